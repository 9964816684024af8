#!/usr/bin/env python3
"""bag_predict on well-formed bags whose content is hostile: command and tf
stamps going backwards or repeated, record times out of order, no messages,
a trajectory type with another definition, NaN and absurd numbers. Each run
must end with exit status 0 or 2 (never a signal, a hang or another status),
leave no temporary, and an output it writes must read back with every number
finite. One line per bag; exit status 1 when one fails.

    source scripts/build && fuzz/bag/probe_bags.py [--keep DIR]
"""
import argparse
import math
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bag_fuzz  # noqa: E402  (check_one, find_bag_predict, default_scene)

import rosbag  # noqa: E402
import rospy  # noqa: E402
from geometry_msgs.msg import TransformStamped  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402
from loader_dem.msg import BucketTrajectory, BucketWaypoint  # noqa: E402

T0 = rospy.Time(1000)
X0 = -0.03


def traj(points, stamp=None, frame='pile'):
    m = BucketTrajectory()
    m.header.frame_id = frame
    if stamp is not None:
        m.header.stamp = stamp
    for t, x, z, pitch in points:
        w = BucketWaypoint()
        w.time_from_start = rospy.Duration.from_sec(t)
        w.x, w.z, w.pitch = x, z, pitch
        m.waypoints.append(w)
    return m


def tf(stamp, x, parent='pile', child='bucket'):
    ts = TransformStamped()
    ts.header.stamp = stamp
    ts.header.frame_id, ts.child_frame_id = parent, child
    ts.transform.translation.x = x
    ts.transform.rotation.w = 1.0
    return TFMessage(transforms=[ts])


def d(s):
    return rospy.Duration.from_sec(s)


def write(path, entries):
    with rosbag.Bag(path, 'w') as b:
        for topic, msg, t in entries:
            b.write(topic, msg, t)


def foreign_definition(path):
    """A /bucket_trajectory of the right type name and another md5sum."""
    from genpy.dynamic import generate_dynamic
    types = generate_dynamic('loader_dem/BucketTrajectory', 'Header header\nfloat32[] x\n'
                             '================================================================================\n'
                             'MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n')
    m = types['loader_dem/BucketTrajectory']()
    m.header.frame_id = 'pile'
    m.x = [0.1, float('nan')]
    write(path, [('/bucket_trajectory', m, T0), ('/bucket_trajectory', m, T0 + d(0.1))])


CASES = {
    # commands
    'command stamps backwards': ([('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)], T0 + d(0.5)), T0),
                                  ('/bucket_trajectory', traj([(0.2, X0 + 0.02, 0, 0)], T0 + d(0.1)), T0 + d(0.1))],
                                 []),
    'command stamps repeated': ([('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)], T0), T0),
                                 ('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)], T0), T0 + d(0.1)),
                                 ('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)], T0), T0 + d(0.1))], []),
    'record times out of order': ([('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)]), T0 + d(0.4)),
                                   ('/bucket_trajectory', traj([(0.2, X0 + 0.02, 0, 0)]), T0)], []),
    'record time 0': ([('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)]), rospy.Time(0, 1)),
                       ('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)]), rospy.Time(0, 2))], []),
    'record time near 2^32': ([('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)]), rospy.Time(4294967290))], []),
    'command NaN and 1e308': ([('/bucket_trajectory', traj([(0.2, float('nan'), 0, 0)]), T0),
                               ('/bucket_trajectory', traj([(0.2, 1e308, 0, 0)]), T0 + d(0.1)),
                               ('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)]), T0 + d(0.2))], []),
    'command empty': ([('/bucket_trajectory', traj([]), T0),
                       ('/bucket_trajectory', traj([(0.2, X0 + 0.01, 0, 0)]), T0 + d(0.1))], []),
    'no messages': ([], []),
    'only another topic': ([('/x', String(data='a'), T0)], []),
    # tf
    'tf stamps backwards': ([('/tf', tf(T0 + d(0.01 * (50 - k)), X0 + 0.001 * k), T0 + d(0.01 * k))
                             for k in range(51)], ['--source', 'tf']),
    'tf stamps repeated': ([('/tf', tf(T0, X0 + 0.001 * k), T0 + d(0.01 * k)) for k in range(51)],
                           ['--source', 'tf']),
    'tf NaN among good': ([('/tf', tf(T0 + d(0.01 * k), float('nan') if k == 20 else X0 + 0.001 * k),
                            T0 + d(0.01 * k)) for k in range(51)], ['--source', 'tf']),
    'tf frame loop': ([('/tf', tf(T0 + d(0.01 * k), X0), T0 + d(0.01 * k)) for k in range(51)] +
                      [('/tf', tf(T0, 0.0, 'bucket', 'pile'), T0 + d(0.2))], ['--source', 'tf']),
    'tf only the pile frame': ([('/tf', tf(T0 + d(0.01 * k), X0, 'pile', 'pile'), T0 + d(0.01 * k))
                                for k in range(20)], ['--source', 'tf']),
    'tf near 2^32 s': ([('/tf', tf(rospy.Time(4294967200) + d(0.01 * k), X0), rospy.Time(4294967200) + d(0.01 * k))
                        for k in range(20)], ['--source', 'tf']),
}


def finite_bag(path):
    bad = []
    with rosbag.Bag(path) as b:
        for topic, msg, _ in b.read_messages():
            stack = [(topic, msg)]
            while stack:
                p, m = stack.pop()
                if isinstance(m, float):
                    if not math.isfinite(m):
                        bad.append(p)
                elif isinstance(m, (list, tuple)):
                    stack += [('%s[%d]' % (p, k), v) for k, v in enumerate(m)]
                elif hasattr(m, '__slots__'):
                    stack += [(p + '.' + s, getattr(m, s)) for s in m.__slots__]
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--keep', default='')
    args = ap.parse_args()
    exe = bag_fuzz.find_bag_predict()
    scene = bag_fuzz.default_scene()
    work = args.keep or tempfile.mkdtemp(prefix='probe_bags_')
    os.makedirs(work, exist_ok=True)
    failed = 0
    cases = dict(CASES)
    cases['trajectory of another definition'] = (None, [])
    for name, (entries, extra) in cases.items():
        path = os.path.join(work, name.replace(' ', '_') + '.bag')
        if entries is None:
            foreign_definition(path)
        else:
            write(path, entries)
        got = bag_fuzz.check_one(exe, scene, path, work, 60.0, extra)
        if isinstance(got, str):
            ok, detail = False, got
        else:
            _, rc, wall, last = got
            ok, detail = rc in (0, 2), 'exit %d in %.1f s: %s' % (rc, wall, last[:140])
            out = os.path.join(work, 'out.bag')
            if rc == 0:
                bad = finite_bag(out)
                if bad:
                    ok, detail = False, 'non-finite in the output: %s' % bad[:3]
        failed += not ok
        print('%-4s %s: %s' % ('ok' if ok else 'FAIL', name, detail), flush=True)
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    print('%d bags, %d failed' % (len(cases), failed))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
