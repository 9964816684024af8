// The Python module `loader_dem` (pybind11; compiled as loader_dem._core,
// whose names python/loader_dem/__init__.py makes the package's): scenes,
// sessions, runs and batch prediction over the installable library, numpy
// arrays out.
// Coordinates and units are the core's: the DEM plane (x forward, y up),
// counter-clockwise angles, SI. Every error the core reports becomes a
// Python exception carrying its message (pybind11 maps std::invalid_argument
// to ValueError, other std::exception to RuntimeError); nothing here ends
// the interpreter. The stepping runs with the GIL released.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "loader_dem/candidates.h"
#include "loader_dem/metrics.h"
#include "loader_dem/predict.h"
#include "loader_dem/run_output.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/scene.h"
#include "loader_dem/scene_file.h"
#include "loader_dem/session.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace loader_dem {
namespace {

// The columns of dem_run's forces.csv (run_output.cpp writes the header).
const char* const kForceColumns[] = {"t",  "x_over_L", "bucket_x", "bucket_y", "bucket_angle",
                                     "fx", "fy",       "torque",   "fx_width", "fy_width"};

struct PyScene {
  Scene scene;
  std::string path;
  std::vector<std::string> overrides;
  std::string hash;  // of the bytes `scene` was read from (summary.json's scene_hash)
};

// The file is read once: a run records the hash of what it runs, even when
// the file changed since.
PyScene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  const std::string text = read_scene_file(path);
  return PyScene{load_scene_text(text, overrides), path, overrides, fnv1a64_text(text)};
}

