#!/usr/bin/env python3
"""Hostile-input probes of the Python module loader_dem: every argument of
every function with the wrong type, shape, dtype, NaN, infinities, huge
sizes and None, each in a child process with a time limit (a crash or a hang
is a finding, not the end of the run). Prints one line per probe and exits 1
when any probe's outcome is not the expected one.

    PYTHONPATH=<built module> fuzz/probe_python.py [--source REPO] [--only NAME]

A probe expects 'raise' (a ValueError, TypeError or RuntimeError with a
message) or 'ok' (returns normally, finite numbers out)."""
import argparse
import os
import subprocess
import sys
import tempfile
import textwrap

SETUP = '''
import math, os, sys, tempfile
import numpy as np
import loader_dem
SCENE = os.path.join({source!r}, 'config', 'paper.yaml')
SMALL = ['pile.count=60', 'pile.settle_time=0.2']
def start():
    return loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=200)
def plan(s):
    t0, x0, y0, a0 = s.plan[0]
    return np.array([[0.05, x0 + 0.01, y0, a0], [0.1, x0 + 0.02, y0, a0]])
'''

# name: (expected, body). The body's last statement decides: an exception
# escaping it is 'raise', normal completion is 'ok'.
PROBES = {
    # load_scene: paths and overrides
    'scene_none': ('raise', 'loader_dem.load_scene(None)'),
    'scene_dir': ('raise', 'loader_dem.load_scene("/tmp")'),
    'scene_dev_zero': ('raise', 'loader_dem.load_scene("/dev/zero")'),
    'scene_fifo': ('raise', 'p = tempfile.mktemp(); os.mkfifo(p); loader_dem.load_scene(p)'),
    'scene_empty_path': ('raise', 'loader_dem.load_scene("")'),
    'scene_nul_in_path': ('raise', 'loader_dem.load_scene("config\\0/paper.yaml")'),
    'override_nan': ('raise', 'loader_dem.load_scene(SCENE, ["time.dt=nan"])'),
    'override_not_kv': ('raise', 'loader_dem.load_scene(SCENE, ["time.dt"])'),
    'overrides_not_list': ('raise', 'loader_dem.load_scene(SCENE, 5)'),
    # Scene.prepare
    'prepare_rate_nan': ('raise', 'loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=float("nan"))'),
    'prepare_rate_negative': ('raise', 'loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=-5)'),
    'prepare_rate_inf': ('raise', 'loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=float("inf"))'),
    'prepare_rate_huge': ('raise', 'loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=1e12)'),
    'prepare_cutoff_nan': ('raise', 'loader_dem.load_scene(SCENE, SMALL).prepare(filter_cutoff=float("nan"))'),
    'prepare_rate_str': ('raise', 'loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate="10")'),
    # Session.command
    'command_none': ('raise', 's = start(); s.command(None)'),
    'command_empty': ('raise', 's = start(); s.command(np.zeros((0, 4)))'),
    'command_nan': ('raise', 's = start(); w = plan(s); w[1, 1] = float("nan"); s.command(w)'),
    'command_inf_time': ('raise', 's = start(); w = plan(s); w[1, 0] = float("inf"); s.command(w)'),
    'command_huge_time': ('raise', 's = start(); w = plan(s); w[1, 0] = 1e300; s.command(w)'),
    'command_negative_time': ('raise', 's = start(); w = plan(s); w[0, 0] = -1e300; s.command(w)'),
    'command_3d': ('raise', 's = start(); s.command(np.zeros((2, 4, 1)))'),
    'command_strings': ('raise', 's = start(); s.command([["a", "b", "c", "d"]])'),
    'command_object_none': ('raise', 's = start(); s.command(np.array([[None, 0, 0, 0]], dtype=object))'),
    'command_1e6_waypoints': ('raise', textwrap.dedent('''\
        s = start(); w = plan(s)
        t = np.linspace(0.01, 10.0, 1000000)
        big = np.column_stack([t, np.full_like(t, w[0, 1]), np.full_like(t, w[0, 2]), np.full_like(t, w[0, 3])])
        s.command(big)''')),
    'command_noncontiguous_ok': ('ok', textwrap.dedent('''\
        s = start(); w = plan(s)
        wide = np.zeros((2, 8)); wide[:, ::2] = w
        s.command(wide[:, ::2]); s.advance(s.plan_end_time)
        assert np.array_equal(s.plan[-1][1:], w[-1][1:]), s.plan''')),
    'command_float32_ok': ('ok', 's = start(); s.command(plan(s).astype(np.float32))'),
    'command_after_error_ok': ('ok', textwrap.dedent('''\
        s = start()
        try:
            s.command(np.array([[0.1, 100.0, 0.0, 0.0]]))
        except ValueError:
            pass
        s.command(plan(s)); c = s.advance(s.plan_end_time)
        assert all(np.isfinite(v).all() for v in c.values())''')),
    # Session.advance
    'advance_nan': ('raise', 's = start(); s.advance(float("nan"))'),
    'advance_inf': ('raise', 's = start(); s.advance(float("inf"))'),
    'advance_huge': ('raise', 's = start(); s.advance(1e9)'),
    'advance_backwards_ok': ('ok', 's = start(); s.advance(0.01); n = s.steps; c = s.advance(-5.0); assert s.steps == n and len(c["t"]) == 0'),
    'advance_str': ('raise', 's = start(); s.advance("1")'),
    # predict_batch
    'batch_start_none': ('raise', 'loader_dem.predict_batch(None, [])'),
    'batch_candidates_none': ('raise', 's = start(); loader_dem.predict_batch(s, None)'),
    'batch_empty_ok': ('ok', 's = start(); r = loader_dem.predict_batch(s, []); assert r["candidates"] == []'),
    'batch_threads_zero': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], threads=0)'),
    'batch_threads_negative': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], threads=-1)'),
    'batch_threads_huge': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], threads=10**12)'),
    'batch_extra_nan': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], extra_time=float("nan"))'),
    'batch_extra_negative': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], extra_time=-1)'),
    'batch_extra_huge': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], extra_time=1e9)'),
    'batch_rate_huge': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], sample_rate=1e12)'),
    'batch_rate_negative': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], sample_rate=-1)'),
    'batch_rate_tiny_ok': ('ok', 's = start(); r = loader_dem.predict_batch(s, [plan(s)], sample_rate=1e-300); assert r["candidates"][0]["error"] == ""'),
    'batch_id_not_str_ok': ('ok', 's = start(); r = loader_dem.predict_batch(s, [{"id": 7, "waypoints": plan(s)}]); assert r["candidates"][0]["id"] == "7"'),
    'batch_dict_waypoints_none': ('raise', 's = start(); loader_dem.predict_batch(s, [{"waypoints": None}])'),
    'batch_str_sequence': ('raise', 's = start(); loader_dem.predict_batch(s, "abc")'),
    'batch_generator': ('raise', 's = start(); loader_dem.predict_batch(s, (plan(s) for _ in range(2)))'),
    # K = 10000 short candidates: within the time budget, but each is a
    # copy of the session held at once.
    'batch_10000_candidates': ('raise', 's = start(); w = plan(s); loader_dem.predict_batch(s, [w] * 10000, threads=1)'),
    # run: output folders
    'run_out_is_file': ('raise', 'f = tempfile.mktemp(); open(f, "w").write("x"); loader_dem.run(loader_dem.load_scene(SCENE, SMALL + ["time.duration=0.3"]), f)'),
    'run_out_dev_null': ('raise', 'loader_dem.run(loader_dem.load_scene(SCENE, SMALL + ["time.duration=0.3"]), "/dev/null")'),
    'run_out_root': ('raise', 'loader_dem.run(loader_dem.load_scene(SCENE, SMALL + ["time.duration=0.3"]), "/")'),
    'run_huge_duration': ('raise', 'loader_dem.run(loader_dem.load_scene(SCENE, SMALL + ["time.duration=1e6"]), tempfile.mkdtemp())'),
    'prepare_settle_at_tiny_dt': ('raise', 'loader_dem.load_scene(SCENE, SMALL + ["time.dt=1e-9"]).prepare()'),
    'run_out_missing_parent_ok': ('ok', 'd = tempfile.mkdtemp(); r = loader_dem.run(loader_dem.load_scene(SCENE, SMALL + ["time.duration=0.3"]), d + "/a/b"); assert len(r["t"]) > 0'),
    # The scene is read once, at load_scene: a file replaced since does not matter.
    'run_scene_replaced_by_fifo_ok': ('ok', textwrap.dedent('''\
        d = tempfile.mkdtemp(); p = os.path.join(d, "s.yaml")
        open(p, "w").write(open(SCENE).read())
        sc = loader_dem.load_scene(p, SMALL + ["time.duration=0.3"])
        os.remove(p); os.mkfifo(p)
        loader_dem.run(sc, os.path.join(d, "out"))''')),
}


