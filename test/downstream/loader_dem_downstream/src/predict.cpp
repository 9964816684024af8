// Uses the installed engine in-process, as a controller would: loads the
// installed paper scene with a small pile, builds it, drives the bucket into
// the pile and reads the force on it. Exit 0 when the force is finite and
// pushes the bucket back (fx < 0 in the slice); 1 otherwise.
#include <cmath>
#include <cstdio>
#include <string>

#include "loader_dem/guard.h"
#include "loader_dem/scene_file.h"

int main() {
  using namespace loader_dem;
  const std::string scene_path = std::string(LOADER_DEM_SHARE_DIR) + "/config/paper.yaml";
  // 60 discs settled briefly, a fast scoop: a second or two of CPU.
  const Scene scene = load_scene_file(scene_path, {"pile.count=60", "pile.settle_time=0.3",
                                                   "motion.penetration_speed=0.5", "motion.start_gap=0.002"});
  const PreparedScene p = prepare_scene(scene);
  State state = p.state;
  GuardedStepper stepper(p.model, scene.guard);
  const double t_end = 0.1;  // [s] the tip is well inside the pile by then
  double peak_fx = 0.0;      // most negative slice force along x [N]
  bool finite = true;
  const bool ok = stepper.advance(
      state, t_end, [&](double t) { return p.trajectory.pose_at(t); },
      [&](const StepRecord& r) {
        finite = finite && std::isfinite(r.report.fx) && std::isfinite(r.report.fy);
        peak_fx = std::min(peak_fx, r.report.fx);
      });
  std::printf("loader_dem_downstream: %d discs, t = %.3f s, peak slice force fx = %.3f N, guard %s\n",
              state.size(), state.time, peak_fx, ok ? "ok" : stepper.status().message.c_str());
  return ok && finite && peak_fx < 0.0 ? 0 : 1;
}
