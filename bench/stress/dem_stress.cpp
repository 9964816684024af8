// dem_stress: the numerical-stability stress suite. A program that
// measures; nothing here asserts (the tests in test/core/test_guard.cpp do).
//
//   dem_stress [--quick] [--only sweep,energy,extreme,jammed] [--scene FILE]
//              [--energy-steps N] [--out DIR]
//
// Sections (docs/stability.md explains each measure):
//   sweep    dt from 0.1x to 5x the paper's 1e-5 s on the paper scene, raw
//            step() with every guard off, so the true stability edge shows;
//            compared with timestep_limits().critical and the guard's limit.
//   energy   an undamped, frictionless, drag-free box of discs under gravity,
//            1e7 steps: total energy (kinetic + potential + spring) drift.
//   extreme  bucket motions a controller should never send (1 and 10 m/s,
//            an instant reversal, a jump into the pile) through GuardedStepper.
//   jammed   discs listed with 20 % overlap: raw release vs relax_overlaps().
// Writes results.md and one CSV per section into DIR (default
// bench/stress/results). --quick: a small pile and short runs (< 60 s), for
// the ctest smoke test.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "../bench_util.h"
#include "loader_dem/guard.h"
#include "loader_dem/timestep.h"
#include "loader_dem/relax.h"
#include "loader_dem/energy.h"
#include "loader_dem/scene_file.h"
#include "stages.h"

using namespace loader_dem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

using bench::shell;

std::string fmt(double v, int prec = 3) {
  if (std::isnan(v)) return "-";
  std::ostringstream os;
  os.precision(prec);
  os << v;
  return os.str();
}

bool state_finite(const State& s) {
  for (int i = 0; i < s.size(); ++i)
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || !std::isfinite(s.vx[i]) ||
        !std::isfinite(s.vy[i]) || !std::isfinite(s.omega[i]) || !std::isfinite(s.angle[i]))
      return false;
  return true;
}

double max_speed(const State& s) {
  double v2 = 0;
  for (int i = 0; i < s.size(); ++i) v2 = std::max(v2, s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]);
  return std::sqrt(v2);
}

bool inside(const Domain& d, const State& s) {
  for (int i = 0; i < s.size(); ++i)
    if (!(s.x[i] >= d.x_min && s.x[i] <= d.x_max && s.y[i] >= d.y_min && s.y[i] <= d.y_max)) return false;
  return true;
}

double min_radius(const State& s) {
  return s.size() ? smallest_radius(s) : 0.0;
}

// The energy scale of a pile: lifting every disc by its own diameter [J].
double lift_energy(const Model& m, const State& s) {
  double e = 0;
  for (int i = 0; i < s.size(); ++i) e += m.gravity.norm() * 2.0 * s.radius[i] / s.inv_mass[i];
  return e;
}

// ------------------------------------------------------------------ dt sweep
struct SweepRow {
  double factor = 0, dt = 0;
  bool stable = true;
  std::string why;          // what broke, when unstable
  double t_fail = NAN;      // when [s]
  double max_overlap = 0;   // largest overlap / radius [-]
  double energy_excess = 0; // max over 1 ms checks of (E - E0 - W_bucket) / E_lift [-]
  double mean_fx = NAN, mean_fy = NAN;  // slice forces, mean over 0 < X/L <= end [N]
  double dev_fx = NAN, dev_fy = NAN;    // |mean - reference mean| / |reference mean| [-]
  double rest_jitter = NAN;  // rms disc speed of the settled pile left alone (2nd half of the run) [m/s]
  bool undamped_stable = true;
  double undamped_error = NAN;  // max |E - E0| / E_lift over the undamped variant [-]
  double wall = 0;
};

// Raw step() (no guard) along the scoop until t_end; unstable on a non-finite
// value, overlap > 0.5 r, a disc faster than 5 m/s or leaving the domain.
void sweep_paper(const PreparedScene& p, double t_end, SweepRow& row) {
  Model m = p.model;
  m.dt = row.dt;
  m.sleep.enabled = false;  // every disc integrated: the integrator's own edge
  State st = p.state;
  Scratch sc;
  const double e_lift = lift_energy(m, st);
  const double e0 = total_energy(m, st);
  const double L = m.bucket.bottom_length();
  const int64_t steps = int64_t(std::llround(t_end / m.dt));
  const int check = std::max(1, int(std::lround(1e-3 / m.dt)));
  double work = 0, sfx = 0, sfy = 0;
  int64_t nf = 0;
  for (int64_t k = 1; k <= steps; ++k) {
    const BucketPose before = st.bucket;
    const StepReport r = step(m, st, sc, p.trajectory.pose_at(st.time + m.dt));
    const double vx = (st.bucket.x - before.x) / m.dt, vy = (st.bucket.y - before.y) / m.dt;
    const double w = (st.bucket.angle - before.angle) / m.dt;
    work -= (r.fx * vx + r.fy * vy + r.torque * w) * m.dt;
    row.max_overlap = std::max(row.max_overlap, r.max_overlap_ratio);
    std::string why;
    if (!std::isfinite(r.fx) || !std::isfinite(r.fy) || !std::isfinite(r.torque)) why = "non-finite force";
    else if (r.max_overlap_ratio > 0.5) why = "overlap > 0.5 r";
    if (why.empty() && k % check == 0) {
      if (!state_finite(st)) why = "non-finite state";
      else if (max_speed(st) > 5.0) why = "disc faster than 5 m/s";
      else if (!inside(m.domain, st)) why = "disc left the domain";
      else row.energy_excess = std::max(row.energy_excess, (total_energy(m, st) - e0 - work) / e_lift);
    }
    if (!why.empty()) {
      row.stable = false;
      row.why = why;
      row.t_fail = st.time;
      return;
    }
    const double x = penetration(p, st.bucket) / L;
    if (x > 0) { sfx += r.fx; sfy += r.fy; ++nf; }
  }
  if (nf) { row.mean_fx = sfx / nf; row.mean_fy = sfy / nf; }
}