// A Session is stepped with the GIL released, so a second Python thread
// could reach it meanwhile and race on its state. Each call holds its
// Session for its duration: any number of readers (the properties, copy,
// predict_batch's start) or one writer (command, advance); a call that
// finds it held the other way raises instead of waiting or racing.
class SessionUse {
 public:
  SessionUse(const Session& s, bool write, const char* what) : s_(&s), write_(write) {
    std::lock_guard<std::mutex> lock(mutex());
    int& n = users()[s_];
    if (write ? n != 0 : n < 0) {
      if (n == 0) users().erase(s_);
      throw std::runtime_error(std::string(what) +
                               ": this Session is in use by another thread's call (a Session takes one "
                               "stepping call at a time; give each thread its own copy())");
    }
    n = write ? -1 : n + 1;
  }
  ~SessionUse() {
    std::lock_guard<std::mutex> lock(mutex());
    const auto it = users().find(s_);
    if (write_ || --it->second == 0) users().erase(it);
  }
  SessionUse(const SessionUse&) = delete;
  SessionUse& operator=(const SessionUse&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static std::map<const Session*, int>& users() {  // > 0 readers, -1 a writer
    static std::map<const Session*, int> u;
    return u;
  }
  const Session* s_;
  bool write_;
};

// A read-only Session property, held as a reader while it runs.
template <class F>
auto reading(const char* what, F f) {
  return [what, f](const Session& s) {
    SessionUse use(s, false, what);
    return f(s);
  };
}

// The longest stepping one call may ask for unless its max_steps says more:
// dem_run's --max-steps default, so a mistyped time or dt is refused before
// it ties up the interpreter (the steps run with the GIL released, out of
// reach of Ctrl-C).
constexpr double kDefaultMaxSteps = 1e8;

void check_steps(const char* what, double seconds, double dt, double max_steps) {
  if (!(max_steps >= 1) || !std::isfinite(max_steps))
    throw std::invalid_argument(std::string(what) + ": max_steps must be a finite number >= 1");
  const double steps = std::round(seconds / dt);
  if (steps > max_steps) {
    std::ostringstream os;
    os.precision(15);
    os << what << ": " << steps << " steps of " << dt << " s (" << seconds << " s simulated), more than max_steps "
       << max_steps << "; pass a larger max_steps to run it anyway";
    throw std::invalid_argument(os.str());
  }
}

py::array_t<double> array(const std::vector<double>& v) {
  py::array_t<double> a(py::ssize_t(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// Samples as numpy columns: forces.csv's names (slice forces and the
// width-scaled fx, fy) plus the width-scaled torque and filtered force.
py::dict sample_columns(const std::vector<Sample>& samples, double k) {
  std::vector<double> t, xl, bx, by, ba, fx, fy, tq, fxw, fyw, tqw, ffxw, ffyw;
  for (const Sample& s : samples) {
    t.push_back(s.time);
    xl.push_back(s.x_over_l);
    bx.push_back(s.pose.x);
    by.push_back(s.pose.y);
    ba.push_back(s.pose.angle);
    fx.push_back(s.fx);
    fy.push_back(s.fy);
    tq.push_back(s.torque);
    fxw.push_back(s.fx * k);
    fyw.push_back(s.fy * k);
    tqw.push_back(s.torque * k);
    ffxw.push_back(s.ffx * k);
    ffyw.push_back(s.ffy * k);
  }
  py::dict d;
  d["t"] = array(t);
  d["x_over_L"] = array(xl);
  d["bucket_x"] = array(bx);
  d["bucket_y"] = array(by);
  d["bucket_angle"] = array(ba);
  d["fx"] = array(fx);
  d["fy"] = array(fy);
  d["torque"] = array(tq);
  d["fx_width"] = array(fxw);
  d["fy_width"] = array(fyw);
  d["torque_width"] = array(tqw);
  d["filtered_fx_width"] = array(ffxw);
  d["filtered_fy_width"] = array(ffyw);
  return d;
}

py::dict metrics_dict(const ScoopMetrics& m) {
  py::dict d;
  for_each_metric([&](const MetricField& f) { d[f.name] = m.*f.value; });
  d["samples"] = m.samples;
  return d;
}

// kMetricFields as a list of {'name', 'unit', 'key'} dicts.
py::list metric_fields() {
  py::list l;
  for_each_metric([&](const MetricField& f) {
    py::dict d;
    d["name"] = f.name;
    d["unit"] = f.unit;
    d["key"] = f.key;
    l.append(d);
  });
  return l;
}

// A motion from Python: an (N, 4) array-like of t [s] (from the fork), x,
// y [m], angle [rad]. `what` names it in errors.
BucketCommand command_from(const py::handle& obj, const std::string& what) {
  // Real numbers only: forcecast read strings as numbers, dropped an
  // imaginary part and took booleans for 0 and 1, all unsaid.
  {
    py::array raw;
    try {
      raw = py::array::ensure(obj);
    } catch (const py::error_already_set&) {
    }
    const char kind = raw ? raw.dtype().kind() : 'f';
    if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'O')
      throw std::invalid_argument(what + ": waypoints must be real numbers, got numpy dtype " +
                                  std::string(py::str(raw.dtype())));
  }
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
    a = {};
  }
  if (!a || a.ndim() != 2 || a.shape(1) != 4)
    throw std::invalid_argument(what + ": waypoints must be an (N, 4) array of t, x, y, angle");
  BucketCommand cmd;
  cmd.start_now = true;
  const double* p = a.data();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    cmd.waypoints.push_back({p[4 * i], BucketPose{p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]}});
  return cmd;
}

// A candidate: an (N, 4) array, or a dict {"waypoints": array, "id": str}.
Candidate candidate_from(const py::handle& obj, std::size_t index) {
  Candidate c;
  c.id = std::to_string(index);
  const std::string what = "candidate " + std::to_string(index);
  if (py::isinstance<py::dict>(obj)) {
    const py::dict d = py::reinterpret_borrow<py::dict>(obj);
    for (const auto& item : d) {
      const std::string key = py::str(item.first);
      if (key != "id" && key != "waypoints")
        throw std::invalid_argument(what + ": unknown key '" + key + "' (known: id, waypoints)");
    }
    if (!d.contains("waypoints")) throw std::invalid_argument(what + ": no 'waypoints'");
    if (d.contains("id")) c.id = py::str(d["id"]);
    c.command = command_from(d["waypoints"], what + " ('" + c.id + "')");
  } else {
    c.command = command_from(obj, what);
  }
  return c;
}

py::array_t<double> plan_array(const Trajectory& plan) {
  const auto& pts = plan.points();
  py::array_t<double> a({py::ssize_t(pts.size()), py::ssize_t(4)});
  double* p = a.mutable_data();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    p[4 * i] = pts[i].t;
    p[4 * i + 1] = pts[i].pose.x;
    p[4 * i + 2] = pts[i].pose.y;
    p[4 * i + 3] = pts[i].pose.angle;
  }
  return a;
}

