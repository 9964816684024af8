// The step's stages (internal). Each stage reads the const Model, updates
// State and uses Scratch for derived data; step() is the list of them, in
// the order step.h describes.
#pragma once

#include "loader_dem/model.h"
#include "loader_dem/state.h"
#include "loader_dem/step.h"
#include "scratch.h"

namespace loader_dem {

// Advances state by model.dt, moving the bucket to `bucket_next`.
StepReport step(const Model& model, State& state, Scratch& scratch, const BucketPose& bucket_next);

// The stages, for step(), tests and profiling.
void stage_bucket(const Model&, State&, Scratch&, const BucketPose& next);
void stage_neighbours(const Model&, State&, Scratch&);
void stage_contacts(const Model&, State&, Scratch&);
void stage_forces(const Model&, State&, Scratch&, StepReport&);
void stage_integrate(const Model&, State&, Scratch&);
void stage_sleep(const Model&, State&, Scratch&);

// The energy budget's hooks (energy_budget.h), run only when
// Model::energy.track: copies before and after the contacts stage, and the
// tally of the step once integrate has the new velocities (before sleep).
void energy_before_contacts(const Model&, State&, Scratch&);
void energy_after_contacts(const Model&, State&, Scratch&);
void energy_after_integrate(const Model&, State&, Scratch&);

// Whether a disc moves too fast to rest (the sleep stage's rest clocks):
// its speed or its rim speed at least sqrt(v2) [m/s] (`|`, not `||`: both
// are cheap, a branch is not).
inline bool too_fast_to_rest(double vx, double vy, double om, double r, double v2) {
  const double spin = om * r;
  return (vx * vx + vy * vy >= v2) | (spin * spin >= v2);
}

// Particles whose list-anchor cell lies within `margin` [m] of the box
// [x0, x1] x [y0, y1] (plus the largest radius and half the skin), sorted.
void particles_near(const Model& model, const State& state, const Scratch& scratch, double x0,
                    double x1, double y0, double y1, double margin, std::vector<int32_t>& out);

}  // namespace loader_dem
