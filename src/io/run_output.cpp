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

#include "loader_dem/guard.h"
#include "loader_dem/step.h"

namespace loader_dem {

namespace fs = std::filesystem;

namespace {

class StagedFile {
 public:
  StagedFile(const std::string& dir, const std::string& name) {
    if (dir.empty()) return;
    final_ = (fs::path(dir) / name).string();
    temp_ = final_ + ".partial";
    out_.open(temp_);
    if (!out_) throw std::runtime_error("cannot write '" + temp_ + "'");
    out_.precision(9);
  }
  ~StagedFile() {
    if (!temp_.empty() && !committed_) {
      out_.close();
      std::remove(temp_.c_str());
    }
  }
  std::ostream& out() { return out_; }
  bool active() const { return !temp_.empty(); }
  void commit() {
    if (temp_.empty()) return;
    out_.close();
    if (!out_) throw std::runtime_error("write failed for '" + temp_ + "'");
    fs::rename(temp_, final_);
    committed_ = true;
  }

 private:
  std::string final_, temp_;
  std::ofstream out_;
  bool committed_ = false;
};

// JSON has no inf or nan.
std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

}  // namespace

RunSummary run_scene(const Scene& scene, PreparedScene& p, const std::string& dir,
                     const std::string& scene_path) {
  if (!dir.empty()) fs::create_directories(dir);
  StagedFile forces(dir, "forces.csv"), parts(dir, "particles.csv"), summary(dir, "summary.json");
  const Model& model = p.model;
  State& st = p.state;
  const double dt = model.dt;
  const double L = model.bucket.bottom_length();
  const double scale = model.bucket.width / model.slice_thickness;
  const int64_t steps = int64_t(std::llround(p.duration / dt));
  const double t_pen = scene.motion == MotionKind::kScoop ? penetration_end_time(p.plan) : p.duration;
  // The guard's view of dt, from the smallest disc at the start.
  double r_min = INFINITY;
  for (double r : st.radius) r_min = std::min(r_min, r);
  const TimestepLimits lim = timestep_limits(model, std::isfinite(r_min) ? r_min : 1.0);

  if (forces.active())
    forces.out() << "t,x_over_L,bucket_x,bucket_y,bucket_angle,fx,fy,torque,fx_width,fy_width\n";
  if (parts.active()) parts.out() << "t,id,x,y,vx,vy,omega,radius\n";
  // One particles.csv snapshot: every disc of `s`.
  auto snapshot_rows = [&](const State& s, std::ostream& o) {
    for (int i = 0; i < s.size(); ++i)
      o << s.time << ',' << s.id[i] << ',' << s.x[i] << ',' << s.y[i] << ',' << s.vx[i] << ',' << s.vy[i] << ','
        << s.omega[i] << ',' << s.radius[i] << '\n';
  };
  if (parts.active() && scene.particle_rate > 0) snapshot_rows(st, parts.out());

  RunSummary sum;
  double afx = 0, afy = 0, atq = 0, pen_fx = 0, pen_fy = 0, awake_sum = 0, contact_sum = 0;
  int64_t acc = 0, pen_n = 0, taken = 0;
  const double force_dt = 1.0 / scene.force_rate;
  const double part_dt = scene.particle_rate > 0 ? 1.0 / scene.particle_rate : 0.0;
  double next_force = force_dt;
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
    if (!(part_dt > 0 && parts.active() && s.time >= next_part_staged - 0.5 * dt)) return;
    std::ostringstream o;
    o.precision(9);
    snapshot_rows(s, o);
    next_part_staged += part_dt;
    staged.stage(s.time, Snapshot{o.str(), next_part_staged});
  };
  auto discard = [&](double t) {
    staged.discard_after(t);
    next_part_staged = next_part;
  };
  GuardedStepper stepper(model, scene.guard);
  const auto t0 = std::chrono::steady_clock::now();
  // Output times are in simulated time, so they hold while the guard shrinks dt.
  stepper.advance(st, steps * dt, [&](double t) { return p.trajectory.pose_at(t); },
                  [&](const StepRecord& s) {
    const StepReport& r = s.report;
    ++taken;
    afx += r.fx; afy += r.fy; atq += r.torque; ++acc;
    awake_sum += r.awake; contact_sum += r.contacts;
    if (s.time <= t_pen + 0.5 * dt) { pen_fx += r.fx; pen_fy += r.fy; ++pen_n; }
    sum.peak_fx_width = std::max(sum.peak_fx_width, std::abs(r.fx) * scale);
    sum.peak_fy_width = std::max(sum.peak_fy_width, std::abs(r.fy) * scale);
    sum.peak_resistive_width = std::max(sum.peak_resistive_width, -r.fx * scale);
    if (s.time >= next_force - 0.5 * dt || s.time >= steps * dt - 0.5 * dt) {
      const double fx = afx / acc, fy = afy / acc, tq = atq / acc;
      if (forces.active())
        forces.out() << s.time << ',' << penetration(p, s.bucket) / L << ',' << s.bucket.x << ','
                     << s.bucket.y << ',' << s.bucket.angle << ',' << fx << ',' << fy << ',' << tq
                     << ',' << fx * scale << ',' << fy * scale << '\n';
      afx = afy = atq = 0;
      acc = 0;
      next_force += force_dt;
    }
    staged.release(s.time, [&](double, const Snapshot& snap) {
      parts.out() << snap.rows;
      next_part = snap.next;
    });
  }, stage, discard);
  sum.guard = stepper.status();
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
  sum.x_over_l_end = (p.plan.toe_x + p.plan.depth - p.plan.toe_x) / L;

