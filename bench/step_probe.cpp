// step_probe: a repeatable timing of the step loop for A/B comparisons of
// engine changes. The paper scene (seed 1) runs to a given time, then the
// same 20000 steps from that state are timed `repeats` times; prints the
// fastest us/step and the contact counts. A program that measures.
//
//   step_probe [--scene FILE] [--at SECONDS] [--steps N] [--repeats N] [--set KEY=VALUE ...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "loader_dem/scene_file.h"
#include "stages.h"

using namespace loader_dem;

int main(int argc, char** argv) {
  std::string scene_path = LOADER_DEM_SOURCE_DIR "/config/paper.yaml";
  double at = 1.0;
  int steps = 20000, repeats = 5;
  std::vector<std::string> sets = {"pile.seed=1", "output.particle_rate=0"};
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string a = argv[k], v = argv[k + 1];
    if (a == "--scene") scene_path = v;
    else if (a == "--at") at = std::atof(v.c_str());
    else if (a == "--steps") steps = std::atoi(v.c_str());
    else if (a == "--repeats") repeats = std::atoi(v.c_str());
    else if (a == "--set") sets.push_back(v);
    else { std::fprintf(stderr, "step_probe: unknown option %s\n", a.c_str()); return 2; }
  }
  PreparedScene p = prepare_scene(load_scene_file(scene_path, sets));
  State start = p.state;
  {
    Scratch sc;
    while (start.time < at) step(p.model, start, sc, p.trajectory.pose_at(start.time + p.model.dt));
  }
  double best = 1e9;
  int64_t awake = 0, contacts = 0, pairs = 0;
  uint64_t hash = 0;
  for (int r = 0; r < repeats; ++r) {
    State st = start;
    Scratch sc;
    step(p.model, st, sc, p.trajectory.pose_at(st.time + p.model.dt));  // lists built outside the timing
    awake = contacts = pairs = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < steps; ++k) {
      const StepReport rep = step(p.model, st, sc, p.trajectory.pose_at(st.time + p.model.dt));
      awake += rep.awake;
      contacts += rep.contacts;
      pairs += int64_t(sc.active_pairs.size());
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::min(best, 1e6 * s / steps);
    hash = st.hash();
  }
  std::printf("us/step %.3f  awake %.1f  active pairs %.1f  contacts %.1f  hash %016llx\n", best,
              double(awake) / steps, double(pairs) / steps, double(contacts) / steps, (unsigned long long)hash);
  return 0;
}