// The same settled pile with eta = 0, mu = 0, no drag and no bucket: a
// conservative system (it slumps, frictionless), so E = K + U_g + U_spring
// is constant in exact arithmetic.
void sweep_undamped(const PreparedScene& p, double t_end, SweepRow& row) {
  Model m = p.model;
  m.dt = row.dt;
  m.sleep.enabled = false;
  Material& a = m.material;
  a.eta_n = a.eta_s = a.air_drag = 0.0;
  a.friction_particle = a.friction_bucket = a.friction_wall = a.rolling_friction = 0.0;
  m.has_bucket = false;
  State st = p.state;
  Scratch sc;
  const double e_lift = lift_energy(m, st), e0 = total_energy(m, st);
  const int64_t steps = int64_t(std::llround(t_end / m.dt));
  const int check = std::max(1, int(std::lround(1e-4 / m.dt)));
  double worst = 0;
  for (int64_t k = 1; k <= steps; ++k) {
    const StepReport r = step(m, st, sc, st.bucket);
    if (!std::isfinite(r.max_overlap_ratio) || r.max_overlap_ratio > 0.5) { row.undamped_stable = false; break; }
    if (k % check) continue;
    if (!state_finite(st) || max_speed(st) > 5.0) { row.undamped_stable = false; break; }
    worst = std::max(worst, std::abs(total_energy(m, st) - e0) / e_lift);
  }
  row.undamped_error = row.undamped_stable ? worst : NAN;
}

// The settled pile left alone (paper material, no bucket) for `t_end`: the
// rms disc speed over the second half. A pile at rest should stay at rest;
// above the rotational bound (guard.h) the sticking contacts "boil".
void sweep_rest(const PreparedScene& p, double t_end, SweepRow& row) {
  Model m = p.model;
  m.dt = row.dt;
  m.has_bucket = false;
  m.sleep.enabled = false;
  State st = p.state;
  Scratch sc;
  const int64_t steps = int64_t(std::llround(t_end / m.dt));
  double v2 = 0;
  int64_t n = 0;
  for (int64_t k = 1; k <= steps; ++k) {
    const StepReport r = step(m, st, sc, st.bucket);
    if (!(r.max_overlap_ratio < 0.5)) return;  // blew up: no figure
    if (2 * k < steps || k % 10) continue;
    for (int i = 0; i < st.size(); ++i) v2 += st.vx[i] * st.vx[i] + st.vy[i] * st.vy[i];
    n += st.size();
  }
  if (n && state_finite(st)) row.rest_jitter = std::sqrt(v2 / n);
}

// True when the settled pile (no bucket) stays sane for `t_end` at `dt`.
bool pile_stable(const PreparedScene& p, Model m, double dt, double t_end) {
  m.dt = dt;
  m.has_bucket = false;
  m.sleep.enabled = false;
  State st = p.state;
  Scratch sc;
  const int64_t steps = int64_t(std::llround(t_end / dt));
  for (int64_t k = 1; k <= steps; ++k) {
    const StepReport r = step(m, st, sc, st.bucket);
    if (!(r.max_overlap_ratio < 0.5)) return false;
    if (k % 100 == 0 && (!state_finite(st) || max_speed(st) > 5.0)) return false;
  }
  return true;
}

// Largest stable dt of the resting pile, bisected (geometrically) in [lo, hi].
double pile_edge(const PreparedScene& p, const Model& m, double lo, double hi, int iterations, double t_end) {
  for (int k = 0; k < iterations; ++k) {
    const double mid = std::sqrt(lo * hi);
    (pile_stable(p, m, mid, t_end) ? lo : hi) = mid;
  }
  return lo;
}

// ------------------------------------------------------------ extreme motion
struct ExtremeRow {
  std::string name, command;
  double sim_time = 0, t_end = 0;
  int64_t steps = 0, bucket_limited = 0, recoveries = 0, removed = 0, nonfinite = 0;
  double max_overlap = 0, peak_force = 0, peak_force_width = 0, final_dt = 0, max_speed = 0;
  bool failed = false;
  std::string message;
};

ExtremeRow run_extreme(const std::string& name, const std::string& command, const PreparedScene& p,
                       const Trajectory& traj, double t_end, GuardParams gp, bool sleep = true) {
  ExtremeRow row;
  row.name = name;
  row.command = command;
  row.t_end = t_end;
  State st = p.state;
  Model m = p.model;
  m.sleep.enabled = m.sleep.enabled && sleep;
  GuardedStepper g(m, gp);
  const double scale = width_scale(p.model);
  // What needs the full state is staged and counted once the guard releases
  // the step (guard.h): a pass it rolls back counts for nothing.
  struct Probe {
    bool finite = true;
    double speed = 0;
  };
  StagedValues<Probe> staged;
  auto stage = [&](const State& s, const StepRecord& rec) {
    staged.stage(s.time, Probe{state_finite(s), rec.step % 100 == 0 ? max_speed(s) : 0.0});
  };
  auto discard = [&](double t) { staged.discard_after(t); };
  g.advance(st, t_end, [&](double t) { return traj.pose_at(t); }, [&](const StepRecord& rec) {
    const StepReport& r = rec.report;
    ++row.steps;
    bool finite = std::isfinite(r.fx) && std::isfinite(r.fy) && std::isfinite(r.torque) &&
                  std::isfinite(r.max_overlap_ratio);
    staged.release(rec.time, [&](double, const Probe& q) {
      finite = finite && q.finite;
      row.max_speed = std::max(row.max_speed, q.speed);
    });
    if (!finite) ++row.nonfinite;
    row.max_overlap = std::max(row.max_overlap, r.max_overlap_ratio);
    row.peak_force = std::max(row.peak_force, std::hypot(r.fx, r.fy));
  }, stage, discard);
  if (!state_finite(st)) ++row.nonfinite;
  const GuardStatus& gs = g.status();
  row.sim_time = st.time;
  row.bucket_limited = gs.bucket_limited;
  row.recoveries = gs.recoveries;
  row.removed = gs.removed;
  row.failed = gs.failed;
  row.message = gs.message;
  row.final_dt = gs.dt;
  row.peak_force_width = row.peak_force * scale;
  return row;
}

