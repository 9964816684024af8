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
  // I_r / (m R^2) of the rolling dashpot, a disc rolling about its contact
  // point: 1 + 2/5 for spheres (Ai et al.'s 1.4), 1 + 1/2 for discs [-].
  Real rolling_inertia;
};

using ContactKinematics = ContactKinematicsT<double>;
using ContactForce = ContactForceT<double>;
using ContactParams = ContactParamsT<double>;

template <class Real = double>
ContactParamsT<Real> contact_params(const Material& m, double mu) {
  return {Real(m.k_n), Real(m.k_s), Real(m.eta_n), Real(m.eta_s), Real(mu), m.no_tension,
          Real(m.rolling_friction), Real(m.rolling_damping_ratio),
          Real(m.mass_model == MassModel::kSphere ? 1.4 : 1.5)};
}

// The lanes the pair law runs on: plain doubles here (ScalarLanes), a
// Highway vector of them in pair_kernel.cpp. A Lanes type names its value
// V and mask M and gives constants, compares, selects and the few functions
// the law needs; arithmetic is the value's own + - * /. Each operation is
// exact IEEE (no contraction: the core builds without it), so every
// instantiation gives the same bits.
struct ScalarLanes {
  using V = double;
  using M = bool;
  static double constant(double c) { return c; }
  static bool lt(double a, double b) { return a < b; }
  static bool gt(double a, double b) { return a > b; }
  static bool both(bool a, bool b) { return a & b; }
  static double select(bool m, double a, double b) { return m ? a : b; }
  static double sqrt(double a) { return std::sqrt(a); }
  static double neg(double a) { return -a; }
  static double abs(double a) { return std::fabs(a); }
  static double copysign(double mag, double sign) { return std::copysign(mag, sign); }
};

// The pair law over Lanes (normal_tangential, pair_frame, pair_slot): one
// text, included here for ScalarLanes and once per instruction set into
// pair_kernel.cpp's Highway namespaces, so each copy is compiled for its
// target and all compute the same operations in the same order.
#include "pair_law-inl.h"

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
  const NormalTangentialT<ScalarLanes> nt =
      normal_tangential<ScalarLanes>(p, normal_force_floor(p), k.overlap, k.v_n, k.v_t, dt, spring_t);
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
      const Real i_r = p.rolling_inertia * k.m_eff * k.r_eff * k.r_eff;
      damp = p.rolling_damping_ratio * Real(2) * std::sqrt(i_r * kr) * k.w_rel;
    }
    out.m_roll = rolling_m + damp;
  }
  return out;
}

}  // namespace loader_dem
