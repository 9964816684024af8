// The Fundamental Earthmoving Equation (McKyes, Soil Cutting and Tillage,
// 1985), cohesionless, quasi-static: a rigid soil wedge ahead of a blade
// slides up a planar failure plane, and the blade force is what holds the
// wedge in equilibrium with its weight and the surcharge on its top:
//
//   F = w (gamma d^2 N_gamma + q d N_q),   H = F sin(alpha + delta),  V = F cos(alpha + delta)
//   N_gamma = (cot alpha + cot beta) / (2 [cos(alpha + delta) + sin(alpha + delta) cot(beta + phi)])
//   N_q     = (cot alpha + cot beta) /   [cos(alpha + delta) + sin(alpha + delta) cot(beta + phi)]
//
// for a horizontal surface. Generalised for a surface rising at psi ahead of
// the blade (the pile's slope): the wedge tip - blade top A - B, with B where
// the failure plane from the tip meets the surface through A,
//   x_B / d = (1 + cot alpha tan psi) / (tan beta - tan psi)     (beta > psi)
//   N_gamma = (x_B / d) (1 + cot alpha tan beta) / (2 den),  N_q = (x_B / d + cot alpha) / den
// with den the bracket above; psi = 0 gives McKyes' form. The failure angle
// beta is the one that minimises F (the wedge of least resistance). For a
// vertical blade, delta = 0, psi = 0 this is Rankine's passive pressure:
// N_gamma = Kp / 2, Kp = tan^2(45 deg + phi / 2), beta = 45 deg - phi / 2.
#pragma once

namespace loader_dem {

// The scene's inputs to the run's comparison with the FEE (docs/science.md).
struct EarthmovingParams {
  double phi_deg = 24.0;          // bulk friction angle of the disc assembly [deg] (docs/science.md)
  double blade_angle_deg = 90.0;  // alpha: the bucket's back wall from the horizontal [deg]
  double bin_width = 0.1;         // X/L bins of the force comparison [-]
};

struct EarthmovingInput {
  double gamma = 0;      // bulk unit weight of the material [N/m^3]
  double depth = 0;      // d: vertical depth of the blade below the surface [m]
  double width = 0;      // w: blade width [m]
  double q = 0;          // surcharge on the wedge's top, per horizontal area [Pa]
  double phi = 0;        // bulk internal friction angle [rad]
  double delta = 0;      // blade-material friction angle [rad]
  double alpha = 1.5707963267948966;  // blade (rake) angle from the horizontal [rad]
  double psi = 0;        // surface slope rising ahead of the blade [rad]
};

struct EarthmovingForce {
  bool valid = false;    // a finite wedge in equilibrium exists for these inputs
  double beta = 0;       // failure-plane angle from the horizontal [rad]
  double n_gamma = 0;    // [-]
  double n_q = 0;        // [-]
  double force = 0;      // F, along the blade force's line [N]
  double horizontal = 0;  // H = F sin(alpha + delta) [N]
  double vertical = 0;   // V = F cos(alpha + delta), pressing the blade down [N]
};

// The wedge for a given failure angle beta [rad]; valid is false where the
// wedge does not close (beta <= psi) or cannot hold (den <= 0).
EarthmovingForce earthmoving_force_at(const EarthmovingInput& in, double beta);

// The failure angle minimising F over the valid wedges with psi < beta <
// 90 deg, and its force: a scan of 2000 angles, then a golden-section
// refinement around the best to 1e-10 rad.
EarthmovingForce earthmoving_force(const EarthmovingInput& in);

// Rankine's passive coefficient Kp = tan^2(pi/4 + phi/2) [-].
double rankine_passive(double phi);

}  // namespace loader_dem
