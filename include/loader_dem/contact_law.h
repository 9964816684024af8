// The paper's contact law for one contact, in a contact frame:
// normal spring + dashpot, incremental tangential spring + dashpot capped by
// Coulomb, optional rolling resistance. Pure functions so tests can drive
// them directly.
//
// Choices the paper leaves open:
// - The normal spring uses the current overlap, k_n * delta. For a linear
//   spring that equals the paper's sum of increments and cannot drift.
// - Dashpot while separating: with Material::no_tension the total normal
//   force is clipped at zero, so the dashpot never pulls discs together. The
//   paper's literal rule (zero only once separated) is Material::no_tension = false.
// - While sliding, the tangential spring is reset so that spring + dashpot
//   equals the Coulomb limit (as LAMMPS gran/hooke/history and Luding 2008),
//   so the force is continuous when sticking resumes.
#pragma once

#include <algorithm>
#include <cmath>

#include "loader_dem/model.h"

namespace loader_dem {

// The law is written once for a scalar type: double everywhere, except the
// pair contacts under numerics.contact_precision = float (step.h).
template <class Real>
struct ContactKinematicsT {
  Real overlap;    // delta > 0 when touching [m]
  Real v_n;        // relative normal velocity, > 0 separating [m/s]
  Real v_t;        // relative tangential velocity [m/s]
  Real w_rel;      // relative rolling rate [rad/s]
  Real r_eff;      // effective rolling radius [m]
  Real m_eff;      // effective mass for rolling damping [kg] (unused when mu_r = 0)
};

template <class Real>
struct ContactForceT {
  Real f_n;      // normal force, >= 0 with no_tension (repulsive positive) [N]
  Real f_t;      // tangential force opposing v_t [N]
  Real m_roll;   // rolling torque opposing w_rel [N*m]
  bool sliding;
};

template <class Real>
struct ContactParamsT {
  Real k_n, k_s, eta_n, eta_s, mu;  // [N/m], [N/m], [N*s/m], [N*s/m], [-]
  bool no_tension;
  Real mu_r, rolling_damping_ratio;  // [-], [-]
};

using ContactKinematics = ContactKinematicsT<double>;
using ContactForce = ContactForceT<double>;
using ContactParams = ContactParamsT<double>;

template <class Real = double>
ContactParamsT<Real> contact_params(const Material& m, double mu) {
  return {Real(m.k_n), Real(m.k_s), Real(m.eta_n), Real(m.eta_s), Real(mu), m.no_tension,
          Real(m.rolling_friction), Real(m.rolling_damping_ratio)};
}

// Advances the contact's history (spring_t [m], rolling_m [N*m]) by dt and
// returns the forces. Sign convention: f_t acts against v_t, m_roll against w_rel.
// Always inlined: it is the innermost call of the hot loop.
template <class Real>
__attribute__((always_inline)) inline ContactForceT<Real> evaluate_contact(
    const ContactParamsT<Real>& p, const ContactKinematicsT<Real>& k, Real dt, Real& spring_t, Real& rolling_m) {
  ContactForceT<Real> out{};
  Real fn = p.k_n * k.overlap - p.eta_n * k.v_n;
  if (p.no_tension && fn < Real(0)) fn = Real(0);
  out.f_n = fn;

  spring_t += k.v_t * dt;
  Real ft = p.k_s * spring_t + p.eta_s * k.v_t;
  const Real cap = p.mu * std::max(fn, Real(0));
  if (std::abs(ft) > cap) {
    ft = std::copysign(cap, ft);
    spring_t = (ft - p.eta_s * k.v_t) / p.k_s;
    out.sliding = true;
  }
  out.f_t = ft;

  if (p.mu_r > Real(0)) {
    // Ai et al. 2011: k_r = 2.25 k_n mu_r^2 R^2, limit mu_r R f_n.
    const Real kr = Real(2.25) * p.k_n * p.mu_r * p.mu_r * k.r_eff * k.r_eff;
    const Real mlim = p.mu_r * k.r_eff * std::max(fn, Real(0));
    rolling_m += kr * k.w_rel * dt;
    Real damp = Real(0);
    if (std::abs(rolling_m) >= mlim) {
      rolling_m = std::copysign(mlim, rolling_m);
    } else {
      const Real i_r = Real(1.4) * k.m_eff * k.r_eff * k.r_eff;  // Ai's I_r for spheres
      damp = p.rolling_damping_ratio * Real(2) * std::sqrt(i_r * kr) * k.w_rel;
    }
    out.m_roll = rolling_m + damp;
  }
  return out;
}

}  // namespace loader_dem
