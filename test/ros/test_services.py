#!/usr/bin/env python3
"""~predict, ~save_state / ~load_state and ~reset, on a node driven by a
test-controlled /clock: a frozen clock freezes the live simulation, so
"unchanged" can be checked by comparing state hashes."""
import os
import unittest

import rospy
import rostest
from std_srvs.srv import Trigger

from loader_dem.msg import BucketTrajectory, ResistiveForce
from loader_dem.srv import LoadState, Predict, SaveState
from dem_testing import NODE, SimClock, get_state, scene_plan, trajectory, wait_for


class ServicesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.clock = SimClock(100.0)
        for s in ('predict', 'save_state', 'load_state', 'reset', 'get_state'):
            rospy.wait_for_service(NODE + '/' + s, timeout=60)
        cls.predict = rospy.ServiceProxy(NODE + '/predict', Predict)
        cls.save = rospy.ServiceProxy(NODE + '/save_state', SaveState)
        cls.load = rospy.ServiceProxy(NODE + '/load_state', LoadState)
        cls.reset = rospy.ServiceProxy(NODE + '/reset', Trigger)
        cls.initial = cls.clock.settle()
        plan = scene_plan()
        cls.x0, cls.z0 = plan.waypoints[0].x, plan.waypoints[0].z
        cls.state_dir = rospy.get_param(NODE + '/state_dir')  # the node resolves and creates it

    def fresh(self):
        """A new pile, at sim time 0 on the current clock."""
        res = self.reset()
        self.assertTrue(res.success, res.message)
        return self.clock.settle()

    def test_reset_rebuilds_the_same_pile(self):
        self.clock.run(0.02)
        s = self.fresh()
        self.assertEqual(s.sim_time, 0.0)
        self.assertEqual(s.state_hash, self.initial.state_hash)  # same parameters, same seed

    def test_predict_leaves_the_live_state_unchanged_and_matches_it(self):
        self.fresh()
        self.clock.run(0.02)
        before = get_state()
        cand = trajectory([(0.3, self.x0 + 0.07, self.z0, 0.0)])
        res = self.predict(trajectory=cand, extra_time=0.05, sample_rate=0.0)
        self.assertTrue(res.success, res.message)
        after = get_state()
        self.assertEqual(after.state_hash, before.state_hash)
        self.assertEqual(after.plan_end_time, before.plan_end_time)
        self.assertEqual(res.start_hash, before.state_hash)
        self.assertAlmostEqual(res.start_time, before.sim_time, places=12)
        n = len(res.time)
        self.assertGreaterEqual(n, 34)
        for arr in (res.x_over_l, res.force_x, res.force_z, res.torque_y, res.filtered_force_x):
            self.assertEqual(len(arr), n)
        self.assertTrue(all(b > a for a, b in zip(res.time, res.time[1:])))
        self.assertGreater(res.x_over_l[-1], 0.3)
        self.assertLess(res.filtered_force_x[-1], 0.0)
        self.assertAlmostEqual(res.predicted_seconds, 0.35, delta=1e-4)
        self.assertGreater(res.lookahead_ratio, 0.0)
        rospy.loginfo('predict: %s', res.message)
        # The same candidate again: the same profile.
        again = self.predict(trajectory=cand, extra_time=0.05, sample_rate=0.0)
        self.assertEqual(list(again.force_x), list(res.force_x))
        # Live, the same command gives what predict said.
        forces = []
        sub = rospy.Subscriber('/resistive_force', ResistiveForce, forces.append, queue_size=1000)
        pub = rospy.Publisher('/bucket_trajectory', BucketTrajectory, queue_size=1, latch=True)
        wait_for(lambda: pub.get_num_connections() > 0 and sub.get_num_connections() > 0, 10, 'connections')
        pub.publish(cand)
        wait_for(lambda: get_state().accepted_commands == before.accepted_commands + 1, 10, 'accepted')
        self.clock.run(0.36)
        wait_for(lambda: forces and forces[-1].sim_time >= res.time[-1] - 1e-9, 10, 'live forces')
        sub.unregister()
        live = {round(f.sim_time, 6): f for f in forces}
        matched = 0
        for t, fx, xl in zip(res.time, res.force_x, res.x_over_l):
            f = live.get(round(t, 6))
            if f is None:
                continue
            matched += 1
            self.assertAlmostEqual(f.x_over_l, xl, places=12)
            self.assertAlmostEqual(f.force_x, fx, delta=1e-9 * max(1.0, abs(fx)))
        self.assertGreater(matched, n - 3)
        pub.unregister()

    def test_save_load_round_trip(self):
        self.fresh()
        self.clock.run(0.02)
        s1 = get_state()
        path = 'pile.ckpt'  # a name inside ~state_dir
        saved = self.save(path=path)
        self.assertTrue(saved.success, saved.message)
        self.assertEqual(saved.state_hash, s1.state_hash)
        self.clock.run(0.03)
        s2 = get_state()
        self.assertNotEqual(s2.state_hash, s1.state_hash)
        loaded = self.load(path=path)
        self.assertTrue(loaded.success, loaded.message)
        self.assertEqual(loaded.state_hash, s1.state_hash)
        s = get_state()
        self.assertEqual(s.state_hash, s1.state_hash)
        self.assertEqual(s.sim_time, s1.sim_time)
        # restoring then stepping = never having stopped
        self.clock.run(0.03)
        self.assertEqual(get_state().state_hash, s2.state_hash)
        # a missing or foreign file leaves the simulation alone
        h = get_state().state_hash
        self.assertFalse(self.load(path='missing.ckpt').success)
        junk = os.path.join(self.state_dir, 'junk.ckpt')
        with open(junk, 'wb') as f:
            f.write(b'not a checkpoint' * 10)
        bad = self.load(path='junk.ckpt')
        self.assertFalse(bad.success)
        self.assertEqual(get_state().state_hash, h)
        self.assertFalse(self.save(path='/nonexistent_dir/x.ckpt').success)


if __name__ == '__main__':
    rospy.init_node('test_services')
    rostest.rosrun('loader_dem', 'services', ServicesTest)
