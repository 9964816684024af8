#!/usr/bin/env python3
"""Bad input at scale: a 1e6-waypoint trajectory and 1 kHz floods of
bucket_trajectory. The node stays up (same pid), rejects every bad message it
handles and counts it, accounts for every message it never handled
(dropped_commands, from header.seq gaps), keeps its state under a frozen
/clock, keeps stepping under a running one, and does not stay inflated in
memory. Measured numbers are logged (rospy.loginfo) for docs/stability.md."""
import math
import struct
import threading
import time
import unittest
from xmlrpc.client import ServerProxy

import numpy as np
import rosgraph
import rosnode
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray

from loader_dem.msg import BucketTrajectory, ResistiveForce
from dem_testing import NODE, SimClock, get_state, scene_plan, trajectory, wait_for

NAN, INF = float('nan'), float('inf')
MAX_WAYPOINTS = 10000   # limits/max_waypoints in config/node.yaml
RATE = 1000.0           # flood rate [Hz]
FLOOD_SECONDS = 3.0
# A retained copy of the 1e6-waypoint message is 32 MB (serialized or
# deserialized alike); 8 MiB is a quarter of one, and far above the
# allocator's small-block noise (tens of kB measured).
RSS_BOUND_KB = 8 * 1024


def raw_trajectory(n, x, z, pitch, frame='pile', count=None, t0=0.1, dt=1e-3):
    """BucketTrajectory bytes (zero stamp; seq patched at publish) with n waypoints
    at (x, z, pitch) every dt from t0: valid but for their number. count, when
    given, is the waypoint count written in the message, whatever n is."""
    w = np.zeros(n, dtype=[('secs', '<i4'), ('nsecs', '<i4'), ('x', '<f8'), ('z', '<f8'), ('pitch', '<f8')])
    ns = np.round((t0 + dt * np.arange(n)) * 1e9).astype(np.int64)
    w['secs'], w['nsecs'] = ns // 1000000000, ns % 1000000000
    w['x'], w['z'], w['pitch'] = x, z, pitch
    f = frame.encode()
    return (struct.pack('<IIII', 0, 0, 0, len(f)) + f + struct.pack('<I', n if count is None else count) +
            w.tobytes())


class RawTrajectory(BucketTrajectory):
    """Publishes prebuilt bytes as a BucketTrajectory (rospy numbers it:
    header.seq, the first four bytes, is written at publish time)."""
    __slots__ = ['_raw']

    def __init__(self, raw):
        BucketTrajectory.__init__(self)
        self._raw = raw

    def serialize(self, buff):
        buff.write(struct.pack('<I', self.header.seq & 0xffffffff))
        buff.write(self._raw[4:])


def vm_rss_kb(pid):
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise AssertionError('no VmRSS for pid %d' % pid)


def node_pid():
    uri = rosnode.get_api_uri(rosgraph.Master(rospy.get_name()), NODE, skip_cache=True)
    code, msg, pid = ServerProxy(uri).getPid(rospy.get_name())
    assert code == 1, msg
    return pid


class FloodTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.clock = SimClock(50.0)
        cls.clock.run(0.01)
        p = scene_plan().waypoints[0]
        cls.x0, cls.z0, cls.p0 = p.x, p.z, p.pitch
        # queue_size=None: publish() writes to the socket before it returns, so
        # rospy drops nothing and "sent" is exact (TCP pushes back on a slow reader).
        cls.pub = rospy.Publisher('/bucket_trajectory', BucketTrajectory, queue_size=None)
        wait_for(lambda: cls.pub.get_num_connections() > 0, 10, 'the node to subscribe')
        cls.diag = None
        cls.diag_lock = threading.Lock()
        rospy.Subscriber('/diagnostics', DiagnosticArray, cls.on_diag)
        cls.forces = []
        rospy.Subscriber('/resistive_force', ResistiveForce, cls.on_force, queue_size=None)
        # The node numbers this publisher's messages from the first it handles.
        first = get_state()
        cls.pub.publish(trajectory([], frame='pile'))
        wait_for(lambda: get_state().rejected_commands == first.rejected_commands + 1, 10, 'the first message')
        cls.pid = node_pid()

    @classmethod
    def on_diag(cls, msg):
        with cls.diag_lock:
            cls.diag = {v.key: v.value for v in msg.status[0].values}

    @classmethod
    def on_force(cls, msg):
        cls.forces.append((time.time(), msg.sim_time, msg.force_x, msg.force_z, msg.bucket_x))

    def counts(self):
        """The node's counts once /diagnostics agrees with ~get_state (the
        report is 1 Hz wall): accepted, rejected, dropped, and the state."""
        def agreeing():
            s = get_state()
            with self.diag_lock:
                d = dict(self.diag) if self.diag else None
            if d and int(d['accepted_commands']) == s.accepted_commands and \
                    int(d['rejected_commands']) == s.rejected_commands and d['state_hash'] == '%x' % s.state_hash:
                return d, s
            return None
        d, s = wait_for(agreeing, 10, '/diagnostics to report the current counts', period=0.05)
        self.assertEqual(d['last_rejection'], s.last_rejection)
        return s.accepted_commands, s.rejected_commands, int(d['dropped_commands']), s, d

    def flood(self, messages, seconds=FLOOD_SECONDS, rate=RATE):
        """Publishes messages round-robin at `rate` (absolute deadlines: a late
        one is sent at once, so the mean rate holds); returns (sent, wall s)."""
        n = int(rate * seconds)
        t0 = time.perf_counter()
        for k in range(n):
            d = t0 + k / rate - time.perf_counter()
            if d > 0:
                time.sleep(d)
            self.pub.publish(messages[k % len(messages)])
        return n, time.perf_counter() - t0

    def assert_alive(self):
        self.assertEqual(node_pid(), self.pid, 'the node restarted')
        self.assertFalse(get_state().diverged)

    def send_and_time(self, msg):
        """Publishes one message; returns (publish s, publish start -> handled s,
        the longest ~get_state answer meanwhile, the state before, after).
        publish() returns once the node has read all but the socket's buffer."""
        before = get_state()
        handled = before.accepted_commands + before.rejected_commands
        lat = []
        stop = threading.Event()

        def poll():
            while not stop.is_set():
                q = time.perf_counter()
                get_state()
                lat.append(time.perf_counter() - q)
                time.sleep(0.005)
        th = threading.Thread(target=poll)
        th.start()
        t0 = time.perf_counter()
        self.pub.publish(msg)
        t1 = time.perf_counter()
        after = wait_for(lambda: (lambda s: s if s.accepted_commands + s.rejected_commands > handled else None)(
            get_state()), 20, 'the message to be handled', period=0.002)
        t2 = time.perf_counter()
        stop.set()
        th.join()
        return t1 - t0, t2 - t0, max(lat) if lat else 0.0, before, after

    def check_rejected_alone(self, before, after, reason):
        self.assertEqual(after.rejected_commands, before.rejected_commands + 1)
        self.assertEqual(after.accepted_commands, before.accepted_commands)
        self.assertEqual(after.state_hash, before.state_hash, 'state changed')
        self.assertEqual(after.plan_end_time, before.plan_end_time, 'plan changed')
        self.assertIn(reason, after.last_rejection)

    def test_1_million_waypoints(self):
        """Rejected by its count, quickly, with no lasting memory."""
        raw = raw_trajectory(1000000, self.x0, self.z0, self.p0)
        self.assertEqual(len(raw), 24 + 1000000 * 32)
        rss0 = vm_rss_kb(self.pid)
        reason = 'too many waypoints: 1000000 > %d (limits/max_waypoints)' % MAX_WAYPOINTS
        rss = []
        for k in range(3):  # glibc would keep the 2nd and later in its heap
            pub_s, total_s, lat_s, before, after = self.send_and_time(RawTrajectory(raw))
            self.check_rejected_alone(before, after, reason)
            # Reading 32 MB off the socket and faulting in its buffer dominates
            # (~0.3 s measured on a 2-core VM); the node's own work is O(1).
            self.assertLess(total_s, 5.0, 'handling a 1e6-waypoint message took %.2f s' % total_s)
            self.assertLess(lat_s, 3.0, '~get_state stalled for %.2f s' % lat_s)
            time.sleep(0.3)
            rss.append(vm_rss_kb(self.pid))
            rospy.loginfo('1e6 waypoints #%d: publish %.3f s, handled %.3f s after publish start '
                          '(%.3f s after it returned), longest ~get_state %.3f s, VmRSS %d kB (before any: %d kB)',
                          k + 1, pub_s, total_s, total_s - pub_s, lat_s, rss[-1], rss0)
        time.sleep(0.5)
        rss1 = vm_rss_kb(self.pid)
        rospy.loginfo('VmRSS before %d kB, after 3 x 1e6 waypoints %d kB (+%d kB)', rss0, rss1, rss1 - rss0)
        self.assertLess(rss1 - rss0, RSS_BOUND_KB, 'VmRSS %d -> %d kB' % (rss0, rss1))
        self.assertLess(max(rss) - rss0, RSS_BOUND_KB, 'VmRSS %d -> %s kB' % (rss0, rss))

        # A count that lies (1e8 announced, nothing sent): never allocated.
        pub_s, total_s, lat_s, before, after = self.send_and_time(
            RawTrajectory(raw_trajectory(0, self.x0, self.z0, self.p0, count=100000000)))
        self.check_rejected_alone(before, after, 'too many waypoints: 100000000 > %d' % MAX_WAYPOINTS)
        rospy.loginfo('count 1e8, no waypoints sent: handled %.3f s after publish start', total_s)
        self.assertLess(total_s, 5.0)
        # Within the limit but shorter than its count: malformed, rejected whole.
        pub_s, total_s, lat_s, before, after = self.send_and_time(
            RawTrajectory(raw_trajectory(2, self.x0, self.z0, self.p0, count=5)))
        self.check_rejected_alone(before, after, 'malformed')
        rss2 = vm_rss_kb(self.pid)
        self.assertLess(rss2 - rss0, RSS_BOUND_KB, 'VmRSS %d -> %d kB' % (rss0, rss2))
        self.assert_alive()

    def bad_messages(self):
        x0, z0 = self.x0, self.z0
        big = RawTrajectory(raw_trajectory(MAX_WAYPOINTS + 1, x0, z0, self.p0))
        kinds = [
            (trajectory([(0.2, NAN, z0, 0.0)]), 'non-finite'),
            (trajectory([(0.2, x0, INF, 0.0)]), 'non-finite'),
            (trajectory([(0.2, x0, z0, NAN)]), 'non-finite'),
            (trajectory([(0.4, x0 + 0.01, z0, 0.0), (0.2, x0 + 0.02, z0, 0.0)]), 'strictly increase'),
            (trajectory([(0.2, x0 + 0.01, z0, 0.0)], frame='map'), 'frame'),
            (trajectory([(0.2, x0 + 0.01, z0, 0.0)], frame=''), 'frame'),
            (trajectory([]), 'empty'),
            (trajectory([(30.0, 1.49, 1.6, 0.0)]), 'workspace'),
            (trajectory([(0.2, x0, z0, 0.0), (0.3, x0 + 0.5, z0, 0.0)]), 'speed'),
        ]
        # 100 messages a cycle, one of them 10001 waypoints (320 kB): 10 Hz of those.
        msgs = [kinds[k % len(kinds)] for k in range(99)] + [(big, 'too many waypoints')]
        return [m for m, _ in msgs], [r for _, r in msgs]

    def check_flood_counts(self, before, after, sent, what):
        (a0, r0, d0), (a1, r1, d1) = before[:3], after[:3]
        rospy.loginfo('%s: sent %d; rejected %d, accepted %d, dropped %d', what, sent, r1 - r0, a1 - a0, d1 - d0)
        # Every message sent is either handled (accepted or rejected) or counted as dropped.
        self.assertEqual((a1 - a0) + (r1 - r0) + (d1 - d0), sent, what)
        # The flood was handled, not just dropped.
        self.assertGreater((a1 - a0) + (r1 - r0), sent // 2, what)

    def test_2_flood_frozen_clock(self):
        """1 kHz of invalid messages, /clock frozen: all counted, nothing moves."""
        msgs, reasons = self.bad_messages()
        c0 = self.counts()
        sent, wall = self.flood(msgs)
        rate = sent / wall
        rospy.loginfo('frozen-clock flood: %d messages in %.3f s = %.0f Hz', sent, wall, rate)
        self.assertGreater(rate, 0.5 * RATE, 'the flood ran at %.0f Hz only' % rate)
        c1 = self.counts()
        self.check_flood_counts(c0, c1, sent, 'frozen-clock flood')
        s0, s1, d1 = c0[3], c1[3], c1[4]
        self.assertEqual(c1[0], c0[0], 'accepted a bad message')
        self.assertEqual(s1.state_hash, s0.state_hash, 'state changed')
        self.assertEqual(s1.sim_time, s0.sim_time)
        self.assertEqual(s1.plan_end_time, s0.plan_end_time, 'plan changed')
        self.assertIn(reasons[(sent - 1) % len(reasons)], s1.last_rejection)  # the last one sent
        self.assertEqual(d1['state_hash'], '%x' % s0.state_hash)
        self.assert_alive()

    def run_clock(self, stop):
        """Advances /clock with the wall clock (5 ms ticks) until stop is set."""
        last = time.perf_counter()
        while not stop.is_set():
            time.sleep(0.005)
            now = time.perf_counter()
            self.clock.advance(now - last)
            last = now

    def flood_stepping(self, msgs, what):
        """Floods while /clock runs; checks that forces kept coming during it."""
        c0 = self.counts()
        del self.forces[:]
        stop = threading.Event()
        th = threading.Thread(target=self.run_clock, args=(stop,))
        th.start()
        w0 = time.time()
        try:
            sent, wall = self.flood(msgs)
        finally:
            stop.set()
            th.join()
        w1 = time.time()
        during = [f for f in self.forces if w0 <= f[0] <= w1]
        rospy.loginfo('%s: %d messages in %.3f s = %.0f Hz; %d force samples meanwhile (sim %.3f -> %.3f s)',
                      what, sent, wall, sent / wall, len(during), during[0][1] if during else NAN,
                      during[-1][1] if during else NAN)
        self.assertGreater(sent / wall, 0.5 * RATE)
        # The simulation kept stepping all through the flood: samples in every 0.5 s.
        bins = int((w1 - w0) / 0.5)
        for b in range(bins):
            self.assertTrue(any(w0 + 0.5 * b <= f[0] < w0 + 0.5 * (b + 1) for f in during),
                            '%s: no force sample %.1f-%.1f s into the flood' % (what, 0.5 * b, 0.5 * (b + 1)))
        self.assertTrue(all(math.isfinite(v) for f in during for v in f[1:]))
        s = self.clock.settle()
        self.assertGreater(s.sim_time, c0[3].sim_time + 0.8 * wall, 'the simulation did not follow /clock')
        c1 = self.counts()
        self.check_flood_counts(c0, c1, sent, what)
        self.assertFalse(c1[3].diverged)
        self.assert_alive()
        return c0, c1, sent

    def test_3_flood_running_clock(self):
        """1 kHz of invalid messages while /clock runs: the node keeps stepping."""
        msgs, _ = self.bad_messages()
        c0, c1, _ = self.flood_stepping(msgs, 'running-clock flood, invalid')
        self.assertEqual(c1[0], c0[0], 'accepted a bad message')
        self.assertEqual(c1[3].plan_end_time, c0[3].plan_end_time, 'plan changed')

    def test_4_flood_valid(self):
        """1 kHz of valid trajectories while /clock runs: each one handled is accepted."""
        targets = [self.x0 + 0.002, self.x0 + 0.004]
        msgs = [trajectory([(0.1, x, self.z0, self.p0)]) for x in targets]
        c0, c1, sent = self.flood_stepping(msgs, 'running-clock flood, valid')
        self.assertEqual(c1[1], c0[1], 'rejected a valid trajectory: ' + c1[3].last_rejection)
        # The last one sent is the plan: the bucket ends at its target.
        self.clock.run(0.2)
        end = get_state().sim_time
        target = targets[(sent - 1) % len(targets)]
        last = wait_for(lambda: self.forces and self.forces[-1][1] > end - 0.015 and self.forces[-1],
                        10, 'the latest force sample')
        self.assertAlmostEqual(last[4], target, places=9)


if __name__ == '__main__':
    rospy.init_node('test_flood')
    rostest.rosrun('loader_dem', 'flood', FloodTest)