// The scene's settled pile as a Session sampling at `sample_rate` [Hz]
// (0 = the scene's force_rate), with the low-pass cutoff [Hz]; its
// `scene_plan` attribute is the scene's own motion.
py::object prepare(const PyScene& s, double sample_rate, double filter_cutoff, double max_steps) {
  if (!(sample_rate == 0 || (std::isfinite(sample_rate) && sample_rate > 0)))
    throw std::invalid_argument("sample_rate must be 0 (the scene's force_rate) or a finite positive rate [Hz]");
  const double rate = sample_rate > 0 ? sample_rate : s.scene.force_rate;
  if (!std::isfinite(rate) || !(rate > 0)) throw std::invalid_argument("sample_rate must be a positive rate");
  if (!std::isfinite(filter_cutoff)) throw std::invalid_argument("filter_cutoff must be finite");
  if (s.scene.use_pile) check_steps("prepare: settling", s.scene.pile.settle_time, s.scene.model.dt, max_steps);
  PreparedScene p;
  {
    py::gil_scoped_release release;
    p = prepare_scene(s.scene);
  }
  SessionConfig cfg;
  cfg.sample_period = 1.0 / rate;
  cfg.filter_cutoff = filter_cutoff;
  py::object session = py::cast(Session(p, cfg, s.scene.guard));
  session.attr("scene_plan") = plan_array(p.trajectory);
  return session;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

// forces.csv -> one array per column (dem_run's numbers as printed).
py::dict read_forces(const std::string& path) {
  std::istringstream in(read_file(path));
  std::string line;
  std::getline(in, line);  // the header
  constexpr std::size_t kCols = sizeof kForceColumns / sizeof kForceColumns[0];
  std::vector<std::vector<double>> cols(kCols);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const char* p = line.c_str();
    for (std::size_t c = 0; c < kCols; ++c) {
      char* end = nullptr;
      errno = 0;
      cols[c].push_back(std::strtod(p, &end));
      if (end == p) throw std::runtime_error("forces.csv: unreadable row '" + line + "'");
      p = *end == ',' ? end + 1 : end;
    }
  }
  py::dict d;
  for (std::size_t c = 0; c < kCols; ++c) d[kForceColumns[c]] = array(cols[c]);
  return d;
}

// A private folder for a run's files when the caller gives none.
struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "loader_dem_run.XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("cannot create a temporary folder");
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// dem_run's run: run_scene (the same code), its forces.csv as arrays and
// its summary.json as a dict.
py::dict run(const PyScene& s, const std::string& out, double max_steps, double max_particle_rows) {
  std::unique_ptr<TempDir> temp;
  std::string dir = out;
  if (dir.empty()) {
    temp = std::make_unique<TempDir>();
    dir = temp->path;
  }
  // dem_run's step budget, before anything is built or written.
  const double planned = planned_duration(s.scene) + (s.scene.use_pile ? s.scene.pile.settle_time : 0.0);
  check_steps("run", planned, s.scene.model.dt, max_steps);
  if (!(max_particle_rows >= 0))
    throw std::invalid_argument("run: max_particle_rows must be a number >= 0");
  const std::string rows = check_particle_rows(s.scene, planned_duration(s.scene), max_particle_rows);
  if (!rows.empty()) throw std::invalid_argument("run: " + rows + "; pass a larger max_particle_rows to write them");
  // dem_run's rule: the scene file is never one of the outputs a run replaces.
  for (const char* name : kRunOutputs)
    if (same_file(s.path, (fs::path(dir) / name).string()))
      throw std::invalid_argument("run: the scene file '" + s.path + "' is out's " + name +
                                  ", which a run replaces; copy it elsewhere first");
  const std::string created = prepare_output_dir(dir);
  RunInfo info;
  info.scene_path = s.path;
  info.scene_hash = s.hash;
  info.command = {"loader_dem.run", s.path};
  info.overrides = s.overrides;
  RunSummary sum;
  try {
    py::gil_scoped_release release;
    PreparedScene p = prepare_scene(s.scene);
    sum = run_scene(s.scene, p, dir, info);
  } catch (...) {
    // A run refused or failed before its outputs: no folder left behind (dem_run's rule).
    remove_created_dirs(dir, created);
    throw;
  }
  py::dict d = read_forces((fs::path(dir) / "forces.csv").string());
  d["summary"] = py::module_::import("json").attr("loads")(read_file((fs::path(dir) / "summary.json").string()));
  d["metrics"] = metrics_dict(sum.metrics);
  d["failed"] = sum.failed;
  d["error"] = sum.error;
  return d;
}