def run_probe(name, expected, body, source, timeout):
    code = SETUP.format(source=source) + '\n' + textwrap.dedent('''\
        try:
        {body}
        except (ValueError, TypeError, RuntimeError) as e:
            msg = str(e).replace("\\n", " ")
            print("OUTCOME raise " + type(e).__name__ + ": " + msg[:300])
            sys.exit(0)
        print("OUTCOME ok")
        ''').format(body=textwrap.indent(body, '    '))
    try:
        p = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return 'hang', 'no answer in %d s' % timeout
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith('OUTCOME ')]
    if p.returncode != 0 or not lines:
        return 'crash', 'exit %d: %s' % (p.returncode, (p.stderr.strip().splitlines() or [''])[-1][:300])
    got = lines[-1][len('OUTCOME '):]
    return got.split()[0], got


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--source', default=os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
    ap.add_argument('--only', default='')
    ap.add_argument('--timeout', type=int, default=60)
    a = ap.parse_args()
    bad = 0
    for name, (expected, body) in PROBES.items():
        if a.only and a.only not in name:
            continue
        kind, detail = run_probe(name, expected, body, os.path.abspath(a.source), a.timeout)
        ok = kind == expected
        bad += not ok
        print('%-28s %-4s expected %-5s got %s' % (name, 'ok' if ok else 'FAIL', expected, detail), flush=True)
    print('%d probe(s) failed' % bad)
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
