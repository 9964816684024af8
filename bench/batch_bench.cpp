// batch_bench [--quick] [--out DIR] [--rounds N] [--ks K,K,...] [--profiles default,fast]
//             [--share on,off,tol] [--share-tolerance M] [--threads 1,2] [--grids paper,tree]
//             [--no-reference]
// Batch prediction throughput (predict_batch, include/loader_dem/predict.h)
// and each candidate's error against its own dt = 1e-6 s reference. The
// paper pile is settled once (default profile); every row forks it. The
// candidates are the paper's scoop over depth D x lift angle: K = 16 is
// D {40, 50, 60, 70} mm x {60, 70, 80, 90} deg, K = 32 adds D {35, 45, 55,
// 65} mm, K < 16 is the first K of the 16 (D-major: the 4 angles of one D
// share its penetration). Rows: each profile (default = paper.yaml; fast =
// --set numerics.profile=fast, stepped from the same settled pile), prefix
// sharing on and off, K = 1, 2, 4, 8, 16, 32, threads 1 and 2, interleaved
// in rounds (3 for K <= 4 and 1 for K >= 8, or --rounds N for all), the
// fastest round kept. References: the first 16 candidates once (dt 1e-6 s,
// sleep off, 2 threads); the error columns average over the candidates of a
// row that have one. Writes DIR/batch.md and DIR/batch.csv. bench/README.md
// defines the error. --no-reference skips the references and the seed
// spread (no error columns), for a throughput-only run. --grids tree adds
// rows whose plans pass through every shallower depth's penetration end (a
// planner's candidate tree: the depths share their penetration too).
// --share tol adds rows sharing while the plans agree within
// --share-tolerance (default 1e-9 m; PredictOptions::share_tolerance), with
// their own error columns: their results are not the bitwise rows'.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench_util.h"
#include "loader_dem/predict.h"
#include "loader_dem/scene_file.h"

