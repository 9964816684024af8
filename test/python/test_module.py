#!/usr/bin/env python3
"""The Python module loader_dem against dem_run and against single
predictions, and the planner's metrics named alike in every face. ctest
runs it with PYTHONPATH set to the built module (CMakeLists.txt,
python.module) or in the catkin workspace's environment; LOADER_DEM_DEM_RUN
and LOADER_DEM_DEM_PREDICT name the programs and LOADER_DEM_SOURCE_DIR the
source tree."""
import csv
import json
import math
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np

import loader_dem

SOURCE = os.environ.get('LOADER_DEM_SOURCE_DIR', os.path.join(os.path.dirname(__file__), '..', '..'))
DEM_RUN = os.environ.get('LOADER_DEM_DEM_RUN', 'dem_run')
DEM_PREDICT = os.environ.get('LOADER_DEM_DEM_PREDICT', 'dem_predict')
SCENE = os.path.join(SOURCE, 'config', 'paper.yaml')
# A 60-disc pile, settled briefly; a short run of the scene's scoop (the tip
# touches the pile after about 0.65 s).
SMALL = ['pile.count=60', 'pile.settle_time=0.2']
SHORT = SMALL + ['time.duration=1.0', 'output.force_rate=200', 'output.particle_rate=0']


class MetricFacesTest(unittest.TestCase):
    """One list (metrics.h, kMetricFields) names the metrics: dem_run's
    summary.json, dem_predict's candidates.csv and summary.json rows, the
    Python dicts and, where the messages are importable (the catkin
    workspace), CandidatePrediction and ~get_state's response agree with it
    and so with each other."""

    @classmethod
    def setUpClass(cls):
        cls.fields = loader_dem.metric_fields()
        cls.names = [f['name'] for f in cls.fields]
        cls.keys = [f['key'] for f in cls.fields]
        cls.out = tempfile.mkdtemp(prefix='loader_dem_faces_')
        sets = []
        for o in SMALL + ['output.force_rate=200', 'motion.penetration_speed=0.5', 'motion.lift_speed=0.5']:
            sets += ['--set', o]
        with open(os.path.join(cls.out, 'c.yaml'), 'w') as f:
            f.write('- {id: a, motion: {depth: 0.04}}\n')
        subprocess.run([DEM_RUN, SCENE, '--out', os.path.join(cls.out, 'run')] + sets, check=True,
                       stdout=subprocess.DEVNULL)
        subprocess.run([DEM_PREDICT, SCENE, '--candidates', os.path.join(cls.out, 'c.yaml'), '--out',
                        os.path.join(cls.out, 'predict'), '--no-plot'] + sets, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.out)

    def test_the_list_has_seven_metrics_with_units_and_keys_ending_in_the_unit(self):
        self.assertEqual(self.names, ['peak_resistive_force', 'mean_resistive_force', 'work', 'payload',
                                      'fill_ratio', 'spilled_mass', 'max_torque'])
        self.assertEqual([f['key'] for f in self.fields],
                         ['peak_resistive_force_N', 'mean_resistive_force_N', 'work_J', 'payload_kg',
                          'fill_ratio', 'spilled_kg', 'max_torque_Nm'])
        for f in self.fields:
            unit = f['unit'].replace('*', '')
            self.assertTrue(f['key'] == f['name'] if unit == '-' else f['key'].endswith('_' + unit), f)

    def test_dem_run_summary_has_every_key(self):
        with open(os.path.join(self.out, 'run', 'summary.json')) as f:
            summary = json.load(f)
        got = [k for k in summary if k in self.keys]
        self.assertEqual(got, self.keys)  # every one, in the list's order

    def test_dem_predict_csv_header_and_summary_rows_are_the_keys(self):
        with open(os.path.join(self.out, 'predict', 'candidates.csv')) as f:
            header = f.readline().strip().split(',')
        self.assertEqual(header, ['id', 'sim_seconds', 'wall_seconds'] + self.keys + ['guard_ok'])
        with open(os.path.join(self.out, 'predict', 'summary.json')) as f:
            row = json.load(f)['candidates'][0]
        self.assertEqual([k for k in row if k in self.keys], self.keys)
        self.assertEqual(list(row)[3:3 + len(self.keys)], self.keys)

    def test_python_dicts_are_the_names(self):
        start = loader_dem.load_scene(SCENE, SMALL).prepare()
        self.assertEqual(list(start.metrics()), self.names + ['samples'])
        res = loader_dem.predict_batch(start, [np.array([[0.1, start.plan[0][1] + 0.01, start.plan[0][2], 0.0]])])
        self.assertEqual(list(res['candidates'][0]['metrics']), self.names + ['samples'])

    def test_ros_messages_have_every_name(self):
        try:
            from loader_dem.msg import CandidatePrediction
            from loader_dem.srv import GetStateResponse
        except ImportError:
            self.skipTest('no generated messages on the path (the ROS-free build)')
        for msg in (CandidatePrediction, GetStateResponse):
            fields = dict(zip(msg.__slots__, msg._slot_types))
            for name in self.names:
                self.assertEqual(fields.get(name), 'float64', (msg.__name__, name))


class RunTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        out = tempfile.mkdtemp(prefix='loader_dem_py_')
        try:
            cmd = [DEM_RUN, SCENE, '--out', out]
            for o in SHORT:
                cmd += ['--set', o]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            with open(os.path.join(out, 'forces.csv')) as f:
                cls.rows = list(csv.DictReader(f))
            with open(os.path.join(out, 'summary.json')) as f:
                cls.summary = json.load(f)
        finally:
            shutil.rmtree(out)

    def test_run_equals_dem_run(self):
        rows, want = self.rows, self.summary
        got = loader_dem.run(loader_dem.load_scene(SCENE, SHORT))
        self.assertFalse(got['failed'], got['error'])
        self.assertGreater(len(rows), 5)
        for col in ('t', 'x_over_L', 'bucket_x', 'bucket_y', 'bucket_angle', 'fx', 'fy', 'torque',
                    'fx_width', 'fy_width'):
            self.assertEqual(len(got[col]), len(rows), col)
            # The same numbers as dem_run prints them: exactly equal.
            self.assertEqual(list(got[col]), [float(r[col]) for r in rows], col)
        self.assertTrue(np.all(np.isfinite(got['fx'])))
        s = got['summary']
        for key in ('steps', 'sim_time_s', 'particle_count', 'particle_count_start', 'peak_fx_width_N',
                    'peak_resistive_force_width_N', 'mean_fx_penetration_width_N', 'toe_x_m', 'scene_hash',
                    'peak_resistive_force_N', 'mean_resistive_force_N', 'work_J', 'payload_kg', 'fill_ratio',
                    'spilled_kg', 'max_torque_Nm'):
            self.assertEqual(s[key], want[key], key)
        # The metrics at full precision are the summary's (JSON keeps a double's 17 digits).
        m = got['metrics']
        for key, name in (('work', 'work_J'), ('payload', 'payload_kg'), ('fill_ratio', 'fill_ratio'),
                          ('spilled_mass', 'spilled_kg'), ('max_torque', 'max_torque_Nm'),
                          ('peak_resistive_force', 'peak_resistive_force_N'),
                          ('mean_resistive_force', 'mean_resistive_force_N')):
            self.assertEqual(m[key], want[name], key)
        self.assertGreater(m['work'], 0.0)

    def test_a_session_stepped_from_python_gives_dem_runs_forces(self):
        # Another path than run(): a Session following the scene's own plan,
        # sampled at the scene's force_rate without the filter, printed as
        # forces.csv prints (9 significant digits), is dem_run's forces.csv.
        scene = loader_dem.load_scene(SCENE, SHORT)
        s = scene.prepare(filter_cutoff=0.0)
        s.command(s.scene_plan)
        cols = s.advance(1.0)  # time.duration in SHORT
        self.assertEqual(len(cols['t']), len(self.rows))
        for col in ('t', 'x_over_L', 'bucket_x', 'bucket_y', 'bucket_angle', 'fx', 'fy', 'torque',
                    'fx_width', 'fy_width'):
            self.assertEqual([float('%.9g' % v) for v in cols[col]], [float(r[col]) for r in self.rows], col)

    def test_bad_scene_input_raises_with_the_core_message(self):
        with self.assertRaises(Exception) as e:
            loader_dem.load_scene(SCENE, ['pile.count=-3'])
        self.assertIn('pile.count', str(e.exception))
        with self.assertRaises(Exception) as e:
            loader_dem.load_scene(SCENE, ['no_such.key=1'])
        self.assertIn('no_such', str(e.exception))
        with self.assertRaises(Exception):
            loader_dem.load_scene('/nonexistent/scene.yaml')


class PredictBatchTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.start = loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=200)
        t0, x0, y0, a0 = cls.start.plan[0]
        cls.x0, cls.y0, cls.a0 = x0, y0, a0
        # Three scoops of different depths and lifts, times from the fork.
        cls.motions = [np.array([[0.10, x0 + d, y0, a0], [0.15, x0 + d, y0 + h, a0]])
                       for d, h in ((0.02, 0.01), (0.04, 0.0), (0.03, 0.02))]

    def single(self, motion, extra):
        s = self.start.copy()
        s.command(motion)
        cols = s.advance(s.plan_end_time + extra)
        return s, cols

    def test_batch_equals_single_predictions(self):
        extra = 0.02
        res = loader_dem.predict_batch(self.start, self.motions, threads=2, extra_time=extra)
        self.assertEqual(len(res['candidates']), 3)
        self.assertGreaterEqual(res['threads'], 1)
        self.assertGreater(res['candidate_seconds_per_wall_second'], 0)
        self.assertGreater(res['cpu_seconds'], 0)
        for k, (motion, c) in enumerate(zip(self.motions, res['candidates'])):
            self.assertEqual(c['id'], str(k))
            self.assertEqual(c['error'], '')
            self.assertTrue(c['guard_ok'], c['guard_message'])
            s, cols = self.single(motion, extra)
            self.assertGreater(len(cols['t']), 20)
            for name, arr in cols.items():
                self.assertTrue(np.array_equal(c[name], arr), (k, name))  # bit for bit
            self.assertEqual(c['final_hash'], s.state_hash, k)
            self.assertAlmostEqual(c['sim_seconds'], s.time - self.start.time, delta=1e-9)
            self.assertEqual(c['metrics'], s.metrics(), k)
            for key, v in c['metrics'].items():
                self.assertTrue(math.isfinite(v), key)
        # The fork is only read.
        self.assertEqual(self.start.time, 0.0)

    def test_a_bad_candidate_gets_its_error_and_the_others_run(self):
        outside = np.array([[0.1, 100.0, self.y0, self.a0]])  # far outside the workspace
        cands = [self.motions[0], {'id': 'far', 'waypoints': outside}, {'id': 'ok', 'waypoints': self.motions[1]}]
        res = loader_dem.predict_batch(self.start, cands, threads=2)
        a, bad, b = res['candidates']
        self.assertEqual(bad['id'], 'far')
        self.assertNotEqual(bad['error'], '')
        self.assertEqual(len(bad['t']), 0)
        self.assertEqual(a['error'], '')
        self.assertEqual(b['error'], '')
        self.assertEqual(b['id'], 'ok')
        self.assertGreater(len(a['t']), 0)
        self.assertGreater(len(b['t']), 0)

    def test_malformed_candidates_raise(self):
        with self.assertRaises(ValueError) as e:
            loader_dem.predict_batch(self.start, [np.zeros((3, 3))])
        self.assertIn('candidate 0', str(e.exception))
        with self.assertRaises(ValueError):
            loader_dem.predict_batch(self.start, [{'waypoints': self.motions[0], 'speed': 1}])
        with self.assertRaises(ValueError):
            loader_dem.predict_batch(self.start, ['not an array'])
        with self.assertRaises(ValueError):
            loader_dem.predict_batch(self.start, self.motions, sample_rate=float('nan'))
        with self.assertRaises(ValueError) as e:
            loader_dem.predict_batch(self.start, self.motions, share_tolerance=-1e-9)
        self.assertIn('share_tolerance', str(e.exception))

    def test_a_batch_over_its_budget_is_refused(self):
        with self.assertRaises(ValueError) as e:
            loader_dem.predict_batch(self.start, self.motions, extra_time=1000.0)
        self.assertTrue(str(e.exception))

    def test_session_command_refusal_raises(self):
        s = self.start.copy()
        with self.assertRaises(ValueError):
            s.command(np.array([[0.1, 100.0, 0.0, 0.0]]))
        self.assertEqual(s.state_hash, self.start.state_hash)

    def test_more_candidates_than_a_file_may_hold_are_refused_before_any_copy(self):
        motion = self.motions[0]
        with self.assertRaises(ValueError) as e:
            loader_dem.predict_batch(self.start, [motion] * 1025, threads=1)
        self.assertIn('1025 candidates, more than 1024', str(e.exception))
        ok = loader_dem.predict_batch(self.start, [motion] * 2, threads=1)
        self.assertEqual([c['error'] for c in ok['candidates']], ['', ''])

    def test_a_sample_rate_above_one_over_dt_is_refused_for_the_batch(self):
        with self.assertRaises(ValueError) as e:
            loader_dem.predict_batch(self.start, self.motions, sample_rate=2.0 / self.start_dt())
        self.assertIn('sample_rate above 1 / dt', str(e.exception))

    def start_dt(self):
        return loader_dem.load_scene(SCENE, SMALL).dt

    def test_advance_past_max_steps_is_refused_before_any_step(self):
        s = self.start.copy()
        dt = self.start_dt()
        for t, limit in ((1e9, 1e8), (s.time + 11 * dt, 10)):
            with self.assertRaises(ValueError) as e:
                s.advance(t, max_steps=limit)
            self.assertIn('max_steps', str(e.exception))
            self.assertEqual(s.steps, self.start.steps)
            self.assertEqual(s.state_hash, self.start.state_hash)
        s.advance(s.time + 10 * dt, max_steps=10)  # exactly the limit runs
        self.assertEqual(s.steps, self.start.steps + 10)
        for bad in (0, -1, float('nan'), float('inf')):
            with self.assertRaises(ValueError):
                s.advance(s.time + dt, max_steps=bad)


