#!/usr/bin/env python3
"""dem_node against hostile input, on a node driven by a test-controlled
/clock: stamps out of ros::Time's range, a clock that restarts below the
sim time or leaps ahead, checkpoints with impossible fields, checkpoint names
that try to leave ~state_dir, FIFOs, and startup with bad parameters. Each
time the node must stay up, refuse with a reason, count it, and leave the
live state as it was."""
import os
import struct
import subprocess
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from visualization_msgs.msg import MarkerArray

from loader_dem.msg import BucketTrajectory
from loader_dem.srv import LoadState, Predict, SaveState
from dem_testing import NODE, SimClock, get_state, scene_plan, trajectory, wait_for


def diagnostics(timeout=10.0):
    msg = rospy.wait_for_message('/diagnostics', DiagnosticArray, timeout=timeout)
    for st in msg.status:
        if st.name.startswith('loader_dem'):
            return {kv.key: kv.value for kv in st.values}
    raise AssertionError('no loader_dem status in /diagnostics')


def dem_node_binary():
    for d in os.environ.get('CMAKE_PREFIX_PATH', '').split(':'):
        p = os.path.join(d, 'lib', 'loader_dem', 'dem_node')
        if os.access(p, os.X_OK):
            return p
    raise AssertionError('dem_node not found on CMAKE_PREFIX_PATH')


class HostileTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.clock = SimClock(100.0)
        for s in ('predict', 'save_state', 'load_state', 'get_state'):
            rospy.wait_for_service(NODE + '/' + s, timeout=60)
        cls.predict = rospy.ServiceProxy(NODE + '/predict', Predict)
        cls.save = rospy.ServiceProxy(NODE + '/save_state', SaveState)
        cls.load = rospy.ServiceProxy(NODE + '/load_state', LoadState)
        cls.state_dir = rospy.get_param(NODE + '/state_dir')
        cls.pub = rospy.Publisher('/bucket_trajectory', BucketTrajectory, queue_size=10)
        wait_for(lambda: cls.pub.get_num_connections() > 0, 10, 'the node to subscribe')
        cls.clock.settle()
        plan = scene_plan()
        cls.x0, cls.z0 = plan.waypoints[0].x, plan.waypoints[0].z

    def send_rejected(self, msg, reason):
        before = get_state()
        self.pub.publish(msg)
        after = wait_for(lambda: (lambda s: s if s.rejected_commands > before.rejected_commands else None)(
            get_state()), 10, 'the command to be rejected')
        self.assertIn(reason, after.last_rejection)
        self.assertEqual(after.accepted_commands, before.accepted_commands)
        self.assertEqual(after.plan_end_time, before.plan_end_time)
        return after

    # 1. stamps out of range

    def test_stamp_far_outside_is_rejected_on_topic_and_predict(self):
        self.clock.run(0.01)
        for secs in (4000000000, 4294967295):
            msg = trajectory([(0.1, self.x0, self.z0, 0.0)], stamp=rospy.Time(secs))
            self.send_rejected(msg, 'limits/max_horizon')
        # a far start with near waypoints, and a near start with a far end
        far_end = trajectory([(0.1, self.x0, self.z0, 0.0), (1e6, self.x0, self.z0, 0.0)])
        self.send_rejected(far_end, 'limits/max_horizon')
        before = get_state()
        res = self.predict(trajectory=trajectory([(0.1, self.x0, self.z0, 0.0)], stamp=rospy.Time(4000000000)),
                           extra_time=0.0, sample_rate=0.0)
        self.assertFalse(res.success)
        self.assertIn('limits/max_horizon', res.message)
        self.assertNotIn('Duration', res.message)
        # numbers in messages are %g: no 300-digit expansion
        res = self.predict(trajectory=trajectory([(0.1, self.x0, self.z0, 0.0)]), extra_time=1e300, sample_rate=0.0)
        self.assertFalse(res.success)
        self.assertIn('1e+300', res.message)
        self.assertLess(len(res.message), 200)
        self.assertEqual(get_state().state_hash, before.state_hash)
        # and the node still steps
        s0 = get_state()
        self.clock.run(0.01)
        self.assertGreater(get_state().sim_time, s0.sim_time)

    # 2. a clock that restarts or leaps

    def test_clock_restart_backward_below_sim_time_and_forward_jump(self):
        self.clock.run(0.05)
        d0 = diagnostics()
        s0 = get_state()
        self.assertGreater(s0.sim_time, 0.02)
        # a restarted simulator: /clock starts again below the sim time
        self.clock.now = rospy.Time.from_sec(0.01)
        self.clock.publish()
        s1 = self.clock.settle()
        self.assertAlmostEqual(s1.sim_time, s0.sim_time, delta=1e-3)  # continuous, re-anchored
        self.clock.run(0.02)
        s2 = get_state()
        self.assertAlmostEqual(s2.sim_time - s1.sim_time, 0.02, delta=1e-4)
        self.assertLess(abs(s2.lag), 1e-3)
        d1 = wait_for(lambda: (lambda d: d if int(d['time_jumps_backward']) > int(d0['time_jumps_backward'])
                               else None)(diagnostics()), 10, 'the backward jump in diagnostics')
        self.assertEqual(int(d1['time_jumps_forward']), int(d0['time_jumps_forward']))
        self.assertEqual(get_state().time_jumps_backward, s0.time_jumps_backward + 1)
        self.assertEqual(get_state().time_jumps_forward, s0.time_jumps_forward)
        # a forward leap: re-anchored too, not simulated
        self.clock.now = rospy.Time.from_sec(1e5)
        self.clock.publish()
        s3 = self.clock.settle(timeout=20)
        self.assertLess(s3.sim_time - s2.sim_time, 0.01)
        d2 = wait_for(lambda: (lambda d: d if int(d['time_jumps_forward']) > int(d1['time_jumps_forward'])
                               else None)(diagnostics()), 10, 'the forward jump in diagnostics')
        self.assertAlmostEqual(float(d2['last_time_jump_s']), 1e5 - 0.03, delta=1.0)
        self.assertEqual(get_state().time_jumps_forward, s0.time_jumps_forward + 1)
        self.clock.run(0.02)
        self.assertAlmostEqual(get_state().sim_time - s3.sim_time, 0.02, delta=1e-4)

    # 3. checkpoints with impossible fields

    def corrupted(self, name, offset, fmt, value):
        with open(os.path.join(self.state_dir, 'good.ckp'), 'rb') as f:
            data = bytearray(f.read())
        data[offset:offset + struct.calcsize(fmt)] = struct.pack(fmt, value)
        with open(os.path.join(self.state_dir, name), 'wb') as f:
            f.write(data)

    def test_corrupted_checkpoint_fields_leave_the_live_state(self):
        self.clock.run(0.01)
        saved = self.save(path='good.ckp')
        self.assertTrue(saved.success, saved.message)
        # layout: magic (8), fingerprint (8), time (f64), step (i64), removed (i64)
        self.corrupted('time_1e10.ckp', 16, '<d', 1e10)
        self.corrupted('time_negative.ckp', 16, '<d', -5.0)
        self.corrupted('step_negative.ckp', 24, '<q', -1)
        self.corrupted('removed_negative.ckp', 32, '<q', -3)
        self.clock.run(0.01)
        before = get_state()
        for name in ('time_1e10.ckp', 'time_negative.ckp', 'step_negative.ckp', 'removed_negative.ckp'):
            res = self.load(path=name)
            self.assertFalse(res.success, name)
            self.assertIn('simulation unchanged', res.message)
            self.assertIn('checkpoint', res.message)
            s = get_state()
            self.assertEqual(s.state_hash, before.state_hash, name)
            self.assertFalse(s.diverged)
        # a markers subscriber afterwards still gets markers
        m = rospy.wait_for_message('/markers', MarkerArray, timeout=10)
        self.assertGreater(len(m.markers), 0)
        self.clock.run(0.01)
        self.assertGreater(get_state().sim_time, before.sim_time)

    # 6. checkpoints stay inside ~state_dir

    def test_names_cannot_leave_state_dir(self):
        outside = tempfile.mkdtemp(prefix='loader_dem_outside_')
        target = os.path.join(outside, 'victim')
        with open(target, 'w') as f:
            f.write('precious')
        rel = os.path.relpath(target, self.state_dir)
        fresh = os.path.join(outside, 'new.ckp')
        for name in (target, fresh, rel, '../x.ckp', 'a/b.ckp', '..', '.', '', 'x\n.ckp'):
            res = self.save(path=name)
            self.assertFalse(res.success, repr(name))
            self.assertIn('not a checkpoint name', res.message)
            res = self.load(path=name)
            self.assertFalse(res.success, repr(name))
            self.assertIn('not a checkpoint name', res.message)
        self.assertFalse(os.path.exists(fresh))
        with open(target) as f:
            self.assertEqual(f.read(), 'precious')
        # a link in state_dir is neither written through nor read
        link = os.path.join(self.state_dir, 'link.ckp')
        if os.path.lexists(link):
            os.unlink(link)
        os.symlink(target, link)
        self.assertFalse(self.save(path='link.ckp').success)
        with open(target) as f:
            self.assertEqual(f.read(), 'precious')
        self.assertTrue(os.path.islink(link))
        # a planted link at NAME.partial is not followed
        planted = os.path.join(self.state_dir, 'fresh.ckp.partial')
        if os.path.lexists(planted):
            os.unlink(planted)
        os.symlink(target, planted)
        res = self.save(path='fresh.ckp')
        self.assertTrue(res.success, res.message)
        with open(target) as f:
            self.assertEqual(f.read(), 'precious')
        self.assertTrue(os.path.isfile(os.path.join(self.state_dir, 'fresh.ckp')))
        # a regular file that is not a checkpoint is not replaced
        notes = os.path.join(self.state_dir, 'notes.txt')
        with open(notes, 'w') as f:
            f.write('precious')
        res = self.save(path='notes.txt')
        self.assertFalse(res.success)
        self.assertIn('not a loader_dem checkpoint', res.message)
        with open(notes) as f:
            self.assertEqual(f.read(), 'precious')
        res = self.save(path='fresh.ckp')  # a checkpoint is
        self.assertTrue(res.success, res.message)
        # a FIFO and a device are not replaced
        fifo = os.path.join(self.state_dir, 'fifo.ckp')
        if not os.path.exists(fifo):
            os.mkfifo(fifo)
        self.assertFalse(self.save(path='fifo.ckp').success)
        self.assertTrue(os.path.exists(fifo) and not os.path.isfile(fifo))
        dev = os.path.join(self.state_dir, 'null.ckp')
        try:
            if not os.path.exists(dev):
                os.mknod(dev, 0o600 | 0o020000, os.makedev(1, 3))  # like /dev/null (as root)
            self.assertFalse(self.save(path='null.ckp').success)
            self.assertFalse(os.path.isfile(dev))
        except PermissionError:
            pass
        # one answer for whatever cannot be read: no existence oracle
        shadow = os.path.join(self.state_dir, 'shadow.ckp')
        if not os.path.lexists(shadow):
            os.symlink('/etc/shadow', shadow)
        os.makedirs(os.path.join(self.state_dir, 'dir.ckp'), exist_ok=True)
        answers = set()
        for name in ('missing.ckp', 'shadow.ckp', 'link.ckp', 'fifo.ckp', 'dir.ckp'):
            res = self.load(path=name)
            self.assertFalse(res.success, name)
            answers.add(res.message.replace(name, 'NAME'))
        self.assertEqual(len(answers), 1, answers)
        self.assertIn('no readable checkpoint', answers.pop())

    # 7. a FIFO blocks nobody

    def test_concurrent_loads_of_a_fifo_return_and_get_state_answers(self):
        fifo = os.path.join(self.state_dir, 'pipe.ckp')
        if not os.path.exists(fifo):
            os.mkfifo(fifo)
        results = []

        def call():
            proxy = rospy.ServiceProxy(NODE + '/load_state', LoadState)
            t0 = time.time()
            res = proxy(path='pipe.ckp')
            results.append((res, time.time() - t0))

        threads = [threading.Thread(target=call) for _ in range(3)]
        for th in threads:
            th.start()
        t0 = time.time()
        s = get_state()  # answered meanwhile
        self.assertLess(time.time() - t0, 5.0)
        self.assertGreater(s.particles, 0)
        for th in threads:
            th.join(10.0)
        self.assertEqual(len(results), 3, 'a load_state call on a FIFO did not return')
        for res, took in results:
            self.assertFalse(res.success)
            self.assertLess(took, 5.0)
            self.assertTrue('no readable checkpoint' in res.message or 'busy' in res.message, res.message)

    # 4. startup errors are printed with the key

    def start_node(self, name, args, params=None, timeout=30.0):
        for k, v in (params or {}).items():
            rospy.set_param('/%s/%s' % (name, k), v)
        out = tempfile.TemporaryFile()
        err = tempfile.TemporaryFile()
        env = dict(os.environ)
        p = subprocess.Popen([dem_node_binary(), '__name:=' + name] + args, stdout=out, stderr=err, env=env)
        return p, out, err

    def finish(self, p, out, err, timeout=30.0):
        rc = p.wait(timeout)
        out.seek(0)
        err.seek(0)
        return rc, out.read().decode(errors='replace'), err.read().decode(errors='replace')

    def test_startup_errors_name_the_key(self):
        cases = [
            ('bad_pose', ['_pose_source:=bogus'], {}, 'pose_source'),
            ('bad_rate', ['_force_rate:=-5'], {}, 'force_rate'),
            ('bad_lag', ['_max_lag:=abc'], {}, 'max_lag'),
            ('str_rate', [], {'force_rate': '50'}, 'force_rate'),
            ('bool_rate', [], {'diagnostics_rate': True}, 'diagnostics_rate'),
            ('int_frame', [], {'pile_frame': 3}, 'pile_frame'),
            # tf2 refuses a frame id with a leading '/' in every lookup
            ('slash_frame', [], {'pile_frame': '/pile', 'pose_source': 'tf'}, 'pile_frame'),
            ('slash_bucket', [], {'bucket_frame': '/pile'}, 'bucket_frame'),
            ('bad_list', [], {'scene_overrides': [1, 2]}, 'scene_overrides'),
            ('not_list', ['_scene_overrides:=pile.count=60'], {}, 'scene_overrides'),
            ('bad_scene', ['_scene:=/nonexistent/scene.yaml'], {}, '/nonexistent/scene.yaml'),
            ('bad_override', [], {'scene_overrides': ['pile.count=-60']}, 'pile.count'),
            ('bad_dir', [], {'state_dir': 'relative/dir'}, 'state_dir'),
            ('tiny_rate', [], {'diagnostics_rate': 1e-300}, 'diagnostics_rate'),
            ('huge_rate', [], {'marker_rate': 1e300}, 'marker_rate'),
            ('tiny_jump', [], {'max_clock_jump': 1e-9}, 'max_clock_jump'),
            ('int_for_list', [], {'limits/max_waypoints': 2.5}, 'limits/max_waypoints'),
            # an arrow of 1e308 m/N times a force is inf in the markers
            ('huge_arrow', [], {'marker_force_scale': 1e308}, 'marker_force_scale'),
            # a denormal rate: its period 1/rate is inf, not "below dt"
            ('denormal_rate', [], {'force_rate': 5e-324}, 'force_rate'),
            # 3e9 settling steps: refused before the pile is built, not hours of settling
            ('long_settle', [], {'scene_overrides': ['time.dt=1e-9']}, 'pile.settle_time'),
        ]
        for name, args, params, key in cases:
            p, out, err = self.start_node(name, args, params)
            rc, o, e = self.finish(p, out, err, timeout=60.0)
            self.assertNotEqual(rc, 0, name)
            self.assertIn(key, e, '%s: stderr %r' % (name, e))
            self.assertIn('startup failed', e, name)

    def test_scoop_commander_refuses_bad_times(self):
        # A NaN timeout never ran out; a NaN lead failed as 'leaves ROS time's range'.
        exe = os.path.join(os.path.dirname(dem_node_binary()), 'scoop_commander')
        for key, value in (('timeout', 'nan'), ('lead', 'nan'), ('hold', '-1'), ('timeout', '0')):
            name = 'commander_%s' % key
            rospy.set_param('/%s/%s' % (name, key), float(value))
            p = subprocess.run([exe, '__name:=' + name], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               timeout=30)
            text = p.stdout.decode(errors='replace')
            self.assertEqual(p.returncode, 1, '%s=%s: %s' % (key, value, text))
            self.assertIn("parameter '%s'" % key, text)
            rospy.delete_param('/%s/%s' % (name, key))

    def test_scene_overrides_as_a_string_and_unknown_params(self):
        name = 'string_overrides'
        p, out, err = self.start_node(name, ['_scene_overrides:=[pile.count=45, pile.settle_time=0.1]',
                                             '_bogus_knob:=1'])
        try:
            from loader_dem.srv import GetState
            rospy.wait_for_service('/%s/get_state' % name, timeout=60)
            s = rospy.ServiceProxy('/%s/get_state' % name, GetState)()
            self.assertEqual(s.particles, 45)
        finally:
            p.send_signal(2)
            rc, o, e = self.finish(p, out, err)
        self.assertIn('unknown parameter /%s/bogus_knob' % name, o + e)

    # the master is watched

    def test_diagnostics_report_master_and_error_counters(self):
        d = diagnostics()
        self.assertEqual(d['master'], 'reachable')
        for key in ('callback_errors', 'time_jumps_backward', 'time_jumps_forward', 'tf_future_stamps',
                    'master_losses'):
            self.assertIn(key, d)
        self.assertEqual(int(d['callback_errors']), 0, d.get('last_callback_error'))

    # the master is watched: a lost and a restarted master are both reported

    def test_lost_and_restarted_master_are_reported(self):
        import socket
        sock = socket.socket()
        sock.bind(('localhost', 0))
        port = sock.getsockname()[1]
        sock.close()
        env = dict(os.environ)
        env['ROS_MASTER_URI'] = 'http://localhost:%d' % port
        env.pop('ROS_IP', None)
        env['ROSCONSOLE_STDOUT_LINE_BUFFERED'] = '1'  # the log is read while the node runs

        def roscore():
            return subprocess.Popen(['rosmaster', '--core', '-p', str(port)], env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

        def master_up():
            try:
                import xmlrpc.client
                xmlrpc.client.ServerProxy(env['ROS_MASTER_URI']).getPid('/test')
                return True
            except Exception:
                return False

        core = roscore()
        out = tempfile.NamedTemporaryFile(delete=False)
        node = None
        try:
            wait_for(master_up, 20, 'a private master')
            node = subprocess.Popen([dem_node_binary(), '__name:=watched',
                                     '_scene_overrides:=[pile.count=20, pile.settle_time=0.05]',
                                     '_warn_period:=0.5', '_diagnostics_rate:=5'],
                                    env=env, stdout=out, stderr=subprocess.STDOUT)

            def log():
                with open(out.name, 'rb') as f:
                    return f.read().decode(errors='replace')
            wait_for(lambda: 'particles' in log(), 30, 'the watched node to start')
            core.send_signal(2)
            core.wait(20)
            wait_for(lambda: 'is unreachable' in log(), 15, 'the unreachable-master warning')
            self.assertIsNone(node.poll())  # still running
            core = roscore()
            wait_for(master_up, 20, 'the restarted master')
            wait_for(lambda: 'does not know this node' in log(), 15, 'the restarted-master warning')
            self.assertIsNone(node.poll())
        finally:
            if node is not None:
                node.send_signal(2)
                try:
                    node.wait(20)
                except subprocess.TimeoutExpired:
                    node.kill()
            core.send_signal(2)
            try:
                core.wait(20)
            except subprocess.TimeoutExpired:
                core.kill()
            os.unlink(out.name)


if __name__ == '__main__':
    rospy.init_node('test_hostile')
    rostest.rosrun('loader_dem', 'hostile', HostileTest)
