#!/usr/bin/env python3
"""Fuzzes bag_predict with corrupted bags.

Writes a small good bag (trajectory commands, tf, an unrelated topic; many
small chunks), makes N corruptions of it with a fixed seed (byte flips,
truncations, length-field, offset, count and stamp mutations, found by
walking the bag's records) and runs bag_predict on each, then on every bag
in fuzz/bag/corpus/. A run fails on a signal death, an exit status other
than 0/1/2, a run over the time limit, an output or temporary left behind
by a failed run, or an unreadable output from a successful one. Failing
inputs are copied to --keep: fix the bug, then commit them to
fuzz/bag/corpus/ as regression seeds.

    bag_fuzz.py [--runs N] [--seed S] [--budget SECONDS] [--timeout SECONDS] [--keep DIR]

Needs the catkin workspace sourced (loader_dem messages, bag_predict built).
Exit status: 0 no failure, 1 failures, 2 setup error.
"""
import argparse
import glob
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, 'corpus')
SCENE_SETS = ['--set', 'pile.count=60', '--set', 'pile.settle_time=0.2']

U32_VALUES = [0, 1, 2, 7, 0x7fffffff, 0x80000000, 0xfffffffe, 0xffffffff, 0x10000, 0x1000000]
SEC_VALUES = [0, 1, 999, 4000000000, 0xffffffff, 0x7fffffff, 0x80000000, 0xfffff000]
NSEC_VALUES = [0, 999999999, 1000000000, 0xffffffff]


def find_bag_predict():
    from catkin.find_in_workspaces import find_in_workspaces
    found = find_in_workspaces(['libexec'], 'loader_dem', 'bag_predict', first_matching_workspace_only=True)
    if not found:
        raise RuntimeError('bag_predict not built (source the catkin workspace)')
    return found[0]


def default_scene():
    return os.path.normpath(os.path.join(HERE, '..', '..', 'config', 'paper.yaml'))


def make_good_bag(path):
    """Commands on /bucket_trajectory, tf on /tf and /tf_static, a String."""
    import rosbag
    import rospy
    from geometry_msgs.msg import TransformStamped
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage
    from loader_dem.msg import BucketTrajectory, BucketWaypoint

    t0 = rospy.Time(1000)

    def traj(points, stamp=None):
        m = BucketTrajectory()
        m.header.frame_id = 'pile'
        if stamp is not None:
            m.header.stamp = stamp
        for t, x, z in points:
            w = BucketWaypoint()
            w.time_from_start = rospy.Duration.from_sec(t)
            w.x, w.z = x, z
            m.waypoints.append(w)
        return m

    with rosbag.Bag(path, 'w', chunk_threshold=512) as b:
        b.write('/bucket_trajectory', traj([(0.1, -0.02, 0.0)]), t0)
        for k in range(11):
            t = t0 + rospy.Duration(0.01 * k)
            ts = TransformStamped()
            ts.header.stamp = t
            ts.header.frame_id = 'pile'
            ts.child_frame_id = 'bucket'
            ts.transform.translation.x = -0.03 + 0.001 * k
            ts.transform.rotation.w = 1.0
            b.write('/tf', TFMessage(transforms=[ts]), t)
        st = TransformStamped()
        st.header.stamp = t0
        st.header.frame_id = 'world'
        st.child_frame_id = 'pile'
        st.transform.rotation.w = 1.0
        b.write('/tf_static', TFMessage(transforms=[st]), t0)
        t1 = t0 + rospy.Duration(0.1)
        b.write('/bucket_trajectory', traj([(0.0, -0.02, 0.0), (0.1, 0.0, 0.0)], stamp=t1), t1)
        b.write('/other', String(data='ignored'), t1)


def compressed_copy(src, dst, compression='lz4'):
    """The same messages with compressed chunks (whose inside only rosbag reads)."""
    import rosbag
    with rosbag.Bag(src) as i, rosbag.Bag(dst, 'w', compression=compression, chunk_threshold=512) as o:
        for topic, msg, t in i.read_messages():
            o.write(topic, msg, t)