class HostileArgumentsTest(unittest.TestCase):
    """Arguments a caller gets wrong are refused with the name of what is
    wrong, before anything is built, stepped or written
    (fuzz/probe_python.py tries every argument)."""

    def test_a_run_records_the_scene_it_loaded_even_when_the_file_changed(self):
        d = tempfile.mkdtemp(prefix='loader_dem_hostile_')
        try:
            path = os.path.join(d, 'scene.yaml')
            shutil.copy(SCENE, path)
            sets = SHORT + ['time.duration=0.3']
            first = loader_dem.run(loader_dem.load_scene(path, sets))
            scene = loader_dem.load_scene(path, sets)
            with open(path, 'a') as f:
                f.write('# edited after loading\n')
            again = loader_dem.run(scene)
            self.assertEqual(again['summary']['scene_hash'], first['summary']['scene_hash'])
            os.remove(path)  # gone, or replaced by a FIFO: the loaded scene still runs
            os.mkfifo(path)
            self.assertEqual(loader_dem.run(scene)['summary']['scene_hash'], first['summary']['scene_hash'])
        finally:
            shutil.rmtree(d)

    def test_prepare_refuses_a_sample_rate_that_is_not_a_rate(self):
        scene = loader_dem.load_scene(SCENE, SMALL)
        for bad in (float('nan'), -5.0, float('-inf'), float('inf')):
            with self.assertRaises(ValueError) as e:
                scene.prepare(sample_rate=bad)
            self.assertIn('sample_rate', str(e.exception))

    def test_prepare_and_run_refuse_more_steps_than_max_steps(self):
        slow = loader_dem.load_scene(SCENE, SMALL + ['time.dt=1e-9'])
        with self.assertRaises(ValueError) as e:
            slow.prepare()  # 0.2 s of settling at 1e-9 s: 2e8 steps
        self.assertIn('max_steps', str(e.exception))
        out = tempfile.mkdtemp(prefix='loader_dem_hostile_')
        try:
            target = os.path.join(out, 'run')
            long_run = loader_dem.load_scene(SCENE, SMALL + ['time.duration=1e6'])
            with self.assertRaises(ValueError) as e:
                loader_dem.run(long_run, target)
            self.assertIn('max_steps', str(e.exception))
            self.assertFalse(os.path.exists(target))  # nothing written
            with self.assertRaises(ValueError) as e:
                loader_dem.run(loader_dem.load_scene(SCENE, SHORT), target, max_steps=10)
            self.assertFalse(os.path.exists(target))
        finally:
            shutil.rmtree(out)

    def test_a_run_refused_after_settling_leaves_no_folder(self):
        # The discs fall through a pile without a floor: refused once settled,
        # after --out was made ready (the folder stayed before).
        out = tempfile.mkdtemp(prefix='loader_dem_hostile_')
        try:
            floorless = loader_dem.load_scene(SCENE, ['pile.count=30', 'pile.settle_time=1.5',
                                                      'walls=[[[0.5, 0], [0.5, 1]]]'])
            with self.assertRaises(ValueError) as e:
                loader_dem.run(floorless, os.path.join(out, 'a', 'b'))
            self.assertIn('outside the domain', str(e.exception))
            self.assertEqual(os.listdir(out), [])
        finally:
            shutil.rmtree(out)

    def test_a_run_writing_over_max_particle_rows_is_refused_before_anything(self):
        out = tempfile.mkdtemp(prefix='loader_dem_hostile_')
        try:
            big = loader_dem.load_scene(SCENE, ['pile.count=2000', 'output.particle_rate=1e5', 'time.duration=1'])
            with self.assertRaises(ValueError) as e:
                loader_dem.run(big, os.path.join(out, 'run'))  # 2e8 rows
            self.assertIn('output.particle_rate', str(e.exception))
            self.assertEqual(os.listdir(out), [])
            with self.assertRaises(ValueError):
                loader_dem.run(loader_dem.load_scene(SCENE, SHORT), os.path.join(out, 'run'), max_particle_rows=-1)
        finally:
            shutil.rmtree(out)

    def test_run_never_replaces_its_scene_file(self):
        # dem_run refused a scene that is one of --out's outputs; run() replaced it.
        out = tempfile.mkdtemp(prefix='loader_dem_hostile_')
        try:
            path = os.path.join(out, 'summary.json')
            shutil.copy(SCENE, path)
            with self.assertRaises(ValueError) as e:
                loader_dem.run(loader_dem.load_scene(path, SHORT), out)
            self.assertIn('summary.json', str(e.exception))
            with open(path) as f, open(SCENE) as g:
                self.assertEqual(f.read(), g.read())
        finally:
            shutil.rmtree(out)

    def test_waypoints_must_be_real_numbers(self):
        # forcecast read numeric strings, dropped an imaginary part and took booleans for 0 and 1.
        s = loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=200)
        t0, x0, y0, a0 = s.plan[0]
        w = np.array([[0.05, x0 + 0.01, y0, a0], [0.1, x0 + 0.02, y0, a0]])
        for bad in (w.astype(str), w.astype(str).tolist(), w + 1e-3j, np.ones((2, 4), dtype=bool)):
            with self.assertRaises(ValueError) as e:
                s.command(bad)
            self.assertIn('real numbers', str(e.exception))
        s.command(w.astype(np.float32))
        s.command(w.tolist())

    def test_a_path_with_a_nul_is_refused(self):
        # The system reads a name up to its NUL: paper.yaml\0.bak opened paper.yaml.
        with self.assertRaises(RuntimeError) as e:
            loader_dem.load_scene(SCENE + '\0.bak')
        self.assertIn('NUL', str(e.exception))
        out = tempfile.mkdtemp(prefix='loader_dem_hostile_')
        try:
            with self.assertRaises(RuntimeError):
                loader_dem.run(loader_dem.load_scene(SCENE, SHORT), os.path.join(out, 'x\0y'))
            self.assertEqual(os.listdir(out), [])
        finally:
            shutil.rmtree(out)


