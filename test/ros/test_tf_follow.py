#!/usr/bin/env python3
"""pose_source tf: the node follows pile -> bucket from tf2 instead of
trajectories (and neither subscribes to bucket_trajectory nor broadcasts)."""
import threading
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import TransformStamped
from diagnostic_msgs.msg import DiagnosticArray
from tf2_msgs.msg import TFMessage

from loader_dem.msg import ResistiveForce
from dem_testing import get_state, wait_for

X0, X1, SPEED = -0.03, 0.03, 0.1   # into the 60-disc pile (toe at x = 0)


class TfFollowTest(unittest.TestCase):
    def test_follows_tf(self):
        get_state()
        pub = rospy.Publisher('/tf', TFMessage, queue_size=100)
        forces = []
        rospy.Subscriber('/resistive_force', ResistiveForce, forces.append, queue_size=1000)
        wait_for(lambda: pub.get_num_connections() > 0, 10, 'the node to listen to /tf')
        stop = threading.Event()
        t_start = [None]

        def loader():
            # The loader's kinematics: hold at X0 for 0.5 s, then drive in at SPEED.
            r = rospy.Rate(100)
            while not stop.is_set() and not rospy.is_shutdown():
                now = rospy.Time.now()
                if t_start[0] is None:
                    t_start[0] = now
                s = (now - t_start[0]).to_sec()
                ts = TransformStamped()
                ts.header.stamp = now
                ts.header.frame_id = 'pile'
                ts.child_frame_id = 'bucket'
                ts.transform.translation.x = min(X1, X0 + SPEED * max(0.0, s - 0.5))
                ts.transform.rotation.w = 1.0
                pub.publish(TFMessage(transforms=[ts]))
                r.sleep()

        th = threading.Thread(target=loader)
        th.start()
        try:
            wait_for(lambda: forces and abs(forces[-1].bucket_x - X1) < 1e-6, 60, 'the bucket to follow tf')
        finally:
            stop.set()
            th.join()
        xs = [f.bucket_x for f in forces if f.header.stamp > t_start[0]]
        self.assertTrue(all(b >= a - 1e-9 for a, b in zip(xs, xs[1:])))
        self.assertGreater(forces[-1].x_over_l, 0.2)
        self.assertGreater(forces[-1].bucket_contacts, 0)
        # bucket_x follows the tf at the stamp each sample belongs to
        for f in forces[-40:]:
            s = (f.header.stamp - t_start[0]).to_sec()
            expect = min(X1, X0 + SPEED * max(0.0, s - 0.5))
            self.assertAlmostEqual(f.bucket_x, expect, delta=0.003)
        # no trajectory subscriber in this mode
        master = rosgraph.Master('/test_tf_follow')
        _, subs, _ = master.getSystemState()
        subscribed = {t for t, nodes in subs if '/loader_dem' in nodes}
        self.assertNotIn('/bucket_trajectory', subscribed)
        self.assertIn('/tf', subscribed)

    def test_future_stamp_does_not_poison_the_buffer(self):
        """One pile -> bucket sample stamped far ahead would make tf2 drop every
        later real one (TF_OLD_DATA); the node clears its buffer, says so in
        /diagnostics, and follows the real samples again."""
        get_state()
        pub = rospy.Publisher('/tf', TFMessage, queue_size=100)
        forces = []
        sub = rospy.Subscriber('/resistive_force', ResistiveForce, forces.append, queue_size=1000)
        wait_for(lambda: pub.get_num_connections() > 0, 10, 'the node to listen to /tf')

        def sample(stamp, x):
            ts = TransformStamped()
            ts.header.stamp = stamp
            ts.header.frame_id = 'pile'
            ts.child_frame_id = 'bucket'
            ts.transform.translation.x = x
            ts.transform.rotation.w = 1.0
            return TFMessage(transforms=[ts])

        wait_for(lambda: forces, 10, 'forces')
        start_x = forces[-1].bucket_x
        pub.publish(sample(rospy.Time.now() + rospy.Duration(1e6), start_x))
        target = start_x - 0.02
        stop = threading.Event()

        def loader():
            t0 = rospy.Time.now()
            r = rospy.Rate(100)
            while not stop.is_set() and not rospy.is_shutdown():
                now = rospy.Time.now()
                s = (now - t0).to_sec()
                pub.publish(sample(now, max(target, start_x - 0.05 * max(0.0, s - 0.3))))
                r.sleep()

        th = threading.Thread(target=loader)
        th.start()
        try:
            wait_for(lambda: forces and abs(forces[-1].bucket_x - target) < 1e-6, 30, 'the bucket to follow tf again')
        finally:
            stop.set()
            th.join()
            sub.unregister()
        def counted():
            msg = rospy.wait_for_message('/diagnostics', DiagnosticArray, timeout=10)
            for st in msg.status:
                if st.name.startswith('loader_dem'):
                    d = {kv.key: kv.value for kv in st.values}
                    return d if int(d['tf_future_stamps']) >= 1 else None
        d = wait_for(counted, 10, 'tf_future_stamps in /diagnostics')
        self.assertAlmostEqual(float(d['tf_last_future_ahead_s']), 1e6, delta=10.0)

    def test_stamps_tf2_cannot_hold_are_ignored(self):
        """tf2 adds its cache time to a stamp in 32-bit ros::Time, which throws
        for one within 30 s of 2^32 s, from the listener's callback: the node
        ended (terminate). It keeps them out of its buffer, counts them, and
        goes on following the real samples."""
        get_state()
        pub = rospy.Publisher('/tf', TFMessage, queue_size=100)
        forces = []
        sub = rospy.Subscriber('/resistive_force', ResistiveForce, forces.append, queue_size=1000)
        wait_for(lambda: pub.get_num_connections() > 0, 10, 'the node to listen to /tf')
        wait_for(lambda: forces, 10, 'forces')

        def sample(stamp, x, nsecs=None):
            ts = TransformStamped()
            ts.header.stamp = stamp
            if nsecs is not None:
                ts.header.stamp.nsecs = nsecs  # as sent, not normalised
            ts.header.frame_id = 'pile'
            ts.child_frame_id = 'bucket'
            ts.transform.translation.x = x
            ts.transform.rotation.w = 1.0
            return TFMessage(transforms=[ts])

        start_x = forces[-1].bucket_x
        for stamp, nsecs in ((rospy.Time(4294967295, 999999999), None), (rospy.Time(4294967280), None),
                             (rospy.Time.now(), 4294967295)):
            pub.publish(sample(stamp, start_x, nsecs))
        time.sleep(0.5)
        s = get_state()  # the node is alive
        self.assertFalse(s.diverged)
        target = start_x + 0.02
        stop = threading.Event()

        def loader():
            t0 = rospy.Time.now()
            r = rospy.Rate(100)
            while not stop.is_set() and not rospy.is_shutdown():
                now = rospy.Time.now()
                pub.publish(sample(now, min(target, start_x + 0.05 * max(0.0, (now - t0).to_sec() - 0.3))))
                r.sleep()

        th = threading.Thread(target=loader)
        th.start()
        try:
            wait_for(lambda: forces and abs(forces[-1].bucket_x - target) < 1e-6, 30, 'the bucket to follow tf')
        finally:
            stop.set()
            th.join()
            sub.unregister()

        def counted():
            msg = rospy.wait_for_message('/diagnostics', DiagnosticArray, timeout=10)
            for st in msg.status:
                if st.name.startswith('loader_dem'):
                    d = {kv.key: kv.value for kv in st.values}
                    return d if int(d['tf_rejected']) >= 3 else None
        d = wait_for(counted, 10, 'tf_rejected in /diagnostics')
        self.assertIn("'pile' -> 'bucket'", d['last_tf_rejection'])


if __name__ == '__main__':
    rospy.init_node('test_tf_follow')
    rostest.rosrun('loader_dem', 'tf_follow', TfFollowTest)