namespace {

namespace ld = loader_dem;

// Width-scaled (fx, fy) means per bin: (phase 0 = penetration by X/L, 1 =
// lift by height / L; bins 0.1 wide), from the samples (equal intervals).
using Bins = std::map<std::pair<int, int>, std::array<double, 3>>;

Bins bin(const std::vector<ld::Sample>& samples, double floor_y, double L, double scale) {
  Bins b;
  for (const ld::Sample& s : samples) {
    const double h = s.pose.y - floor_y;
    const bool lift = h > 1e-9;
    const int k = int(std::floor((lift ? h / L : s.x_over_l) / 0.1));
    auto& v = b[{lift ? 1 : 0, k}];
    v[0] += s.fx * scale;
    v[1] += s.fy * scale;
    v[2] += 1;
  }
  for (auto& kv : b) {
    kv.second[0] /= kv.second[2];
    kv.second[1] /= kv.second[2];
  }
  return b;
}

// RMS over the bins both have of the difference in component c [N].
double rms_diff(const Bins& a, const Bins& ref, int c) {
  double s = 0;
  int n = 0;
  for (const auto& kv : ref) {
    const auto it = a.find(kv.first);
    if (it == a.end()) continue;
    s += std::pow(it->second[c] - kv.second[c], 2);
    ++n;
  }
  return n ? std::sqrt(s / n) : NAN;
}

// RMS over the bins all runs have of the runs' standard deviation in c [N].
double rms_spread(const std::vector<Bins>& runs, int c) {
  double s2 = 0;
  int n = 0;
  for (const auto& kv : runs[0]) {
    std::vector<double> v;
    for (const Bins& r : runs) {
      const auto it = r.find(kv.first);
      if (it != r.end()) v.push_back(it->second[c]);
    }
    if (v.size() != runs.size()) continue;
    double m = 0, q = 0;
    for (double x : v) m += x / v.size();
    for (double x : v) q += (x - m) * (x - m);
    s2 += q / (v.size() - 1);
    ++n;
  }
  return n ? std::sqrt(s2 / n) : NAN;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, with_reference = true;
  std::vector<int> ks = {1, 2, 4, 8, 16, 32};
  std::vector<std::string> profiles = {"default", "fast"};
  std::vector<std::string> shares = {"on", "off"};
  double share_tolerance = 1e-9;  // of the `tol` rows [m, rad]
  std::vector<int> thread_counts = {1, 2};
  std::vector<std::string> grids = {"paper"};
  int rounds = 0;  // 0: 3 for K <= 4, 1 for K >= 8
  std::string out_dir = LOADER_DEM_SOURCE_DIR "/bench/results";
  std::string cmdline = "batch_bench";
  auto split = [](const std::string& v) {
    std::vector<std::string> out;
    std::stringstream in(v);
    for (std::string item; std::getline(in, item, ',');) out.push_back(item);
    return out;
  };
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    cmdline += " " + a;
    const bool has = k + 1 < argc;
    if (a == "--quick") quick = true;
    else if (a == "--no-reference") with_reference = false;
    else if (has && (a == "--out" || a == "--rounds" || a == "--ks" || a == "--profiles" || a == "--share" ||
                     a == "--threads" || a == "--grids" || a == "--share-tolerance")) {
      const std::string v = argv[++k];
      cmdline += " " + v;
      if (a == "--out") out_dir = v;
      else if (a == "--rounds") rounds = std::atoi(v.c_str());
      else if (a == "--ks") {
        ks.clear();
        for (const auto& x : split(v)) ks.push_back(std::atoi(x.c_str()));
      } else if (a == "--profiles") profiles = split(v);
      else if (a == "--grids") grids = split(v);
      else if (a == "--share-tolerance") share_tolerance = std::atof(v.c_str());
      else if (a == "--threads") {
        thread_counts.clear();
        for (const auto& x : split(v)) thread_counts.push_back(std::atoi(x.c_str()));
      } else shares = split(v);
    } else {
      std::cerr << "usage: batch_bench [--quick] [--out DIR] [--rounds N] [--ks K,K,...] "
                   "[--profiles default,fast] [--share on,off,tol] [--share-tolerance M] [--threads 1,2] [--grids paper,tree] "
                   "[--no-reference]\n";
      return 2;
    }
  }
  for (int k : ks)
    if (k < 1 || k > 32) {
      std::cerr << "batch_bench: K must be 1 to 32\n";
      return 2;
    }
  for (const auto& p : profiles)
    if (p != "default" && p != "fast") {
      std::cerr << "batch_bench: profiles are default and fast\n";
      return 2;
    }
  for (const auto& v : shares)
    if (v != "on" && v != "off" && v != "tol") {
      std::cerr << "batch_bench: --share takes on, off and tol\n";
      return 2;
    }
  if (!(share_tolerance > 0 && share_tolerance <= ld::kMaxShareTolerance)) {
    std::cerr << "batch_bench: --share-tolerance must be > 0 and at most " << ld::kMaxShareTolerance << "\n";
    return 2;
  }
  for (const auto& g : grids)
    if (g != "paper" && g != "tree") {
      std::cerr << "batch_bench: grids are paper and tree\n";
      return 2;
    }
  if (!loader_dem::bench::out_dir_ready(out_dir, "batch_bench")) return 2;
  const std::string paper = LOADER_DEM_SOURCE_DIR "/config/paper.yaml";
  std::vector<std::string> base = {"output.particle_rate=0"};
  if (quick) base.push_back("pile.count=120");
  const ld::Scene scene = ld::load_scene_file(paper, base);
  std::vector<std::string> fast_sets = base;
  fast_sets.push_back("numerics.profile=fast");
  const ld::Scene fast_scene = ld::load_scene_file(paper, fast_sets);
  const auto t_all = std::chrono::steady_clock::now();
  std::cerr << "batch_bench: settling the pile once\n";
  const ld::PreparedScene prep = ld::prepare_scene(scene);
  const double L = prep.model.bucket.bottom_length(), scale = ld::width_scale(prep.model);
  const ld::SessionConfig sampling{1e-3, 0.0};
  // The fast profile from the same settled pile: its model (dt, sleep
  // speed) and guard (check interval), the walls prepare_scene resolved.
  ld::PreparedScene fast_prep = prep;
  fast_prep.model = fast_scene.model;
  fast_prep.model.walls = prep.model.walls;
  const std::map<std::string, ld::Session> starts = {
      {"default", ld::Session(prep, sampling, scene.guard)},
      {"fast", ld::Session(fast_prep, sampling, fast_scene.guard)}};

