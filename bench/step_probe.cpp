// step_probe: a repeatable timing of the step loop for A/B comparisons of
// engine changes. The paper scene (seed 1) runs to a given time, then the
// same 20000 steps from that state are timed `repeats` times; prints the
// fastest us/step (wall clock, and the main thread's CPU time, which other
// jobs on a shared machine disturb less), the contact counts and the state hash. A program that
// measures. The other options switch the step's speed paths (Scratch's
// Tuning) to measure each against its simpler path:
//   --pair-pass rule|scalar|vector   which pair pass runs (default rule)
//   --target NAME                    the vectorized pass's instruction set (Highway's name: AVX3, AVX2, SSE4, ...)
//   --profile 1                      also prints the stage clocks (one more, untimed run)
//   --bucket-reuse M --wake-scan-travel F --sleep-check N --integrate-all-awake F
//   --inner-skin M (the slots' inner skin at the scene's dt) or --inner-skin-speed M/S, --verlet-bound 0|1
//   --pack-awake-below F --scalar-pass-below N --travel-list-below F
//
//   step_probe --targets             lists the instruction sets of --target, best first
//   step_probe [--scene FILE] [--at SECONDS] [--steps N] [--repeats N] [--set KEY=VALUE ...] [OPTIONS]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "loader_dem/scene_file.h"
#include "pair_kernel.h"
#include "stages.h"

using namespace loader_dem;

// CPU time of the calling thread [s]: on a shared machine it leaves out the
// time other jobs hold the core, which the wall clock counts.
static double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

int main(int argc, char** argv) {
  std::string scene_path = LOADER_DEM_SOURCE_DIR "/config/paper.yaml";
  double at = 1.0;
  int steps = 20000, repeats = 5;
  std::vector<std::string> sets = {"pile.seed=1", "output.particle_rate=0"};
  Tuning tune;
  double inner_skin = -1.0;  // --inner-skin [m], set as a speed once dt is known
  bool profile = false;
  if (argc == 2 && std::string(argv[1]) == "--targets") {  // the vectorized pass's instruction sets here
    for (const std::string& t : pair_kernel_targets()) std::printf("%s\n", t.c_str());
    return 0;
  }
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string a = argv[k], v = argv[k + 1];
    if (a == "--scene") scene_path = v;
    else if (a == "--pair-pass" && (v == "rule" || v == "scalar" || v == "vector"))
      tune.pair_pass = v == "rule" ? PairPass::kRule : v == "scalar" ? PairPass::kScalar : PairPass::kVector;
    else if (a == "--target") {
      if (!force_pair_kernel_target(v)) {
        std::fprintf(stderr, "step_probe: no target %s here; this CPU has:", v.c_str());
        for (const std::string& t : pair_kernel_targets()) std::fprintf(stderr, " %s", t.c_str());
        std::fprintf(stderr, "\n");
        return 2;
      }
    }
    else if (a == "--bucket-reuse") tune.bucket_reuse = std::atof(v.c_str());
    else if (a == "--wake-scan-travel") tune.wake_scan_travel = std::atof(v.c_str());
    else if (a == "--profile") profile = v == "1";
    else if (a == "--integrate-all-awake") tune.integrate_all_awake = std::atof(v.c_str());
    else if (a == "--inner-skin") inner_skin = std::atof(v.c_str());
    else if (a == "--inner-skin-speed") tune.inner_skin_speed = std::atof(v.c_str());
    else if (a == "--verlet-bound") tune.verlet_bound = v == "1";
    else if (a == "--pack-awake-below") tune.pack_awake_below = std::atof(v.c_str());
    else if (a == "--scalar-pass-below") tune.scalar_pass_below = std::atoll(v.c_str());
    else if (a == "--travel-list-below") tune.travel_list_below = std::atof(v.c_str());
    else if (a == "--sleep-check") tune.sleep_check = std::max(1, std::atoi(v.c_str()));
    else if (a == "--at") at = std::atof(v.c_str());
    else if (a == "--steps") steps = std::atoi(v.c_str());
    else if (a == "--repeats") repeats = std::atoi(v.c_str());
    else if (a == "--set") sets.push_back(v);
    else { std::fprintf(stderr, "step_probe: unknown option %s\n", a.c_str()); return 2; }
  }
  PreparedScene p = prepare_scene(load_scene_file(scene_path, sets));
  if (inner_skin >= 0.0) tune.inner_skin_speed = inner_skin / p.model.dt;
  State start = p.state;
  {
    Scratch sc;
    while (start.time < at) step(p.model, start, sc, p.trajectory.pose_at(start.time + p.model.dt));
  }
  double best = 1e9, best_cpu = 1e9;
  int64_t awake = 0, contacts = 0, pairs = 0, slots = 0, slot_builds = 0, active_builds = 0, list_builds = 0, skin_tests = 0;
  uint64_t hash = 0;
  for (int r = 0; r < repeats; ++r) {
    State st = start;
    Scratch sc;
    sc.tuning = tune;
    step(p.model, st, sc, p.trajectory.pose_at(st.time + p.model.dt));  // lists built outside the timing
    awake = contacts = pairs = slots = 0;
    const int64_t builds0 = sc.slot_builds, active0 = sc.active_builds, lists0 = sc.rebuilds, tests0 = sc.skin_tests;
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_seconds();
    for (int k = 0; k < steps; ++k) {
      const StepReport rep = step(p.model, st, sc, p.trajectory.pose_at(st.time + p.model.dt));
      awake += rep.awake;
      contacts += rep.contacts;
      pairs += int64_t(sc.active_pairs.size());
      slots += int64_t(sc.slot_pairs.size());
    }
    slot_builds = sc.slot_builds - builds0;
    active_builds = sc.active_builds - active0;
    list_builds = sc.rebuilds - lists0;
    skin_tests = sc.skin_tests - tests0;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::min(best, 1e6 * s / steps);
    best_cpu = std::min(best_cpu, 1e6 * (thread_cpu_seconds() - c0) / steps);
    hash = st.hash();
  }
  if (profile) {  // one more run with the stage clocks, not part of the timing
    State st = start;
    Scratch sc;
    sc.tuning = tune;
    step(p.model, st, sc, p.trajectory.pose_at(st.time + p.model.dt));
    sc.profile = true;
    sc.stage_seconds = {};
    for (int k = 0; k < steps; ++k) step(p.model, st, sc, p.trajectory.pose_at(st.time + p.model.dt));
    double total = 0;
    for (double v : sc.stage_seconds) total += v;
    std::printf("stages (us/step, share):");
    for (int k = 0; k < kStageCount; ++k)
      std::printf("  %s %.3f %.0f%%", stage_name(k), 1e6 * sc.stage_seconds[k] / steps,
                  100.0 * sc.stage_seconds[k] / total);
    std::printf("\n");
  }
  std::printf(
      "us/step %.3f  cpu_us/step %.3f  awake %.1f  active pairs %.1f  slots %.1f  slot builds %lld (awake set %lld, "
      "lists %lld)  skin tests %lld  contacts %.1f  hash %016llx  target %s\n",
      best, best_cpu, double(awake) / steps, double(pairs) / steps, double(slots) / steps, (long long)slot_builds,
      (long long)active_builds, (long long)list_builds, (long long)skin_tests,
      double(contacts) / steps, (unsigned long long)hash, pair_kernel_target());
  return 0;
}