py::dict predict_batch_py(const Session& start, const py::sequence& candidates, int threads, double extra_time,
                          double sample_rate, double share_tolerance) {
  SessionUse use(start, false, "predict_batch");
  std::vector<Candidate> list;
  // Every candidate is a copy of `start` held at once: a file's limit.
  if (std::size_t(py::len(candidates)) > kMaxCandidates)
    throw std::invalid_argument(std::to_string(py::len(candidates)) + " candidates, more than " +
                                std::to_string(kMaxCandidates));
  for (std::size_t i = 0; i < std::size_t(py::len(candidates)); ++i)
    list.push_back(candidate_from(candidates[i], i));
  PredictOptions o;
  o.threads = threads;
  o.extra_time = extra_time;
  o.share_tolerance = share_tolerance;
  if (sample_rate != 0) {
    if (!std::isfinite(sample_rate) || sample_rate < 0)
      throw std::invalid_argument("sample_rate must be finite and >= 0 (0 = the session's)");
    o.sample_period = 1.0 / sample_rate;
    if (!std::isfinite(o.sample_period))
    {
      std::ostringstream os;
      os << "sample_rate " << sample_rate << " Hz: so small its sample period is not a finite time";
      throw std::invalid_argument(os.str());
    }
    if (!(o.sample_period >= start.model().dt))
      throw std::invalid_argument("sample_rate above 1 / dt (" + std::to_string(1.0 / start.model().dt) + " Hz)");
  }
  BatchResult b;
  {
    py::gil_scoped_release release;
    b = predict_batch(start, list, o);
  }
  if (!b.error.empty()) throw std::invalid_argument(b.error);
  const double k = start.width_scale();
  py::list out;
  for (const CandidateResult& r : b.candidates) {
    py::dict c = sample_columns(r.samples, k);
    c["id"] = r.id;
    c["error"] = r.error;
    c["guard_ok"] = r.guard_ok;
    c["guard_message"] = r.guard.message;
    c["metrics"] = metrics_dict(r.metrics);
    c["start_time"] = r.start_time;
    c["sim_seconds"] = r.sim_seconds;
    c["wall_seconds"] = r.wall_seconds;
    c["cpu_seconds"] = r.cpu_seconds;
    c["final_hash"] = r.final_hash;
    out.append(c);
  }
  py::dict d;
  d["candidates"] = out;
  d["threads"] = b.threads;
  d["sim_seconds_total"] = b.sim_seconds_total;
  d["wall_seconds"] = b.wall_seconds;
  d["candidate_seconds_per_wall_second"] = b.candidate_seconds_per_wall_second;
  d["cpu_seconds"] = b.cpu_seconds;
  return d;
}

}  // namespace
}  // namespace loader_dem