// ------------------------------------------------------------ jammed start
struct JammedRow {
  std::string variant;
  int discs = 0;
  double initial_overlap = 0;
  // Released as listed (raw step, no relaxation).
  double raw_max_speed = 0, raw_max_overlap = 0;
  int raw_escaped = 0;
  bool raw_finite = true;
  // With relax_overlaps (what prepare_scene does), then a guarded run.
  RelaxReport relax;
  double relax_seconds = 0;
  double run_max_speed = 0, run_max_overlap = 0;
  int64_t run_recoveries = 0, run_removed = 0;
  bool run_finite = true, run_failed = false;
};

// A scene text: a hexagonal lattice of `cols` x `rows` discs of radius r on
// the floor of an open box, centre spacing 2 r (1 - f): overlap f of the
// diameter. No bucket, parked.
std::string jammed_scene(int cols, int rows, double r, double f) {
  std::ostringstream y;
  y.precision(10);
  const double a = 2.0 * r * (1.0 - f), h = a * std::sqrt(3.0) / 2.0;
  y << "particles:\n  source: list\n  list: [";
  bool first = true;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) {
      const double x = -0.5 * cols * a + i * a + (j % 2) * 0.5 * a, yy = r + j * h;
      y << (first ? "" : ", ") << "[" << x << ", " << yy << ", " << r << ", 0, 0, 0]";
      first = false;
    }
  y << "]\nwalls: [[[-0.3, 0.6], [-0.3, 0.0], [0.3, 0.0], [0.3, 0.6]]]\n"
    << "bucket:\n  enabled: false\nmotion:\n  plan: none\n"
    << "domain:\n  x_min: -0.5\n  x_max: 0.5\n  y_min: -0.2\n  y_max: 1.0\n";
  return y.str();
}

