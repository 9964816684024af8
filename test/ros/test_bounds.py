#!/usr/bin/env python3
"""What a client can make the node keep is bounded: checkpoints in state_dir
(limits/max_saved_states, limits/max_state_dir_bytes), what a malformed
~predict or ~predict_batch request makes the node allocate, log lines of
services called in a loop (throttled to one per warn_period), and, on a node following
tf, the frames (tf_max_frames) and samples (tf_max_rate) a /tf publisher adds
to the tf buffer and what a malformed /tf message makes it allocate, while the
configured pile -> bucket chain is still followed."""
import os
import struct
import threading
import time
import unittest
from xmlrpc.client import ServerProxy

import rosgraph
import rosnode
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Log
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from loader_dem.msg import ResistiveForce
from loader_dem.srv import Predict, PredictBatch, PredictBatchRequest, PredictRequest, SaveState
from dem_testing import NODE, get_state, scene_plan, trajectory, wait_for

TF_NODE = '/tfb/loader_dem'


class RawTf(TFMessage):
    """Publishes prebuilt bytes as a tf2_msgs/TFMessage."""
    __slots__ = ['_raw']

    def __init__(self, raw):
        TFMessage.__init__(self)
        self._raw = raw

    def serialize(self, buff):
        buff.write(self._raw)


def raw_request(base, raw):
    """A request of class `base` whose bytes on the wire are `raw`."""
    class Raw(base):
        __slots__ = []

        def serialize(self, buff):
            buff.write(raw)
    return Raw()


def vm_hwm_kb(node):
    uri = rosnode.get_api_uri(rosgraph.Master(rospy.get_name()), node, skip_cache=True)
    code, msg, pid = ServerProxy(uri).getPid(rospy.get_name())
    assert code == 1, msg
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1])
    raise AssertionError('no VmHWM for pid %d' % pid)


LATEST = {}  # pose_source -> the last /diagnostics values of that node


def on_diagnostics(msg):
    for st in msg.status:
        d = {kv.key: kv.value for kv in st.values}
        if st.name.startswith('loader_dem'):
            LATEST[d.get('pose_source')] = d


def diagnostics(pose_source, pred=lambda d: True, timeout=15):
    """The values of the node whose pose_source is `pose_source`, once pred
    holds (a subscriber of its own: both nodes publish /diagnostics, and a
    wait for one message could always get the other one's)."""
    def one():
        d = LATEST.get(pose_source)
        return d if d is not None and pred(d) else None
    return wait_for(one, timeout, 'diagnostics of the %s node' % pose_source)


class BoundsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        get_state()
        cls.save = rospy.ServiceProxy(NODE + '/save_state', SaveState)
        cls.state_dir = rospy.get_param(NODE + '/state_dir')
        cls.log = []
        rospy.Subscriber('/rosout', Log, cls.log.append, queue_size=1000)
        rospy.Subscriber('/diagnostics', DiagnosticArray, on_diagnostics, queue_size=10)

    def test_save_state_keeps_state_dir_within_its_limits(self):
        d = self.state_dir
        for f in os.listdir(d):  # earlier runs
            os.remove(os.path.join(d, f))
        for name in ('a.ckp', 'b.ckp', 'c.ckp', 'd.ckp'):
            r = self.save(path=name)
            self.assertTrue(r.success, r.message)
        size = os.path.getsize(os.path.join(d, 'a.ckp'))
        r = self.save(path='e.ckp')
        self.assertFalse(r.success)
        self.assertIn('limits/max_saved_states', r.message)
        self.assertFalse(os.path.exists(os.path.join(d, 'e.ckp')))
        # Replacing one by its name does not count twice.
        r = self.save(path='b.ckp')
        self.assertTrue(r.success, r.message)
        self.assertEqual(sorted(os.listdir(d)), ['a.ckp', 'b.ckp', 'c.ckp', 'd.ckp'])
        # The byte budget (10 MB here) counts every file in the folder.
        os.remove(os.path.join(d, 'c.ckp'))
        os.remove(os.path.join(d, 'd.ckp'))
        with open(os.path.join(d, 'junk'), 'wb') as f:
            f.write(b'\0' * (10000000 - 2 * size - size // 2))
        r = self.save(path='c.ckp')
        self.assertFalse(r.success)
        self.assertIn('limits/max_state_dir_bytes', r.message)
        self.assertFalse(os.path.exists(os.path.join(d, 'c.ckp')))
        os.remove(os.path.join(d, 'junk'))
        r = self.save(path='c.ckp')
        self.assertTrue(r.success, r.message)

    def test_malformed_predict_requests_allocate_nothing(self):
        """An array count larger than the request's bytes: the stock
        deserializer allocated every element first (4 bytes announcing 1e7
        trajectories took the node to about 700 MB); now refused."""
        hwm = vm_hwm_kb(NODE)
        batch = rospy.ServiceProxy(NODE + '/predict_batch', PredictBatch)
        predict = rospy.ServiceProxy(NODE + '/predict', Predict)
        raws = ((batch, raw_request(PredictBatchRequest, struct.pack('<I', 10000000))),
                # one trajectory whose waypoint count says 3e7
                (batch, raw_request(PredictBatchRequest, struct.pack('<IIIIII', 1, 0, 0, 0, 0, 30000000))),
                # ids: 1e7 strings
                (batch, raw_request(PredictBatchRequest, struct.pack('<II', 0, 10000000))),
                (predict, raw_request(PredictRequest, struct.pack('<IIIII', 0, 0, 0, 0, 30000000))))
        for proxy, req in raws:
            r = proxy(req)
            self.assertFalse(r.success)
            self.assertIn('malformed', r.message)
        self.assertLess(vm_hwm_kb(NODE) - hwm, 50000)
        # A well-formed request is read as before.
        p0 = scene_plan().waypoints[0]
        r = predict(trajectory=trajectory([(0.02, p0.x + 0.001, p0.z, p0.pitch)]), extra_time=0.0, sample_rate=0.0)
        self.assertTrue(r.success or 'busy' in r.message, r.message)
        r = batch(trajectories=[trajectory([(0.02, p0.x + 0.001, p0.z, p0.pitch)])], ids=['a'], extra_time=0.0,
                  sample_rate=0.0, share_tolerance=0.0)
        self.assertTrue(r.success or 'busy' in r.message, r.message)

    def lines(self, word, since):
        return [m for m in self.log if m.name == NODE and word in m.msg and m.header.stamp.to_sec() >= since]

    def test_services_in_a_loop_log_a_line_per_warn_period(self):
        plan = scene_plan()
        p0 = plan.waypoints[0]
        predict = rospy.ServiceProxy(NODE + '/predict', Predict)
        t0 = rospy.Time.now().to_sec()
        start = time.time()
        for _ in range(20):
            r = predict(trajectory=trajectory([(0.02, p0.x + 0.001, p0.z, p0.pitch)]), extra_time=0.0, sample_rate=0.0)
            self.assertTrue(r.success or 'busy' in r.message, r.message)
        # A failing ~reset (the scene is missing) is fast: ten of them.
        rospy.set_param(NODE + '/scene', '/nonexistent/scene.yaml')
        try:
            reset = rospy.ServiceProxy(NODE + '/reset', Trigger)
            for _ in range(10):
                self.assertFalse(reset().success)
        finally:
            rospy.delete_param(NODE + '/scene')
        periods = 1 + int((time.time() - start) / 5.0)  # warn_period 5 s (config/node.yaml)
        time.sleep(1.0)  # /rosout delivery
        # (another test's ~predict within warn_period may have taken this period's line)
        self.assertGreaterEqual(len(self.lines('predicted', 0)), 1)
        self.assertLessEqual(len(self.lines('predicted', t0)), periods)
        self.assertGreaterEqual(len(self.lines('reset failed', t0)), 1)
        self.assertLessEqual(len(self.lines('reset failed', t0)), periods)

    def test_tf_buffer_keeps_within_its_frames_and_rate(self):
        rospy.wait_for_service(TF_NODE + '/get_state', timeout=60)
        pub = rospy.Publisher('/tf', TFMessage, queue_size=100)
        forces = []
        sub = rospy.Subscriber('/tfb/resistive_force', ResistiveForce, forces.append, queue_size=1000)
        wait_for(lambda: pub.get_num_connections() > 0, 10, 'the tf node to listen to /tf')
        x = [-0.03]

        def transform(stamp, child='tbucket', parent='tpile', tx=None):
            ts = TransformStamped()
            ts.header.stamp = stamp
            ts.header.frame_id, ts.child_frame_id = parent, child
            ts.transform.translation.x = x[0] if tx is None else tx
            ts.transform.rotation.w = 1.0
            return ts

        stop = threading.Event()

        def loader():  # the loader's kinematics at 100 Hz
            r = rospy.Rate(100)
            while not stop.is_set() and not rospy.is_shutdown():
                pub.publish(TFMessage(transforms=[transform(rospy.Time.now())]))
                r.sleep()
        th = threading.Thread(target=loader)
        th.start()
        try:
            wait_for(lambda: forces and abs(forces[-1].bucket_x - x[0]) < 1e-6, 60, 'the bucket to follow tf')
            # 100 new frame names in one message, then 10000 samples of one of them 1 us apart.
            now = rospy.Time.now()
            pub.publish(TFMessage(transforms=[transform(now, 'hostile_%d' % k) for k in range(100)]))
            pub.publish(TFMessage(transforms=[transform(now + rospy.Duration(0, 1000 * (k + 1)), 'hostile_0')
                                              for k in range(10000)]))
            d = diagnostics('tf', lambda d: int(d['tf_frames_refused']) > 0 and int(d['tf_thinned']) > 0)
            self.assertLessEqual(int(d['tf_frames']), 20)
            self.assertEqual(int(d['tf_frames']), 20)  # the room left was taken
            self.assertGreaterEqual(int(d['tf_frames_refused']), 80)
            self.assertIn('tf_max_frames', d['last_tf_rejection'])
            # 10000 samples over 10 ms at tf_max_rate 200 Hz: at most 3 kept
            d = diagnostics('tf', lambda d: int(d['tf_thinned']) >= 9997)
            # A count its bytes cannot hold: 4 bytes saying 1e7 transforms made the node
            # allocate them (about 800 MB); and a frame id longer than the bytes left.
            hwm = vm_hwm_kb(TF_NODE)
            rejected = int(diagnostics('tf')['tf_rejected'])
            pub.publish(RawTf(struct.pack('<I', 10000000)))
            pub.publish(RawTf(struct.pack('<IIII', 1, 0, 0, 0) + struct.pack('<I', 1 << 30) + b'p' * 100))
            d = diagnostics('tf', lambda d: int(d['tf_rejected']) >= rejected + 2)
            self.assertIn('malformed', d['last_tf_rejection'])
            self.assertLess(vm_hwm_kb(TF_NODE) - hwm, 50000)
            # The chain is still followed: the bucket moves on to a new x.
            x[0] = 0.0
            wait_for(lambda: forces and abs(forces[-1].bucket_x - x[0]) < 1e-6, 60, 'the bucket to follow tf again')
        finally:
            stop.set()
            th.join()
            sub.unregister()
        self.assertFalse(get_state().diverged)


if __name__ == '__main__':
    rospy.init_node('test_bounds')
    rostest.rosrun('loader_dem', 'bounds', BoundsTest)