class ThreadsTest(unittest.TestCase):
    """A Session is stepped with the GIL released: a call on it from a
    second thread meanwhile raised nothing and raced on its state. Now it
    raises RuntimeError and the first call ends as it would alone; readers
    (predict_batch from one start) may share it."""

    def test_a_busy_session_refuses_a_second_thread(self):
        import threading
        import time
        s = loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=200)
        ref = s.copy()
        t0, x0, y0, a0 = s.plan[0]
        w = np.array([[0.05, x0 + 0.01, y0, a0], [0.1, x0 + 0.02, y0, a0]])
        th = threading.Thread(target=lambda: s.advance(10.0))
        th.start()
        deadline = time.monotonic() + 60
        while True:  # until the stepping is seen under way
            try:
                s.time
            except RuntimeError:
                break
            self.assertTrue(th.is_alive() and time.monotonic() < deadline, 'the stepping was never seen')
            time.sleep(0.001)
        calls = [lambda: s.advance(4.0), lambda: s.time, lambda: s.command(w), lambda: s.copy(),
                 lambda: loader_dem.predict_batch(s, [w])]
        raised = []
        for call in calls:
            with self.assertRaises(RuntimeError) as e:
                call()
            raised.append('in use' in str(e.exception))
        th.join()
        self.assertEqual(raised, [True] * len(calls))
        ref.advance(10.0)
        self.assertEqual(s.state_hash, ref.state_hash)
        s.advance(10.01)  # free again

    def test_two_batches_may_read_one_start(self):
        import threading
        s = loader_dem.load_scene(SCENE, SMALL).prepare(sample_rate=200)
        t0, x0, y0, a0 = s.plan[0]
        w = np.array([[0.05, x0 + 0.01, y0, a0], [0.1, x0 + 0.02, y0, a0]])
        out = []
        ths = [threading.Thread(target=lambda: out.append(loader_dem.predict_batch(s, [w], threads=1)))
               for _ in range(2)]
        for t in ths:
            t.start()
        for t in ths:
            t.join()
        self.assertEqual(len(out), 2)
        self.assertEqual(out[0]['candidates'][0]['final_hash'], out[1]['candidates'][0]['final_hash'])


if __name__ == '__main__':
    unittest.main()
