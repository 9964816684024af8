// libFuzzer target: checkpoint loading, read_checkpoint().
//
// Input: the bytes of a checkpoint file, read against fuzz_model() (the
// seeds in fuzz/corpus/checkpoint were written with it). Contract: a bad
// file throws CheckpointError - never another exception, a crash or an
// allocation far beyond the file's size (libFuzzer's -malloc_limit_mb
// catches those). A file that loads is a state the engine can step: the
// node steps whatever its load service accepted, so one step is taken here,
// and its time, counts and disc positions are within the ranges the node
// relies on.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "fuzz_model.h"
#include "loader_dem/checkpoint.h"
#include "loader_dem/guard.h"
#include "stages.h"

using namespace loader_dem;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Model model = fuzz_model();
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  State s;
  try {
    s = read_checkpoint(in, model);
  } catch (const CheckpointError&) {
    return 0;
  }
  const size_t n = s.x.size();
  if (s.y.size() != n || s.radius.size() != n || s.inv_mass.size() != n || s.asleep.size() != n) {
    std::fprintf(stderr, "checkpoint invariant broken: particle arrays differ in length\n");
    std::abort();
  }
  // The ranges the node relies on (a stamp for the time, discs in the domain).
  if (!(s.time >= 0 && s.time <= kMaxCheckpointTime) || s.step < 0 || s.removed < 0) {
    std::fprintf(stderr, "checkpoint invariant broken: time %g, step %lld, removed %lld\n", s.time,
                 (long long)s.step, (long long)s.removed);
    std::abort();
  }
  for (size_t k = 0; k < n; ++k)
    if (!(s.x[k] >= model.domain.x_min && s.x[k] <= model.domain.x_max && s.y[k] >= model.domain.y_min &&
          s.y[k] <= model.domain.y_max)) {
      std::fprintf(stderr, "checkpoint invariant broken: disc %zu outside the domain\n", k);
      std::abort();
    }
  if (n <= 512) {
    // Through the guard, as the node and dem_run step; and one raw step.
    State g = s;
    GuardedStepper stepper(model);
    stepper.advance(g, g.time + 3 * model.dt, [&](double) { return g.bucket; },
                    [](const StepRecord&) {});
    Scratch sc;
    step(model, s, sc, s.bucket);
  }
  return 0;
}