  // Candidates: depths x lift angles, D-major.
  const std::vector<double> depths = quick ? std::vector<double>{0.03, 0.04}
                                           : std::vector<double>{0.04, 0.05, 0.06, 0.07, 0.035, 0.045, 0.055, 0.065};
  const std::vector<double> angles = quick ? std::vector<double>{70, 90} : std::vector<double>{60, 70, 80, 90};
  std::vector<ld::Candidate> cands;
  for (double d : depths)
    for (double a : angles) {
      ld::Scene m = scene;
      m.depth = d;
      m.lift_angle_deg = a;
      ld::Candidate c;
      char id[64];
      std::snprintf(id, sizeof id, "D%.0fmm_%.0fdeg", d * 1000, a);
      c.id = id;
      c.command.waypoints = ld::plan_motion(scene, prep, m).points();
      cands.push_back(std::move(c));
    }
  // The tree grid: the same scoops, each passing through the penetration
  // end of every shallower depth of the grid as a waypoint (on its line, at
  // its time), so every depth shares the shallower ones' penetration.
  const bool with_tree = std::find(grids.begin(), grids.end(), "tree") != grids.end();
  std::vector<double> sorted = depths;
  std::sort(sorted.begin(), sorted.end());
  std::vector<ld::Candidate> tree_cands = cands;
  double tree_dev = 0;  // largest |pose difference| between a tree plan and its paper plan [m]
  for (std::size_t j = 0; j < cands.size(); ++j) {
    const double d = depths[j / angles.size()];
    auto& w = tree_cands[j].command.waypoints;
    const ld::Waypoint lift = w.back();
    w.resize(1);
    for (double e : sorted) {
      if (e > d) break;
      ld::Scene m = scene;
      m.depth = e;
      w.push_back(ld::plan_motion(scene, prep, m).points()[1]);
    }
    w.push_back(lift);
    if (!with_tree) continue;  // the sweep below is setup, not the timed batch, but it shows in a profile
    const ld::Trajectory a(cands[j].command.waypoints), b(w);
    for (double t = 0; t <= a.end_time(); t += prep.model.dt) {
      const ld::BucketPose p = a.pose_at(t), q = b.pose_at(t);
      tree_dev = std::max({tree_dev, std::abs(p.x - q.x), std::abs(p.y - q.y), std::abs(p.angle - q.angle)});
    }
  }
  const std::map<std::string, const std::vector<ld::Candidate>*> grid_cands = {{"paper", &cands},
                                                                               {"tree", &tree_cands}};
  const int kmax = *std::max_element(ks.begin(), ks.end());
  const std::size_t n_ref = std::min<std::size_t>(16, std::min<std::size_t>(cands.size(), std::size_t(kmax)));

  // References: each candidate at dt = 1e-6 s, nothing skipped, from the same
  // settled state (two threads across candidates; bit-identical to one).
  ld::PreparedScene ref_prep = prep;
  ref_prep.model.dt = 1e-6;
  ref_prep.model.sleep.enabled = false;
  const ld::Session ref_start(ref_prep, sampling, scene.guard);
  ld::PredictOptions ropt;
  ropt.threads = 2;
  ropt.max_total_seconds = 1e4;
  ropt.share_prefixes = true;  // the same bits as alone, one penetration per depth
  if (with_reference) std::cerr << "batch_bench: " << n_ref << " references at dt = 1e-6 s\n";
  const auto t_ref = std::chrono::steady_clock::now();
  const std::vector<ld::Candidate> ref_cands(cands.begin(), cands.begin() + n_ref);
  const ld::BatchResult refs = with_reference ? ld::predict_batch(ref_start, ref_cands, ropt) : ld::BatchResult{};
  const double ref_wall = seconds_since(t_ref);
  if (!refs.error.empty()) {
    std::cerr << "batch_bench: references: " << refs.error << "\n";
    return 1;
  }