  if (summary.active()) {
    std::ostream& o = summary.out();
    o << "{\n"
      << "  \"scene\": \"" << scene_path << "\",\n"
      << "  \"particle_count\": " << sum.particles << ",\n"
      << "  \"particles_removed\": " << sum.removed << ",\n"
      << "  \"designed_slope_deg\": " << scene.pile.slope_deg << ",\n"
      << "  \"realized_slope_deg\": " << p.pile.slope_deg << ",\n"
      << "  \"packing_fraction\": " << p.pile.packing_fraction << ",\n"
      << "  \"pile_settled\": " << (p.pile.settled ? "true" : "false") << ",\n"
      << "  \"pile_settle_s\": " << p.pile.settle_seconds << ",\n"
      << "  \"toe_x_m\": " << p.plan.toe_x << ",\n"
      << "  \"bucket_bottom_length_L_m\": " << L << ",\n"
      << "  \"bucket_area_m2\": " << model.bucket.area() << ",\n"
      << "  \"bucket_width_m\": " << model.bucket.width << ",\n"
      << "  \"slice_thickness_m\": " << model.slice_thickness << ",\n"
      << "  \"D_m\": " << p.plan.depth << ",\n"
      << "  \"D_over_L\": " << p.plan.depth / L << ",\n"
      << "  \"lift_length_m\": " << lift_length(p.plan.depth, p.plan.alpha, p.plan.theta) << ",\n"
      << "  \"penetration_end_s\": " << t_pen << ",\n"
      << "  \"dt_s\": " << dt << ",\n"
      << "  \"critical_dt_s\": " << lim.critical << ",\n"
      << "  \"safe_dt_s\": " << lim.safe << ",\n"
      << "  \"rotational_dt_s\": " << json_number(lim.rotational) << ",\n"
      << "  \"contact_time_s\": " << json_number(lim.contact_time) << ",\n"
      << "  \"jammed_start_relaxed\": " << (p.relax.relaxed ? "true" : "false") << ",\n"
      << "  \"relax_initial_overlap_ratio\": " << p.relax.initial_overlap << ",\n"
      << "  \"relax_final_overlap_ratio\": " << p.relax.final_overlap << ",\n"
      << "  \"steps\": " << sum.steps << ",\n"
      << "  \"sim_time_s\": " << sum.sim_time << ",\n"
      << "  \"wall_time_s\": " << sum.wall_time << ",\n"
      << "  \"real_time_factor\": " << sum.real_time_factor << ",\n"
      << "  \"us_per_step\": " << (sum.steps ? 1e6 * sum.wall_time / sum.steps : 0) << ",\n"
      << "  \"neighbour_rebuilds\": " << stepper.scratch().rebuilds << ",\n"
      << "  \"mean_awake_particles\": " << sum.mean_awake << ",\n"
      << "  \"mean_contacts\": " << sum.mean_contacts << ",\n"
      << "  \"guard_failed\": " << (sum.guard.failed ? "true" : "false") << ",\n"
      << "  \"guard_message\": \"" << sum.guard.message << "\",\n"
      << "  \"guard_recoveries\": " << sum.guard.recoveries << ",\n"
      << "  \"guard_bucket_limited_steps\": " << sum.guard.bucket_limited << ",\n"
      << "  \"dt_warning\": \"" << scene.dt_warning << "\",\n"
      << "  \"peak_resistive_force_width_N\": " << sum.peak_resistive_width << ",\n"
      << "  \"peak_fx_width_N\": " << sum.peak_fx_width << ",\n"
      << "  \"mean_fx_penetration_width_N\": " << sum.mean_fx_width << ",\n"
      << "  \"peak_fy_width_N\": " << sum.peak_fy_width << ",\n"
      << "  \"mean_fy_penetration_width_N\": " << sum.mean_fy_width << "\n"
      << "}\n";
  }
  forces.commit();
  parts.commit();
  summary.commit();
  return sum;
}

}  // namespace loader_dem
