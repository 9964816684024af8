#include "loader_dem/run_output.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <errno.h>
#include <unistd.h>

#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>

#include "loader_dem/guard.h"
#include "loader_dem/hash.h"
#include "loader_dem/metrics.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/sampler.h"
#include "loader_dem/step.h"
#include "csv_number.h"
#include "science_output.h"

namespace loader_dem {

namespace fs = std::filesystem;

namespace {

// One output: an AtomicFile in `dir`, or nothing when dir is empty.
class StagedFile {
 public:
  StagedFile(const std::string& dir, const std::string& name) {
    if (dir.empty()) return;
    file_ = std::make_unique<AtomicFile>((fs::path(dir) / name).string());
    file_->out().precision(9);
  }
  std::ostream& out() { return file_->out(); }
  bool active() const { return bool(file_); }
  void commit() {
    if (file_) file_->commit();
  }

 private:
  std::unique_ptr<AtomicFile> file_;
};

// JSON has no inf or nan: a non-finite number is null.
nlohmann::ordered_json number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

// A run that lost too many discs: ends advance() from inside its callback.
struct TooManyRemoved {
  std::string why;
};

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }
bool ends_with(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}

}  // namespace

std::string fnv1a64_text(const std::string& bytes) {
  Fnv1a f;
  f.bytes(bytes.data(), bytes.size());
  char buf[32];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016llx", (unsigned long long)f.h);
  return buf;
}

namespace {

// prepare_output_dir's checks and clean-up inside the existing folder `dir`.
void clear_output_dir(const std::string& dir) {
  using K = FileError::Kind;
  // Every output must be writable before a pile is built: each probe makes
  // (and removes) the temporary its file would be written through.
  for (const char* name : kRunOutputs) {
    const std::string path = (fs::path(dir) / name).string();
    try {
      AtomicFile probe(path);
      probe.discard();
    } catch (const FileError& e) {
      throw FileError(e.kind(), std::string("--out: ") + e.what());
    }
  }
  // The previous run's outputs (regular files: the probes refused anything
  // else) and temporaries left by a run that was killed outright.
  for (const char* name : kRunOutputs) {
    const std::string path = (fs::path(dir) / name).string();
    if (path_kind(path) == PathKind::kRegular && ::unlink(path.c_str()) != 0 && errno != ENOENT)
      throw FileError(K::kUnwritable, "--out: cannot remove the previous '" + path + "': " + std::strerror(errno));
  }
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string f = it->path().filename().string();
    for (const char* name : kRunOutputs) {
      const bool temp = (starts_with(f, std::string(".") + name + ".") && ends_with(f, ".partial")) ||
                        f == std::string(name) + ".partial";
      if (temp && path_kind(it->path().string()) == PathKind::kRegular) ::unlink(it->path().c_str());
    }
  }
}

}  // namespace

double particle_rows(const Scene& scene, double duration) {
  if (!(scene.particle_rate > 0)) return 0;
  const double discs = scene.use_pile ? double(scene.pile.count) : double(scene.particles.size());
  return (std::floor(duration * scene.particle_rate + 1e-9) + 1) * discs;
}

std::string check_particle_rows(const Scene& scene, double duration, double max_rows) {
  const double rows = particle_rows(scene, duration);
  if (!(rows > max_rows)) return "";
  std::ostringstream os;
  os.precision(6);
  os << "scene key 'output.particle_rate': " << scene.particle_rate << " Hz over " << duration << " s of "
     << (scene.use_pile ? scene.pile.count : int(scene.particles.size())) << " discs writes " << rows
     << " particles.csv rows (tens of bytes each), more than " << max_rows;
  return os.str();
}

