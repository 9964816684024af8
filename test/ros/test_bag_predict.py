#!/usr/bin/env python3
"""bag_predict turns a bag with N bucket commands (or a tf recording) into a
bag with the expected ResistiveForce and WrenchStamped messages, without a
master and faster than real time."""
import math
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag
import rospkg
import rospy
import rostest
from catkin.find_in_workspaces import find_in_workspaces
from geometry_msgs.msg import TransformStamped
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from dem_testing import trajectory, wait_for

T0 = rospy.Time(1000)
SCENE_SETS = ['--set', 'pile.count=60', '--set', 'pile.settle_time=0.2']
X0 = -0.03  # left of the 60-disc pile's toe (x = 0)


def bag_predict():
    if os.environ.get('LOADER_DEM_BAG_PREDICT'):  # another build of it, to compare
        return os.environ['LOADER_DEM_BAG_PREDICT']
    found = find_in_workspaces(['libexec'], 'loader_dem', 'bag_predict', first_matching_workspace_only=True)
    assert found, 'bag_predict not built'
    return found[0]


def command(inp, out, *extra):
    scene = os.path.join(rospkg.RosPack().get_path('loader_dem'), 'config', 'paper.yaml')
    return [bag_predict(), inp, out, '--scene', scene] + SCENE_SETS + list(extra)


ENV = dict(os.environ, ROS_MASTER_URI='http://127.0.0.1:1')  # no master reachable


def run(inp, out, *extra, timeout=120):
    p = subprocess.run(command(inp, out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV,
                       timeout=timeout)
    return p.returncode, p.stdout.decode(), p.stderr.decode()


def temporaries(folder):
    return [f for f in os.listdir(folder) if f.endswith('.partial')]


def tf_bag(path, n=51, extra=()):
    """0.5 s of pile -> bucket tf at 100 Hz, 0.1 m/s into the pile, plus `extra` (topic, msg, t)."""
    with rosbag.Bag(path, 'w') as b:
        for k in range(n):
            t = T0 + rospy.Duration(0.01 * k)
            ts = TransformStamped()
            ts.header.stamp = t
            ts.header.frame_id = 'pile'
            ts.child_frame_id = 'bucket'
            ts.transform.translation.x = X0 + 0.1 * 0.01 * k
            ts.transform.rotation.w = 1.0
            b.write('/tf', TFMessage(transforms=[ts]), t)
        for topic, msg, t in extra:
            b.write(topic, msg, t)


def good_commands(path):
    with rosbag.Bag(path, 'w') as b:
        b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)]), T0)
        b.write('/bucket_trajectory', trajectory([(0.1, 0.0, 0.01, 0.0)]), T0 + rospy.Duration(0.2))


def read(path):
    with rosbag.Bag(path) as b:
        return [(topic, msg, t) for topic, msg, t in b.read_messages()]


class BagPredictTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix='loader_dem_bag_')

    def check_output(self, msgs, expected):
        forces = [(m, t) for topic, m, t in msgs if topic == '/resistive_force']
        wrenches = [(m, t) for topic, m, t in msgs if topic == '/wrench']
        self.assertEqual(len(forces), expected)
        self.assertEqual(len(wrenches), expected)
        for k, (f, t) in enumerate(forces):
            self.assertEqual(f.header.frame_id, 'pile')
            self.assertEqual(t, f.header.stamp)   # recorded at the time it belongs to
            self.assertAlmostEqual((f.header.stamp - T0).to_sec(), f.sim_time, delta=1e-6)
            self.assertAlmostEqual(f.sim_time, 0.01 * (k + 1), delta=1e-6)
            self.assertTrue(all(math.isfinite(v) for v in (f.force_x, f.force_z, f.filtered_force_x,
                                                           f.torque_y, f.x_over_l)))
        for (w, t), (f, _) in zip(wrenches, forces):
            self.assertEqual(w.header.frame_id, 'bucket')
            self.assertEqual(w.header.stamp, f.header.stamp)
        return [f for f, _ in forces]

    def test_trajectories(self):
        inp = os.path.join(self.tmp, 'commands.bag')
        out = os.path.join(self.tmp, 'forces.bag')
        with rosbag.Bag(inp, 'w') as b:
            # 4 commands: move to the toe, penetrate 5 cm (stamped at its start),
            # lift, and a bad one (NaN) that must be rejected.
            b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)]), T0)
            t1 = T0 + rospy.Duration(0.2)
            b.write('/bucket_trajectory', trajectory([(0.0, 0.0, 0.0, 0.0), (0.3, 0.05, 0.0, 0.0)],
                                                     stamp=t1), t1)
            b.write('/bucket_trajectory', trajectory([(0.2, 0.05, 0.03, 0.0)]), T0 + rospy.Duration(0.5))
            b.write('/bucket_trajectory', trajectory([(0.1, float('nan'), 0.0, 0.0)]),
                    T0 + rospy.Duration(0.6))
            b.write('/other', String(data='ignored'), T0 + rospy.Duration(0.6))
        rc, stdout, stderr = run(inp, out, '--extra', '0.1')
        self.assertEqual(rc, 0, stderr)
        self.assertIn('4 trajectories (3 accepted, 1 rejected)', stdout)
        # the lift ends at 0.7 s, plus 0.1 s: 80 samples at 100 Hz
        forces = self.check_output(read(out), 80)
        by_t = {round(f.sim_time, 2): f for f in forces}
        self.assertAlmostEqual(by_t[0.2].bucket_x, 0.0, delta=1e-9)
        self.assertAlmostEqual(by_t[0.5].bucket_x, 0.05, delta=1e-9)
        self.assertAlmostEqual(by_t[0.8].bucket_z, 0.03, delta=1e-9)
        xl = [by_t[round(0.2 + 0.01 * k, 2)].x_over_l for k in range(31)]
        self.assertTrue(all(b >= a - 1e-12 for a, b in zip(xl, xl[1:])))
        self.assertGreater(xl[-1], xl[0] + 0.3)
        speed = float(re.search(r'\(([0-9.e+-]+)x real time\)', stdout).group(1))
        rospy.loginfo('bag_predict: %s', stdout.strip())
        self.assertGreater(speed, 1.0)

    def test_tf(self):
        inp = os.path.join(self.tmp, 'tf.bag')
        out = os.path.join(self.tmp, 'tf_forces.bag')
        with rosbag.Bag(inp, 'w') as b:
            for k in range(51):  # 0.5 s at 100 Hz, 0.1 m/s into the pile
                t = T0 + rospy.Duration(0.01 * k)
                ts = TransformStamped()
                ts.header.stamp = t
                ts.header.frame_id = 'pile'
                ts.child_frame_id = 'bucket'
                ts.transform.translation.x = X0 + 0.1 * 0.01 * k
                ts.transform.rotation.w = 1.0
                b.write('/tf', TFMessage(transforms=[ts]), t)
        rc, stdout, stderr = run(inp, out, '--source', 'tf')
        self.assertEqual(rc, 0, stderr)
        forces = self.check_output(read(out), 50)
        self.assertAlmostEqual(forces[-1].bucket_x, X0 + 0.05, delta=1e-6)
        self.assertAlmostEqual(forces[24].bucket_x, X0 + 0.025, delta=1e-6)

    def test_bad_input(self):
        rc, _, _ = run(os.path.join(self.tmp, 'missing.bag'), os.path.join(self.tmp, 'x.bag'))
        self.assertEqual(rc, 2)

    def test_settling_over_its_step_budget_is_refused_before_building(self):
        # 0.2 s of settling at dt 1e-9 s is 2e8 steps: refused (the node's
        # startup and ~reset build through the same function).
        inp = os.path.join(self.tmp, 'settle.bag')
        tf_bag(inp, 51)
        out = os.path.join(self.tmp, 'settle_out.bag')
        rc, _, stderr = run(inp, out, '--source', 'tf', '--set', 'time.dt=1e-9', timeout=60)
        self.assert_refused(rc, stderr, out, ['settling', 'pile.settle_time', 'time.dt', '1e+08'])

    def test_frames_must_differ(self):
        # The same frame twice is an identity transform: the bucket would sit
        # at the pile's origin for the whole bag. Refused, as the node does.
        inp = os.path.join(self.tmp, 'frames.bag')
        tf_bag(inp, 51)
        out = os.path.join(self.tmp, 'frames_out.bag')
        for frames in (('pile', 'pile'), ('a', 'a'), ('', 'bucket'), ('pile', '')):
            rc, _, stderr = run(inp, out, '--source', 'tf', '--pile-frame', frames[0], '--bucket-frame', frames[1])
            self.assert_refused(rc, stderr, out, ['--pile-frame', '--bucket-frame', 'different'])

    def folder(self, name):
        d = os.path.join(self.tmp, name)
        os.mkdir(d)
        return d

    def assert_refused(self, rc, stderr, out, words, old=None):
        """Exit 2 with a message holding `words`, OUT absent (or still `old`), no temporary."""
        self.assertEqual(rc, 2, stderr)
        for w in words:
            self.assertIn(w, stderr)
        self.assertNotIn('terminate called', stderr)
        if old is None:
            self.assertFalse(os.path.lexists(out), out)
        else:
            with open(out, 'rb') as f:
                self.assertEqual(f.read(), old)
        self.assertEqual(temporaries(os.path.dirname(out)), [])

    def test_stamp_out_of_duration_range(self):
        # A trajectory stamped 4e9 s, 4e9 - 1000 s after the bag's start:
        # exit 2 before any stepping, and an existing OUT is left as it was.
        d = self.folder('huge_stamp')
        inp, out = os.path.join(d, 'in.bag'), os.path.join(d, 'out.bag')
        with rosbag.Bag(inp, 'w') as b:
            b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)]), T0)
            b.write('/bucket_trajectory', trajectory([(0.0, 0.0, 0.0, 0.0), (0.1, 0.01, 0.0, 0.0)],
                                                     stamp=rospy.Time(4000000000)), T0 + rospy.Duration(0.1))
        with open(out, 'wb') as f:
            f.write(b'an earlier result')
        t = time.monotonic()
        rc, _, stderr = run(inp, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['trajectory 1', '--max-duration 3600 s', '4e+09'],
                            old=b'an earlier result')
        self.assertIsNone(re.search(r'[0-9]{11,}', stderr), stderr)  # %g numbers, not 1e300 in full
        # The same for a message received at 4e9 s (ros::Duration overflow in the span).
        late = os.path.join(d, 'late.bag')
        with rosbag.Bag(late, 'w') as b:
            b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)]), T0)
            b.write('/other', String(data='late'), rospy.Time(4000000000))
        rc, _, stderr = run(late, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['spans 4e+09 s', '--max-duration 3600 s'], old=b'an earlier result')
        self.assertLess(time.monotonic() - t, 20.0)

    def test_span_limit(self):
        # A bag whose messages span 5000 s (one received 5000 s late), or a
        # trajectory stamped 4000 s after the start: refused at once.
        d = self.folder('span')
        inp, out = os.path.join(d, 'in.bag'), os.path.join(d, 'out.bag')
        with rosbag.Bag(inp, 'w') as b:
            b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)]), T0)
            b.write('/other', String(data='late'), T0 + rospy.Duration(5000))
        t = time.monotonic()
        rc, _, stderr = run(inp, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['spans 5000 s', '--max-duration 3600 s'])
        stamped = os.path.join(d, 'stamped.bag')
        with rosbag.Bag(stamped, 'w') as b:
            b.write('/bucket_trajectory', trajectory([(0.0, 0.0, 0.0, 0.0), (0.1, 0.01, 0.0, 0.0)],
                                                     stamp=T0 + rospy.Duration(4000)), T0)
        rc, _, stderr = run(stamped, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['trajectory 0', 'ends at 4000.1 s'])
        # --extra counts, and a smaller limit applies to a short bag too.
        rc, _, stderr = run(inp, out, '--max-duration', '1e5', '--extra', '1e300', timeout=60)
        self.assertEqual(rc, 2, stderr)
        good = os.path.join(d, 'good.bag')
        good_commands(good)
        rc, _, stderr = run(good, out, '--max-duration', '0.25', timeout=60)
        self.assert_refused(rc, stderr, out, ['ends at 0.3 s', '--max-duration 0.25 s'])
        self.assertLess(time.monotonic() - t, 40.0)

    def test_tf_stamps_out_of_range(self):
        # One pile -> bucket transform stamped 3e9 s in a good tf recording:
        # ignored with a warning (tf2's 32-bit time arithmetic would throw).
        d = self.folder('tf_stamp')
        inp, out = os.path.join(d, 'in.bag'), os.path.join(d, 'out.bag')
        bad = TransformStamped()
        bad.header.stamp = rospy.Time(3000000000)
        bad.header.frame_id = 'pile'
        bad.child_frame_id = 'bucket'
        bad.transform.rotation.w = 1.0
        bad_nsec = TransformStamped()
        bad_nsec.header.stamp = rospy.Time(1000, 0)
        bad_nsec.header.stamp.nsecs = 1500000000  # not normalized: as a corrupted bag can hold it
        bad_nsec.header.frame_id = 'pile'
        bad_nsec.child_frame_id = 'bucket'
        bad_nsec.transform.rotation.w = 1.0
        late_static = TransformStamped()  # a static transform's stamp does not matter
        late_static.header.stamp = rospy.Time(4294967000)
        late_static.header.frame_id = 'world'
        late_static.child_frame_id = 'pile'
        late_static.transform.rotation.w = 1.0
        tf_bag(inp, extra=[('/tf', TFMessage(transforms=[bad]), T0 + rospy.Duration(0.25)),
                           ('/tf', TFMessage(transforms=[bad_nsec]), T0 + rospy.Duration(0.3)),
                           ('/tf_static', TFMessage(transforms=[late_static]), T0)])
        rc, _, stderr = run(inp, out, '--source', 'tf', timeout=60)
        self.assertEqual(rc, 0, stderr)
        self.assertIn('ignored 2 of 54 transforms', stderr)
        forces = self.check_output(read(out), 50)
        self.assertAlmostEqual(forces[-1].bucket_x, X0 + 0.05, delta=1e-6)
        self.assertEqual(temporaries(d), [])

    def test_output_is_input(self):
        # OUT naming the input in any way (same path, ./path, a hard link, a
        # symbolic link) is refused and the recording is kept byte for byte.
        d = self.folder('same')
        inp = os.path.join(d, 'x.bag')
        good_commands(inp)
        with open(inp, 'rb') as f:
            original = f.read()
        os.link(inp, os.path.join(d, 'hard.bag'))
        os.symlink('x.bag', os.path.join(d, 'soft.bag'))
        cwd = os.getcwd()
        os.chdir(d)
        try:
            for out in (inp, './x.bag', os.path.join(d, '.', 'x.bag'), 'hard.bag'):
                rc, _, stderr = run(inp, out, timeout=60)
                self.assertEqual(rc, 2, out + ': ' + stderr)
                self.assertIn('is the input bag', stderr)
            rc, _, stderr = run('soft.bag', 'x.bag', timeout=60)  # the input through a link
            self.assertEqual(rc, 2, stderr)
            self.assertIn('is the input bag', stderr)
            rc, _, stderr = run(inp, 'soft.bag', timeout=60)
            self.assertEqual(rc, 2, stderr)
            self.assertIn('symbolic link', stderr)
        finally:
            os.chdir(cwd)
        with open(inp, 'rb') as f:
            self.assertEqual(f.read(), original)
        self.assertEqual(temporaries(d), [])
        self.assertEqual(len(read(inp)), 2)

    def test_output_kinds(self):
        # OUT may not be a directory, a symbolic link (its target stays), a
        # device or a FIFO (which would block); none is touched.
        d = self.folder('kinds')
        inp = os.path.join(d, 'in.bag')
        good_commands(inp)
        target = os.path.join(d, 'target')
        with open(target, 'wb') as f:
            f.write(b'keep')
        os.symlink(target, os.path.join(d, 'link.bag'))
        os.mkfifo(os.path.join(d, 'fifo.bag'))
        os.mkdir(os.path.join(d, 'dir.bag'))
        for name, words in (('dir.bag', 'directory'), ('link.bag', 'symbolic link'),
                            ('fifo.bag', 'not a regular file'), ('/dev/null', 'not a regular file')):
            rc, _, stderr = run(inp, os.path.join(d, name), timeout=30)
            self.assertEqual(rc, 2, name + ': ' + stderr)
            self.assertIn(words, stderr)
        with open(target, 'rb') as f:
            self.assertEqual(f.read(), b'keep')
        self.assertTrue(os.path.isdir(os.path.join(d, 'dir.bag')))
        self.assertEqual(temporaries(d), [])
        # A folder that does not exist: exit 2, a message.
        rc, _, stderr = run(inp, os.path.join(d, 'nowhere', 'out.bag'), timeout=30)
        self.assertEqual(rc, 2, stderr)
        self.assertIn('cannot write OUT', stderr)

    def test_input_not_regular(self):
        # A FIFO (which would block rosbag forever), a directory or a device as IN: exit 2 at once.
        d = self.folder('in_kinds')
        os.mkfifo(os.path.join(d, 'fifo.bag'))
        for name in ('fifo.bag', '.', '/dev/zero'):
            rc, _, stderr = run(os.path.join(d, name), os.path.join(d, 'out.bag'), timeout=30)
            self.assertEqual(rc, 2, name + ': ' + stderr)
            self.assertIn('not a regular file', stderr)
        self.assertEqual(os.listdir(d), ['fifo.bag'])

    def test_nothing_to_replay(self):
        # No BucketTrajectory at all, --topic naming a topic of another type,
        # --source tf without pile -> bucket, or no accepted trajectory: exit 2, no OUT.
        d = self.folder('nothing')
        out = os.path.join(d, 'out.bag')
        only = os.path.join(d, 'strings.bag')
        with rosbag.Bag(only, 'w') as b:
            b.write('/x', String(data='a'), T0)
            b.write('/x', String(data='b'), T0 + rospy.Duration(0.3))
        rc, _, stderr = run(only, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['no loader_dem/BucketTrajectory messages', '/x (std_msgs/String)'])
        mixed = os.path.join(d, 'mixed.bag')
        with rosbag.Bag(mixed, 'w') as b:
            b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)]), T0)
            b.write('/x', String(data='a'), T0 + rospy.Duration(0.1))
        rc, _, stderr = run(mixed, out, '--topic', '/x', timeout=60)
        self.assert_refused(rc, stderr, out, ['topic /x carries std_msgs/String, not loader_dem/BucketTrajectory'])
        rc, _, stderr = run(mixed, out, '--topic', '/y', timeout=60)
        self.assert_refused(rc, stderr, out, ['no messages on topic /y'])
        rc, _, stderr = run(mixed, out, '--source', 'tf', timeout=60)
        self.assert_refused(rc, stderr, out, ['no pile -> bucket transform'])
        other_tf = os.path.join(d, 'other_tf.bag')
        ts = TransformStamped()
        ts.header.stamp = T0
        ts.header.frame_id = 'world'
        ts.child_frame_id = 'pile'
        ts.transform.rotation.w = 1.0
        with rosbag.Bag(other_tf, 'w') as b:
            b.write('/tf', TFMessage(transforms=[ts]), T0)
            b.write('/tf', TFMessage(transforms=[ts]), T0 + rospy.Duration(0.2))
        rc, _, stderr = run(other_tf, out, '--source', 'tf', timeout=60)
        self.assert_refused(rc, stderr, out, ['no pile -> bucket transform', 'world'])
        rejected = os.path.join(d, 'rejected.bag')
        with rosbag.Bag(rejected, 'w') as b:
            b.write('/bucket_trajectory', trajectory([(0.2, 1e300, 0.0, 0.0)]), T0)
            b.write('/bucket_trajectory', trajectory([(0.2, 0.0, 0.0, 0.0)], frame='world'), T0)
        rc, _, stderr = run(rejected, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['none of its 2 trajectories was accepted', '1e+300'])
        self.assertIsNone(re.search(r'[0-9]{11,}', stderr), stderr)

    def test_corrupted_bag(self):
        # Truncated, garbage, a bad length or offset in the header: exit 2
        # and a message, at once, OUT untouched.
        d = self.folder('corrupted')
        good, out = os.path.join(d, 'good.bag'), os.path.join(d, 'out.bag')
        good_commands(good)
        with open(good, 'rb') as f:
            data = f.read()
        bad = os.path.join(d, 'bad.bag')
        index_pos = data.find(b'index_pos=') + len(b'index_pos=')
        cases = {'truncated': data[:len(data) // 2], 'garbage': b'#ROSBAG V2.0\n' + b'\xff' * 100,
                 'empty': b'', 'not a bag': b'hello\n' * 10,
                 'index_pos': data[:index_pos] + struct.pack('<Q', len(data) + 100) + data[index_pos + 8:],
                 'header length': data[:13] + struct.pack('<I', 0xfffffff0) + data[17:]}
        for what, content in cases.items():
            with open(bad, 'wb') as f:
                f.write(content)
            t = time.monotonic()
            rc, _, stderr = run(bad, out, timeout=60)
            self.assertEqual(rc, 2, what + ': ' + stderr)
            self.assertTrue(stderr.strip(), what)
            self.assertFalse(os.path.lexists(out), what)
            self.assertLess(time.monotonic() - t, 20.0, what)
        self.assertEqual(temporaries(d), [])

    def test_reader_crash(self):
        # Index offsets pointing 2 GB into compressed chunks make rosbag read
        # outside its buffer (SIGSEGV): the reader process dies, bag_predict
        # says so and exits 2.
        d = self.folder('reader_crash')
        plain, lz4, out = (os.path.join(d, n) for n in ('plain.bag', 'lz4.bag', 'out.bag'))
        good_commands(plain)
        with rosbag.Bag(plain) as i, rosbag.Bag(lz4, 'w', compression='lz4') as o:
            for topic, msg, t in i.read_messages():
                o.write(topic, msg, t)
        with open(lz4, 'rb') as f:
            data = bytearray(f.read())
        pos, entries = 13, 0
        while pos + 4 <= len(data):  # top-level records; index data (op 0x04): 12-byte entries
            hlen = struct.unpack_from('<I', data, pos)[0]
            header = bytes(data[pos + 4:pos + 4 + hlen])
            dlen = struct.unpack_from('<I', data, pos + 4 + hlen)[0]
            start = pos + 8 + hlen
            if b'op=\x04' in header:
                for k in range(dlen // 12):
                    struct.pack_into('<I', data, start + 12 * k + 8, 0x80000000)
                    entries += 1
            pos = start + dlen
        self.assertGreater(entries, 0)
        with open(lz4, 'wb') as f:
            f.write(data)
        t = time.monotonic()
        rc, _, stderr = run(lz4, out, timeout=60)
        self.assert_refused(rc, stderr, out, ['corrupted bag', 'the bag reader crashed with SIG'])
        self.assertLess(time.monotonic() - t, 20.0)

    def test_read_timeout(self):
        # A reader slower than --read-timeout is killed: exit 2, a message, no OUT.
        d = self.folder('read_timeout')
        inp, out = os.path.join(d, 'in.bag'), os.path.join(d, 'out.bag')
        good_commands(inp)
        rc, _, stderr = run(inp, out, '--read-timeout', '1e-6', timeout=60)
        self.assert_refused(rc, stderr, out, ['took longer than --read-timeout 1e-06 s'])
        rc, _, stderr = run(inp, out, '--read-timeout', '0', timeout=60)
        self.assertEqual(rc, 2, stderr)
        self.assertIn("bad or incomplete argument '--read-timeout'", stderr)

    def test_signal_removes_temporary(self):
        # SIGTERM or SIGINT while the output is being written: the temporary
        # is removed, OUT keeps its old content.
        d = self.folder('signal')
        inp, out = os.path.join(d, 'in.bag'), os.path.join(d, 'out.bag')
        good_commands(inp)
        for sig in (signal.SIGTERM, signal.SIGINT):
            with open(out, 'wb') as f:
                f.write(b'old')
            p = subprocess.Popen(command(inp, out, '--extra', '600', '--set', 'sleep.enabled=false'),
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV)
            try:
                wait_for(lambda: temporaries(d), timeout=60, what='the temporary output', period=0.01)
                time.sleep(0.2)
                p.send_signal(sig)
                p.wait(timeout=30)
            finally:
                if p.poll() is None:
                    p.kill()
                p.stderr.close()
            self.assertEqual(p.returncode, -sig)
            self.assertEqual(temporaries(d), [])
            with open(out, 'rb') as f:
                self.assertEqual(f.read(), b'old')

    def test_fuzz_corrupted_bags(self):
        # Corruptions of a good bag (fixed seed) and the committed regression
        # corpus: no crash, no hang, no output left by a failed run.
        sys.path.insert(0, os.path.join(rospkg.RosPack().get_path('loader_dem'), 'fuzz', 'bag'))
        import bag_fuzz
        failures, st = bag_fuzz.fuzz(runs=int(os.environ.get('BAG_FUZZ_RUNS', '60')), seed=7, budget=60.0,
                                     timeout=20.0, exe=bag_predict(), log=rospy.loginfo)
        rospy.loginfo('bag fuzz: %s', st)
        self.assertEqual(failures, [])
        self.assertEqual(st['runs'], st['planned'])  # all ran inside the budget
        self.assertGreater(st['codes'][0], 0)   # some corruptions leave a usable bag
        self.assertGreater(st['codes'][2], 0)   # and some are refused


if __name__ == '__main__':
    rospy.init_node('test_bag_predict')
    rostest.rosrun('loader_dem', 'bag_predict', BagPredictTest)
