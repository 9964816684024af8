// Relaxation of a jammed start before the first step.
#pragma once

#include <cstdint>

#include "loader_dem/model.h"
#include "loader_dem/state.h"

namespace loader_dem {

// Jammed starts. A disc list written with overlaps (a lattice packed too
// tight, positions from another code) stores 1/2 k_n delta^2 per contact: at
// 20 % of a diameter that is ~1.4 J against a 2 g disc, which released at once
// leaves at tens of m/s and blows the run up. relax_overlaps() pushes the
// discs apart first, quasi-statically: the normal contact law only (friction
// and gravity off, no bucket), each disc's speed capped at max_speed so no
// disc moves more than max_speed * dt per step (the idea of LAMMPS
// fix nve/limit), and a disc's velocity zeroed whenever it points against its
// force (per-disc "quick-min" quench), so the stored energy is bled off
// instead of turned into motion. It stops once the largest overlap is below
// target_overlap_ratio of the smaller radius. Only positions change: the
// velocities, time, step and contact histories are restored or cleared.
struct RelaxParams {
  double trigger_overlap_ratio = 0.02;  // relax only if some overlap / radius exceeds this [-]
  double target_overlap_ratio = 1e-3;   // stop once every overlap / radius is below this [-]
  double max_speed = 0.05;              // speed cap while relaxing [m/s]
  double max_time = 2.0;                // give up after this much relaxation time [s]
};
struct RelaxReport {
  bool relaxed = false;          // the start was jammed and relaxation ran
  bool converged = false;        // it ended below the target (or nothing was needed)
  double initial_overlap = 0;    // largest overlap / radius before [-]
  double final_overlap = 0;      // and after [-]
  int64_t steps = 0;             // relaxation steps [-]
  double max_displacement = 0;   // farthest a disc was moved [m]
};
RelaxReport relax_overlaps(const Model& model, State& state, const RelaxParams& params = {});
// Largest overlap / radius (smaller radius for a pair) over the touching
// particle and static-wall contacts of `state`, found through the neighbour grid.
double max_overlap_ratio(const Model& model, const State& state);

}  // namespace loader_dem