PYBIND11_MODULE(_core, m) {
  using namespace loader_dem;
  m.doc() =
      "loader_dem: a 2D DEM of a rock pile and the forces on a wheel-loader bucket. DEM plane: x forward, "
      "y up, counter-clockwise angles, SI units. See README.md.";

  py::class_<PyScene>(m, "Scene", "A scene file loaded and validated (config/paper.yaml is the schema).")
      .def_readonly("path", &PyScene::path)
      .def_readonly("overrides", &PyScene::overrides)
      .def_property_readonly("dt", [](const PyScene& s) { return s.scene.model.dt; }, "DEM step [s]")
      .def_property_readonly("force_rate", [](const PyScene& s) { return s.scene.force_rate; },
                             "force samples per simulated second [Hz]")
      .def("prepare", &prepare, py::arg("sample_rate") = 0.0, py::arg("filter_cutoff") = 10.0,
           py::arg("max_steps") = kDefaultMaxSteps,
           "Builds and settles the pile: a Session at its start, sampling at sample_rate [Hz] (0 = the scene's "
           "force_rate) with the low-pass cutoff [Hz]. Its scene_plan is the scene's own motion, an (N, 4) "
           "array of sim time, x, y, angle. ValueError, before any step, when settling may take more than "
           "max_steps steps.");

  py::class_<Session>(m, "Session", py::dynamic_attr(),
                      "One simulation: the pile, the bucket plan and the force sampler (session.h). Copies are "
                      "independent.")
      .def("copy", reading("copy", [](const Session& s) { return Session(s); }))
      .def_property_readonly("time", reading("time", [](const Session& s) { return s.time(); }), "sim time [s]")
      .def_property_readonly("steps", reading("steps", [](const Session& s) { return s.steps(); }),
                             "DEM steps taken [-]")
      .def_property_readonly("particles", reading("particles", [](const Session& s) { return s.state().size(); }))
      .def_property_readonly("state_hash", reading("state_hash", [](const Session& s) { return s.state().hash(); }),
                             "State::hash(): equal hashes mean equal states")
      .def_property_readonly("width_scale", reading("width_scale", [](const Session& s) { return s.width_scale(); }),
                             "W / t [-]")
      .def_property_readonly("diverged", reading("diverged", [](const Session& s) { return s.diverged(); }))
      .def_property_readonly("plan_end_time",
                             reading("plan_end_time", [](const Session& s) { return s.plan().end_time(); }),
                             "sim time the plan's last waypoint is reached [s]")
      .def_property_readonly("plan", reading("plan", [](const Session& s) { return plan_array(s.plan()); }),
                             "the plan as an (N, 4) array of absolute sim time, x, y, angle")
      .def(
          "command",
          [](Session& s, const py::handle& waypoints) {
            SessionUse use(s, true, "command");
            const std::string why = s.command(command_from(waypoints, "command"), CommandLimits{});
            if (!why.empty()) throw std::invalid_argument(why);
          },
          py::arg("waypoints"),
          "Replaces the plan from now with (N, 4) waypoints (t from now, x, y, angle), checked against the "
          "default CommandLimits; ValueError with the reason when refused.")
      .def(
          "advance",
          [](Session& s, double t, double max_steps) {
            SessionUse use(s, true, "advance");
            if (!std::isfinite(t)) throw std::invalid_argument("advance: the target time must be finite");
            if (t > s.time()) check_steps("advance", t - s.time(), s.model().dt, max_steps);
            std::vector<Sample> samples;
            {
              py::gil_scoped_release release;
              s.advance(t, 0.0, &samples);
            }
            return sample_columns(samples, s.width_scale());
          },
          py::arg("t"), py::arg("max_steps") = kDefaultMaxSteps,
          "Steps to sim time t [s]; returns the samples taken as numpy columns. ValueError, before any step, when "
          "that takes more than max_steps steps.")
      .def("metrics", reading("metrics", [](const Session& s) { return metrics_dict(s.metrics()); }),
           "The run's scoop metrics so far (width-scaled, docs/planning.md).");

  m.def("metric_fields", &metric_fields,
        "The planner's metrics (metrics.h), in order: [{'name': the key of the 'metrics' dicts and the ROS "
        "messages' field, 'unit': its SI unit ('-' for a ratio), 'key': summary.json's and candidates.csv's "
        "name for it}].");
  m.def("load_scene", &load_scene, py::arg("path"), py::arg("overrides") = std::vector<std::string>{},
        "Loads a scene YAML with 'key=value' overrides; ValueError/RuntimeError with the key on bad input.");
  m.def("run", &run, py::arg("scene"), py::arg("out") = std::string(), py::arg("max_steps") = kDefaultMaxSteps,
        py::arg("max_particle_rows") = kMaxParticleRows,
        "Runs the scene as dem_run does (the same code): a dict of forces.csv's columns as arrays (the numbers "
        "as forces.csv prints them), 'summary' (summary.json), 'metrics' (the run's scoop metrics) and "
        "'failed'/'error'. out: keep the files in "
        "this folder (default: a temporary one, removed). ValueError, before anything is built or written, when "
        "the run and its settling may take more than max_steps steps (dem_run's --max-steps), or particles.csv would "
        "hold more than max_particle_rows rows (output.particle_rate x the run's time x the discs).");
  m.def("predict_batch", &predict_batch_py, py::arg("start"), py::arg("candidates"), py::arg("threads") = 2,
        py::arg("extra_time") = 0.0, py::arg("sample_rate") = 0.0, py::arg("share_tolerance") = 0.0,
        "Runs each candidate (an (N, 4) array of t from the fork, x, y, angle, or a dict {'id', 'waypoints'}) on "
        "its own copy of `start`. Returns {'candidates': [per candidate: sample columns, 'metrics', 'error' "
        "(non-empty: refused, nothing ran), 'guard_ok', ...], 'threads', 'sim_seconds_total', 'wall_seconds', "
        "'candidate_seconds_per_wall_second'}. share_tolerance [m, rad]: share steps while plans agree within it "
        "(0: equal waypoints only). A batch over its budget or a bad option raises ValueError.");
}
