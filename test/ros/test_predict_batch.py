#!/usr/bin/env python3
"""~predict_batch on a node driven by a test-controlled /clock (a frozen
clock freezes the live simulation, so "untouched" is checked by comparing
state hashes), and the live scoop metrics in ~get_state."""
import math
import os
import threading
import time
import unittest
import xmlrpc.client

import rosgraph
import rosnode
import rospy
import rostest
from std_srvs.srv import Trigger

from loader_dem.msg import BucketTrajectory
from loader_dem.srv import Predict, PredictBatch
from dem_testing import NODE, SimClock, get_state, scene_plan, trajectory, wait_for

PROFILE = ('time', 'x_over_l', 'force_x', 'force_z', 'torque_y', 'filtered_force_x', 'filtered_force_z')
METRICS = ('peak_resistive_force', 'mean_resistive_force', 'work', 'payload', 'fill_ratio', 'spilled_mass',
           'max_torque')
MAX_CANDIDATES = 64    # limits/max_batch_candidates in config/node.yaml
MAX_SECONDS = 120.0    # limits/max_batch_seconds
MAX_PREDICT = 30.0     # limits/max_predict_time


PREDICT_NICE = 10      # predict_nice


def node_pid():
    uri = rosnode.get_api_uri(rosgraph.Master(rospy.get_name()), NODE, skip_cache=True)
    code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
    assert code == 1, msg
    return pid


def thread_nices(pid):
    """The Linux niceness of each thread of process pid."""
    out = []
    for tid in os.listdir('/proc/%d/task' % pid):
        try:
            with open('/proc/%d/task/%s/stat' % (pid, tid)) as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue  # the thread ended meanwhile
        out.append(int(fields[16]))  # field 19 of stat(5), counted from field 3
    return out


class PredictBatchTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.clock = SimClock(100.0)
        for s in ('predict', 'predict_batch', 'reset', 'get_state'):
            rospy.wait_for_service(NODE + '/' + s, timeout=60)
        cls.predict = rospy.ServiceProxy(NODE + '/predict', Predict)
        cls.batch = rospy.ServiceProxy(NODE + '/predict_batch', PredictBatch)
        cls.reset = rospy.ServiceProxy(NODE + '/reset', Trigger)
        cls.clock.settle()
        plan = scene_plan()
        cls.x0, cls.z0 = plan.waypoints[0].x, plan.waypoints[0].z

    def fresh(self):
        res = self.reset()
        self.assertTrue(res.success, res.message)
        self.clock.settle()
        self.clock.run(0.02)
        return get_state()

    def scoop(self, depth, lift, t=0.3):
        return trajectory([(t, self.x0 + depth, self.z0, 0.0), (t + 0.05, self.x0 + depth, self.z0 + lift, 0.0)])

    def assert_untouched(self, before):
        after = get_state()
        self.assertEqual(after.state_hash, before.state_hash)
        self.assertEqual(after.sim_time, before.sim_time)
        self.assertEqual(after.plan_end_time, before.plan_end_time)

    def test_bad_candidate_rejected_by_index_others_equal_predict(self):
        before = self.fresh()
        good = [self.scoop(0.07, 0.01), self.scoop(0.05, 0.02)]
        bad = trajectory([(0.3, 100.0, self.z0, 0.0)])  # outside the workspace
        res = self.batch(trajectories=[good[0], bad, good[1]], ids=[], extra_time=0.05, sample_rate=0.0)
        self.assertTrue(res.success, res.message)
        rospy.loginfo('predict_batch: %s', res.message)
        self.assert_untouched(before)
        self.assertEqual(res.start_hash, before.state_hash)
        self.assertAlmostEqual(res.start_time, before.sim_time, places=12)
        self.assertEqual([c.id for c in res.candidates], ['0', '1', '2'])
        rejected = res.candidates[1]
        self.assertFalse(rejected.accepted)
        self.assertIn('candidate 1', rejected.error)
        self.assertIn('workspace', rejected.error)
        self.assertEqual(len(rejected.time), 0)
        self.assertGreaterEqual(res.threads, 1)
        self.assertGreater(res.wall_seconds, 0.0)
        self.assertGreater(res.candidate_seconds_per_wall_second, 0.0)
        self.assertGreater(res.cpu_seconds, 0.0)
        total = 0.0
        for k, traj in ((0, good[0]), (2, good[1])):
            c = res.candidates[k]
            self.assertTrue(c.accepted, c.error)
            self.assertTrue(c.guard_ok, c.error)
            self.assertEqual(c.error, '')
            single = self.predict(trajectory=traj, extra_time=0.05, sample_rate=0.0)
            self.assertTrue(single.success, single.message)
            self.assertGreaterEqual(len(c.time), 34)
            for name in PROFILE:  # the same numbers ~predict gives
                self.assertEqual(list(getattr(c, name)), list(getattr(single, name)), (k, name))
            self.assertAlmostEqual(c.predicted_seconds, single.predicted_seconds, delta=1e-9)
            for name in METRICS:
                self.assertTrue(math.isfinite(getattr(c, name)), name)
            self.assertGreater(c.peak_resistive_force, 0.0)
            self.assertGreaterEqual(c.payload, 0.0)
            self.assertTrue(0.0 <= c.fill_ratio <= 1.0, c.fill_ratio)
            total += c.predicted_seconds
        self.assertAlmostEqual(res.predicted_seconds, total, delta=1e-9)
        self.assert_untouched(before)

    def test_ids(self):
        before = self.fresh()
        res = self.batch(trajectories=[self.scoop(0.05, 0.0), self.scoop(0.06, 0.0)], ids=['shallow', 'deep'],
                         extra_time=0.0, sample_rate=50.0)
        self.assertTrue(res.success, res.message)
        self.assertEqual([c.id for c in res.candidates], ['shallow', 'deep'])
        self.assertTrue(all(c.accepted for c in res.candidates))
        for c in res.candidates:  # 50 Hz of the 0.35 s candidate
            self.assertTrue(all(abs((b - a) - 0.02) < 1e-9 for a, b in zip(c.time, c.time[1:])))
        for ids in (['one'], ['same', 'same']):
            res = self.batch(trajectories=[self.scoop(0.05, 0.0), self.scoop(0.06, 0.0)], ids=ids,
                             extra_time=0.0, sample_rate=0.0)
            self.assertFalse(res.success)
            self.assertEqual(len(res.candidates), 0)
        self.assert_untouched(before)

    def test_refused_whole_over_the_budget(self):
        before = self.fresh()
        res = self.batch(trajectories=[self.scoop(0.05, 0.0)] * (MAX_CANDIDATES + 1), ids=[], extra_time=0.0,
                         sample_rate=0.0)
        self.assertFalse(res.success)
        self.assertIn('limits/max_batch_candidates', res.message)
        self.assertIn(str(MAX_CANDIDATES + 1), res.message)
        self.assertEqual(len(res.candidates), 0)
        # Each alone within max_predict_time, together over max_batch_seconds.
        extra = MAX_PREDICT - 1.0
        n = int(MAX_SECONDS // extra) + 1
        res = self.batch(trajectories=[self.scoop(0.05, 0.0)] * n, ids=[], extra_time=extra, sample_rate=0.0)
        self.assertFalse(res.success)
        self.assertIn('limits/max_batch_seconds', res.message)
        self.assertIn('%g' % MAX_SECONDS, res.message)
        self.assertEqual(len(res.candidates), 0)
        # Within the seconds, over the samples a response may hold (at 1e5 Hz, 4 x 3 s and more):
        # refused whole before anything runs, and so is ~predict's one candidate.
        res = self.batch(trajectories=[self.scoop(0.05, 0.0)] * 4, ids=[], extra_time=3.0, sample_rate=1e5)
        self.assertFalse(res.success)
        self.assertIn('limits/max_response_samples', res.message)
        self.assertEqual(len(res.candidates), 0)
        one = self.predict(trajectory=self.scoop(0.05, 0.0), extra_time=MAX_PREDICT - 15.0, sample_rate=1e5)
        self.assertFalse(one.success)
        self.assertIn('limits/max_response_samples', one.message)
        self.assertEqual(len(one.time), 0)
        # One over max_predict_time alone: rejected by its index, the other runs.
        res = self.batch(trajectories=[self.scoop(0.05, 0.0), self.scoop(0.05, 0.0, t=MAX_PREDICT + 1.0)],
                         ids=[], extra_time=0.0, sample_rate=0.0)
        self.assertTrue(res.success, res.message)
        self.assertTrue(res.candidates[0].accepted)
        self.assertFalse(res.candidates[1].accepted)
        self.assertIn('limits/max_predict_time', res.candidates[1].error)
        for bad in (float('nan'), -1.0):
            res = self.batch(trajectories=[self.scoop(0.05, 0.0)], ids=[], extra_time=bad, sample_rate=0.0)
            self.assertFalse(res.success)
        self.assertFalse(self.batch(trajectories=[], ids=[], extra_time=0.0, sample_rate=0.0).success)
        for bad in (float('nan'), -1e-9, 0.01):
            res = self.batch(trajectories=[self.scoop(0.05, 0.0)], ids=[], extra_time=0.0, sample_rate=0.0,
                             share_tolerance=bad)
            self.assertFalse(res.success)
            self.assertIn('share_tolerance', res.message)
        self.assert_untouched(before)

    def test_the_live_simulation_goes_on_during_a_batch(self):
        self.fresh()
        # Long candidates: the batch runs for seconds of wall time.
        trajs = [self.scoop(0.05 + 0.01 * k, 0.02) for k in range(4)]
        out = {}
        worker = threading.Thread(target=lambda: out.update(res=self.batch(
            trajectories=trajs, ids=[], extra_time=MAX_SECONDS / 4 - 1.0, sample_rate=10.0)))
        worker.start()
        time.sleep(0.5)
        self.assertTrue(worker.is_alive(), 'the batch ended too soon to tell')
        # Another slow service answers busy at once; the live simulation follows the clock.
        busy = self.predict(trajectory=trajs[0], extra_time=0.0, sample_rate=0.0)
        self.assertFalse(busy.success)
        self.assertIn('busy', busy.message)
        # The workers run below the node's priority (predict_nice, default 10).
        nices = thread_nices(node_pid())
        base = min(nices)  # the node's own threads
        want = min(19, base + PREDICT_NICE)  # Linux niceness stops at 19
        if want > base:
            self.assertGreaterEqual(nices.count(want), 2, nices)  # the batch's thread and a worker
        s0 = get_state()
        self.clock.run(0.05)
        s1 = get_state()
        self.assertTrue(worker.is_alive(), 'the batch ended before the live simulation was checked')
        self.assertAlmostEqual(s1.sim_time - s0.sim_time, 0.05, delta=1e-4)
        worker.join(240)
        self.assertFalse(worker.is_alive())
        self.assertTrue(out['res'].success, out['res'].message)

    def test_get_state_has_the_live_metrics(self):
        before = self.fresh()
        for name in METRICS:
            self.assertTrue(math.isfinite(getattr(before, name)), name)
        # Live, push the bucket into the pile: work is done and a resistive force felt.
        pub = rospy.Publisher('/bucket_trajectory', BucketTrajectory, queue_size=1, latch=True)
        wait_for(lambda: pub.get_num_connections() > 0, 10, 'connection')
        pub.publish(self.scoop(0.07, 0.0))
        wait_for(lambda: get_state().accepted_commands == before.accepted_commands + 1, 10, 'accepted')
        self.clock.run(0.35)
        s = get_state()
        for name in METRICS:
            self.assertTrue(math.isfinite(getattr(s, name)), name)
        self.assertGreater(s.work, 0.0)
        self.assertGreater(s.peak_resistive_force, 0.0)
        self.assertGreaterEqual(s.payload, 0.0)
        self.assertTrue(0.0 <= s.fill_ratio <= 1.0)
        self.assertGreaterEqual(s.spilled_mass, 0.0)
        self.assertGreater(s.max_torque, 0.0)
        self.assertGreater(s.mean_resistive_force, 0.0)
        self.assertLessEqual(s.mean_resistive_force, s.peak_resistive_force)
        pub.unregister()


if __name__ == '__main__':
    rospy.init_node('test_predict_batch', anonymous=True)
    rostest.rosrun('loader_dem', 'predict_batch', PredictBatchTest)
