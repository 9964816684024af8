// Contact law (contact_law.h) driven directly: fixed cases against the
// formulas in its header, then properties over many random calls.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "contact_law.h"
#include "loader_dem/model.h"

namespace loader_dem {
namespace {

ContactParams paper_params(bool no_tension) {
  Material m;  // Table 1: k = 5e5 N/m, eta = 8 N*s/m
  m.no_tension = no_tension;
  return contact_params(m, 0.59);
}

ContactKinematics kin(double overlap, double v_n, double v_t) {
  ContactKinematics k{};
  k.overlap = overlap;
  k.v_n = v_n;
  k.v_t = v_t;
  k.r_eff = 0.003;
  k.m_eff = 1e-3;
  return k;
}

// f_n = k_n delta - eta_n v_n, exactly (1e-12 relative).
TEST(ContactLaw, NormalSpringDashpot) {
  const ContactParams p = paper_params(true);
  double s = 0, r = 0;
  const ContactForce f = evaluate_contact(p, kin(1e-5, -0.1, 0.0), 1e-5, s, r);
  EXPECT_NEAR(f.f_n, 5e5 * 1e-5 + 8.0 * 0.1, 1e-12 * 5.8);
  EXPECT_EQ(f.f_t, 0.0);
  EXPECT_FALSE(f.sliding);
}

// Separating fast: the dashpot would pull. no_tension clips at exactly 0;
// the literal rule keeps the negative value k delta - eta v_n, and then the
// Coulomb cap is mu * max(f_n, 0) = 0, so no tangential force.
TEST(ContactLaw, NoTensionClipsLiteralRulePulls) {
  const ContactKinematics k = kin(1e-6, 1.0, 0.2);
  double s = 0, r = 0;
  const ContactForce clipped = evaluate_contact(paper_params(true), k, 1e-5, s, r);
  EXPECT_EQ(clipped.f_n, 0.0);
  EXPECT_EQ(clipped.f_t, 0.0);
  s = 0;
  const ContactForce literal = evaluate_contact(paper_params(false), k, 1e-5, s, r);
  EXPECT_NEAR(literal.f_n, 5e5 * 1e-6 - 8.0 * 1.0, 1e-12 * 8.0);
  EXPECT_EQ(literal.f_t, 0.0);
  EXPECT_TRUE(literal.sliding);
}

// Sticking: the spring integrates v_t dt exactly and f_t = k_s s + eta_s v_t.
TEST(ContactLaw, TangentialSpringAccumulates) {
  const ContactParams p = paper_params(true);
  double s = 0, r = 0;
  const double dt = 1e-5, vt = 1e-3;
  ContactForce f{};
  for (int n = 0; n < 10; ++n) f = evaluate_contact(p, kin(1e-4, 0.0, vt), dt, s, r);
  // f_n = 50 N, cap 29.5 N; spring 1e-7 m -> 0.05 N + dashpot 8e-3 N: sticks.
  EXPECT_FALSE(f.sliding);
  EXPECT_NEAR(s, 10 * vt * dt, 1e-12 * 10 * vt * dt);
  EXPECT_NEAR(f.f_t, 5e5 * s + 8.0 * vt, 1e-12);
}

// Sliding: |f_t| = mu f_n and the spring is reset so spring + dashpot = cap.
TEST(ContactLaw, SlidingResetsSpringToCap) {
  const ContactParams p = paper_params(true);
  double s = 1e-3, r = 0;  // 500 N of stored spring, far past the cap
  const double vt = -0.05;
  const ContactForce f = evaluate_contact(p, kin(1e-4, 0.0, vt), 1e-5, s, r);
  const double cap = 0.59 * 50.0;
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(f.f_t, cap, 1e-12 * cap);                    // sign of the trial force (+)
  EXPECT_NEAR(p.k_s * s + p.eta_s * vt, f.f_t, 1e-9 * cap);  // continuity when sticking resumes
}

// Rolling resistance (Ai et al. model C): torque limited by mu_r r_eff f_n.
TEST(ContactLaw, RollingTorqueLimited) {
  Material m;
  m.rolling_friction = 0.1;
  const ContactParams p = contact_params(m, 0.59);
  ContactKinematics k = kin(1e-4, 0.0, 0.0);
  k.w_rel = 50.0;
  double s = 0, r = 0;
  ContactForce f{};
  for (int n = 0; n < 1000; ++n) f = evaluate_contact(p, k, 1e-5, s, r);
  const double mlim = 0.1 * k.r_eff * 50.0;
  EXPECT_NEAR(r, mlim, 1e-12 * mlim);  // saturated at the plastic limit
  EXPECT_NEAR(f.m_roll, mlim, 1e-12 * mlim);  // no dashpot once plastic
}

// Below the cap the rolling dashpot is rolling_damping_ratio x 2 sqrt(I_r
// k_r) w_rel, with I_r the disc's moment about its contact point, (f + 1)
// m R^2 for the mass model's inertia factor f: 7/5 for spheres (Ai et
// al.), 3/2 for discs. One call from zero history: M = k_r w dt + damp.
TEST(ContactLaw, RollingDashpotUsesTheMassModelsInertiaAboutTheContact) {
  for (const MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model;
    model.material.rolling_friction = 0.1;
    model.material.mass_model = mm;
    const ContactParams p = contact_params(model.material, 0.59);
    ContactKinematics k = kin(1e-4, 0.0, 0.0);
    k.w_rel = 1e-3;  // far below the cap
    double s = 0, r = 0;
    const double dt = 1e-5;
    const ContactForce f = evaluate_contact(p, k, dt, s, r);
    const double kr = 2.25 * model.material.k_n * 0.01 * k.r_eff * k.r_eff;
    const double i_r = (1.0 + model.inertia_factor()) * k.m_eff * k.r_eff * k.r_eff;
    const double want = kr * k.w_rel * dt + model.material.rolling_damping_ratio * 2.0 * std::sqrt(i_r * kr) * k.w_rel;
    EXPECT_NEAR(f.m_roll, want, 1e-12 * want) << (mm == MassModel::kSphere ? "sphere" : "disc");
  }
}

// Properties over 20000 random calls with random history:
//  - no_tension: f_n >= 0 exactly;
//  - always |f_t| <= mu max(f_n, 0) (1e-12 relative + 1e-15 N);
//  - sticking: spring_out = spring_in + v_t dt (1e-12 relative) and
//    f_t = k_s spring_out + eta_s v_t;
//  - sliding: |f_t| = cap, sign(f_t) = sign of the trial force
//    k_s (spring_in + v_t dt) + eta_s v_t, and k_s spring_out + eta_s v_t = f_t;
//  - from an empty history, f_t has the sign of v_t (it opposes the slip);
//  - |rolling_m| <= mu_r r_eff max(f_n, 0) after every call.
TEST(ContactLaw, RandomCallsKeepCoulombAndNoTension) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  int slid = 0, stuck = 0, clipped = 0;
  for (int n = 0; n < 20000; ++n) {
    Material m;
    m.k_n = std::pow(10.0, 3 + 4 * u01(rng));
    m.k_s = std::pow(10.0, 3 + 4 * u01(rng));
    m.eta_n = 20 * u01(rng);
    m.eta_s = 20 * u01(rng);
    m.no_tension = n % 3 != 0;
    m.rolling_friction = n % 2 ? 0.0 : 0.3 * u01(rng);
    const double mu = 1.2 * u01(rng);
    const ContactParams p = contact_params(m, mu);
    ContactKinematics k = kin(1e-4 * u01(rng), 2.0 * u(rng), 2.0 * u(rng));
    k.w_rel = 100.0 * u(rng);
    const double dt = 1e-5 * (0.1 + u01(rng));
    const bool empty = n % 5 == 0;
    double spring = empty ? 0.0 : 1e-3 * u(rng);
    double roll = empty ? 0.0 : 1e-3 * u(rng);
    const double spring_in = spring;
    const ContactForce f = evaluate_contact(p, k, dt, spring, roll);
    const double fn_pos = std::max(f.f_n, 0.0);
    const double cap = mu * fn_pos;
    if (m.no_tension) {
      ASSERT_GE(f.f_n, 0.0) << n;
    }
    if (f.f_n == 0.0) ++clipped;
    ASSERT_LE(std::abs(f.f_t), cap * (1 + 1e-12) + 1e-15) << n;
    const double trial = p.k_s * (spring_in + k.v_t * dt) + p.eta_s * k.v_t;
    if (f.sliding) {
      ++slid;
      ASSERT_NEAR(std::abs(f.f_t), cap, 1e-12 * cap) << n;
      if (cap > 0) {
        ASSERT_EQ(std::signbit(f.f_t), std::signbit(trial)) << n;
      }
      ASSERT_NEAR(p.k_s * spring + p.eta_s * k.v_t, f.f_t,
                  1e-9 * (std::abs(f.f_t) + p.eta_s * std::abs(k.v_t))) << n;
    } else {
      ++stuck;
      ASSERT_NEAR(spring, spring_in + k.v_t * dt, 1e-12 * (std::abs(spring_in) + std::abs(k.v_t * dt))) << n;
      ASSERT_NEAR(f.f_t, trial, 1e-12 * (std::abs(trial) + 1e-12)) << n;
    }
    if (empty && k.v_t != 0.0 && f.f_t != 0.0) {
      ASSERT_EQ(std::signbit(f.f_t), std::signbit(k.v_t)) << n;
    }
    if (p.mu_r > 0) {
      ASSERT_LE(std::abs(roll), p.mu_r * k.r_eff * fn_pos * (1 + 1e-12) + 1e-18) << n;
    }
  }
  // The random draw exercised every branch.
  EXPECT_GT(slid, 1000);
  EXPECT_GT(stuck, 1000);
  EXPECT_GT(clipped, 100);
}

}  // namespace
}  // namespace loader_dem