JammedRow run_jammed(const std::string& variant, int cols, int rows, double f, double run_time) {
  JammedRow row;
  row.variant = variant;
  const double r = 0.006;
  const std::string text = jammed_scene(cols, rows, r, f);
  Scene scene = load_scene_text(text);
  // As listed: the same scene with the relaxation switched off by hand.
  {
    Model m = scene.model;
    State st;
    st.bucket = st.bucket_prev = BucketPose{-10, -10, 0};
    for (const auto& q : scene.particles) st.add_particle(m, q[0], q[1], q[2]);
    row.discs = st.size();
    row.initial_overlap = max_overlap_ratio(m, st);
    Scratch sc;
    const int64_t steps = int64_t(std::llround(run_time / m.dt));
    for (int64_t k = 1; k <= steps; ++k) {
      const StepReport rep = step(m, st, sc, st.bucket);
      row.raw_max_overlap = std::max(row.raw_max_overlap, rep.max_overlap_ratio);
      if (k % 10) continue;
      if (!state_finite(st)) { row.raw_finite = false; break; }
      row.raw_max_speed = std::max(row.raw_max_speed, max_speed(st));
    }
    for (int i = 0; i < st.size(); ++i)
      if (!(st.x[i] >= m.domain.x_min && st.x[i] <= m.domain.x_max && st.y[i] >= m.domain.y_min &&
            st.y[i] <= m.domain.y_max))
        ++row.raw_escaped;
  }
  // Through prepare_scene: relaxation, then the guarded run.
  const auto t0 = Clock::now();
  PreparedScene p = prepare_scene(scene);
  row.relax_seconds = seconds_since(t0);
  row.relax = p.relax;
  GuardedStepper g(p.model, scene.guard);
  State& st = p.state;
  // Every 10th step's state, counted once the guard releases it.
  StagedValues<std::pair<bool, double>> staged;
  auto stage = [&](const State& s, const StepRecord& rec) {
    if (rec.step % 10 == 0) staged.stage(s.time, {state_finite(s), max_speed(s)});
  };
  auto discard = [&](double t) { staged.discard_after(t); };
  g.advance(st, run_time, [&](double) { return st.bucket; }, [&](const StepRecord& rec) {
    row.run_max_overlap = std::max(row.run_max_overlap, rec.report.max_overlap_ratio);
    staged.release(rec.time, [&](double, const std::pair<bool, double>& q) {
      if (!q.first) row.run_finite = false;
      row.run_max_speed = std::max(row.run_max_speed, q.second);
    });
  }, stage, discard);
  row.run_finite = row.run_finite && state_finite(st);
  row.run_recoveries = g.status().recoveries;
  row.run_removed = g.status().removed;
  row.run_failed = g.status().failed;
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path = LOADER_DEM_SOURCE_DIR "/config/paper.yaml";
  std::string out_dir = LOADER_DEM_SOURCE_DIR "/bench/stress/results";
  std::string only = "sweep,energy,extreme,jammed";
  bool quick = false;
  int64_t energy_steps = -1;
  std::string cmdline = "dem_stress";
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    cmdline += " " + a;
    if (a == "--quick") {
      quick = true;
    } else if ((a == "--scene" || a == "--out" || a == "--only" || a == "--energy-steps") && k + 1 < argc) {
      const std::string v = argv[++k];
      cmdline += " " + v;
      if (a == "--scene") scene_path = v;
      if (a == "--out") out_dir = v;
      if (a == "--only") only = v;
      if (a == "--energy-steps") energy_steps = std::atoll(v.c_str());
    } else {
      std::cerr << "usage: dem_stress [--quick] [--only sweep,energy,extreme,jammed] [--scene FILE]\n"
                   "                  [--energy-steps N] [--out DIR]\n";
      return 2;
    }
  }
  auto want = [&](const char* s) { return ("," + only + ",").find(std::string(",") + s + ",") != std::string::npos; };
  const auto t_all = Clock::now();
  std::system(("mkdir -p '" + out_dir + "'").c_str());
  std::ostringstream md;
  md.precision(3);

  // The paper pile, settled once at the default dt; every section starts from it.
  std::vector<std::string> base = {"output.particle_rate=0"};
  if (quick) base = {"output.particle_rate=0", "pile.count=120", "bucket.shape=[[0,0],[-0.06,0.003],[-0.06,0.05]]"};
  PreparedScene paper;
  double r_min = 0;
  TimestepLimits lim;
  if (want("sweep") || want("extreme")) {
    paper = prepare_scene(load_scene_file(scene_path, base));
    r_min = min_radius(paper.state);
    lim = timestep_limits(paper.model, r_min);
    std::cerr << "pile: " << paper.state.size() << " discs, slope " << paper.pile.slope_deg << " deg; critical dt "
              << lim.critical << " s, guard limit " << lim.safe << " s\n";
  }

  // ---------------------------------------------------------------- sweep
  if (want("sweep")) {
    const double dt0 = 1e-5;
    const std::vector<double> factors = quick ? std::vector<double>{0.5, 1, 2, 3, 5}
                                              : std::vector<double>{0.1, 0.25, 0.5, 1, 1.5, 2, 2.5, 3, 3.25,
                                                                    3.5, 3.75, 4, 4.5, 5};
    // The whole penetration (the lift is left out: it adds time, not new stress).
    const double L = paper.model.bucket.bottom_length();
    const double t_end = penetration_end_time(paper.plan);
    const double x_end = paper.plan.depth / L;
    const double t_undamped = quick ? 0.01 : 0.05;
    std::vector<SweepRow> rows;
    for (double f : factors) {
      SweepRow row;
      row.factor = f;
      row.dt = f * dt0;
      const auto t0 = Clock::now();
      sweep_paper(paper, t_end, row);
      sweep_undamped(paper, t_undamped, row);
      sweep_rest(paper, t_undamped * 2, row);
      row.wall = seconds_since(t0);
      std::cerr << "sweep dt " << row.dt << ": " << (row.stable ? "stable" : "UNSTABLE (" + row.why + ")")
                << ", max overlap " << row.max_overlap << ", excess " << row.energy_excess << ", undamped "
                << row.undamped_error << ", fx " << row.mean_fx << " (" << row.wall << " s)\n";
      rows.push_back(row);
    }
    const SweepRow& ref = rows.front();
    for (SweepRow& r : rows) {
      if (!r.stable || !ref.stable) continue;
      r.dev_fx = std::abs(r.mean_fx - ref.mean_fx) / std::abs(ref.mean_fx);
      r.dev_fy = std::abs(r.mean_fy - ref.mean_fy) / std::abs(ref.mean_fy);
    }
    double edge_stable = NAN, edge_unstable = NAN, edge_undamped = NAN, edge_undamped_bad = NAN;
    for (const SweepRow& r : rows) {
      if (r.stable && std::isnan(edge_unstable)) edge_stable = r.dt;
      if (!r.stable && std::isnan(edge_unstable)) edge_unstable = r.dt;
      if (r.undamped_stable && std::isnan(edge_undamped_bad)) edge_undamped = r.dt;
      if (!r.undamped_stable && std::isnan(edge_undamped_bad)) edge_undamped_bad = r.dt;
    }
    std::ofstream csv(out_dir + "/sweep.csv");
    csv.precision(6);
    csv << "dt_factor,dt,dt_over_critical,stable,failure,rest_jitter,t_fail,max_overlap_ratio,energy_excess,mean_fx,mean_fy,"
           "dev_fx,dev_fy,undamped_stable,undamped_energy_error,wall_s\n";
    for (const SweepRow& r : rows)
      csv << r.factor << ',' << r.dt << ',' << r.dt / lim.critical << ',' << r.stable << ",\"" << r.why << "\","
          << r.rest_jitter << ','

          << r.t_fail << ',' << r.max_overlap << ',' << r.energy_excess << ',' << r.mean_fx << ',' << r.mean_fy
          << ',' << r.dev_fx << ',' << r.dev_fy << ',' << r.undamped_stable << ',' << r.undamped_error << ','
          << r.wall << '\n';
    md << "## dt sweep (paper scene, raw step(), guards off, sleep off)\n\n"
       << "Pile: " << paper.state.size() << " discs, smallest radius " << r_min * 1e3 << " mm; run until X/L = "
       << fmt(x_end, 3) << " (" << fmt(t_end) << " s). timestep_limits(): critical " << lim.critical
       << " s, rotational " << lim.rotational << " s, guard limit " << lim.safe << " s, contact time "
       << lim.contact_time << " s.\n\n"
       << "| dt [s] | x default | dt / critical | stable | max overlap / r | energy excess | mean fx [N] | "
          "mean fy [N] | fx dev | fy dev | pile at rest: rms speed [m/s] | undamped stable | undamped energy error |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const SweepRow& r : rows)
      md << "| " << r.dt << " | " << r.factor << " | " << fmt(r.dt / lim.critical) << " | "
         << (r.stable ? "yes" : "NO: " + r.why + " at t = " + fmt(r.t_fail, 3) + " s") << " | "
         << fmt(r.max_overlap) << " | " << fmt(r.energy_excess) << " | " << fmt(r.mean_fx, 4) << " | "
         << fmt(r.mean_fy, 4) << " | " << fmt(r.dev_fx) << " | " << fmt(r.dev_fy) << " | " << fmt(r.rest_jitter)
         << " | " << (r.undamped_stable ? "yes" : "NO") << " | " << fmt(r.undamped_error) << " |\n";
    md << "\nMeasured edge (paper scene): stable at " << fmt(edge_stable) << " s, unstable at " << fmt(edge_unstable)
       << " s. Undamped variant: stable at " << fmt(edge_undamped) << " s, unstable at " << fmt(edge_undamped_bad)
       << " s. Computed critical " << fmt(lim.critical) << " s; guard limit " << fmt(lim.safe) << " s = "
       << fmt(lim.safe / edge_stable) << " x the largest stable dt measured.";
    const double calm = std::max(1e-3, 10.0 * rows.front().rest_jitter);
    for (const SweepRow& r : rows)
      if (!(r.rest_jitter < calm)) {
        md << " The pile left alone stops being at rest (rms disc speed above " << fmt(calm)
           << " m/s, 10x the smallest dt's and at least 1 mm/s) from dt = " << fmt(r.dt)
           << " s; the rotational bound is " << fmt(lim.rotational) << " s.";
        break;
      }
    md << "\n\n";

    // The edge against damping: the resting pile (no bucket), bisected.
    const std::vector<double> etas = quick ? std::vector<double>{8, 80} : std::vector<double>{0, 8, 40, 80, 200, 800};
    std::ofstream dcsv(out_dir + "/edge_vs_damping.csv");
    dcsv.precision(6);
    dcsv << "eta,measured_edge,critical,safe,critical_over_edge,safe_over_edge\n";
    md << "### Stability edge against damping (settled pile at rest, no bucket, " << (quick ? 0.02 : 0.1)
       << " s per try, bisected)\n\n| eta_n = eta_s [N s/m] | zeta of the stiffest mode | measured edge [s] | "
          "critical [s] | critical / edge | guard limit / edge |\n|---|---|---|---|---|---|\n";
    for (double eta : etas) {
      Model m = paper.model;
      m.material.eta_n = m.material.eta_s = eta;
      const TimestepLimits l = timestep_limits(m, r_min);
      const double edge = pile_edge(paper, m, 0.3 * l.critical, 4.0 * l.critical, quick ? 5 : 10, quick ? 0.02 : 0.1);
      const double w = std::sqrt(2.0 * kCoordinationBound * m.material.k_n / l.min_mass);
      dcsv << eta << ',' << edge << ',' << l.critical << ',' << l.safe << ',' << l.critical / edge << ','
           << l.safe / edge << '\n';
      md << "| " << eta << " | " << fmt(eta * w / (2 * m.material.k_n)) << " | " << fmt(edge) << " | "
         << fmt(l.critical) << " | " << fmt(l.critical / edge) << " | " << fmt(l.safe / edge) << " |\n";
      std::cerr << "edge eta " << eta << ": " << edge << " (critical " << l.critical << ")\n";
    }
    md << "\n";
  }

  // ---------------------------------------------------------------- energy
  if (want("energy")) {
    const Scene sc = load_scene_file(LOADER_DEM_SOURCE_DIR "/bench/stress/scenes/energy_box.yaml");
    const int64_t n_steps = energy_steps > 0 ? energy_steps : quick ? 200000 : 10000000;
    // The paper's dt, then t_c / 50 and t_c / 100 (the usual dt <= t_c / N rule).
    const PreparedScene p0 = prepare_scene(sc);
    const TimestepLimits el = timestep_limits(p0.model, min_radius(p0.state));
    std::vector<double> dts = {p0.model.dt};
    if (!quick) { dts.push_back(el.contact_time / 50); dts.push_back(el.contact_time / 100); }
    std::ofstream csv(out_dir + "/energy.csv");
    csv.precision(8);
    csv << "dt,step,time_s,plain_rel_error,plain_window_drift,plain_worst,sync_rel_error,sync_window_drift,"
           "sync_worst,kinetic_share\n";
    md << "## Energy: undamped, frictionless, drag-free box (bench/stress/scenes/energy_box.yaml)\n\n"
       << p0.state.size() << " discs with random velocities in a closed box, gravity on, " << n_steps
       << " steps per dt. E = kinetic + potential (datum y = 0, the floor) + spring energy, sampled every 100 steps; "
       << "E0 = " << fmt(total_energy(p0.model, p0.state), 4) << " J. Two measures of the same run: plain = K from the "
       << "stored velocity (half a step behind the position, so it oscillates by O(dt) while contacts are loaded); "
       << "sync = the leapfrog energy 1/2 m v(k-1/2).v(k+1/2) + U(x_k), which this integrator conserves exactly "
       << "between contact events, so what it shows is the error made where contacts open and close. Drift = (mean E "
       << "over the last window - mean E over the first window) / E0, windows of 1e5 steps (or 1/20 of the run).\n\n";
    std::vector<std::string> summary;
    for (double dt : dts) {
      Scene sd = sc;
      sd.model.dt = dt;
      PreparedScene p = prepare_scene(sd);
      const Model& m = p.model;
      State& st = p.state;
      const int sample = 100;  // energy every 100 steps
      const int64_t window = std::min<int64_t>(1000, std::max<int64_t>(1, n_steps / sample / 20));  // samples
      const int64_t every = std::max<int64_t>(sample, n_steps / 10 / sample * sample);
      struct Track {
        double e0 = NAN, first = NAN, worst = 0, last = NAN, mean = NAN, sum = 0;
        std::vector<double> ring;
        int64_t filled = 0;
        void add(double e, int64_t window) {
          if (std::isnan(e0)) { e0 = e; ring.assign(size_t(window), 0.0); }
          last = e;
          worst = std::max(worst, std::abs(e - e0) / e0);
          const size_t slot = size_t(filled % window);
          sum += e - ring[slot];  // running sum over the window
          ring[slot] = e;
          ++filled;
          mean = sum / double(std::min<int64_t>(filled, window));
          if (filled == window) first = mean;
        }
        double drift() const { return std::isnan(first) ? NAN : (mean - first) / e0; }
      } plain, sync;
      struct Row { int64_t step; double time, plain_now, plain_drift, plain_worst, sync_now, sync_drift, sync_worst, kin; };
      std::vector<Row> rows;
      Scratch scr;
      std::vector<double> vx0, vy0, w0;
      int64_t contacts = 0;
      const auto t0 = Clock::now();
      for (int64_t k = 0; k < n_steps; ++k) {
        const bool samp = k % sample == 0;
        double u = 0;
        if (samp) {
          const double e = total_energy(m, st);
          u = e - kinetic_energy(st);
          plain.add(e, window);
          vx0 = st.vx; vy0 = st.vy; w0 = st.omega;
        }
        const StepReport r = step(m, st, scr, st.bucket);
        contacts += r.contacts;
        if (!samp) continue;
        double cross = 0;
        for (int i = 0; i < st.size(); ++i)
          cross += 0.5 * (vx0[i] * st.vx[i] + vy0[i] * st.vy[i]) / st.inv_mass[i] +
                   0.5 * w0[i] * st.omega[i] / st.inv_inertia[i];
        sync.add(u + cross, window);
        if (k > 0 && (k % every == 0 || k + sample >= n_steps))
          rows.push_back({k, double(k) * m.dt, (plain.last - plain.e0) / plain.e0, plain.drift(), plain.worst,
                          (sync.last - sync.e0) / sync.e0, sync.drift(), sync.worst, kinetic_energy(st) / plain.last});
      }
      const double wall = seconds_since(t0);
      // Contacts last about t_c / dt steps each.
      const double collisions = double(contacts) / (el.contact_time / dt);
      for (const Row& r : rows)
        csv << dt << ',' << r.step << ',' << r.time << ',' << r.plain_now << ',' << r.plain_drift << ','
            << r.plain_worst << ',' << r.sync_now << ',' << r.sync_drift << ',' << r.sync_worst << ',' << r.kin << '\n';
      md << "### dt = " << fmt(dt) << " s (t_c / " << fmt(el.contact_time / dt) << ", omega_pair dt = "
         << fmt(M_PI * dt / el.contact_time) << ")\n\n"
         << n_steps << " steps = " << fmt(n_steps * dt, 4) << " s simulated, " << fmt(wall) << " s wall, about "
         << fmt(collisions, 3) << " collisions (" << fmt(double(contacts) / n_steps) << " contacts per step).\n\n"
         << "| step | t [s] | plain (E - E0) / E0 | plain drift | plain worst so far | sync (E - E0) / E0 | "
            "sync drift | sync worst so far | kinetic share |\n|---|---|---|---|---|---|---|---|---|\n";
      for (const Row& r : rows)
        md << "| " << r.step << " | " << fmt(r.time, 4) << " | " << fmt(r.plain_now) << " | " << fmt(r.plain_drift)
           << " | " << fmt(r.plain_worst) << " | " << fmt(r.sync_now) << " | " << fmt(r.sync_drift) << " | "
           << fmt(r.sync_worst) << " | " << fmt(r.kin) << " |\n";
      md << "\n";
      std::ostringstream line;
      line << "| " << fmt(dt) << " | " << fmt(el.contact_time / dt) << " | " << n_steps << " | " << fmt(collisions, 3)
           << " | " << fmt(plain.drift()) << " | " << fmt(sync.drift()) << " | " << fmt(plain.worst) << " | "
           << fmt(sync.worst) << " |";
      summary.push_back(line.str());
      std::cerr << "energy dt " << dt << ": " << n_steps << " steps, drift plain " << plain.drift() << " sync "
                << sync.drift() << ", worst plain " << plain.worst << " sync " << sync.worst << " (" << wall << " s)\n";
    }
    md << "### Summary\n\n| dt [s] | t_c / dt | steps | collisions | plain drift | sync drift | plain worst | "
          "sync worst |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& l : summary) md << l << "\n";
    md << "\n";
  }

  // --------------------------------------------------------------- extreme
  if (want("extreme")) {
    const PreparedScene& p = paper;
    const GuardParams gp;  // the defaults a scene gets (config/paper.yaml)
    const double L = p.model.bucket.bottom_length();
    std::vector<ExtremeRow> rows;
    auto scoop_at = [&](double v) {
      ScoopPlan plan = p.plan;
      plan.penetration_speed = plan.lift_speed = v;
      return scoop_trajectory(plan);
    };
    // Commanded path length / the guard's speed limit: when a limited bucket arrives.
    auto path_time = [&](const Trajectory& t) {
      double len = 0;
      for (size_t k = 1; k < t.points().size(); ++k)
        len += std::hypot(t.points()[k].pose.x - t.points()[k - 1].pose.x, t.points()[k].pose.y - t.points()[k - 1].pose.y);
      return std::max(t.end_time(), len / gp.max_bucket_speed);
    };
    const double tail = quick ? 0.01 : 0.05;
    for (double v : {1.0, 10.0}) {
      const Trajectory t = scoop_at(v);
      std::ostringstream nm, cmd;
      nm << v << " m/s penetration + lift";
      cmd << "scoop, penetration and lift at " << v << " m/s";
      rows.push_back(run_extreme(nm.str(), cmd.str(), p, t, path_time(t) + tail, gp));
    }
    const double x_in = p.plan.toe_x + p.plan.depth;  // where the scoop's penetration ends
    std::ostringstream at;
    at << "X/L = " << fmt(p.plan.depth / L, 2);
    {
      // +1 m/s to the end of penetration, then -1 m/s at once: the loaded
      // bucket's velocity jumps by 2 m/s in one step.
      const double t1 = (x_in - p.plan.start_x) / 1.0;
      const BucketPose a{p.plan.start_x, p.plan.floor_y, 0}, b{x_in, p.plan.floor_y, 0};
      const Trajectory t({{0, a}, {t1, b}, {2 * t1, a}});
      rows.push_back(run_extreme("sudden reversal", "+1 m/s to " + at.str() + ", then -1 m/s within one step", p, t,
                                 2 * t1 + tail, gp));
    }
    // A command that places the tip inside the pile: from the start pose to
    // the end of penetration, 1.25 d above the floor (the bottom plate cuts
    // through the second row of discs), within 1 us: a jump of ~D in one step.
    const double d = 2.0 * r_min, tj = 0.005;
    const BucketPose a{p.plan.start_x, p.plan.floor_y, 0};
    auto jump_to = [&](const BucketPose& in) { return Trajectory({{0, a}, {tj, a}, {tj + 1e-6, in}, {10.0, in}}); };
    auto jump_time = [&](const BucketPose& in, double speed) {
      return tj + std::hypot(in.x - a.x, in.y - a.y) / speed + tail;
    };
    // On the floor: where the scoop's penetration ends, reached in 1 us.
    const BucketPose floor_in{x_in, p.plan.floor_y, 0};
    rows.push_back(run_extreme("jump to the end of penetration", "tip moved to " + at.str() + " on the floor in 1 us",
                               p, jump_to(floor_in), jump_time(floor_in, gp.max_bucket_speed), gp));
    // Up in the pack: the plate has to cut through the second row of discs.
    const BucketPose in{x_in, p.plan.floor_y + 1.25 * d, 0};
    const Trajectory jump = jump_to(in);
    const double t_jump = jump_time(in, gp.max_bucket_speed);
    rows.push_back(run_extreme("jump into the pack", "tip moved to " + at.str() + ", 1.25 d up, in 1 us", p, jump,
                               t_jump, gp));
    {
      GuardParams slow = gp;
      slow.max_bucket_speed = 0.2;
      rows.push_back(run_extreme("jump into the pack, limit 0.2 m/s",
                                 "the same jump with guard.max_bucket_speed = 0.2 m/s", p, jump,
                                 jump_time(in, slow.max_bucket_speed), slow));
      rows.push_back(run_extreme("jump into the pack, limit 0.2 m/s, sleep off",
                                 "the same, with sleep.enabled = false", p, jump, jump_time(in, slow.max_bucket_speed),
                                 slow, false));
    }
    {
      GuardParams off = gp;
      off.max_bucket_speed = 1e6;  // speed limit effectively off: the jump happens in one step
      rows.push_back(run_extreme("jump, speed limit off", "the same jump with guard.max_bucket_speed = 1e6 m/s", p,
                                 jump, t_jump, off));
    }
    std::ofstream csv(out_dir + "/extreme.csv");
    csv.precision(6);
    csv << "case,command,t_end,sim_time,steps,bucket_limited,recoveries,removed,nonfinite,max_overlap_ratio,"
           "peak_force_slice_N,peak_force_width_N,max_speed,final_dt,failed,message\n";
    md << "## Extreme bucket motion (paper pile, GuardedStepper with the default guard)\n\n"
       << "The scene as configured (sleep " << (p.model.sleep.enabled ? "on" : "off") << ", config/paper.yaml). "
       << "Guard: speed limit " << gp.max_bucket_speed << " m/s, " << gp.max_bucket_rate << " rad/s; overlap limit "
       << gp.max_overlap_ratio << " r; energy budget checked every " << gp.check_interval * 1e3 << " ms; recovery "
       << "halves dt for " << gp.retry_time * 1e3 << " ms, at most " << gp.max_retries << " in a row. Non-finite "
       << "counts every accepted step with a NaN/inf in the state or the bucket force.\n\n"
       << "| case | sim time [s] | steps | bucket-limited steps | recoveries | removed | non-finite | max overlap / r "
          "| peak force slice [N] | peak force x W/t [N] | max disc speed [m/s] | outcome |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const ExtremeRow& r : rows) {
      csv << '"' << r.name << "\",\"" << r.command << "\"," << r.t_end << ',' << r.sim_time << ',' << r.steps << ','
          << r.bucket_limited << ',' << r.recoveries << ',' << r.removed << ',' << r.nonfinite << ',' << r.max_overlap
          << ',' << r.peak_force << ',' << r.peak_force_width << ',' << r.max_speed << ',' << r.final_dt << ','
          << r.failed << ",\"" << r.message << "\"\n";
      md << "| " << r.name << " | " << fmt(r.sim_time, 4) << " | " << r.steps << " | " << r.bucket_limited << " | "
         << r.recoveries << " | " << r.removed << " | " << r.nonfinite << " | " << fmt(r.max_overlap) << " | "
         << fmt(r.peak_force) << " | " << fmt(r.peak_force_width) << " | " << fmt(r.max_speed) << " | "
         << (r.failed ? "stopped: " + r.message : r.recoveries ? "ran; last: " + r.message : "ran") << " |\n";
      std::cerr << "extreme " << r.name << ": limited " << r.bucket_limited << ", recoveries " << r.recoveries
                << ", nonfinite " << r.nonfinite << ", max overlap " << r.max_overlap << ", peak " << r.peak_force
                << (r.failed ? " FAILED: " + r.message : "") << "\n";
    }
    md << "\n";
  }

  // ---------------------------------------------------------------- jammed
  if (want("jammed")) {
    std::vector<JammedRow> rows;
    const int cols = quick ? 8 : 16, nrows = quick ? 5 : 10;
    const double run = quick ? 0.02 : 0.2;
    rows.push_back(run_jammed("overlap 20 % of the diameter (0.4 r)", cols, nrows, 0.2, run));
    rows.push_back(run_jammed("overlap 20 % of the radius (0.2 r)", cols, nrows, 0.1, run));
    std::ofstream csv(out_dir + "/jammed.csv");
    csv.precision(6);
    csv << "variant,discs,initial_overlap_ratio,raw_finite,raw_max_speed,raw_max_overlap,raw_escaped,relax_steps,"
           "relax_converged,relax_final_overlap,relax_max_displacement,relax_wall_s,run_finite,run_max_speed,"
           "run_max_overlap,run_recoveries,run_removed,run_failed\n";
    md << "## Jammed start (hexagonal lattice on the floor of an open box, paper material)\n\n"
       << "Released as listed = raw step() from the overlapping lattice for " << run << " s. Relaxed = "
       << "prepare_scene(), which calls relax_overlaps() (speed cap 0.05 m/s, quench, gravity and friction off), then "
       << run << " s through GuardedStepper with gravity.\n\n"
       << "| start | discs | overlap / r | as listed: max speed [m/s] | as listed: escaped | relax steps | "
          "relaxed overlap / r | max displacement [mm] | relaxed run: max speed [m/s] | max overlap / r | "
          "recoveries | non-finite |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const JammedRow& r : rows) {
      csv << '"' << r.variant << "\"," << r.discs << ',' << r.initial_overlap << ',' << r.raw_finite << ','
          << r.raw_max_speed << ',' << r.raw_max_overlap << ',' << r.raw_escaped << ',' << r.relax.steps << ','
          << r.relax.converged << ',' << r.relax.final_overlap << ',' << r.relax.max_displacement << ','
          << r.relax_seconds << ',' << r.run_finite << ',' << r.run_max_speed << ',' << r.run_max_overlap << ','
          << r.run_recoveries << ',' << r.run_removed << ',' << r.run_failed << '\n';
      md << "| " << r.variant << " | " << r.discs << " | " << fmt(r.initial_overlap) << " | "
         << (r.raw_finite ? fmt(r.raw_max_speed) : "NaN") << " | " << r.raw_escaped << " | " << r.relax.steps << " | "
         << fmt(r.relax.final_overlap) << " | " << fmt(r.relax.max_displacement * 1e3) << " | "
         << fmt(r.run_max_speed) << " | " << fmt(r.run_max_overlap) << " | " << r.run_recoveries << " | "
         << (r.run_finite ? "0" : "yes") << " |\n";
      std::cerr << "jammed " << r.variant << ": raw max speed " << r.raw_max_speed << " escaped " << r.raw_escaped
                << "; relaxed in " << r.relax.steps << " steps to " << r.relax.final_overlap << ", run max speed "
                << r.run_max_speed << "\n";
    }
    md << "\n";
  }

  const std::string commit = shell("git -C " LOADER_DEM_SOURCE_DIR " rev-parse --short HEAD 2>/dev/null");
  const std::string dirty = shell("git -C " LOADER_DEM_SOURCE_DIR " status --porcelain -- src include bench/stress 2>/dev/null | head -1");
  const std::string cpu = shell("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2");
  const std::string cores = shell("nproc");
  const std::string load = shell("cut -d' ' -f1-3 /proc/loadavg");
  const std::string date = shell("date -u +%Y-%m-%dT%H:%MZ");
  std::ofstream out(out_dir + "/results.md");
  out << "# loader_dem stress suite (" << (quick ? "quick" : "full") << ")\n\n"
      << "- command: `" << cmdline << "`\n- commit: " << commit << (dirty.empty() ? "" : " (with local changes)")
      << "\n- date: " << date << "\n- cpu:" << cpu << " (" << cores << " cores, shared; load average at the end "
      << load << ")\n- wall time: " << fmt(seconds_since(t_all)) << " s\n\n"
      << md.str();
  std::cout << "wrote " << out_dir << "/results.md and CSVs (" << seconds_since(t_all) << " s)\n";
  return 0;
}