  // The seed-to-seed spread: the paper scoop (the scene's own motion) on 5
  // piles (pile.seed 1-5) at the default settings, binned the same way.
  std::vector<Bins> seeds;
  const int n_seeds = !with_reference ? 0 : quick ? 3 : 5;
  if (with_reference) std::cerr << "batch_bench: seed spread from " << n_seeds << " piles\n";
  for (int s = 1; s <= n_seeds; ++s) {
    std::vector<std::string> sets = base;
    sets.push_back("pile.seed=" + std::to_string(s));
    const ld::Scene sc = ld::load_scene_file(paper, sets);
    const ld::PreparedScene p = ld::prepare_scene(sc);
    ld::Session run(p, sampling, sc.guard);
    run.set_plan(p.trajectory);
    std::vector<ld::Sample> samples;
    run.advance(p.trajectory.end_time(), 0.0, &samples);
    seeds.push_back(bin(samples, p.plan.floor_y, L, scale));
  }
  const double spread_fx = seeds.empty() ? NAN : rms_spread(seeds, 0);
  const double spread_fy = seeds.empty() ? NAN : rms_spread(seeds, 1);

  // The rows, interleaved: each round runs every (profile, sharing, K,
  // threads) once; the fastest kept.
  struct Row {
    std::string grid, profile, share;  // share: on, off or tol
    int k, threads;
    // Rows whose candidates get the same bits: bitwise sharing (on, off)
    // is each run alone; tol rows are their own.
    std::string group() const { return grid + "/" + profile + (share == "tol" ? "/tol" : "/bitwise"); }
  };
  std::vector<Row> rows;
  for (const auto& g : grids)
    for (const auto& p : profiles)
      for (const auto& sh : shares)
        for (int k : ks)
          for (int th : thread_counts) rows.push_back({g, p, sh, k, th});
  auto key = [](const Row& r) {
    return r.grid + "/" + r.profile + "/" + r.share + "/" + std::to_string(r.k) + "/" + std::to_string(r.threads);
  };
  std::map<std::string, ld::BatchResult> best;
  const int n_rounds = rounds > 0 ? rounds : quick ? 1 : 3;
  for (int round = 0; round < n_rounds; ++round) {
    for (const Row& row : rows) {
      if (rounds == 0 && round > 0 && row.k >= 8) continue;
      const auto& gc = *grid_cands.at(row.grid);
      std::vector<ld::Candidate> batch(gc.begin(), gc.begin() + row.k);
      ld::PredictOptions o;
      o.threads = row.threads;
      o.max_total_seconds = 1e4;
      o.share_prefixes = row.share != "off";
      o.share_tolerance = row.share == "tol" ? share_tolerance : 0.0;
      ld::BatchResult r = ld::predict_batch(starts.at(row.profile), batch, o);
      std::cerr << "batch_bench: round " << round + 1 << " " << key(row) << ": "
                << r.candidate_seconds_per_wall_second << " candidate-s per wall s, "
                << (r.cpu_seconds > 0 ? r.sim_seconds_total / r.cpu_seconds : NAN) << " per CPU s\n";
      auto it = best.find(key(row));
      if (it == best.end() || r.wall_seconds < it->second.wall_seconds) best[key(row)] = std::move(r);
    }
  }

  // Each candidate's result is the same bits in every row of its group
  // (test_predict); checked here across K, threads and sharing. Every
  // group's errors are against the paper plans' references (the tree and
  // tol rows move within rounding or the tolerance of those plans).
  std::map<std::string, std::vector<uint64_t>> hash_of;
  std::map<std::string, const ld::BatchResult*> largest;  // per group
  bool identical = true;
  for (const Row& row : rows) {
    const ld::BatchResult& r = best.at(key(row));
    auto& h = hash_of[row.group()];
    for (int j = 0; j < row.k; ++j) {
      if (h.size() <= std::size_t(j)) h.push_back(r.candidates[j].final_hash);
      else identical = identical && h[j] == r.candidates[j].final_hash;
    }
    const ld::BatchResult*& l = largest[row.group()];
    if (!l || l->candidates.size() < r.candidates.size()) l = &r;
  }
  // Each candidate's error against its reference, per group.
  std::map<std::string, std::vector<std::array<double, 2>>> err;
  for (const auto& g : largest) {
    auto& e = err[g.first];
    e.assign(cands.size(), {NAN, NAN});
    for (std::size_t j = 0; j < n_ref && with_reference && j < g.second->candidates.size(); ++j) {
      const Bins a = bin(g.second->candidates[j].samples, prep.plan.floor_y, L, scale);
      const Bins r = bin(refs.candidates[j].samples, prep.plan.floor_y, L, scale);
      e[j] = {rms_diff(a, r, 0) / spread_fx, rms_diff(a, r, 1) / spread_fy};
    }
  }

