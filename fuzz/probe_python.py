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
    # Paths with a NUL byte: the system would open the name up to it (another file).
    'scene_nul_after_name': ('raise', 'loader_dem.load_scene(SCENE + "\\0.bak")'),
    'run_out_nul': ('raise', 'd = tempfile.mkdtemp(); loader_dem.run(loader_dem.load_scene(SCENE, SMALL + ["time.duration=0.3"]), d + "/x\\0y"); assert not os.listdir(d)'),
    # Bytes name the file as a str does.
    'scene_bytes_path_ok': ('ok', 'loader_dem.load_scene(SCENE.encode())'),
    # More force samples than steps: the scene's key, at load.
    'scene_force_rate_above_1_over_dt': ('raise', 'loader_dem.load_scene(SCENE, SMALL + ["output.force_rate=200000"])'),
    # A run refused after settling (discs fall through a floorless pile) leaves no folder.
    'run_refused_after_settling_no_folder': ('ok', textwrap.dedent('''\
        d = tempfile.mkdtemp(); sc = loader_dem.load_scene(SCENE, ["pile.count=30", "pile.settle_time=1.5", "walls=[[[0.5, 0], [0.5, 1]]]"])
        try:
            loader_dem.run(sc, d + "/a/b")
            raise AssertionError("ran")
        except ValueError:
            pass
        assert os.listdir(d) == [], os.listdir(d)''')),
    # particles.csv bounded as the steps are: 2e8 rows refused before anything.
    'run_particle_rows_huge': ('raise', 'loader_dem.run(loader_dem.load_scene(SCENE, ["pile.count=2000", "output.particle_rate=1e5", "time.duration=1"]), tempfile.mkdtemp())'),
    'batch_rate_denormal': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], sample_rate=5e-324)'),
    'batch_share_tolerance_nan': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], share_tolerance=float("nan"))'),
    'batch_threads_past_int32': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s)], threads=2**31)'),
    # The scene file as one of the outputs (dem_run's rule): refused, the file kept.
    'run_out_holds_the_scene_as_summary': ('raise', textwrap.dedent('''\
        d = tempfile.mkdtemp(); p = os.path.join(d, "summary.json")
        open(p, "w").write(open(SCENE).read())
        sc = loader_dem.load_scene(p, SMALL + ["time.duration=0.3"])
        try:
            loader_dem.run(sc, d)
        finally:
            assert open(p).read() == open(SCENE).read(), "the scene file was replaced"''')),
    # Wrong types: bool for a number, a huge int, a read-only array (read, never written).
    'batch_threads_bool_true_ok': ('ok', 's = start(); loader_dem.predict_batch(s, [plan(s)], threads=True)'),
    'advance_huge_int': ('raise', 's = start(); s.advance(10**400)'),
    'command_readonly_ok': ('ok', 's = start(); w = plan(s); w.setflags(write=False); s.command(w)'),
    'command_list_of_lists_ok': ('ok', 's = start(); s.command(plan(s).tolist())'),
    'command_bool_array': ('raise', 's = start(); s.command(np.ones((2, 4), dtype=bool))'),
    # Numeric strings and complex numbers were read as reals (imaginary part dropped), unsaid.
    'command_numeric_strings': ('raise', 's = start(); s.command(plan(s).astype(str))'),
    'command_complex': ('raise', 's = start(); s.command(plan(s) + 1e-3j)'),
    'batch_numeric_strings': ('raise', 's = start(); loader_dem.predict_batch(s, [plan(s).astype(str).tolist()])'),
    'command_transposed': ('raise', 's = start(); s.command(plan(s).T)'),
    'command_nan_then_good_ok': ('ok', textwrap.dedent('''\
        s = start(); w = plan(s); bad = w.copy(); bad[0, 2] = float("nan")
        try:
            s.command(bad)
        except ValueError:
            pass
        s.command(w); s.advance(s.plan_end_time); assert not s.diverged''')),
    'batch_refused_then_session_ok': ('ok', textwrap.dedent('''\
        s = start(); h = s.state_hash
        try:
            loader_dem.predict_batch(s, [plan(s)], extra_time=float("nan"))
        except ValueError:
            pass
        assert s.state_hash == h; s.command(plan(s)); s.advance(s.plan_end_time)''')),
    # One Session from two threads: the stepping runs with the GIL released,
    # so a second call meanwhile raised nothing and raced on the state. Now
    # the second raises RuntimeError, and the first ends as it would alone.
    'session_two_threads_ok': ('ok', textwrap.dedent('''\
        import threading, time
        s = start(); ref = s.copy()
        errs = []
        def long():
            s.advance(10.0)
        th = threading.Thread(target=long); th.start()
        while True:  # until the stepping is seen under way
            try:
                s.time; assert th.is_alive(), "never seen busy"; time.sleep(0.001)
            except RuntimeError:
                break
        for call in (lambda: s.advance(0.4), lambda: s.time, lambda: s.command(plan(ref)), lambda: s.copy(),
                     lambda: loader_dem.predict_batch(s, [plan(ref)])):
            try:
                call(); errs.append("no error")
            except RuntimeError as e:
                errs.append("in use" if "in use" in str(e) else str(e))
        th.join()
        ref.advance(10.0)
        assert s.state_hash == ref.state_hash, "the first call was disturbed"
        assert errs == ["in use"] * 5, errs
        s.advance(10.01)  # free again''')),
    # Readers at once (two predict_batch from one start) are fine.
    'session_two_readers_ok': ('ok', textwrap.dedent('''\
        import threading
        s = start(); out = []
        ths = [threading.Thread(target=lambda: out.append(loader_dem.predict_batch(s, [plan(s)], threads=1))) for _ in range(2)]
        [t.start() for t in ths]; [t.join() for t in ths]
        assert len(out) == 2 and out[0]["candidates"][0]["final_hash"] == out[1]["candidates"][0]["final_hash"]''')),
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
