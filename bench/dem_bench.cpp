// dem_bench: run time against error for the paper scene, the stage profile
// and the scaling table. A program that measures; nothing here asserts.
//
//   dem_bench [--quick | --smoke] [--scene FILE] [--seeds N] [--out DIR]
//             [--only TEXT,TEXT,...] [--timing-only] [--rounds N] [--sizes N,N,... | --sizes none]
//             [--previous RESULTS.csv --previous-note TEXT]
//   dem_bench --jitter [--out DIR]
//
// --only keeps the reference and the settings whose name contains one of the
// TEXTs; --timing-only drops the reference too (no errors: for settings whose
// physics is known to equal a measured one's, such as a skin); --rounds times every setting but the reference N times, interleaved
// (round after round over all settings), and keeps each seed's fastest;
// --sizes replaces the scaling table's pile sizes (none: the scaling table
// and scaling.csv are left as they are). --previous lists the settings of an
// earlier run's results.csv that this run did not measure, in a table of
// their own (TEXT says which run; its times are not comparable). --jitter measures only
// the resting pile's speed jitter against dt (DIR/jitter.md): the settled
// paper pile left alone, sleep off, for 0.2 s; per disc the largest of its
// speed and its surface spin speed |omega| r over the last 0.1 s, by height
// band (what the fast profile's sleep threshold is derived against,
// docs/stability.md).
//
// Settings marked guarded step through GuardedStepper with their scene's
// guard parameters (as dem_run does) and count its recoveries; the others
// call step() alone.
//
// Error of a setting (see bench/README.md): the mean horizontal and vertical
// force on the bucket in bins (X/L, 0.1 wide, during penetration; lift
// height, 0.1 L wide, during lifting), averaged over the seeds. The RMS over
// bins of (setting mean - reference mean), divided by the RMS over bins of
// the reference's seed-to-seed standard deviation. The reference runs at
// dt = 1e-6 s with nothing skipped.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench_util.h"
#include "loader_dem/guard.h"
#include "loader_dem/scene_file.h"
#include "stages.h"

using namespace loader_dem;

namespace {

struct Setting {
  std::string name;                 // short label
  std::string knob;                 // which knob it varies
  std::vector<std::string> sets;    // scene overrides (model knobs only)
  std::string scene;                // scene file for the model knobs; empty = the bench's scene
  bool guarded = false;             // step through GuardedStepper
};

// CPU time of this thread [s]: less disturbed than wall time by other jobs
// on a shared machine.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Bins {
  // bin -> (sum fx, sum fy, samples)
  std::map<int, std::array<double, 3>> pen, lift;
  void add(std::map<int, std::array<double, 3>>& m, int b, double fx, double fy) {
    auto& v = m[b];
    v[0] += fx; v[1] += fy; v[2] += 1;
  }
};

struct RunResult {
  double wall = 0;        // stepping wall time [s]
  double cpu = 0;         // stepping CPU time of the thread [s]
  int64_t recoveries = -1;  // guard rollbacks; -1 = not guarded
  int64_t steps = 0;
  double sim = 0;         // [s]
  double mean_awake = 0;
  bool stable = true;
  double max_overlap = 0; // largest overlap / radius seen [-]
  Bins bins;
  std::array<double, kStageCount> stages{};
};

// Runs `traj` on a copy of `start` with `model`; bins width-scaled forces.
RunResult run_one(const Model& model, const State& start, const PreparedScene& prep, bool profile) {
  RunResult out;
  State st = start;
  st.anchor_x.clear();  // lists rebuild for this model's skin
  st.anchor_y.clear();
  Scratch sc;
  sc.profile = profile;
  const double dt = model.dt;
  const double L = model.bucket.bottom_length();
  const double scale = width_scale(model);
  const double t_pen = penetration_end_time(prep.plan);
  const int64_t steps = int64_t(std::llround(prep.duration / dt));
  double awake = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_seconds();
  for (int64_t k = 0; k < steps; ++k) {
    const StepReport r = step(model, st, sc, prep.trajectory.pose_at(st.time + dt));
    awake += r.awake;
    out.max_overlap = std::max(out.max_overlap, r.max_overlap_ratio);
    if (!std::isfinite(r.fx) || !std::isfinite(r.fy) || r.max_overlap_ratio > 0.5) {
      out.stable = false;
      break;
    }
    const double fx = r.fx * scale, fy = r.fy * scale;
    if (st.time <= t_pen) {
      out.bins.add(out.bins.pen, int(std::floor(penetration(prep, st.bucket) / L / 0.1)), fx, fy);
    } else {
      const double h = st.bucket.y - prep.plan.floor_y;
      out.bins.add(out.bins.lift, int(std::floor(h / L / 0.1)), fx, fy);
    }
  }
  out.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.cpu = cpu_seconds() - c0;
  out.steps = st.step;
  out.sim = st.time;
  out.mean_awake = st.step ? awake / st.step : 0;
  out.stages = sc.stage_seconds;
  return out;
}