  const std::string load = loader_dem::bench::shell("cut -d' ' -f1-3 /proc/loadavg");
  const std::string commit = loader_dem::bench::shell("git -C " LOADER_DEM_SOURCE_DIR " rev-parse --short HEAD");
  const std::string date = loader_dem::bench::shell("date -u +%Y-%m-%dT%H:%MZ");
  std::ofstream csv(out_dir + "/batch.csv");
  csv << "grid,profile,share_prefixes,K,threads,sim_seconds_total,steps_total,steps_alone,wall_seconds,"
         "candidate_seconds_per_wall_second,cpu_seconds,candidate_seconds_per_cpu_second,mean_error_fx,"
         "mean_error_fy,max_error_fx,max_error_fy,guard_ok,share_tolerance\n";
  std::ostringstream md;
  md << "# Batch prediction (predict_batch)\n\n"
     << "- command: `" << cmdline << "` (build/core/bin, Release)\n"
     << "- commit: " << commit << " (working tree at the run)\n- date: " << date << "\n"
     << "- cpu: " << loader_dem::bench::shell("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'")
     << ", " << loader_dem::bench::shell("nproc") << " cores\n"
     << "- load average at the end: " << load << "\n"
     << "- scene: paper.yaml" << (quick ? " with pile.count=120 (--quick)" : "") << ", settled once ("
     << prep.state.size() << " discs) at the default profile; sampling every 1 ms. default: dt "
     << prep.model.dt << " s, sleep below " << prep.model.sleep.speed << " m/s; fast (numerics.profile=fast): dt "
     << fast_prep.model.dt << " s, sleep below " << fast_prep.model.sleep.speed << " m/s, guard check every "
     << fast_scene.guard.check_interval << " s\n"
     << "- rounds: " << (rounds > 0 ? std::to_string(rounds) + " for every row" : quick ? std::string("1") : std::string("3 for K <= 4, 1 for K >= 8"))
     << " (interleaved; the fastest kept); whole run " << seconds_since(t_all) << " s, of which the references "
     << ref_wall << " s\n"
     << "- each candidate's final state hash is the same in every row of its profile, grid and sharing rule "
        "(bitwise: on and off; tol) across K, threads and sharing: "
     << (identical ? "yes" : "NO") << "\n\n"
     << "Candidates: the paper scoop from the settled pile, depth D x lift angle {";
  for (double a : angles) md << a << " ";
  md << "} deg, D-major, D in {";
  for (double d : depths) md << d << " ";
  md << "} m; a row of K takes the first K. The 4 angles of one D share its penetration (the plans' first two "
        "waypoints are the same): with sharing on it is stepped once per D and cloned at a step before the lift.\n\n";
  if (std::find(grids.begin(), grids.end(), "tree") != grids.end())
    md << "Grid `tree`: the same scoops with the penetration end of every shallower depth of the grid as an extra "
          "waypoint on the penetration line, at its time, so each depth shares the shallower ones' whole penetration "
          "(a planner's tree of candidates); its poses differ from the paper plans' by at most "
       << tree_dev << " m (rounding of the interpolation), so it is the same motion, but not the same bits: its "
          "errors are against the paper plans' references.\n\n";
  if (std::find(shares.begin(), shares.end(), "tol") != shares.end())
    md << "Sharing `tol`: candidates share a span while their plans' poses agree within " << share_tolerance
       << " (m, rad; PredictOptions::share_tolerance, docs/planning.md), so the depths share the shallower ones' "
          "penetration; a candidate's motion is then within that of its own plan, not its run alone, and its "
          "errors are its own (against the same references).\n\n";
  if (!with_reference) md << "--no-reference: no references, no error columns (nan).\n\n";
  else md << "Error of a candidate = RMS over its force bins (X/L 0.1 wide in penetration, lift height 0.1 L "
        "wide) of (its binned width-scaled force - the same candidate's at dt 1e-6 s, sleep off, from the "
        "same settled state), over the seed-to-seed spread S: the RMS over bins of the standard deviation "
        "of the paper scoop's binned force across "
     << n_seeds << " piles (pile.seed 1-" << n_seeds << ") at the default settings, S_fx = " << spread_fx
     << " N, S_fy = " << spread_fy
     << " N. One chaotic run against one reference differs by about sqrt(2) S when both are as repeatable "
        "as the physics, so an error near 1.4 or below is inside the spread. References exist for the first "
     << n_ref << " candidates; a row's error columns are over those.\n\n";
  md << "CPU [s] is the workers' thread CPU time; candidate-seconds per CPU second is what one core gives with "
        "nothing else running. stepped / alone: steps the batch took over the steps its candidates take one "
        "by one.\n\n"
     << "| grid | profile | sharing | K | threads | simulated [s] | stepped / alone | wall [s] | candidate-seconds per wall "
        "second | CPU [s] | candidate-seconds per CPU second | mean error fx | mean error fy | max error fx | max "
        "error fy | all guard ok |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& row : rows) {
    const ld::BatchResult& r = best.at(key(row));
    const auto& e = err.at(row.group());
    double mfx = 0, mfy = 0, xfx = 0, xfy = 0;
    int ne = 0;
    bool ok = true;
    int64_t alone = 0;
    for (int j = 0; j < row.k; ++j) {
      ok = ok && r.candidates[j].guard_ok;
      alone += r.candidates[j].steps;
      if (!std::isfinite(e[j][0])) continue;
      mfx += e[j][0]; mfy += e[j][1]; ++ne;
      xfx = std::max(xfx, e[j][0]); xfy = std::max(xfy, e[j][1]);
    }
    if (ne) mfx /= ne, mfy /= ne;
    else mfx = mfy = xfx = xfy = NAN;
    const double per_cpu = r.cpu_seconds > 0 ? r.sim_seconds_total / r.cpu_seconds : NAN;
    const double stepped = alone > 0 ? double(r.steps_total) / double(alone) : NAN;
    char line[512];
    std::snprintf(line, sizeof line,
                  "| %s | %s | %s | %d | %d | %.3g | %.2f | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %s |\n",
                  row.grid.c_str(), row.profile.c_str(), row.share.c_str(), row.k, row.threads, r.sim_seconds_total, stepped,
                  r.wall_seconds, r.candidate_seconds_per_wall_second, r.cpu_seconds, per_cpu, mfx, mfy, xfx, xfy,
                  ok ? "yes" : "NO");
    md << line;
    csv << row.grid << ',' << row.profile << ',' << (row.share != "off" ? 1 : 0) << ',' << row.k << ',' << row.threads << ','
        << r.sim_seconds_total << ',' << r.steps_total << ',' << alone << ',' << r.wall_seconds << ','
        << r.candidate_seconds_per_wall_second << ',' << r.cpu_seconds << ',' << per_cpu << ',' << mfx << ','
        << mfy << ',' << xfx << ',' << xfy << ',' << (ok ? 1 : 0) << ','
        << (row.share == "tol" ? share_tolerance : 0.0) << '\n';
  }
  // Per candidate, per group (grid/profile/rule) in the rows' order.
  std::vector<std::string> groups;
  for (const Row& row : rows)
    if (std::find(groups.begin(), groups.end(), row.group()) == groups.end()) groups.push_back(row.group());
  md << "\n## Per candidate (against its own dt 1e-6 s reference)\n\n| candidate | simulated [s] |";
  for (const auto& g : groups) md << " " << g << " error fx | error fy | payload [kg] | work [J] |";
  md << "\n|---|---|";
  for (std::size_t g = 0; g < groups.size(); ++g) md << "---|---|---|---|";
  md << "\n";
  std::size_t n_show = cands.size();
  for (const auto& g : groups) n_show = std::min(n_show, largest.at(g)->candidates.size());
  for (std::size_t j = 0; j < n_show; ++j) {
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %.3g |", cands[j].id.c_str(),
                  largest.at(groups[0])->candidates[j].sim_seconds);
    md << line;
    for (const auto& g : groups) {
      const auto& c = largest.at(g)->candidates[j];
      std::snprintf(line, sizeof line, " %.3g | %.3g | %.3g | %.3g |", err.at(g)[j][0], err.at(g)[j][1],
                    c.metrics.payload, c.metrics.work);
      md << line;
    }
    md << "\n";
  }
  std::ofstream mdf(out_dir + "/batch.md");
  mdf << md.str();
  std::cout << md.str();
  csv.close();
  mdf.close();
  if (!csv || !mdf) {
    std::cerr << "batch_bench: could not write " << out_dir << "/batch.csv or batch.md\n";
    return 1;
  }
  return 0;
}
