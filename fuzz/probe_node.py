#!/usr/bin/env python3
"""Hostile-input probes of the live dem_node, against a master of its own.

Starts rosmaster on a free port, a node driven by a /clock this script owns
(use_sim_time) and records every output topic with rosbag. While the clock
is frozen the node takes no step, so a rejected input must leave the state
hash exactly as it was. Probes: every field of bucket_trajectory, ~predict
and ~predict_batch with NaN, +-inf, 1e308, -0, denormals, negative and zero
numbers, empty and oversized arrays; header stamps at 0, in the far past and
future, near 2^32 s, going backwards and repeated; /clock jumping back and
forth, near 2^32 s and with an unnormalised nsec; ~load_state and ~reset
with hostile names and scene files; startup parameters of the wrong type,
NaN (YAML .nan) and absurd values; pose_source tf with NaN, zero and
non-unit quaternions, a frame loop, stale and future samples and a slow
tf_rate; what a client can make the node keep (checkpoints in state_dir, tf
frames and samples, log lines) or allocate (malformed /tf messages and
~predict / ~predict_batch requests whose array counts exceed their bytes);
commands and services at once. At the end the recorded bag is
scanned for a non-finite number on any topic. Prints one line per probe and
exits 1 when any probe fails.

    source scripts/build && fuzz/probe_node.py [--only GROUP,...] [--keep DIR]
"""
import argparse
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time

RESULTS = []


def record(name, ok, detail=''):
    RESULTS.append((name, ok, detail))
    print('%-4s %s%s' % ('ok' if ok else 'FAIL', name, (': ' + detail) if detail else ''), flush=True)


