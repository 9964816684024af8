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
#include <limits>

#include "loader_dem/model.h"

namespace loader_dem {

// The law is written once, as templates over its scalar type; the engine
// instantiates them for double only.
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

// The normal and tangential law, written once and branch-free (selects
// only), so the scalar loops call it and the vectorized pair loop
// (contacts.cpp) compiles it into vector lanes: the same operations in the
// same order either way, hence the same bits (the core builds without
// floating-point contraction). fn_floor is 0 under no_tension (the dashpot
// never pulls) and -inf for the paper's literal rule; `spring` is the
// tangential spring before the step [m].
template <class Real>
struct NormalTangentialT {
  Real f_n;     // [N]
  Real f_t;     // [N]
  Real spring;  // tangential spring after the step [m]
  bool sliding;
};

template <class Real>
__attribute__((always_inline)) inline NormalTangentialT<Real> normal_tangential(
    const ContactParamsT<Real>& p, Real fn_floor, Real overlap, Real v_n, Real v_t, Real dt, Real spring) {
  const Real fn_raw = p.k_n * overlap - p.eta_n * v_n;
  const Real fn = fn_raw < fn_floor ? fn_floor : fn_raw;
  const Real stick = spring + v_t * dt;
  const Real ft_stick = p.k_s * stick + p.eta_s * v_t;
  const Real cap = p.mu * (fn > Real(0) ? fn : Real(0));
  const Real ft_slide = std::copysign(cap, ft_stick);
  const bool sliding = std::fabs(ft_stick) > cap;
  const Real ft = sliding ? ft_slide : ft_stick;
  // While sliding the spring is reset so that spring + dashpot equals the cap.
  const Real spring_new = sliding ? (ft_slide - p.eta_s * v_t) / p.k_s : stick;
  return {fn, ft, spring_new, sliding};
}

template <class Real>
inline Real normal_force_floor(const ContactParamsT<Real>& p) {
  return p.no_tension ? Real(0) : -std::numeric_limits<Real>::infinity();
}

// Advances the contact's history (spring_t [m], rolling_m [N*m]) by dt and
// returns the forces: normal_tangential, then rolling resistance when mu_r > 0.
// Sign convention: f_t acts against v_t, m_roll against w_rel.
template <class Real>
__attribute__((always_inline)) inline ContactForceT<Real> evaluate_contact(
    const ContactParamsT<Real>& p, const ContactKinematicsT<Real>& k, Real dt, Real& spring_t, Real& rolling_m) {
  const NormalTangentialT<Real> nt = normal_tangential(p, normal_force_floor(p), k.overlap, k.v_n, k.v_t, dt, spring_t);
  spring_t = nt.spring;
  ContactForceT<Real> out{};
  out.f_n = nt.f_n;
  out.f_t = nt.f_t;
  out.sliding = nt.sliding;
  const Real fn = nt.f_n;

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