// The same run through GuardedStepper with `guard` (what dem_run does).
RunResult run_guarded(const Model& model, const GuardParams& guard, const State& start, const PreparedScene& prep) {
  RunResult out;
  State st = start;
  st.anchor_x.clear();
  st.anchor_y.clear();
  GuardedStepper g(model, guard);
  const double L = model.bucket.bottom_length();
  const double scale = width_scale(model);
  const double t_pen = penetration_end_time(prep.plan);
  double awake = 0;
  int64_t released = 0;
  auto on_step = [&](const StepRecord& rec) {
    ++released;
    awake += rec.report.awake;
    out.max_overlap = std::max(out.max_overlap, rec.report.max_overlap_ratio);
    const double fx = rec.report.fx * scale, fy = rec.report.fy * scale;
    if (rec.time <= t_pen) {
      out.bins.add(out.bins.pen, int(std::floor(penetration(prep, rec.bucket) / L / 0.1)), fx, fy);
    } else {
      const double h = rec.bucket.y - prep.plan.floor_y;
      out.bins.add(out.bins.lift, int(std::floor(h / L / 0.1)), fx, fy);
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_seconds();
  out.stable = g.advance(st, prep.duration, [&](double t) { return prep.trajectory.pose_at(t); }, on_step);
  out.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.cpu = cpu_seconds() - c0;
  out.steps = released;
  out.sim = st.time;
  out.mean_awake = released ? awake / released : 0;
  out.recoveries = g.status().recoveries;
  return out;
}

// Per-bin means of one run: key (phase, bin) -> (fx, fy).
using BinMeans = std::map<std::pair<int, int>, std::array<double, 2>>;
BinMeans bin_means(const Bins& b) {
  BinMeans m;
  for (const auto& [k, v] : b.pen) m[{0, k}] = {v[0] / v[2], v[1] / v[2]};
  for (const auto& [k, v] : b.lift) m[{1, k}] = {v[0] / v[2], v[1] / v[2]};
  return m;
}

struct Ensemble {
  std::vector<BinMeans> runs;
  // Bins every run has (seeds differ slightly in D).
  std::vector<std::pair<int, int>> common() const {
    std::vector<std::pair<int, int>> keys;
    if (runs.empty()) return keys;
    for (const auto& [k, v] : runs[0]) {
      bool all = true;
      for (const auto& r : runs) all = all && r.count(k);
      if (all) keys.push_back(k);
    }
    return keys;
  }
  double mean(const std::pair<int, int>& k, int c) const {
    double s = 0;
    for (const auto& r : runs) s += r.at(k)[c];
    return s / runs.size();
  }
  double stdev(const std::pair<int, int>& k, int c) const {
    const double m = mean(k, c);
    double s = 0;
    for (const auto& r : runs) s += (r.at(k)[c] - m) * (r.at(k)[c] - m);
    return runs.size() > 1 ? std::sqrt(s / (runs.size() - 1)) : 0.0;
  }
};

// Error of `e` against reference `ref` for component c (0 fx, 1 fy).
double error_vs(const Ensemble& e, const Ensemble& ref, int c) {
  std::vector<std::pair<int, int>> keys;
  for (const auto& k : ref.common()) {
    bool all = !e.runs.empty();
    for (const auto& r : e.runs) all = all && r.count(k);
    if (all) keys.push_back(k);
  }
  if (keys.empty()) return NAN;
  double d2 = 0, s2 = 0;
  for (const auto& k : keys) {
    const double d = e.mean(k, c) - ref.mean(k, c);
    const double s = ref.stdev(k, c);
    d2 += d * d;
    s2 += s * s;
  }
  return std::sqrt(d2 / keys.size()) / std::sqrt(s2 / keys.size());
}

using bench::shell;

// --jitter: see the header.
int rest_jitter(const std::string& out_dir, const std::string& cmdline) {
  const std::vector<double> dts = {1e-5, 1.5e-5, 2e-5, 2.5e-5};
  constexpr int kBands = 5;
  std::ostringstream md;
  md.precision(3);
  PreparedScene p = prepare_scene(load_scene_file(LOADER_DEM_SOURCE_DIR "/config/paper.yaml",
                                                  {"pile.seed=1", "output.particle_rate=0", "motion.plan=none"}));
  double top = 0;
  for (int i = 0; i < p.state.size(); ++i) top = std::max(top, p.state.y[i] + p.state.radius[i]);
  const double floor = p.plan.floor_y, height = top - floor;
  md << "| dt [s] | median [m/s] | 90 % | max |";
  for (int b = 0; b < kBands; ++b) md << " band " << b + 1 << " max [m/s] |";
  md << "\n|---|---|---|---|";
  for (int b = 0; b < kBands; ++b) md << "---|";
  md << "\n";
  for (double dt : dts) {
    Model m = p.model;
    m.dt = dt;
    m.sleep.enabled = false;
    State st = p.state;
    Scratch sc;
    const int n = st.size();
    std::vector<double> top_speed(n, 0.0);
    while (st.time < 0.2) {
      step(m, st, sc, st.bucket);
      if (st.time < 0.1) continue;
      for (int i = 0; i < n; ++i)
        top_speed[i] = std::max({top_speed[i], std::hypot(st.vx[i], st.vy[i]), std::abs(st.omega[i]) * st.radius[i]});
    }
    std::vector<double> sorted = top_speed;
    std::sort(sorted.begin(), sorted.end());
    md << "| " << dt << " | " << sorted[n / 2] << " | " << sorted[n * 9 / 10] << " | " << sorted[n - 1] << " |";
    for (int b = 0; b < kBands; ++b) {
      double v = 0;
      for (int i = 0; i < n; ++i)
        if (std::min(kBands - 1, int((p.state.y[i] - floor) / height * kBands)) == b) v = std::max(v, top_speed[i]);
      md << " " << v << " |";
    }
    md << "\n";
    std::cerr << "jitter dt " << dt << ": median " << sorted[n / 2] << " max " << sorted[n - 1] << " m/s\n";
  }
  if (!loader_dem::bench::out_dir_ready(out_dir, "dem_bench")) return 2;
  std::ofstream f(out_dir + "/jitter.md");
  f << "# Speed jitter of the resting paper pile against dt\n\n"
    << "- command: `" << cmdline << "`\n"
    << "- commit: " << shell("git -C " LOADER_DEM_SOURCE_DIR " rev-parse --short HEAD 2>/dev/null")
    << "\n- date: " << shell("date -u +%Y-%m-%dT%H:%MZ") << "\n\n"
    << "The settled paper pile (seed 1, " << p.state.size() << " discs, " << height
    << " m high) left alone, sleep off, 0.2 s at each dt; per disc the largest of |v| and |omega| r over the "
       "last 0.1 s. Bands: fifths of the pile's height from the floor (band 1 at the bottom, carrying the most "
       "weight). docs/stability.md, \"The fast profile\", compares it with mu g n dt / beta.\n\n"
    << md.str();
  std::cout << "wrote " << out_dir << "/jitter.md\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path = LOADER_DEM_SOURCE_DIR "/config/paper.yaml";
  std::string out_dir = LOADER_DEM_SOURCE_DIR "/bench/results";
  std::string mode = "full";
  int seeds = 5, rounds = 1;
  bool timing_only = false;
  std::string only, sizes_arg, previous, previous_note;
  std::string cmdline = "dem_bench";
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    const bool has_value = k + 1 < argc;
    cmdline += " " + a;
    if (a == "--jitter") {
      std::string line = "dem_bench --jitter";
      for (int j = k + 1; j + 1 < argc; ++j)
        if (std::string(argv[j]) == "--out") {
          out_dir = argv[j + 1];
          line += " --out " + out_dir;
        }
      return rest_jitter(out_dir, line);
    }
    if (a == "--timing-only") {
      timing_only = true;
    } else if (a == "--quick" || a == "--smoke") {
      mode = a.substr(2);
    } else if ((a == "--scene" || a == "--out" || a == "--seeds" || a == "--only" || a == "--sizes" ||
                a == "--rounds" || a == "--previous" || a == "--previous-note") &&
               has_value) {
      const std::string v = argv[++k];
      cmdline += " " + v;
      if (a == "--only") only = v;
      if (a == "--sizes") sizes_arg = v;
      if (a == "--scene") scene_path = v;
      if (a == "--out") out_dir = v;
      if (a == "--seeds") seeds = std::max(2, std::atoi(v.c_str()));
      if (a == "--rounds") rounds = std::max(1, std::atoi(v.c_str()));
      if (a == "--previous") previous = v;
      if (a == "--previous-note") previous_note = v;
    } else {
      std::cerr << "usage: dem_bench [--quick|--smoke] [--scene FILE] [--seeds N] [--out DIR] "
                   "[--only TEXT,TEXT,...] [--timing-only] [--rounds N] [--sizes N,N,...|none] "
                   "[--previous RESULTS.csv --previous-note TEXT]\n"
                   "       dem_bench --jitter [--out DIR]\n";
      return 2;
    }
  }
  if (!loader_dem::bench::out_dir_ready(out_dir, "dem_bench")) return 2;
  const bool smoke = mode == "smoke", quick = mode == "quick";
  if (smoke) seeds = 2;
  if (quick) seeds = std::min(seeds, 3);

  // The scene for every setting; smaller piles for the quick and smoke modes.
  std::vector<std::string> base;
  if (smoke) base = {"pile.count=40", "bucket.shape=[[0,0],[-0.04,0],[-0.04,0.03]]", "pile.settle_time=0.2"};
  if (quick) base = {"pile.count=120", "bucket.shape=[[0,0],[-0.06,0],[-0.06,0.05]]"};

  const std::string ref_dt = smoke ? "5e-6" : quick ? "2.5e-6" : "1e-6";
  const std::string fast_scene = LOADER_DEM_SOURCE_DIR "/config/fast.yaml";
  std::vector<Setting> settings = {
      {"reference dt=" + ref_dt, "reference", {"time.dt=" + ref_dt, "time.allow_unsafe_dt=true", "sleep.enabled=false"}},
      {"dt=5e-6", "dt", {"time.dt=5e-6", "sleep.enabled=false"}},
      {"dt=1e-5 (paper)", "dt", {"time.dt=1e-5", "sleep.enabled=false"}},
      {"dt=2e-5", "dt", {"time.dt=2e-5", "time.allow_unsafe_dt=true", "sleep.enabled=false"}},
      {"dt=3e-5", "dt", {"time.dt=3e-5", "time.allow_unsafe_dt=true", "sleep.enabled=false"}},
      {"dt=4e-5", "dt", {"time.dt=4e-5", "time.allow_unsafe_dt=true", "sleep.enabled=false"}},
      {"dt=1e-5 skin=0.5mm", "skin", {"time.dt=1e-5", "neighbour.skin=0.0005", "sleep.enabled=false"}},
      {"dt=1e-5 skin=4mm", "skin", {"time.dt=1e-5", "neighbour.skin=0.004", "sleep.enabled=false"}},
      {"dt=1e-5 rebuild every 1000", "rebuild policy", {"time.dt=1e-5", "neighbour.rebuild_every=1000", "sleep.enabled=false"}},
      {"dt=1e-5 rebuild every 100", "rebuild policy", {"time.dt=1e-5", "neighbour.rebuild_every=100", "sleep.enabled=false"}},
      {"dt=1e-5 sleep rebuild every 1000", "rebuild policy", {"time.dt=1e-5", "sleep.enabled=true", "neighbour.rebuild_every=1000"}},
      {"dt=1e-5 sleep v<2mm/s (default)", "sleep", {"time.dt=1e-5", "sleep.enabled=true"}},
      {"dt=1e-5 sleep v<3mm/s", "sleep", {"time.dt=1e-5", "sleep.enabled=true", "sleep.speed=3e-3"}},
      {"dt=1e-5 sleep v<5mm/s", "sleep", {"time.dt=1e-5", "sleep.enabled=true", "sleep.speed=5e-3"}},
      {"dt=1e-5 sleep v<10mm/s", "sleep", {"time.dt=1e-5", "sleep.enabled=true", "sleep.speed=1e-2"}},
      {"dt=1e-5 sleep v<0.5mm/s", "sleep", {"time.dt=1e-5", "sleep.enabled=true", "sleep.speed=5e-4"}},
      {"dt=1e-5 sleep wake_force=0", "sleep", {"time.dt=1e-5", "sleep.enabled=true", "sleep.wake_force=0"}},
      {"dt=1e-5 sleep zone=1cm", "active zone", {"time.dt=1e-5", "sleep.enabled=true", "sleep.bucket_margin=0.01"}},
      {"dt=1e-5 sleep zone=6cm", "active zone", {"time.dt=1e-5", "sleep.enabled=true", "sleep.bucket_margin=0.06"}},
      {"dt=2e-5 sleep", "combined", {"time.dt=2e-5", "time.allow_unsafe_dt=true", "sleep.enabled=true"}},
      {"dt=2e-5 sleep v<5mm/s", "combined", {"time.dt=2e-5", "time.allow_unsafe_dt=true", "sleep.enabled=true", "sleep.speed=5e-3"}},
      {"dt=3e-5 sleep", "combined", {"time.dt=3e-5", "time.allow_unsafe_dt=true", "sleep.enabled=true"}},
      // numerics.profile fast (config/fast.yaml): its own dt, guard and sleep
      // threshold, through the guard as dem_run runs it.
      {"fast profile (config/fast.yaml)", "fast profile", {}, fast_scene, true},
      {"fast profile sleep off", "fast profile", {"sleep.enabled=false"}, fast_scene, true},
      {"fast profile sleep v<2mm/s", "fast profile", {"sleep.speed=2e-3"}, fast_scene, true},
      // The threshold at the jitter of half the pile's depth instead of its full depth.
      {"fast profile sleep v<5.5mm/s (half depth)", "fast profile", {"sleep.speed=5.49e-3"}, fast_scene, true},
      {"fast profile sleep v<8mm/s", "fast profile", {"sleep.speed=8e-3"}, fast_scene, true},
      {"fast profile sleep v<10mm/s", "fast profile", {"sleep.speed=1e-2"}, fast_scene, true},
      {"fast profile sleep v<11mm/s (full depth)", "fast profile", {"sleep.speed=1.1e-2"}, fast_scene, true},
      {"fast profile sleep v<15mm/s", "fast profile", {"sleep.speed=1.5e-2"}, fast_scene, true},
      // The other knobs, each from the full-depth threshold.
      {"fast profile dt=0.9 x critical v<11mm/s", "fast profile",
       {"time.dt=2.24e-5", "time.allow_unsafe_dt=true", "sleep.speed=1.1e-2"}, fast_scene, true},
      {"fast profile sleep.time=0.02 v<11mm/s", "fast profile", {"sleep.time=0.02", "sleep.speed=1.1e-2"}, fast_scene, true},
      {"fast profile margin=2cm v<11mm/s", "fast profile", {"sleep.bucket_margin=0.02", "sleep.speed=1.1e-2"}, fast_scene, true},
      {"fast profile skin=4mm", "fast profile", {"neighbour.skin=0.004"}, fast_scene, true},
      {"fast profile unguarded", "fast profile", {}, fast_scene, false},
      {"dt=1e-5 sleep (default) guarded", "fast profile", {"time.dt=1e-5", "sleep.enabled=true"}, "", true},
  };
  if (smoke) settings.resize(3);
  if (timing_only)
    settings.erase(std::remove_if(settings.begin(), settings.end(),
                                  [](const Setting& x) { return x.knob == "reference"; }),
                   settings.end());
  if (!only.empty()) {
    std::vector<std::string> wanted;
    std::stringstream list(only);
    for (std::string item; std::getline(list, item, ',');)
      if (!item.empty()) wanted.push_back(item);
    settings.erase(std::remove_if(settings.begin(), settings.end(),
                                  [&](const Setting& x) {
                                    if (x.knob == "reference") return false;
                                    for (const auto& w : wanted)
                                      if (x.name.find(w) != std::string::npos) return false;
                                    return true;
                                  }),
                   settings.end());
  }

  const std::string load_start = shell("cut -d' ' -f1-3 /proc/loadavg");
  // One settled pile per seed, shared by every setting.
  std::vector<PreparedScene> piles;
  for (int s = 1; s <= seeds; ++s) {
    std::vector<std::string> o = base;
    o.push_back("pile.seed=" + std::to_string(s));
    o.push_back("output.particle_rate=0");
    piles.push_back(prepare_scene(load_scene_file(scene_path, o)));
    std::cerr << "seed " << s << ": " << piles.back().state.size() << " discs, slope "
              << piles.back().pile.slope_deg << " deg, D/L "
              << piles.back().plan.depth / piles.back().model.bucket.bottom_length() << "\n";
  }

  struct Row {
    Setting set;
    double us_per_step = 0, rtf = 0, err_fx = 0, err_fy = 0, awake = 0, wall = 0, max_overlap = 0;
    double cpu_us_per_step = 0, cpu_rtf = 0;
    double dt = 0, sleep_speed = 0;
    bool stable = true;
    int64_t recoveries = -1;  // -1: not guarded
    std::array<double, kStageCount> stages{};
    // Per seed, the fastest round's wall and CPU time [s].
    std::vector<double> wall_s, cpu_s;
    double sim = 0;
    int64_t steps = 0;
  };
  std::vector<Row> rows;
  for (const Setting& set : settings) rows.push_back(Row{set});
  Ensemble ref;
  // Round 0 runs every setting (and gives the errors, which do not depend
  // on the round); later rounds only time, all settings in turn, so a
  // change of load hits every setting alike.
  for (int round = 0; round < rounds; ++round) {
    for (Row& row : rows) {
      const Setting& set = row.set;
      if (round > 0 && set.knob == "reference") continue;  // long: timed once
      Ensemble e;
      for (std::size_t k = 0; k < piles.size(); ++k) {
        const PreparedScene& p = piles[k];
        std::vector<std::string> o = base;
        o.insert(o.end(), set.sets.begin(), set.sets.end());
        Scene sc = load_scene_file(set.scene.empty() ? scene_path : set.scene, o);
        Model m = p.model;  // walls as built for this pile
        m.dt = sc.model.dt;
        m.profile = sc.model.profile;
        m.neighbour = sc.model.neighbour;
        m.sleep = sc.model.sleep;
        row.dt = m.dt;
        row.sleep_speed = m.sleep.enabled ? m.sleep.speed : 0.0;
        const RunResult r = set.guarded ? run_guarded(m, sc.guard, p.state, p) : run_one(m, p.state, p, false);
        if (round == 0) {
          row.wall_s.push_back(r.wall);
          row.cpu_s.push_back(r.cpu);
          row.sim += r.sim;
          row.steps += r.steps;
          row.awake += r.mean_awake / piles.size();
          row.stable = row.stable && r.stable;
          row.max_overlap = std::max(row.max_overlap, r.max_overlap);
          if (r.recoveries >= 0) row.recoveries = std::max<int64_t>(0, row.recoveries) + r.recoveries;
          e.runs.push_back(bin_means(r.bins));
          // The stage profile of the default comes from one more, untimed run
          // (its clock reads would otherwise be in the timing).
          if (set.knob == "sleep" && set.sets.size() == 2 && k == 0)
            row.stages = run_one(m, p.state, p, true).stages;
        } else {
          row.wall_s[k] = std::min(row.wall_s[k], r.wall);
          row.cpu_s[k] = std::min(row.cpu_s[k], r.cpu);
        }
      }
      if (round == 0) {
        if (set.knob == "reference") ref = e;
        row.err_fx = row.stable ? error_vs(e, ref, 0) : NAN;
        row.err_fy = row.stable ? error_vs(e, ref, 1) : NAN;
      }
      double wall = 0, cpu = 0;
      for (double w : row.wall_s) wall += w;
      for (double c : row.cpu_s) cpu += c;
      row.wall = wall / piles.size();
      row.us_per_step = 1e6 * wall / std::max<int64_t>(1, row.steps);
      row.cpu_us_per_step = 1e6 * cpu / std::max<int64_t>(1, row.steps);
      row.rtf = row.sim / wall;
      row.cpu_rtf = row.sim / cpu;
      std::cerr << "round " << round + 1 << "/" << rounds << " " << set.name << ": " << row.us_per_step
                << " us/step (CPU " << row.cpu_us_per_step << "), RTF " << row.rtf << ", error fx " << row.err_fx
                << " fy " << row.err_fy << (row.stable ? "" : " UNSTABLE") << "\n";
    }
  }

  // Scaling: time per step on settled hex piles, for 1 and 2 threads from
  // the same start; the state hashes must agree.
  struct Scale { int n, threads; double us_per_step, psps, contacts_per_disc; bool same_hash; };
  std::vector<Scale> scaling;
  std::vector<int> sizes = smoke ? std::vector<int>{500} : quick ? std::vector<int>{3000, 30000}
                                                                 : std::vector<int>{3000, 30000, 100000};
  if (!sizes_arg.empty()) {
    sizes.clear();
    std::stringstream list(sizes_arg);
    for (std::string item; std::getline(list, item, ',');)
      if (item != "none") sizes.push_back(std::max(1, std::atoi(item.c_str())));
  }
  for (int n : sizes) {
    // A hex lattice of equal discs settled under gravity for 0.02 s, so each
    // disc rests on its neighbours as in a pile at rest (threads do not
    // change the result, so two build it).
    Scene sc = load_scene_file(scene_path, {"pile.count=" + std::to_string(n), "pile.size_spread=0",
                                            "pile.settle_time=" + std::string(smoke ? "0.002" : "0.02"),
                                            "bucket.enabled=false", "motion.plan=none", "sleep.enabled=false",
                                            "output.particle_rate=0", "domain.x_max=100", "domain.y_max=100",
                                            "parallel.threads=2"});
    PreparedScene p = prepare_scene(sc);
    const int timed = smoke ? 50 : (n > 50000 ? 300 : 1000);
    uint64_t hash1 = 0;
    for (int threads : {1, 2}) {
      Model m = p.model;
      m.parallel.threads = threads;
      m.parallel.min_contacts = smoke ? 0 : m.parallel.min_contacts;
      State st = p.state;
      Scratch s;
      for (int k = 0; k < 20; ++k) step(m, st, s, st.bucket);  // lists and pool, untimed
      int64_t contacts = 0;
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < timed; ++k) contacts += step(m, st, s, st.bucket).contacts;
      const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (threads == 1) hash1 = st.hash();
      scaling.push_back({st.size(), threads, 1e6 * w / timed, double(st.size()) * timed / w,
                         double(contacts) / timed / st.size(), st.hash() == hash1});
      std::cerr << "scaling " << st.size() << " x" << threads << ": " << scaling.back().us_per_step
                << " us/step, hash " << (scaling.back().same_hash ? "equal" : "DIFFERENT") << "\n";
    }
  }

  // Outputs.
  if (!loader_dem::bench::out_dir_ready(out_dir, "dem_bench")) return 2;
  const std::string commit = shell("git -C " LOADER_DEM_SOURCE_DIR " rev-parse --short HEAD 2>/dev/null");
  const std::string cpu = shell("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2");
  const std::string load = shell("cut -d' ' -f1-3 /proc/loadavg");
  const std::string date = shell("date -u +%Y-%m-%dT%H:%MZ");
  {
    std::ofstream csv(out_dir + "/results.csv");
    csv << "setting,knob,dt,stable,us_per_step,real_time_factor,error_fx,error_fy,mean_awake,max_overlap_ratio,"
           "cpu_us_per_step,cpu_real_time_factor,sleep_speed,guard_recoveries\n";
    for (const Row& r : rows)
      csv << '"' << r.set.name << "\"," << r.set.knob << ',' << r.dt << ',' << (r.stable ? 1 : 0) << ','
          << r.us_per_step << ',' << r.rtf << ',' << r.err_fx << ',' << r.err_fy << ',' << r.awake << ','
          << r.max_overlap << ',' << r.cpu_us_per_step << ',' << r.cpu_rtf << ',' << r.sleep_speed << ','
          << r.recoveries << '\n';
  }
  if (!scaling.empty()) {
    std::ofstream csv(out_dir + "/scaling.csv");
    csv << "particles,threads,us_per_step,particle_steps_per_s,contacts_per_disc,hash_equals_1_thread\n";
    for (const Scale& s : scaling)
      csv << s.n << ',' << s.threads << ',' << s.us_per_step << ',' << s.psps << ',' << s.contacts_per_disc << ','
          << s.same_hash << '\n';
  }
  std::ofstream md(out_dir + "/results.md");
  md.precision(3);
  md << "# loader_dem benchmark (" << mode << ")\n\n"
     << "- command: `" << cmdline << "`\n- commit: " << commit << "\n- date: " << date << "\n- cpu:" << cpu
     << "\n- load average at the start: " << load_start << "; at the end: " << load << "\n- seeds: " << seeds
     << "; timing rounds: " << rounds << " (each seed's fastest round; the reference once)"
     << "; scene: " << scene_path.substr(scene_path.rfind('/') + 1);
  for (const auto& b : base) md << " `" << b << "`";
  md << "\n\nError = RMS over force bins of (ensemble mean - reference mean) / RMS of the reference's "
        "seed-to-seed standard deviation. With " << seeds << " seeds, an exact setting still shows about "
     << std::sqrt(2.0 / seeds) << " from sampling alone.\n\n"
     << "A setting is on the front when no other stable setting has both a higher real-time factor (from CPU "
        "time) and a smaller max(error fx, error fy). us/step and the real-time factors are wall and CPU time of "
        "the stepping loop, one thread. Guard recoveries: rollbacks of GuardedStepper for the guarded settings "
        "(- = step() alone).\n\n"
     << "| setting | knob | dt [s] | sleep below [m/s] | us/step | CPU us/step | real-time factor | CPU real-time "
        "factor | error fx | error fy | mean awake | max overlap/r | guard recoveries | stable | on the front |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto worst_error = [](const Row& r) { return std::max(r.err_fx, r.err_fy); };
  auto on_front = [&](const Row& r) {
    if (!r.stable || !std::isfinite(worst_error(r))) return false;
    for (const Row& o : rows)
      if (&o != &r && o.stable && std::isfinite(worst_error(o)) && o.cpu_rtf > r.cpu_rtf &&
          worst_error(o) < worst_error(r))
        return false;
    return true;
  };
  for (const Row& r : rows)
    md << "| " << r.set.name << " | " << r.set.knob << " | " << r.dt << " | "
       << (r.sleep_speed > 0 ? std::to_string(r.sleep_speed).substr(0, 7) : std::string("off")) << " | "
       << r.us_per_step << " | " << r.cpu_us_per_step << " | " << r.rtf << " | " << r.cpu_rtf << " | " << r.err_fx
       << " | " << r.err_fy << " | " << r.awake << " | " << r.max_overlap << " | "
       << (r.recoveries < 0 ? std::string("-") : std::to_string(r.recoveries)) << " | " << (r.stable ? "yes" : "NO")
       << " | " << (on_front(r) ? "yes" : "") << " |\n";
  for (const Row& r : rows) {
    double tot = 0;
    for (double v : r.stages) tot += v;
    if (tot <= 0) continue;
    md << "\n## Stage profile: " << r.set.name << "\n\n| stage | share |\n|---|---|\n";
    for (int k = 0; k < kStageCount; ++k) md << "| " << stage_name(k) << " | " << 100 * r.stages[k] / tot << " % |\n";
  }
  if (!previous.empty()) {
    // The earlier run's rows this run did not measure, as that run wrote them.
    std::ifstream in(previous);
    std::string line, header;
    std::getline(in, header);
    md << "\n## Settings not measured in this run: " << previous_note << "\n\n"
       << "Copied from that run's results.csv; its times come from another load and commit, so compare them "
          "with each other only. Its errors are against its own reference run.\n\n| ";
    for (char c : header) md << (c == ',' ? std::string(" | ") : std::string(1, c));
    md << " |\n|";
    for (char c : header + ",")
      if (c == ',') md << "---|";
    md << "\n";
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      const std::string name = line[0] == '"' ? line.substr(1, line.find('"', 1) - 1) : line.substr(0, line.find(','));
      bool measured = false;
      for (const Row& r : rows) measured = measured || r.set.name == name;
      if (measured) continue;
      std::string cells;
      bool quoted = false;
      for (char c : line) {
        if (c == '"') quoted = !quoted;
        else if (c == ',' && !quoted) cells += " | ";
        else cells += c;
      }
      md << "| " << cells << " |\n";
    }
  }
  if (scaling.empty()) {
    md << "\n## Scaling\n\nNot run this time (`--sizes none`): scaling.csv is from the last run that ran it.\n";
    std::cout << "wrote " << out_dir << "/results.md, results.csv\n";
    return 0;
  }
  md << "\n## Scaling (hex piles of equal discs settled 0.02 s under gravity, paper material, no bucket, nothing skipped)\n\n"
     << "| particles | threads | us/step | particle-steps/s | contacts per disc | state hash = 1 thread |\n"
     << "|---|---|---|---|---|---|\n";
  for (const Scale& s : scaling)
    md << "| " << s.n << " | " << s.threads << " | " << s.us_per_step << " | " << s.psps << " | "
       << s.contacts_per_disc << " | " << (s.same_hash ? "yes" : "NO") << " |\n";
  std::cout << "wrote " << out_dir << "/results.md, results.csv, scaling.csv\n";
  return 0;
}