def free_port():
    s = socket.socket()
    s.bind(('localhost', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def node_binary():
    for d in [os.environ.get('LOADER_DEM_BIN', '')] + [os.path.join(p, 'lib', 'loader_dem') for p in
                                                        os.environ.get('CMAKE_PREFIX_PATH', '').split(':')]:
        p = os.path.join(d, 'dem_node')
        if d and os.access(p, os.X_OK):
            return p
    sys.exit('dem_node not found: source scripts/build first')


def parse():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--only', default='', help='run only the probe groups whose name contains one of these '
                    '(comma-separated)')
    ap.add_argument('--keep', default='', help='keep the bag and node logs in this folder')
    return ap.parse_args()


ARGS = parse()
WORK = ARGS.keep or tempfile.mkdtemp(prefix='probe_node_')
os.makedirs(WORK, exist_ok=True)
PORT = free_port()
ENV = dict(os.environ)
ENV['ROS_MASTER_URI'] = 'http://localhost:%d' % PORT
ENV['ROS_HOME'] = os.path.join(WORK, 'ros_home')
ENV.pop('ROS_IP', None)
ENV['ROSCONSOLE_STDOUT_LINE_BUFFERED'] = '1'
os.environ.update(ENV)

import rospy  # noqa: E402  (after ROS_MASTER_URI is set)
import rosbag  # noqa: E402
from geometry_msgs.msg import TransformStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402
from loader_dem.msg import BucketTrajectory, BucketWaypoint, ResistiveForce  # noqa: E402
from loader_dem.srv import GetState, LoadState, Predict, PredictBatch, SaveState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

SMALL = "['pile.count=60', 'pile.settle_time=0.2']"
BIN = node_binary()
PROCS = []


def start(cmd, log):
    # A process group of its own: rosbag record's wrapper runs the recorder
    # as a child, which must get the SIGINT too to close its bag.
    f = open(os.path.join(WORK, log), 'wb')
    p = subprocess.Popen(cmd, env=ENV, stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    PROCS.append(p)
    return p


def stop(p):
    if p.poll() is None:
        os.killpg(p.pid, 2)
        try:
            p.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, 9)
            p.wait()


def log_of(name):
    with open(os.path.join(WORK, name), 'rb') as f:
        return f.read().decode(errors='replace')


def wait_for(pred, timeout=20.0, period=0.02):
    end = time.time() + timeout
    while time.time() < end:
        v = pred()
        if v:
            return v
        time.sleep(period)
    return None


def non_finite(msg, path=''):
    """The paths of the non-finite floats anywhere in a message."""
    bad = []
    if isinstance(msg, float):
        if not math.isfinite(msg):
            bad.append(path)
    elif isinstance(msg, (list, tuple)):
        for k, v in enumerate(msg):
            bad += non_finite(v, '%s[%d]' % (path, k))
    elif hasattr(msg, '__slots__'):
        for s in msg.__slots__:
            bad += non_finite(getattr(msg, s), path + '.' + s)
    elif isinstance(msg, str) and path.endswith('.value') and msg.strip().lower() in ('nan', 'inf', '-inf', '-nan'):
        bad.append(path)
    return bad


class Node(object):
    """A dem_node under name NAME in namespace NS, its services and counters."""

    def __init__(self, name, ns='/', params=None, args=(), log=None):
        self.name, self.ns = name, ns
        self.full = (ns.rstrip('/') + '/' + name)
        for k, v in (params or {}).items():
            rospy.set_param(self.full + '/' + k, v)
        self.log = log or (name + '.log')
        cmd = [BIN, '__name:=' + name, '_scene_overrides:=' + SMALL] + list(args)
        if ns != '/':
            cmd.append('__ns:=' + ns)
        self.proc = start(cmd, self.log)

    def topic(self, t):
        return self.ns.rstrip('/') + '/' + t

    def srv(self, s, cls):
        return rospy.ServiceProxy(self.full + '/' + s, cls)

    def ready(self, timeout=90):
        try:
            rospy.wait_for_service(self.full + '/get_state', timeout=timeout)
            return True
        except rospy.ROSException:
            return False

    def state(self):
        return self.srv('get_state', GetState)()

    def alive(self):
        if self.proc.poll() is not None:
            return False
        try:
            self.state()
            return True
        except Exception:
            return False


class SimClock(object):
    def __init__(self, start=100.0):
        self.pub = rospy.Publisher('/clock', Clock, queue_size=1, latch=True)
        self.now = rospy.Time.from_sec(start)
        self.publish()

    def publish(self, t=None):
        self.pub.publish(Clock(clock=t if t is not None else self.now))

    def set(self, secs, nsecs=0):
        self.now = rospy.Time(secs)
        self.now.nsecs = nsecs  # as sent, not normalised (a hostile clock need not be)
        self.publish()

    def run(self, seconds, step=0.01):
        target = self.now + rospy.Duration.from_sec(seconds)
        while self.now < target:
            self.now = self.now + rospy.Duration.from_sec(min(step, (target - self.now).to_sec()))
            self.publish()
            time.sleep(0.002)


def trajectory(points, stamp=None, frame='pile'):
    msg = BucketTrajectory()
    msg.header.frame_id = frame
    if stamp is not None:
        msg.header.stamp = stamp
    for t, x, z, pitch in points:
        w = BucketWaypoint()
        if isinstance(t, rospy.Duration):
            w.time_from_start = t
        elif math.isfinite(t) and abs(t) < 2e9:
            w.time_from_start = rospy.Duration.from_sec(t)
        else:
            w.time_from_start = rospy.Duration(2**31 - 1 if t > 0 else -2**31)
        w.x, w.z, w.pitch = x, z, pitch
        msg.waypoints.append(w)
    return msg


def counts(node):
    s = node.state()
    return s.accepted_commands + s.rejected_commands, s


def send_handled(node, pub, msg, timeout=10):
    """Publishes msg and waits until the node counted it; its state after."""
    n0, _ = counts(node)
    pub.publish(msg)
    got = wait_for(lambda: (lambda c: c[1] if c[0] > n0 else None)(counts(node)), timeout)
    return got


# ---------------------------------------------------------------------------
# Probe groups. Each takes the main node and the clock.

VALUES_BAD = [('nan', float('nan')), ('inf', float('inf')), ('-inf', float('-inf')), ('1e308', 1e308),
              ('-1e308', -1e308)]
VALUES_ODD = [('-0', -0.0), ('denormal', 5e-324), ('-denormal', -5e-324), ('zero', 0.0)]


def group_trajectory(node, clock):
    pub = rospy.Publisher(node.topic('bucket_trajectory'), BucketTrajectory, queue_size=100)
    wait_for(lambda: pub.get_num_connections() > 0, 10)
    s0 = node.state()
    p0 = rospy.wait_for_message(node.full + '/scene_trajectory', BucketTrajectory, timeout=30).waypoints[0]
    x0, z0, a0 = p0.x, p0.z, p0.pitch
    base = [(0.1, x0, z0, a0), (0.2, x0 + 0.001, z0, a0)]

    def one(name, msg, expect):
        before = node.state()
        after = send_handled(node, pub, msg)
        if after is None:
            return record('trajectory ' + name, False, 'not counted (node alive: %s)' % node.alive())
        rejected = after.rejected_commands > before.rejected_commands
        ok = after.state_hash == before.state_hash
        detail = after.last_rejection if rejected else 'accepted'
        if expect == 'reject':
            ok = ok and rejected and after.plan_end_time == before.plan_end_time and bool(after.last_rejection)
        record('trajectory ' + name, ok, detail[:160])

    for field, k in (('time', 0), ('x', 1), ('z', 2), ('pitch', 3)):
        for vname, v in VALUES_BAD:
            pts = [list(p) for p in base]
            pts[1][k] = v  # a time beyond a Duration's range is sent as +-2^31 s
            one('%s=%s' % (field, vname), trajectory(pts), 'reject')
        for vname, v in VALUES_ODD:
            pts = [list(p) for p in base]
            pts[1][k] = v
            one('%s=%s' % (field, vname), trajectory(pts), 'any')
    # times
    one('time negative', trajectory([(rospy.Duration(-1, 0), x0, z0, a0)]), 'reject')
    one('time unnormalised nsec', trajectory([(rospy.Duration(0, 0), x0, z0, a0),
                                               (rospy.Duration(0, 4000000000), x0, z0, a0)]), 'any')
    one('times equal', trajectory([(0.1, x0, z0, a0), (0.1, x0, z0, a0)]), 'reject')
    one('times backwards', trajectory([(0.2, x0, z0, a0), (0.1, x0, z0, a0)]), 'reject')
    one('empty', trajectory([]), 'any')
    one('frame empty', trajectory(base, frame=''), 'reject')
    one('frame bucket', trajectory(base, frame='bucket'), 'reject')
    one('frame with control bytes', trajectory(base, frame='pi\x00le\n\x1b[31m'), 'reject')
    one('frame 1 MB', trajectory(base, frame='p' * 1000000), 'reject')
    one('10001 waypoints', trajectory([(0.1 + 1e-4 * k, x0, z0, a0) for k in range(10001)]), 'reject')
    # stamps
    now = clock.now
    for sname, st in (('(0,1)', rospy.Time(0, 1)), ('1 s', rospy.Time(1)), ('far past', rospy.Time(50)),
                      ('far future', rospy.Time(4000000000)), ('2^32-1', rospy.Time(4294967295, 999999999)),
                      ('unnormalised nsec', rospy.Time(100, 4294967295))):
        one('stamp ' + sname, trajectory(base, stamp=st), 'any')
    one('stamp now', trajectory(base, stamp=now), 'any')
    one('stamp now duplicate', trajectory(base, stamp=now), 'any')
    one('stamp backwards', trajectory(base, stamp=now - rospy.Duration(0.05)), 'any')
    s1 = node.state()
    record('trajectory: hash unchanged while the clock is frozen', s1.state_hash == s0.state_hash,
           '%x -> %x' % (s0.state_hash, s1.state_hash))
    # a command stream while services run
    stop_flag = threading.Event()

    def stream():
        while not stop_flag.is_set():
            pub.publish(trajectory(base))
            time.sleep(0.002)
    th = threading.Thread(target=stream)
    th.start()
    try:
        pred = node.srv('predict', Predict)
        batch = node.srv('predict_batch', PredictBatch)
        oks = []
        for _ in range(3):
            r = pred(trajectory=trajectory(base), extra_time=0.05, sample_rate=0)
            oks.append(r.success or 'busy' in r.message)
            r = batch(trajectories=[trajectory(base)] * 3, ids=[], extra_time=0.02, sample_rate=0, share_tolerance=0)
            oks.append(r.success or 'busy' in r.message)
        record('services during a command stream', all(oks) and node.alive())
    finally:
        stop_flag.set()
        th.join()
    record('trajectory: hash unchanged after the stream', node.state().state_hash == s0.state_hash)


def group_predict(node, clock):
    pred = node.srv('predict', Predict)
    batch = node.srv('predict_batch', PredictBatch)
    p0 = rospy.wait_for_message(node.full + '/scene_trajectory', BucketTrajectory, timeout=30).waypoints[0]
    base = trajectory([(0.1, p0.x, p0.z, p0.pitch), (0.2, p0.x + 0.001, p0.z, p0.pitch)])
    h0 = node.state().state_hash
    for field in ('extra_time', 'sample_rate'):
        for vname, v in VALUES_BAD + VALUES_ODD + [('-1', -1.0), ('1e-300', 1e-300)]:
            kw = dict(trajectory=base, extra_time=0.0, sample_rate=0.0)
            kw[field] = v
            try:
                r = pred(**kw)
            except Exception as e:
                record('predict %s=%s' % (field, vname), False, 'call failed: %s' % e)
                continue
            bad = non_finite(r)
            ok = not bad and (r.success or bool(r.message))
            if not r.success and 'below dt' in r.message:
                ok = False  # the period of a rate is not 'below dt'
            record('predict %s=%s' % (field, vname), ok, (r.message if not bad else 'non-finite %s' % bad)[:160])
            kw = dict(trajectories=[base], ids=[], extra_time=0.0, sample_rate=0.0, share_tolerance=0.0)
            kw[field] = v
            r = batch(**kw)
            bad = non_finite(r)
            ok = not bad and (r.success or bool(r.message))
            if not r.success and 'below dt' in r.message:
                ok = False
            record('predict_batch %s=%s' % (field, vname), ok, (r.message if not bad else 'non-finite %s' % bad)[:160])
    for vname, v in VALUES_BAD + [('-0', -0.0), ('denormal', 5e-324), ('-1', -1.0)]:
        r = batch(trajectories=[base], ids=[], extra_time=0.0, sample_rate=0.0, share_tolerance=v)
        record('predict_batch share_tolerance=%s' % vname, not non_finite(r) and (r.success or bool(r.message)),
               r.message[:160])
    for name, req in (('no trajectories', dict(trajectories=[])),
                      ('65 candidates', dict(trajectories=[base] * 65)),
                      ('ids mismatch', dict(trajectories=[base] * 2, ids=['a'])),
                      ('ids duplicate', dict(trajectories=[base] * 2, ids=['a', 'a'])),
                      ('ids control bytes', dict(trajectories=[base] * 2, ids=['\x00\n', '\x1b'])),
                      ('one bad candidate', dict(trajectories=[base, trajectory([(0.1, float('nan'), 0, 0)])]))):
        full = dict(ids=[], extra_time=0.0, sample_rate=0.0, share_tolerance=0.0)
        full.update(req)
        r = batch(**full)
        record('predict_batch ' + name, not non_finite(r) and bool(r.message), r.message[:160])
    record('predict: hash unchanged', node.state().state_hash == h0)


def group_clock(node, clock):
    clock.run(0.05)
    s0 = wait_for(lambda: (lambda s: s if abs(s.lag) < 1e-3 else None)(node.state()), 30)
    cases = [('back to 1 s', 1, 0), ('forward by days', 1 + 5 * 86400, 0), ('near 2^32 s', 4294967200, 0),
             ('2^32-1 s', 4294967295, 999999999), ('unnormalised nsec', 4294967295, 4294967295),
             ('back to 200 s', 200, 0)]
    for name, secs, nsecs in cases:
        clock.set(secs, nsecs)
        time.sleep(0.3)
        ok = node.alive()
        s = node.state() if ok else None
        record('clock ' + name, ok and math.isfinite(s.lag) and not s.diverged,
               'sim %.4f lag %g' % (s.sim_time, s.lag) if s else 'node dead')
        if secs < 4294967000:
            clock.run(0.02)
    s1 = node.state()
    # simulated: the 0.02 s runs and the 4.3 s from 2^32-1 s to the unnormalised reading (under max_clock_jump)
    record('clock: simulation continuous across the jumps', s0.sim_time <= s1.sim_time < s0.sim_time + 5,
           '%.4f -> %.4f' % (s0.sim_time, s1.sim_time))


def group_files(node, clock):
    save = node.srv('save_state', SaveState)
    load = node.srv('load_state', LoadState)
    reset = node.srv('reset', Trigger)
    state_dir = rospy.get_param(node.full + '/state_dir')
    h0 = node.state().state_hash
    r = save(path='good.ckp')
    record('save good.ckp', r.success, r.message)
    good = open(os.path.join(state_dir, 'good.ckp'), 'rb').read()
    with open(os.path.join(state_dir, 'trunc.ckp'), 'wb') as f:
        f.write(good[:len(good) // 2])
    open(os.path.join(state_dir, 'empty.ckp'), 'wb').close()
    with open(os.path.join(state_dir, 'foreign.ckp'), 'wb') as f:
        f.write(b'\x89PNG\r\n\x1a\n' + b'\0' * 100)
    os.makedirs(os.path.join(state_dir, 'dir.ckp'), exist_ok=True)
    if not os.path.lexists(os.path.join(state_dir, 'link.ckp')):
        os.symlink(os.path.join(state_dir, 'good.ckp'), os.path.join(state_dir, 'link.ckp'))
    # a real checkpoint of another scene (45 discs), saved into the same folder
    other = Node('other', '/fx', {'state_dir': state_dir}, args=['_scene_overrides:=[pile.count=45, pile.settle_time=0.1]'])
    if other.ready():
        r = other.srv('save_state', SaveState)(path='other_scene.ckp')
        record('save other_scene.ckp from a 45-disc node', r.success, r.message)
    stop(other.proc)
    for name in ('other_scene.ckp', 'trunc.ckp', 'empty.ckp', 'foreign.ckp', 'dir.ckp', 'link.ckp', '..', '../good.ckp',
                 '/etc/passwd', '', 'a' * 300, 'x\x00y', 'good.ckp/'):
        r = load(path=name)
        record('load_state %r' % name[:40], not r.success and 'unchanged' in r.message and
               node.state().state_hash == h0, r.message[:160])
    # ~reset with a hostile scene file: refused, the pile kept
    fifo = os.path.join(WORK, 'scene.fifo')
    if not os.path.exists(fifo):
        os.mkfifo(fifo)
    for sname, scene in (('directory', WORK), ('fifo', fifo), ('/dev/zero', '/dev/zero'),
                         ('missing', '/nonexistent.yaml'), ('number', 5.0)):
        rospy.set_param(node.full + '/scene', scene)
        t0 = time.time()
        r = reset()
        record('reset scene %s' % sname, not r.success and 'unchanged' in r.message and time.time() - t0 < 10 and
               node.state().state_hash == h0, r.message[:160])
    rospy.delete_param(node.full + '/scene')
    for oname, ov in (('nan', ['time.dt=.nan']), ('inf', ['pile.count=.inf']), ('not a list', 'pile.count'),
                      ('dict', {'a': 1})):
        rospy.set_param(node.full + '/scene_overrides', ov)
        r = reset()
        record('reset overrides %s' % oname, not r.success and node.state().state_hash == h0, r.message[:160])
    rospy.set_param(node.full + '/scene_overrides', ['pile.count=60', 'pile.settle_time=0.2'])


def group_params(node, clock):
    """Startup with bad parameters: exits 1 naming the key; never hangs.
    (YAML 1.1, as rosparam reads it: a float needs a '.' and a signed
    exponent, 1e308 is a string.)"""
    cases = [
        ('force_rate', '.nan'), ('force_rate', '[1, 2]'), ('force_rate', '-1'), ('force_rate', '5.0e-324'),
        ('marker_rate', '.inf'), ('tf_rate', '.nan'), ('tf_timeout', '-0.0'), ('filter_cutoff', '.nan'),
        ('limits/max_speed', "'fast'"), ('limits/max_waypoints', '1.0e+10'), ('limits/max_horizon', '.inf'),
        ('workspace/x_min', '.nan'), ('workspace/pitch_max', '-10'), ('step_budget', '0'),
        ('max_state_bytes', '-1'), ('predict_threads', '0'), ('predict_nice', '20'),
        ('pile_frame', "''"), ('bucket_frame', 'pile'), ('pose_source', 'TF'), ('state_dir', '/dev/null'),
        ('scene_overrides', "['time.dt=.nan']", 'time.dt'), ('scene', '/dev/zero'),
        ('marker_force_scale', '1.0e+308'), ('tf_max_future', '.inf'), ('pile_frame', "'/pile'"),
        ('tf_max_frames', '1'), ('tf_max_frames', '1.0e+10'), ('tf_max_rate', '.nan'), ('tf_max_rate', '0'),
        ('limits/max_saved_states', '0'), ('limits/max_saved_states', "'many'"),
        ('limits/max_state_dir_bytes', '-1.0'), ('limits/max_state_dir_bytes', '1.0e+300'),
    ]
    for k, case in enumerate(cases):
        key, yaml_value, word = (case + (case[0].split('/')[-1],))[:3]
        name = 'bad%d' % k
        ns = '/' + name
        yaml = os.path.join(WORK, name + '.yaml')
        with open(yaml, 'w') as f:
            f.write('%s: %s\n' % (key.split('/')[-1], yaml_value))
        prefix = ns + '/' + name + ('/' + key.rsplit('/', 1)[0] if '/' in key else '')
        subprocess.run(['rosparam', 'load', yaml, prefix], env=ENV, check=False)
        p = start([BIN, '__name:=' + name, '__ns:=' + ns], name + '.log')
        try:
            rc = p.wait(60)
        except subprocess.TimeoutExpired:
            stop(p)
            rc = None
        text = log_of(name + '.log')
        record('startup %s=%s' % (key, yaml_value), rc not in (None, 0) and word in text and
               'startup failed' in text, 'rc %s: %s' % (rc, text.strip().splitlines()[-1][:160] if text.strip() else ''))


def group_markers(node, clock):
    """A node drawing with the largest marker_force_scale and the smallest
    marker_speed_max: no inf in a marker."""
    from visualization_msgs.msg import MarkerArray
    n = Node('markers', '/mk', {'marker_force_scale': 1e3, 'marker_speed_max': 5e-324})
    if not n.ready():
        return record('markers node starts', False, log_of(n.log)[-300:])
    pub = rospy.Publisher(n.topic('bucket_trajectory'), BucketTrajectory, queue_size=10)
    wait_for(lambda: pub.get_num_connections() > 0, 10)
    plan = rospy.wait_for_message(n.full + '/scene_trajectory', BucketTrajectory, timeout=30)
    pub.publish(plan)  # the scene's scoop: into the pile, so a force
    clock.run(1.0)
    got = []
    sub = rospy.Subscriber(n.topic('markers'), MarkerArray, got.append)
    wait_for(lambda: len(got) >= 3, 20)
    sub.unregister()
    bad = [b for m in got for b in non_finite(m)]
    f = n.state()
    record('markers with marker_force_scale 1e3 (peak force %.3g N)' % f.peak_resistive_force,
           bool(got) and not bad, ('%d non-finite, e.g. %s' % (len(bad), bad[:3])) if bad else '%d arrays' % len(got))
    stop(n.proc)


def group_tf(node, clock):
    """pose_source tf: hostile transforms, and a tf_rate below 2 Hz."""
    # frames of its own: the main node broadcasts pile -> bucket on the same /tf
    n = Node('tfnode', '/tfn', {'pose_source': 'tf', 'tf_rate': 1.0, 'pile_frame': 'tpile', 'bucket_frame': 'tbucket'})
    if not n.ready():
        return record('tf node starts', False, log_of(n.log)[-300:])
    pub = rospy.Publisher('/tf', TFMessage, queue_size=100)
    wait_for(lambda: pub.get_num_connections() > 0, 10)
    plan = rospy.wait_for_message(n.full + '/scene_trajectory', BucketTrajectory, timeout=30).waypoints[0]

    def tf(stamp, x=plan.x, z=plan.z, q=(0, 0, 0, 1), parent='tpile', child='tbucket'):
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id, t.child_frame_id = parent, child
        t.transform.translation.x, t.transform.translation.z = x, z
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w) = q
        return TFMessage(transforms=[t])

    # a loader publishing a steady pose at 200 Hz of wall time: with tf_rate 1 Hz the node must step
    stop_flag = threading.Event()

    def loader():
        while not stop_flag.is_set():
            pub.publish(tf(clock.now))
            time.sleep(0.005)
    th = threading.Thread(target=loader)
    th.start()
    try:
        t0 = n.state().sim_time
        clock.run(3.0, step=0.01)
        s = wait_for(lambda: (lambda s: s if s.sim_time > t0 + 1.0 else None)(n.state()), 10)
        record('tf_rate 1 Hz: the node steps', s is not None,
               'sim time %.3f -> %.3f over 3 s of /clock' % (t0, n.state().sim_time))
        nan = float('nan')
        for name, msgs in (('NaN translation', [tf(clock.now, x=nan)]),
                           ('NaN quaternion', [tf(clock.now, q=(nan, 0, 0, 1))]),
                           ('zero quaternion', [tf(clock.now, q=(0, 0, 0, 0))]),
                           ('non-unit quaternion', [tf(clock.now, q=(0, 0, 0, 7))]),
                           ('1e308 translation', [tf(clock.now, x=1e308)]),
                           ('frame loop', [tf(clock.now, parent='tbucket', child='a'),
                                           tf(clock.now, parent='a', child='tbucket')]),
                           ('pile = bucket', [tf(clock.now, parent='tpile', child='tpile')]),
                           ('stale', [tf(rospy.Time(1))]), ('far future', [tf(rospy.Time(4000000000))]),
                           ('future 2^32-1', [tf(rospy.Time(4294967295))]),
                           ('within 30 s of 2^32', [tf(rospy.Time(4294967280))]),
                           ('child frame id 1 MB', [tf(clock.now, child='b' * 1000000)]),
                           ('publisher-sized parent 257 bytes', [tf(clock.now, parent='p' * 257)])):
            # at 1 Hz the node catches up a period at a time: wait until it stands
            wait_for(lambda: (lambda a: time.sleep(0.3) or n.state().state_hash == a)(n.state().state_hash), 10)
            h0 = n.state().state_hash
            for m in msgs:
                pub.publish(m)
            time.sleep(0.3)
            s = n.state() if n.alive() else None
            record('tf %s' % name, s is not None and s.state_hash == h0 and not s.diverged,
                   'node dead' if s is None else '')
            if s is None:
                break
        if n.alive():
            # malformed: a count its bytes cannot hold (the stock deserializer allocated for it), a frame id
            # longer than the message
            import struct

            class RawTf(TFMessage):
                __slots__ = ['_raw']

                def __init__(self, raw):
                    TFMessage.__init__(self)
                    self._raw = raw

                def serialize(self, buff):
                    buff.write(self._raw)
            for name, raw in (('count 2e7 in 4 bytes', struct.pack('<I', 20000000)),
                              ('count 4e9 in 4 bytes', struct.pack('<I', 0xffffffff)),
                              ('frame id of 2^30 bytes announced', struct.pack('<IIIII', 1, 0, 0, 0, 1 << 30) + b'p' * 100)):
                rss = vm_kb(n, 'VmHWM')
                pub.publish(RawTf(raw))
                time.sleep(0.5)
                grown = vm_kb(n, 'VmHWM') - rss if n.alive() else None
                record('tf malformed: %s' % name, grown is not None and grown < 50000,
                       'node dead' if grown is None else 'VmHWM +%d kB' % grown)
            # 1000 new frame names in one message, then 20000 samples of one frame 1 us apart
            now = clock.now
            pub.publish(TFMessage(transforms=[tf(now, parent='tpile', child='h%d' % k).transforms[0] for k in range(1000)]))
            pub.publish(TFMessage(transforms=[tf(now + rospy.Duration(0, 1000 * (k + 1)), parent='tpile',
                                                 child='h0').transforms[0] for k in range(20000)]))
            d = wait_for(lambda: (lambda d: d if d and int(d.get('tf_thinned', 0)) >= 19000 else None)(
                tf_diagnostics()), 20)
            record('tf 1000 new frames: at most tf_max_frames (256) held', d is not None and
                   int(d['tf_frames']) <= 256 and int(d['tf_frames_refused']) >= 1000 - 256,
                   'tf_frames %s, refused %s' % (d['tf_frames'], d['tf_frames_refused']) if d else 'no diagnostics')
            record('tf 20000 samples 1 us apart: thinned to tf_max_rate', d is not None and node.alive() and n.alive(),
                   'tf_thinned %s' % d['tf_thinned'] if d else 'no diagnostics')
        if n.alive():
            t1 = n.state().sim_time
            clock.run(2.0, step=0.01)
            s = wait_for(lambda: (lambda s: s if s.sim_time > t1 + 1.0 else None)(n.state()), 10)
            record('tf: the node follows tf after the hostile transforms', s is not None,
                   'sim time %.3f -> %.3f' % (t1, n.state().sim_time))
    finally:
        stop_flag.set()
        th.join()
    stop(n.proc)


def vm_kb(node, field):
    """A /proc/PID/status field of a Node we started [kB]."""
    with open('/proc/%d/status' % node.proc.pid) as f:
        for line in f:
            if line.startswith(field + ':'):
                return int(line.split()[1])
    return 0


TF_DIAG = {}


def tf_diagnostics():
    """The last /diagnostics values of the node following tf, or None (a
    subscriber of its own: every node publishes /diagnostics, and a wait for
    one message could always get another node's)."""
    from diagnostic_msgs.msg import DiagnosticArray

    def cb(msg):
        for st in msg.status:
            d = {kv.key: kv.value for kv in st.values}
            if d.get('pose_source') == 'tf':
                TF_DIAG['last'] = d
    if 'sub' not in TF_DIAG:
        TF_DIAG['sub'] = rospy.Subscriber('/diagnostics', DiagnosticArray, cb, queue_size=10)
    return TF_DIAG.get('last')


def group_bounds(node, clock):
    """What a client can make the node keep: checkpoints in state_dir, and
    log lines of services called in a loop."""
    state_dir = os.path.join(WORK, 'bounded_states')
    n = Node('bounded', '/bd', {'state_dir': state_dir, 'limits/max_saved_states': 5,
                                'limits/max_state_dir_bytes': 3000000})
    if not n.ready():
        return record('bounded node starts', False, log_of(n.log)[-300:])
    save = n.srv('save_state', SaveState)
    results = [save(path='s%d.ckp' % k) for k in range(12)]
    refused = [r for r in results if not r.success]
    files = os.listdir(state_dir)
    size = sum(os.path.getsize(os.path.join(state_dir, f)) for f in files)
    record('save_state x12 with limits/max_saved_states 5', len(files) <= 5 and refused and
           all('limits/max_' in r.message for r in refused), '%d files, %d bytes; %s' %
           (len(files), size, refused[0].message[:120] if refused else 'none refused'))
    record('save_state: state_dir within limits/max_state_dir_bytes', size <= 3000000, '%d bytes' % size)
    r = save(path=sorted(files)[0]) if files else None
    record('save_state: overwriting a checkpoint by its name is not refused', r is not None and r.success,
           r.message[:120] if r else 'no file')
    for name in ('..', '', 'a' * 300):
        r = save(path=name)
        record('save_state %r near the limit' % name[:20], not r.success, r.message[:120])
    # malformed requests: array counts larger than the bytes sent (the stock deserializer allocated for them)
    import struct
    from loader_dem.srv import PredictBatchRequest, PredictRequest

    def raw_request(base, raw):
        class Raw(base):
            __slots__ = []

            def serialize(self, buff):
                buff.write(raw)
        return Raw()
    batch = n.srv('predict_batch', PredictBatch)
    for name, proxy, req in (
            ('predict_batch 2e7 trajectories in 4 bytes', batch, raw_request(PredictBatchRequest, struct.pack('<I', 20000000))),
            ('predict_batch 4e9 trajectories', batch, raw_request(PredictBatchRequest, struct.pack('<I', 0xffffffff))),
            ('predict_batch 5e7 waypoints', batch, raw_request(PredictBatchRequest, struct.pack('<IIIIII', 1, 0, 0, 0, 0, 50000000))),
            ('predict_batch 2e7 ids', batch, raw_request(PredictBatchRequest, struct.pack('<II', 0, 20000000))),
            ('predict 5e7 waypoints', n.srv('predict', Predict), raw_request(PredictRequest, struct.pack('<IIIII', 0, 0, 0, 0, 50000000))),
            ('predict frame id of 2^30 bytes', n.srv('predict', Predict), raw_request(PredictRequest, struct.pack('<IIII', 0, 0, 0, 1 << 30) + b'p' * 100))):
        hwm = vm_kb(n, 'VmHWM')
        try:
            r = proxy(req)
            answer = (r.success, r.message)
        except Exception as e:
            answer = (None, str(e))
        grown = vm_kb(n, 'VmHWM') - hwm if n.alive() else None
        record('malformed %s' % name, answer[0] is False and 'malformed' in answer[1] and grown is not None and
               grown < 50000, '%s; VmHWM +%s kB' % (answer[1][:100], grown))
    # a loop of ~predict: one log line per warn_period
    from rosgraph_msgs.msg import Log
    lines = []
    sub = rospy.Subscriber('/rosout', Log, lambda m: lines.append(m) if m.name == n.full and 'predicted' in m.msg else None)
    p0 = rospy.wait_for_message(n.full + '/scene_trajectory', BucketTrajectory, timeout=30).waypoints[0]
    pred = n.srv('predict', Predict)
    t0 = time.time()
    for _ in range(30):
        pred(trajectory=trajectory([(0.02, p0.x + 0.001, p0.z, p0.pitch)]), extra_time=0.0, sample_rate=0)
    time.sleep(1.0)
    sub.unregister()
    record('predict x30: log lines throttled', 1 <= len(lines) <= 1 + int((time.time() - t0) / 5.0),
           '%d lines' % len(lines))
    stop(n.proc)


def group_plan(node, clock):
    """Commands stamped back to back in the future each keep the plan before
    their stamp: the plan must not grow past 4 x limits/max_waypoints."""
    pub = rospy.Publisher(node.topic('bucket_trajectory'), BucketTrajectory, queue_size=100)
    wait_for(lambda: pub.get_num_connections() > 0, 10)
    s0 = node.state()
    p0 = rospy.wait_for_message(node.full + '/scene_trajectory', BucketTrajectory, timeout=30).waypoints[0]
    n = 10000
    results = []
    for k in range(5):
        # the first waypoint 1 s after the stamp: slow enough from wherever the plan is then
        stamp = clock.now + rospy.Duration(10 + 3 * k)
        msg = trajectory([(1.0 + 1e-4 * i, p0.x, p0.z, p0.pitch) for i in range(n)], stamp=stamp)
        t0 = time.time()
        after = send_handled(node, pub, msg, timeout=30)
        results.append((after, time.time() - t0))
    accepted = [a.rejected_commands == b.rejected_commands for (a, _), (b, _) in
                zip(results, [(s0, 0)] + results[:-1]) if a is not None]
    last = results[-1][0]
    record('plan: future-stamped commands back to back are bounded', accepted == [True, True, True, False, False] and
           'limits/max_waypoints' in last.last_rejection, 'accepted %s; %s' % (accepted, last.last_rejection[:120]))
    record('plan: hash unchanged', node.state().state_hash == s0.state_hash)
    # a command stamped now replaces the queued ones
    r = send_handled(node, pub, trajectory([(0.1, p0.x, p0.z, p0.pitch)]))
    record('plan: a command stamped now is accepted again', r is not None and r.accepted_commands > last.accepted_commands,
           r.last_rejection[:120] if r is not None else 'not counted')


GROUPS = [('trajectory', group_trajectory), ('plan', group_plan), ('predict', group_predict), ('files', group_files),
          ('clock', group_clock), ('markers', group_markers), ('tf', group_tf), ('bounds', group_bounds),
          ('params', group_params)]


OUT = {'n': 0, 'bad': []}


def watch_outputs():
    """Scans every output message as it arrives (rosbag record itself dies on
    a /clock near 2^32 s: 'Time is out of dual 32-bit range')."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from visualization_msgs.msg import MarkerArray

    def cb(topic):
        def f(msg):
            if getattr(msg, '_connection_header', {}).get('callerid') == rospy.get_name():
                return  # the probe's own hostile /tf
            OUT['n'] += 1
            OUT['bad'] += [topic + b for b in non_finite(msg)]
        return f
    subs = [rospy.Subscriber('/diagnostics', DiagnosticArray, cb('/diagnostics'), queue_size=100),
            rospy.Subscriber('/tf', TFMessage, cb('/tf'), queue_size=1000)]
    for ns in ('', '/mk', '/tfn'):
        subs += [rospy.Subscriber(ns + '/resistive_force', ResistiveForce, cb(ns + '/resistive_force'), queue_size=1000),
                 rospy.Subscriber(ns + '/wrench', WrenchStamped, cb(ns + '/wrench'), queue_size=1000),
                 rospy.Subscriber(ns + '/markers', MarkerArray, cb(ns + '/markers'), queue_size=10)]
    return subs


def scan_bag(path):
    bad, n = [], 0
    # rosbag's wrapper may exit before its recorder renames NAME.bag.active
    wait_for(lambda: os.path.exists(path) and not os.path.exists(path + '.active'), 20)
    try:
        with rosbag.Bag(path) as bag:
            # raw: the probe's own hostile /tf includes malformed messages, which do not deserialize
            for topic, raw, _, header in bag.read_messages(raw=True, return_connection_header=True):
                caller = header.get('callerid', b'')
                if (caller.decode() if isinstance(caller, bytes) else caller) == rospy.get_name():
                    continue  # the probe's own hostile /tf
                msg = raw[4]().deserialize(raw[1])
                n += 1
                for b in non_finite(msg):
                    bad.append(topic + b)
    except Exception as e:
        crashed = 'out of dual 32-bit range' in log_of('record.log')
        return record('recorded outputs finite', crashed, 'rosbag record died on the clock near 2^32 s (its '
                      'own limit), see the live scan' if crashed else 'cannot read %s: %s' % (path, e))
    record('recorded outputs finite (%d messages)' % n, n > 0 and not bad, ', '.join(bad[:5]))


def main():
    core = start(['rosmaster', '--core', '-p', str(PORT)], 'master.log')
    try:
        import xmlrpc.client
        if not wait_for(lambda: _up(xmlrpc.client), 20):
            sys.exit('no master')
        rospy.set_param('/use_sim_time', True)
        rospy.init_node('probe_node', disable_signals=True)
        clock = SimClock(100.0)
        watchers = watch_outputs()  # noqa: F841 (kept alive)
        bag = os.path.join(WORK, 'outputs.bag')
        rec = start(['rosbag', 'record', '-O', bag, '-a', '-x', '/clock|/rosout.*|/tf_static'], 'record.log')
        node = Node('loader_dem', '/', {'state_dir': os.path.join(WORK, 'states')})
        if not node.ready():
            sys.exit('dem_node did not start: ' + log_of(node.log)[-500:])
        clock.run(0.05)
        for name, fn in GROUPS:
            if ARGS.only and not any(o and o in name for o in ARGS.only.split(',')):
                continue
            try:
                fn(node, clock)
            except Exception as e:  # a probe that cannot run is a finding too
                record('group %s' % name, False, 'raised %r' % e)
            record('node alive after %s' % name, node.alive())
        clock.run(0.2)
        time.sleep(1.0)
        stop(rec)
        scan_bag(bag)
        record('outputs finite, scanned live (%d messages)' % OUT['n'], OUT['n'] > 0 and not OUT['bad'],
               ', '.join(OUT['bad'][:5]))
        errs = node.state()
        record('no callback errors', 'callback_errors' not in log_of(node.log), '')
        del errs
    finally:
        for p in reversed(PROCS):
            stop(p)
        if not ARGS.keep:
            shutil.rmtree(WORK, ignore_errors=True)
    failed = [r for r in RESULTS if not r[1]]
    print('%d probes, %d failed' % (len(RESULTS), len(failed)))
    return 1 if failed else 0


def _up(xmlrpc_client):
    try:
        xmlrpc_client.ServerProxy(ENV['ROS_MASTER_URI']).getPid('/probe')
        return True
    except Exception:
        return False


if __name__ == '__main__':
    sys.exit(main())