std::string prepare_output_dir(const std::string& dir) {
  using K = FileError::Kind;
  if (dir.empty()) throw FileError(K::kBadName, "--out: empty folder name");
  if (dir.find('\0') != std::string::npos) throw FileError(K::kBadName, "--out: the folder name holds a NUL byte");
  // The outputs' names are common ones: the root would get them, and lose
  // its own files of those names (dem_predict's rule too).
  std::error_code aec;
  fs::path abs = fs::absolute(dir, aec).lexically_normal();
  if (!aec && abs.filename().empty()) abs = abs.parent_path();
  if (aec || abs == abs.root_path())
    throw FileError(K::kUnwritable, "--out '" + dir + "': give a folder other than the root");
  const PathKind kind = path_kind(dir);
  if (kind == PathKind::kSymlink) {
    // A link planted where the folder should be would take the outputs elsewhere.
    throw FileError(K::kUnwritable, "--out '" + dir + "' is a symbolic link; give the folder itself");
  } else if (kind == PathKind::kRegular || kind == PathKind::kOther) {
    throw FileError(K::kUnwritable, "--out '" + dir + "' exists and is not a folder");
  }
  std::string created;
  if (kind == PathKind::kMissing) {
    // The topmost missing folder on the way, which create_directories makes first.
    fs::path top = abs;
    while (top.parent_path() != top && path_kind(top.parent_path().string()) == PathKind::kMissing)
      top = top.parent_path();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw FileError(K::kUnwritable, "--out: cannot create the folder '" + dir + "': " + ec.message());
    created = top.string();
  }
  try {
    clear_output_dir(dir);
  } catch (...) {
    remove_created_dirs(dir, created);
    throw;
  }
  return created;
}

void remove_created_dirs(const std::string& dir, const std::string& created) {
  if (created.empty()) return;
  std::error_code ec;
  fs::path p = fs::absolute(dir, ec).lexically_normal();
  if (ec) return;
  if (p.filename().empty()) p = p.parent_path();
  for (;; p = p.parent_path()) {
    // rmdir: only an empty folder goes, and never through a link.
    if (path_kind(p.string()) != PathKind::kDirectory || ::rmdir(p.c_str()) != 0) return;
    if (p.string() == created || p == p.root_path() || p.parent_path() == p) return;
  }
}

RunSummary run_scene(const Scene& scene, PreparedScene& p, const std::string& dir,
                     const std::string& scene_path) {
  RunInfo info;
  info.scene_path = scene_path;
  return run_scene(scene, p, dir, info);
}