# ------------------------------------------------------------- bag structure
def walk(data, start, end):
    """Records in data[start:end]: dicts with the offsets of every field."""
    out = []
    pos = start
    while pos + 4 <= end:
        hlen = struct.unpack_from('<I', data, pos)[0]
        if pos + 4 + hlen + 4 > end:
            break
        fields = {}
        at = pos + 4
        hend = at + hlen
        while at + 4 <= hend:
            flen = struct.unpack_from('<I', data, at)[0]
            if at + 4 + flen > hend:
                break
            f = data[at + 4:at + 4 + flen]
            eq = f.find(b'=')
            if eq >= 0:
                fields[f[:eq].decode('latin-1')] = (at, at + 4 + eq + 1, flen - eq - 1)  # (len pos, value pos, size)
            at += 4 + flen
        dlen_pos = hend
        dlen = struct.unpack_from('<I', data, dlen_pos)[0]
        data_pos = dlen_pos + 4
        if data_pos + dlen > end:
            break
        op = fields.get('op')
        out.append(dict(pos=pos, fields=fields, dlen_pos=dlen_pos, data_pos=data_pos, dlen=dlen,
                        op=data[op[1]] if op and op[2] == 1 else None))
        pos = data_pos + dlen
    return out


def sites(data):
    """Mutation sites: lists of byte offsets by kind."""
    s = {'len32': [], 'u32': [], 'u64': [], 'time': [], 'msg': [], 'index': []}
    top = walk(data, 13, len(data))
    # What rosbag reads when it opens a bag: the bag header, the index
    # section, the index data after each chunk and each chunk's header.
    for r in top:
        if r['op'] in (0x03, 0x04, 0x06, 0x07):
            s['index'].append((r['pos'], r['data_pos'] + r['dlen']))
        elif r['op'] == 0x05:
            s['index'].append((r['pos'], r['data_pos']))
    recs = list(top)
    for r in top:
        if r['op'] == 0x05 and data[r['fields']['compression'][1]:][:4] == b'none':
            recs += walk(data, r['data_pos'], r['data_pos'] + r['dlen'])
    for r in recs:
        s['len32'] += [r['pos'], r['dlen_pos']]
        for name, (lpos, vpos, size) in r['fields'].items():
            s['len32'].append(lpos)
            if name in ('time', 'start_time', 'end_time') and size == 8:
                s['time'].append(vpos)
            elif size == 4:
                s['u32'].append(vpos)
            elif size == 8:
                s['u64'].append(vpos)
        if r['op'] == 0x04:  # index entries: time (8) + offset (4)
            for k in range(r['dlen'] // 12):
                s['time'].append(r['data_pos'] + 12 * k)
                s['u32'].append(r['data_pos'] + 12 * k + 8)
        elif r['op'] == 0x06:  # (conn, count) pairs
            for k in range(r['dlen'] // 8):
                s['u32'] += [r['data_pos'] + 8 * k, r['data_pos'] + 8 * k + 4]
        elif r['op'] == 0x02 and r['dlen'] >= 16:
            s['msg'].append((r['data_pos'], r['dlen']))
    return s


def mutate(good, rng, s):
    """One corruption of the bag bytes `good`, and a short description."""
    data = bytearray(good)
    kind = rng.choice(['flip', 'flip', 'index', 'index', 'truncate', 'len32', 'u32', 'u64', 'time', 'time', 'msg',
                       'msg', 'splice'])
    if kind == 'index' and s['index']:
        n = rng.choice([1, 1, 2, 4])
        for _ in range(n):
            a, b = rng.choice(s['index'])
            data[rng.randrange(a, b)] ^= 1 << rng.randrange(8)
        return bytes(data), 'flip %d bits in the index' % n
    if kind in ('flip', 'index') or not s.get(kind, True):
        n = rng.choice([1, 1, 2, 4, 16])
        for _ in range(n):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        return bytes(data), 'flip %d bits' % n
    if kind == 'truncate':
        n = rng.randrange(len(data))
        return bytes(data[:n]), 'truncate to %d' % n
    if kind == 'splice':
        a, b = sorted(rng.randrange(len(data)) for _ in range(2))
        c = rng.randrange(len(data))
        return bytes(data[:c] + good[a:b] + data[c:]), 'splice %d..%d at %d' % (a, b, c)
    if kind in ('len32', 'u32'):
        at = rng.choice(s[kind])
        old = struct.unpack_from('<I', data, at)[0]
        v = rng.choice(U32_VALUES + [old + 1, max(old - 1, 0), old * 2, rng.getrandbits(32)]) & 0xffffffff
        struct.pack_into('<I', data, at, v)
        return bytes(data), '%s at %d: %d -> %d' % (kind, at, old, v)
    if kind == 'u64':
        at = rng.choice(s[kind])
        old = struct.unpack_from('<Q', data, at)[0]
        v = rng.choice([0, 1, len(data), len(data) - 1, old + 1, old - 1, 2 ** 63, 2 ** 64 - 1, rng.getrandbits(64)])
        struct.pack_into('<Q', data, at, v % 2 ** 64)
        return bytes(data), 'u64 at %d: %d -> %d' % (at, old, v % 2 ** 64)
    if kind == 'time':
        at = rng.choice(s[kind])
        old = struct.unpack_from('<I', data, at)[0]
        if rng.random() < 0.75:
            v = rng.choice(SEC_VALUES + [old + 5, old + 86400, max(old - 500, 0)]) & 0xffffffff
            struct.pack_into('<I', data, at, v)
            return bytes(data), 'time sec at %d: %d -> %d' % (at, old, v)
        v = rng.choice(NSEC_VALUES)
        struct.pack_into('<I', data, at + 4, v)
        return bytes(data), 'time nsec at %d -> %d' % (at + 4, v)
    # msg: a u32 inside a message's serialized data (a stamp, a length, a count)
    pos, n = rng.choice(s['msg'])
    at = pos + 4 * rng.randrange(n // 4)
    old = struct.unpack_from('<I', data, at)[0]
    v = rng.choice(SEC_VALUES + U32_VALUES + [old + 1000, old * 2]) & 0xffffffff
    struct.pack_into('<I', data, at, v)
    return bytes(data), 'message u32 at %d: %d -> %d' % (at, old, v)


# ------------------------------------------------------------------ running
def check_one(exe, scene, path, work, timeout, extra):
    """Runs bag_predict on `path`; returns None or why it failed."""
    out = os.path.join(work, 'out.bag')
    for f in glob.glob(os.path.join(work, '.out.bag.*')) + [out]:
        if os.path.lexists(f):
            os.unlink(f)
    env = dict(os.environ, ROS_MASTER_URI='http://127.0.0.1:1')
    limits = [] if os.environ.get('BAG_FUZZ_NO_LIMITS') else ['--max-duration', '2', '--read-timeout', '10']
    cmd = [exe, path, out, '--scene', scene] + limits + SCENE_SETS + extra
    t = time.monotonic()
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return 'ran past %g s' % timeout
    wall = time.monotonic() - t
    err = p.stderr.decode(errors='replace').strip().splitlines()
    last = err[-1] if err else ''
    if p.returncode < 0:
        return 'killed by signal %d (%s)' % (-p.returncode, last)
    if p.returncode not in (0, 1, 2):
        return 'exit %d (%s)' % (p.returncode, last)
    left = glob.glob(os.path.join(work, '.out.bag.*'))
    if left:
        return 'temporary left behind: %s' % left
    if p.returncode != 0:
        if os.path.exists(out):
            return 'exit %d but %s was written' % (p.returncode, out)
        if not last:
            return 'exit %d without a message' % p.returncode
    else:
        import rosbag
        try:
            with rosbag.Bag(out) as b:
                b.get_message_count()
        except Exception as e:  # noqa: BLE001 - any failure to read it back is the finding
            return 'exit 0 but the output does not read back: %s' % e
    return None, p.returncode, wall, last


def fuzz(runs=150, seed=1, budget=60.0, timeout=20.0, keep=None, exe=None, scene=None, log=print):
    """Returns (failures, stats). failures: [(description, why)]."""
    exe = exe or find_bag_predict()
    scene = scene or default_scene()
    work = tempfile.mkdtemp(prefix='loader_dem_bag_fuzz_')
    try:
        good_path = os.path.join(work, 'good.bag')
        make_good_bag(good_path)
        compressed_copy(good_path, os.path.join(work, 'good_lz4.bag'))
        goods = []
        for name in ('good.bag', 'good_lz4.bag'):
            with open(os.path.join(work, name), 'rb') as f:
                data = f.read()
            goods.append((name, data, sites(data)))
        rng = random.Random(seed)
        # Each corpus bag in both modes (trajectory, then tf).
        cases = [('corpus ' + os.path.basename(p), open(p, 'rb').read())
                 for p in sorted(glob.glob(os.path.join(CORPUS, '*.bag'))) for _ in range(2)]
        failures = []
        codes = {0: 0, 1: 0, 2: 0}
        slowest = 0.0
        crashes = 0  # contained: the reader process died, bag_predict said so
        start = time.monotonic()
        done = 0
        k = 0
        while k < len(cases) + runs:
            if k < len(cases):
                desc, data = cases[k]
                tf = k % 2 == 1
            else:
                n = k - len(cases)
                name, good, s = goods[n % 2]
                data, desc = mutate(good, rng, s)
                desc = 'case %d (%s): %s' % (n, name, desc)
                tf = (n // 2) % 2 == 1
            k += 1
            if time.monotonic() - start > budget:
                break
            path = os.path.join(work, 'in.bag')
            with open(path, 'wb') as f:
                f.write(data)
            extra = ['--source', 'tf'] if tf else []
            r = check_one(exe, scene, path, work, timeout, extra)
            done += 1
            if isinstance(r, str):
                failures.append((desc + (' --source tf' if extra else ''), r))
                log('FAIL %s: %s' % (desc, r))
                if keep:
                    os.makedirs(keep, exist_ok=True)
                    shutil.copy(path, os.path.join(keep, 'failure-%d-%d.bag' % (seed, k)))
            else:
                _, rc, wall, last = r
                codes[rc] += 1
                crashes += 'bag reader crashed' in last
                slowest = max(slowest, wall)
        stats = dict(runs=done, planned=len(cases) + runs, seconds=time.monotonic() - start, codes=codes,
                     slowest=slowest, corpus=len(cases), reader_crashes=crashes)
        return failures, stats
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--runs', type=int, default=150)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--budget', type=float, default=60.0, help='stop starting runs after this many seconds')
    ap.add_argument('--timeout', type=float, default=20.0, help='one run longer than this is a failure [s]')
    ap.add_argument('--keep', default=None, help='copy failing inputs here')
    ap.add_argument('--exe', default=None, help='bag_predict to run (default: the workspace\'s)')
    a = ap.parse_args()
    try:
        failures, st = fuzz(a.runs, a.seed, a.budget, a.timeout, a.keep, exe=a.exe)
    except Exception as e:  # noqa: BLE001
        print('bag_fuzz: setup failed: %s' % e, file=sys.stderr)
        return 2
    print('bag_fuzz: %d of %d runs in %.1f s (%d corpus), exit 0/1/2: %d/%d/%d (%d contained reader crashes), '
          'slowest %.2f s, %d failures'
          % (st['runs'], st['planned'], st['seconds'], st['corpus'], st['codes'][0], st['codes'][1],
             st['codes'][2], st['reader_crashes'], st['slowest'], len(failures)))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
