// batch_bench [--quick] [--out DIR] [--rounds N] [--ks K,K,...] [--no-reference]
// Batch prediction throughput (predict_batch, include/loader_dem/predict.h)
// and each candidate's error against its own dt = 1e-6 s reference. The
// paper pile is settled once; 16 distinct candidates of the paper's scoop
// (4 depths x 4 lift angles, 2-3 s each) fork it. Rows: K = 1, 2, 4, 8, 16,
// 32 candidates (the first K; K = 32 is the 16 twice) on 1 and 2 threads,
// interleaved in rounds (K <= 4; K >= 8 once), the fastest round kept. Writes DIR/batch.md and
// DIR/batch.csv. bench/README.md defines the error. --ks runs only those
// rows; --no-reference skips the references and the seed spread (no error
// columns), for a throughput-only run.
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
  int rounds = 3;
  std::string out_dir = LOADER_DEM_SOURCE_DIR "/bench/results";
  std::string cmdline = "batch_bench";
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    cmdline += " " + a;
    if (a == "--quick") quick = true;
    else if (a == "--out" && k + 1 < argc) cmdline += std::string(" ") + (out_dir = argv[++k]);
    else if (a == "--rounds" && k + 1 < argc) cmdline += std::string(" ") + argv[k + 1], rounds = std::atoi(argv[++k]);
    else if (a == "--no-reference") with_reference = false;
    else if (a == "--ks" && k + 1 < argc) {
      cmdline += std::string(" ") + argv[k + 1];
      ks.clear();
      std::stringstream in(argv[++k]);
      for (std::string item; std::getline(in, item, ',');) ks.push_back(std::atoi(item.c_str()));
    } else {
      std::cerr << "usage: batch_bench [--quick] [--out DIR] [--rounds N] [--ks K,K,...] [--no-reference]\n";
      return 2;
    }
  }
  const std::string paper = LOADER_DEM_SOURCE_DIR "/config/paper.yaml";
  std::vector<std::string> base = {"output.particle_rate=0"};
  if (quick) base.push_back("pile.count=120");
  const ld::Scene scene = ld::load_scene_file(paper, base);
  const auto t_all = std::chrono::steady_clock::now();
  std::cerr << "batch_bench: settling the pile once\n";
  const ld::PreparedScene prep = ld::prepare_scene(scene);
  const double L = prep.model.bucket.bottom_length(), scale = ld::width_scale(prep.model);
  const ld::SessionConfig sampling{1e-3, 0.0};
  const ld::Session start(prep, sampling, scene.guard);

  // 16 candidates: depths x lift angles.
  const std::vector<double> depths = quick ? std::vector<double>{0.03, 0.04} : std::vector<double>{0.04, 0.05, 0.06, 0.07};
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
  const std::size_t n16 = cands.size();

  // References: each candidate at dt = 1e-6 s, nothing skipped, from the same
  // settled state (two threads across candidates; bit-identical to one).
  ld::PreparedScene ref_prep = prep;
  ref_prep.model.dt = 1e-6;
  ref_prep.model.sleep.enabled = false;
  const ld::Session ref_start(ref_prep, sampling, scene.guard);
  ld::PredictOptions ropt;
  ropt.threads = 2;
  ropt.max_total_seconds = 1e4;
  std::cerr << "batch_bench: " << n16 << " references at dt = 1e-6 s\n";
  const auto t_ref = std::chrono::steady_clock::now();
  const ld::BatchResult refs =
      with_reference ? ld::predict_batch(ref_start, cands, ropt) : ld::BatchResult{};
  const double ref_wall = seconds_since(t_ref);
  if (!refs.error.empty()) {
    std::cerr << "batch_bench: references: " << refs.error << "\n";
    return 1;
  }

  // The seed-to-seed spread: the paper scoop (the scene's own motion) on 5
  // piles (pile.seed 1-5) at the default settings, binned the same way.
  std::vector<Bins> seeds;
  const int n_seeds = !with_reference ? 0 : quick ? 3 : 5;
  std::cerr << "batch_bench: seed spread from " << n_seeds << " piles\n";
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

  // The batch rows, interleaved: each round runs every (K, threads) once.
  std::map<std::pair<int, int>, ld::BatchResult> best;
  // Rows of K >= 8 run once: each takes minutes on this loaded machine, and
  // one at a time they vary less than the short rows.
  for (int round = 0; round < rounds; ++round) {
    for (int k : ks) {
      if (round > 0 && k >= 8) continue;
      for (int th : {1, 2}) {
        std::vector<ld::Candidate> batch;
        for (int j = 0; j < k; ++j) batch.push_back(cands[j % n16]);
        ld::PredictOptions o;
        o.threads = th;
        o.max_total_seconds = 1e4;
        ld::BatchResult r = ld::predict_batch(start, batch, o);
        std::cerr << "batch_bench: round " << round + 1 << " K " << k << " threads " << th << ": "
                  << r.candidate_seconds_per_wall_second << " candidate-s per wall s\n";
        auto it = best.find({k, th});
        if (it == best.end() || r.wall_seconds < it->second.wall_seconds) best[{k, th}] = std::move(r);
      }
    }
    if (quick) break;
  }

  // Each candidate's error against its reference (the same for every row:
  // a candidate's result does not depend on K or the threads).
  std::vector<std::array<double, 2>> err(n16, {NAN, NAN});
  // Every candidate once: the largest row run (K = 16 in the full run).
  const int kmax = *std::max_element(ks.begin(), ks.end());
  const ld::BatchResult& b16 = best.at({kmax, 1});
  for (std::size_t j = 0; j < n16 && with_reference; ++j) {
    const Bins a = bin(b16.candidates[j].samples, prep.plan.floor_y, L, scale);
    const Bins r = bin(refs.candidates[j].samples, prep.plan.floor_y, L, scale);
    err[j] = {rms_diff(a, r, 0) / spread_fx, rms_diff(a, r, 1) / spread_fy};
  }

  const std::string load = loader_dem::bench::shell("cut -d' ' -f1-3 /proc/loadavg");
  const std::string commit = loader_dem::bench::shell("git -C " LOADER_DEM_SOURCE_DIR " rev-parse --short HEAD");
  const std::string date = loader_dem::bench::shell("date -u +%Y-%m-%dT%H:%MZ");
  std::ofstream csv(out_dir + "/batch.csv");
  csv << "K,threads,sim_seconds_total,wall_seconds,candidate_seconds_per_wall_second,cpu_seconds,"
         "candidate_seconds_per_cpu_second,mean_error_fx,mean_error_fy,max_error_fx,max_error_fy,guard_ok\n";
  std::ostringstream md;
  md << "# Batch prediction (predict_batch)\n\n"
     << "- command: `" << cmdline << "` (build/core/bin, Release)\n"
     << "- commit: " << commit << " (working tree at the run)\n- date: " << date << "\n"
     << "- cpu: " << loader_dem::bench::shell("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'")
     << ", 2 cores shared with other builds and runs\n"
     << "- load average at the end: " << load << "\n"
     << "- scene: paper.yaml" << (quick ? " with pile.count=120 (--quick)" : "") << ", settled once ("
     << prep.state.size() << " discs); sampling every 1 ms; default accuracy (dt 1e-5 s, sleeping on)\n"
     << "- rounds: " << (quick ? 1 : rounds) << " for K <= 4, 1 for K >= 8 (interleaved; the fastest kept); whole run "
     << seconds_since(t_all) << " s, of which the references " << ref_wall << " s\n\n"
     << "Candidates: the paper scoop from the settled pile with depth D in {";
  for (double d : depths) md << d << " ";
  md << "} m x lift angle in {";
  for (double a : angles) md << a << " ";
  md << "} deg; K = 32 runs the 16 twice.\n\n"
     << "Error of a candidate = RMS over its force bins (X/L 0.1 wide in penetration, lift height 0.1 L "
        "wide) of (its binned width-scaled force - the same candidate's at dt 1e-6 s, sleep off, from the "
        "same settled state), over the seed-to-seed spread S: the RMS over bins of the standard deviation "
        "of the paper scoop's binned force across "
     << n_seeds << " piles (pile.seed 1-" << n_seeds << ") at the default settings, S_fx = " << spread_fx
     << " N, S_fy = " << spread_fy
     << " N. One chaotic run against one reference differs by about sqrt(2) S when both are as repeatable "
        "as the physics, so an error near 1.4 or below is inside the spread.\n\n"
     << "CPU [s] is the candidates' worker-thread CPU time; candidate-seconds per CPU second is what one "
        "core gives with nothing else running, the throughput to expect per core on an idle machine.\n\n"
     << "| K | threads | simulated [s] | wall [s] | candidate-seconds per wall second | CPU [s] | candidate-seconds "
        "per CPU second | mean error fx | mean error fy | max error fx | max error fy | all guard ok |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (int k : ks)
    for (int th : {1, 2}) {
      const ld::BatchResult& r = best.at({k, th});
      double mfx = 0, mfy = 0, xfx = 0, xfy = 0;
      bool ok = true;
      for (int j = 0; j < k; ++j) {
        const auto& e = err[j % n16];
        mfx += e[0] / k; mfy += e[1] / k;
        xfx = std::max(xfx, e[0]); xfy = std::max(xfy, e[1]);
        ok = ok && r.candidates[j].guard_ok;
      }
      char line[512];
      const double per_cpu = r.cpu_seconds > 0 ? r.sim_seconds_total / r.cpu_seconds : NAN;
      std::snprintf(line, sizeof line, "| %d | %d | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %s |\n",
                    k, th, r.sim_seconds_total, r.wall_seconds, r.candidate_seconds_per_wall_second, r.cpu_seconds,
                    per_cpu, mfx, mfy, xfx, xfy, ok ? "yes" : "NO");
      md << line;
      csv << k << ',' << th << ',' << r.sim_seconds_total << ',' << r.wall_seconds << ','
          << r.candidate_seconds_per_wall_second << ',' << r.cpu_seconds << ','
          << (r.cpu_seconds > 0 ? r.sim_seconds_total / r.cpu_seconds : NAN) << ',' << mfx << ',' << mfy << ',' << xfx << ',' << xfy << ','
          << (ok ? 1 : 0) << '\n';
    }
  md << "\n## Per candidate (dt 1e-5 s against its own dt 1e-6 s reference)\n\n"
     << "| candidate | simulated [s] | error fx | error fy | payload [kg] | work [J] | fill ratio |\n"
        "|---|---|---|---|---|---|---|\n";
  for (std::size_t j = 0; j < n16; ++j) {
    const auto& c = b16.candidates[j];
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g |\n", c.id.c_str(),
                  c.sim_seconds, err[j][0], err[j][1], c.metrics.payload, c.metrics.work, c.metrics.fill_ratio);
    md << line;
  }
  std::ofstream(out_dir + "/batch.md") << md.str();
  std::cout << md.str();
  return 0;
}
