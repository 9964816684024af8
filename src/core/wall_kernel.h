// The vectorized wall and bucket law (internal): the law of pair_law-inl.h
// for the touches of a step against a zero-radius element, over Highway
// vectors (wall_kernel.cpp), on the instruction set pair_kernel dispatches
// to. It computes each touch's force and spring; forces.cpp adds them to the
// discs in the touches' order, as the scalar law would. No rolling
// resistance: with it the scalar law runs.
#pragma once

#include <cstdint>

#include "contact_law.h"
#include "loader_dem/state.h"
#include "scratch.h"

namespace loader_dem {

struct WallKernelArgs {
  // Per disc: velocity [m/s], spin [rad/s] and radius [m].
  const double *vx, *vy, *om, *rad;
  const Touch* touch;   // the touches, in their frames (to_contact_frames)
  int64_t n;
  WallContact* hist;    // indexed by Touch::k: the disc and the history (spring advanced in place)
  ContactParams par;
  double dt;        // [s]
  double fn_floor;  // normal_force_floor(par) [N]
  // The element's material point at the contact point moves with
  // BucketStep::velocity_at; null: a wall at rest.
  const BucketStep* bucket;
  Scratch::WallForce* out;  // per touch: force, torque and spring after the step
};

// Runs the law for touches [0, n); reads the history, writes only `out`.
void wall_kernel(WallKernelArgs& a);

// The scalar law of one touch of disc i (velocity (vx, vy) [m/s], spin om
// [rad/s], radius ri [m], mass [kg], read only with rolling resistance)
// against an element moving with (wvx, wvy) [m/s] and spinning at womega
// [rad/s]: advances the history (spring_t [m], rolling_m [N*m]) and gives
// the force on the disc, the torque and the spring after the step.
inline Scratch::WallForce wall_law(const ContactParams& par, const Touch& t, double vx, double vy, double om,
                                   double ri, double mass, double wvx, double wvy, double womega, double dt,
                                   double& spring_t, double& rolling_m) {
  const double nx = t.nx, ny = t.ny, tx = -ny, ty = nx;
  const double w = om * ri;
  const double vrx = vx - w * tx - wvx, vry = vy - w * ty - wvy;
  const ContactKinematics k{t.overlap, vrx * nx + vry * ny, vrx * tx + vry * ty, om - womega, ri, mass};
  const ContactForce f = evaluate_contact(par, k, dt, spring_t, rolling_m);
  return {f.f_n * nx - f.f_t * tx, f.f_n * ny - f.f_t * ty, ri * f.f_t - f.m_roll, spring_t};
}

}  // namespace loader_dem