RunSummary run_scene(const Scene& scene, PreparedScene& p, const std::string& dir,
                     const RunInfo& info) {
  if (!dir.empty()) fs::create_directories(dir);
  StagedFile forces(dir, "forces.csv"), parts(dir, "particles.csv"), summary(dir, "summary.json"),
      regions(dir, "regions.csv"), energy(dir, "energy.csv");
  const Model& model = p.model;
  State& st = p.state;
  const double dt = model.dt;
  const double L = model.bucket.bottom_length();
  const double scale = width_scale(model);
  const int64_t steps = int64_t(std::llround(p.duration / dt));
  const double t_pen = scene.motion == MotionKind::kScoop ? penetration_end_time(p.plan) : p.duration;
  // The guard's view of dt, from the smallest disc at the start.
  const double r_min = smallest_radius(st);
  const TimestepLimits lim = timestep_limits(model, std::isfinite(r_min) ? r_min : 1.0);

  if (forces.active())
    forces.out() << "t,x_over_L,bucket_x,bucket_y,bucket_angle,fx,fy,torque,fx_width,fy_width\n";
  if (parts.active()) parts.out() << "t,id,x,y,vx,vy,omega,radius\n";
  // One particles.csv snapshot: every disc of `s`.
  auto snapshot_rows = [&](const State& s, std::string& rows) {
    for (int i = 0; i < s.size(); ++i)
      csv_row(rows, s.time, s.id[i], s.x[i], s.y[i], s.vx[i], s.vy[i], s.omega[i], s.radius[i]);
  };
  std::string line;  // reused for every forces.csv row
  if (parts.active() && scene.particle_rate > 0) {
    snapshot_rows(st, line);
    parts.out() << line;
  }

  RunSummary sum;
  double pen_fx = 0, pen_fy = 0, awake_sum = 0, contact_sum = 0;
  int64_t pen_n = 0, taken = 0;
  // Interval means only: forces.csv has no filtered columns.
  ForceSampler sampler(SamplerConfig{1.0 / scene.force_rate, 0.0}, dt, st.time);
  // The scoop metrics (metrics.h) from the same samples as forces.csv.
  MetricsTracker metrics;
  metrics.reset(model, st);
  // The regions, the failure plane and the FEE comparison (docs/science.md).
  ScienceRecorder science(scene, p, st);
  const double part_dt = scene.particle_rate > 0 ? 1.0 / scene.particle_rate : 0.0;
  // Snapshots are taken from the state as it is stepped, but written only
  // once the guard releases their step (guard.h): one from a pass it rolls
  // back is dropped with that pass, and the next one is due again from the
  // time it went back to.
  struct Snapshot {
    std::string rows;
    double next = 0;  // next_part after this snapshot [s]
  };
  StagedValues<Snapshot> staged;
  double next_part = part_dt;        // of the released history [s]
  double next_part_staged = part_dt;  // of the steps stepped so far [s]
  auto stage = [&](const State& s, const StepRecord&) {
    metrics.stage(model, s, sampler.config().sample_period);
    science.stage(s);
    if (!(part_dt > 0 && parts.active() && s.time >= next_part_staged - 0.5 * dt)) return;
    std::string rows;
    snapshot_rows(s, rows);
    next_part_staged += part_dt;
    staged.stage(s.time, Snapshot{std::move(rows), next_part_staged});
  };
  auto discard = [&](double t) {
    metrics.discard_after(t);
    science.discard_after(t);
    staged.discard_after(t);
    next_part_staged = next_part;
  };
  GuardedStepper stepper(model, scene.guard);
  const int start_count = st.size();
  std::string removed_error;
  const auto t0 = std::chrono::steady_clock::now();
  // Output times are in simulated time, so they hold while the guard shrinks dt.
  try {
  stepper.advance(st, steps * dt, [&](double t) { return p.trajectory.pose_at(t); },
                  [&](const StepRecord& s) {
    const StepReport& r = s.report;
    ++taken;
    metrics.release(s.time);
    metrics.add_step(s);
    const bool due = sampler.add(s);
    awake_sum += r.awake; contact_sum += r.contacts;
    if (s.time <= t_pen + 0.5 * dt) { pen_fx += r.fx; pen_fy += r.fy; ++pen_n; }
    sum.peak_fx_width = std::max(sum.peak_fx_width, std::abs(r.fx) * scale);
    sum.peak_fy_width = std::max(sum.peak_fy_width, std::abs(r.fy) * scale);
    sum.peak_resistive_width = std::max(sum.peak_resistive_width, -r.fx * scale);
    if (due || s.time >= steps * dt - 0.5 * dt) {  // and the run's last step
      const Sample m = sampler.take(s);
      if (m.finite()) metrics.add_sample(m, scale);
      if (s.time <= t_pen + 0.5 * dt) science.add_sample(penetration(p, s.bucket) / L, -m.fx * scale);
      if (forces.active()) {
        line.clear();
        csv_row(line, s.time, penetration(p, s.bucket) / L, s.bucket.x, s.bucket.y, s.bucket.angle, m.fx, m.fy,
                m.torque, m.fx * scale, m.fy * scale);
        forces.out() << line;
      }
    }
    staged.release(s.time, [&](double, const Snapshot& snap) {
      parts.out() << snap.rows;
      next_part = snap.next;
    });
    const int lost = start_count - s.particles;
    if (lost > 0 && (s.particles == 0 || lost > scene.max_removed_fraction * start_count)) {
      std::ostringstream os;
      os << "run failed at t = " << s.time << " s: " << lost << " of " << start_count
         << " discs left the domain (guard.max_removed_fraction " << scene.max_removed_fraction
         << "); the forces mean nothing";
      throw TooManyRemoved{os.str()};
    }
    if (info.progress) info.progress(s.time, taken);
  }, stage, discard);
  } catch (const TooManyRemoved& e) {
    removed_error = e.why;
  }
  sum.guard = stepper.status();
  sum.neighbour_rebuilds = stepper.rebuilds();
  sum.failed = sum.guard.failed || !removed_error.empty();
  sum.error = !removed_error.empty() ? removed_error : sum.guard.failed ? sum.guard.message : "";
  sum.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.particles = st.size();
  sum.removed = int(st.removed);
  sum.steps = taken;
  sum.sim_time = st.time;
  sum.real_time_factor = sum.wall_time > 0 ? sum.sim_time / sum.wall_time : 0;
  sum.mean_fx_width = pen_n ? pen_fx / pen_n * scale : 0;
  sum.mean_fy_width = pen_n ? pen_fy / pen_n * scale : 0;
  sum.mean_awake = taken ? awake_sum / taken : 0;
  sum.mean_contacts = taken ? contact_sum / taken : 0;
  sum.metrics = metrics.metrics(model, st);
  sum.x_over_l_end = (p.plan.toe_x + p.plan.depth - p.plan.toe_x) / L;
  science.finish(st);
  if (regions.active()) science.write_regions(regions.out());
  if (energy.active()) science.write_energy(energy.out());

  if (summary.active()) {
    nlohmann::ordered_json o;
    o["scene"] = info.scene_path;
    o["scene_hash"] = info.scene_hash;
    o["command_line"] = info.command;
    o["overrides"] = info.overrides;
    o["run_failed"] = sum.failed;
    o["error"] = sum.error;
    o["particle_count"] = sum.particles;
    o["particle_count_start"] = start_count;
    o["particles_removed"] = sum.removed;
    summary_scene_facts(o, scene, p, t_pen, lim);
    o["steps"] = sum.steps;
    o["sim_time_s"] = number(sum.sim_time);
    o["wall_time_s"] = number(sum.wall_time);
    o["real_time_factor"] = number(sum.real_time_factor);
    o["us_per_step"] = number(sum.steps ? 1e6 * sum.wall_time / sum.steps : 0);
    o["neighbour_rebuilds"] = sum.neighbour_rebuilds;
    o["mean_awake_particles"] = number(sum.mean_awake);
    o["mean_contacts"] = number(sum.mean_contacts);
    o["guard_failed"] = sum.guard.failed;
    o["guard_message"] = sum.guard.message;
    o["guard_recoveries"] = sum.guard.recoveries;
    o["guard_bucket_limited_steps"] = sum.guard.bucket_limited;
    o["dt_warning"] = scene.dt_warning;
    o["peak_resistive_force_width_N"] = number(sum.peak_resistive_width);
    o["peak_fx_width_N"] = number(sum.peak_fx_width);
    o["mean_fx_penetration_width_N"] = number(sum.mean_fx_width);
    o["peak_fy_width_N"] = number(sum.peak_fy_width);
    o["mean_fy_penetration_width_N"] = number(sum.mean_fy_width);
    // The planner's metrics (docs/planning.md), width-scaled.
    for_each_metric([&](const MetricField& f) { o[f.key] = number(sum.metrics.*f.value); });
    // The regions, the failure plane and the FEE (docs/science.md).
    science.summary(o);
    // Invalid UTF-8 (a path is bytes) is replaced, not thrown on.
    summary.out() << o.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  }
  forces.commit();
  parts.commit();
  summary.commit();
  regions.commit();
  energy.commit();
  return sum;
}

}  // namespace loader_dem
