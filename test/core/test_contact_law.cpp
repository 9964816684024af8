// Contact law (contact_law.h) driven directly: fixed cases against the
// formulas in its header, a steady slip-stick cycle, then properties over
// many random calls; and the rolling spring, dashpot and slider through the
// full step against the damped oscillator they make.
#include "fixtures.h"
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "contact_law.h"
#include "loader_dem/model.h"
#include "stages.h"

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

// A steady slip-stick cycle of the tangential spring, eta_s = 0 so the
// force is the spring's alone: at a constant overlap (f_n = k_n delta, cap
// F_c = mu f_n) the contact is driven through u(t) = U sin(w t), U = 5 F_c
// / k_s, 20000 steps a cycle, each step's v_t = (u_{n+1} - u_n) / dt so the
// spring integrates u. From the first reversal on every half cycle is the
// same elastic-perfectly plastic branch: leaving a reversal at u_rev = +-U
// with s = +-F_c / k_s, the spring sticks, s = +-F_c / k_s + (u - u_rev),
// until it reaches the opposite cap at u = +-(U - 2 F_c / k_s), then
// slides there: s = clamp(+-F_c / k_s + u - u_rev, -F_c / k_s, F_c / k_s)
// at every step (1e-9 of F_c / k_s: rounding of the increments). The force's
// work per cycle, the loop's area, is 4 F_c (U - F_c / k_s), the same every
// cycle; 1e-3: the steps' increments du = 2 pi U / 20000 enter the sum at
// first order (du / (U - F_c / k_s) = 4e-4).
TEST(ContactLaw, SteadySlipStickCycleFollowsTheElasticPlasticLoop) {
  Material m;
  m.eta_s = 0.0;
  const ContactParams p = contact_params(m, 0.59);
  const double overlap = 1e-5, f_c = 0.59 * m.k_n * overlap, s_c = f_c / m.k_s;
  const double amp = 5 * s_c, w = 2 * M_PI * 50.0;
  const int per_cycle = 20000;
  const double dt = 2 * M_PI / w / per_cycle;
  double spring = 0, roll = 0, u_rev = 0, s_rev = 0;
  int dir = 0;  // the sign of the current half cycle's motion, 0 before the first reversal
  std::vector<double> work(3, 0.0);
  for (int n = 0; n < 3 * per_cycle; ++n) {
    const double u0 = amp * std::sin(w * n * dt), u1 = amp * std::sin(w * (n + 1) * dt);
    const double v = (u1 - u0) / dt;
    const int d = v > 0 ? 1 : -1;
    if (n > 0 && d != dir) {  // a reversal at u0
      if (dir != 0) {
        u_rev = u0;
        s_rev = dir * s_c;
      }
      dir = d;
    }
    const ContactForce f = evaluate_contact(p, kin(overlap, 0.0, v), dt, spring, roll);
    ASSERT_NEAR(f.f_t, m.k_s * spring, 1e-12 * f_c) << n;
    if (u_rev != 0.0) {
      const double want = std::clamp(s_rev + (u1 - u_rev), -s_c, s_c);
      ASSERT_NEAR(spring, want, 1e-9 * s_c) << n;
    }
    work[n / per_cycle] += f.f_t * v * dt;
  }
  const double area = 4 * f_c * (amp - s_c);
  std::printf("closed form: slip-stick loop work per cycle: measured %.6g, formula %.6g\n", work[2], area);
  EXPECT_NEAR(work[1], area, 1e-3 * area);
  EXPECT_NEAR(work[2], area, 1e-3 * area);
  EXPECT_NEAR(work[1], work[2], 1e-9 * area);  // steady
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

// The rolling spring, dashpot and slider (Ai et al. 2011, model C) through
// the full step, on a disc resting on the floor (no drag, sleep off). The
// floor contact's couple is M = k_r theta + c_r theta', theta the angle
// rolled since the contact's spring was zero, with k_r = 2.25 k_n mu_r^2
// R^2 (contact_law.h; R = r and m* = m for a wall) and c_r = zeta 2
// sqrt(I_r k_r), I_r = (1 + f) m r^2. Rolling without slip (the tangential
// spring sticks, x = -r theta), the floor's friction F and the couple give
//   m x'' = F,   f m r^2 theta'' = r F - M
//   =>  (1 + f) m r^2 theta'' + c_r theta' + k_r theta = 0:
// a damped oscillator with omega_n = sqrt(k_r / I_r) and damping ratio
// zeta = rolling_damping_ratio. Its successive maxima of M fall by the log
// decrement 2 pi zeta / sqrt(1 - zeta^2) and come T_d = 2 pi / (omega_n
// sqrt(1 - zeta^2)) apart. The tangential spring is not rigid: it sits in
// series with the rolling spring, and the two degrees of freedom (x,
// theta) with k_s, eta_s, k_r, c_r have a slow mode whose decrement is low
// by about eps and whose period is long by less than eps / 2, eps = k_r /
// ((1 + f) k_s r^2) = 2.25 mu_r^2 k_n / ((1 + f) k_s) (6.4e-4 for spheres
// at mu_r = 0.02). coupled_slow_mode computes that mode exactly.
struct Mode {
  double decrement, period;  // log decrement [-] and damped period [s]
};

// The slow eigenmode of m x'' = F, f m r^2 theta'' = r F - k_r theta - c_r
// theta' with F = -k_s u - eta_s u', u = x + r theta (the contact's slip).
Mode coupled_slow_mode(double m, double f, double r, double k_s, double eta_s, double k_r, double c_r) {
  Eigen::Matrix2d mass = Eigen::Vector2d(m, f * m * r * r).asDiagonal(), k, c;
  k << k_s, k_s * r, k_s * r, k_s * r * r + k_r;
  c << eta_s, eta_s * r, eta_s * r, eta_s * r * r + c_r;
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  a.topRightCorner<2, 2>().setIdentity();
  a.bottomLeftCorner<2, 2>() = -mass.inverse() * k;
  a.bottomRightCorner<2, 2>() = -mass.inverse() * c;
  const Eigen::Vector4cd ev = Eigen::EigenSolver<Eigen::Matrix4d>(a).eigenvalues();
  std::complex<double> slow(0, std::numeric_limits<double>::infinity());
  for (int q = 0; q < 4; ++q)
    if (ev[q].imag() > 0 && ev[q].imag() < slow.imag()) slow = ev[q];
  return {2 * M_PI * -slow.real() / slow.imag(), 2 * M_PI / slow.imag()};
}

struct RollingRun {
  std::vector<double> t, couple;  // after each step: time [s], the floor contact's rolling spring M [N*m]
  double max_spring_force = 0;    // largest |k_s s| of the floor contact [N]
  double kr = 0, i_r = 0, m = 0;  // k_r [N*m/rad], I_r [kg*m^2], the disc's mass [kg]
  Mode coupled{};                 // coupled_slow_mode of this run's disc
};

RollingRun roll_on_floor(MassModel mm, double mu_r, double zeta, double omega0_over_limit, double t_end) {
  Model model = test_fixtures::floor_model();
  model.dt = 1e-6;
  model.material.mass_model = mm;
  model.material.air_drag = 0.0;
  model.material.rolling_friction = mu_r;
  model.material.rolling_damping_ratio = zeta;
  constexpr double r = test_fixtures::kR, g = 9.81;
  RollingRun run;
  run.m = model.mass(r);
  run.kr = 2.25 * model.material.k_n * mu_r * mu_r * r * r;
  run.i_r = (1.0 + model.inertia_factor()) * run.m * r * r;
  run.coupled = coupled_slow_mode(run.m, model.inertia_factor(), r, model.material.k_s, model.material.eta_s, run.kr,
                                  zeta * 2 * std::sqrt(run.i_r * run.kr));
  // A start at theta = 0 spinning omega0 gives |M| up to about k_r omega0 /
  // omega_n: omega0_over_limit = 1 would just reach the slider's limit.
  const double m_lim = mu_r * r * run.m * g, omega_n = std::sqrt(run.kr / run.i_r);
  const double omega0 = omega0_over_limit * m_lim * omega_n / run.kr;
  State s = test_fixtures::empty_state();
  s.add_particle(model, 0.0, r - run.m * g / model.material.k_n, r, -omega0 * r, 0.0, omega0);
  Scratch sc;
  const int n = int(std::llround(t_end / model.dt));
  for (int k = 0; k < n; ++k) {
    step(model, s, sc, s.bucket);
    if (s.wall_pairs.size() != 1u) {
      ADD_FAILURE() << "the floor contact is gone at step " << k;
      return run;
    }
    run.t.push_back(s.time);
    run.couple.push_back(s.wall_pairs[0].rolling_m);
    run.max_spring_force = std::max(run.max_spring_force, std::abs(model.material.k_s * s.wall_pairs[0].spring_t));
  }
  return run;
}

void report(const std::string& what, double measured, double formula) {
  std::printf("closed form: %s: measured %.6g, formula %.6g, relative error %.2g\n", what.c_str(), measured, formula,
              measured / formula - 1.0);
}

// Below the slider's limit (the start's spin gives half of it): the log
// decrement of successive maxima of M and the period, for both mass models
// and zeta = 0.05 and 0.3. Against the closed form within 2 eps (the
// tangential spring's coupling); against the coupled slow mode within
// 2e-4 (the scheme: O(zeta omega dt) in the dashpot's decay, omega dt =
// 4e-4 at dt = 1e-6). The contact sticks throughout: its friction is
// about M / ((1 + f) r), below mu_r m g / (1 + f), a tenth of the cap at most.
TEST(RollingSpring, LogDecrementAndPeriodOfTheDampedOscillator) {
  const double mu_r = 0.02;
  for (const MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    for (const double zeta : {0.05, 0.3}) {
      Model probe;
      probe.material.mass_model = mm;
      const double f = probe.inertia_factor();
      const double eps = 2.25 * mu_r * mu_r * probe.material.k_n / ((1 + f) * probe.material.k_s);
      const std::string name =
          std::string(mm == MassModel::kSphere ? "sphere" : "disc") + ", zeta " + std::to_string(zeta);
      SCOPED_TRACE(name);
      const double omega_n0 =
          std::sqrt(2.25 * probe.material.k_n * mu_r * mu_r / ((1 + f) * probe.mass(test_fixtures::kR)));
      const double t_d0 = 2 * M_PI / (omega_n0 * std::sqrt(1 - zeta * zeta));
      const RollingRun run = roll_on_floor(mm, mu_r, zeta, 0.5, 2.6 * t_d0);
      ASSERT_FALSE(run.couple.empty());
      const double omega_n = std::sqrt(run.kr / run.i_r);
      ASSERT_NEAR(omega_n, omega_n0, 1e-12 * omega_n0);
      const test_fixtures::Oscillation o = test_fixtures::oscillation(run.t, run.couple);
      ASSERT_GE(o.peak.size(), 4u);
      ASSERT_GE(o.up_cross.size(), 2u);
      // Elastic throughout: below the slider's limit, and the floor contact sticks.
      const double m_lim = mu_r * test_fixtures::kR * run.m * 9.81;
      EXPECT_LT(std::abs(o.peak[0]), 0.6 * m_lim);
      EXPECT_LT(run.max_spring_force, 0.1 * 0.59 * run.m * 9.81);
      const double decrement = 2 * M_PI * zeta / std::sqrt(1 - zeta * zeta);
      const double t_d = 2 * M_PI / (omega_n * std::sqrt(1 - zeta * zeta));
      const double measured = std::log(o.peak[0] / o.peak[2]), period = o.up_cross[1] - o.up_cross[0];
      report("rolling log decrement, " + name, measured, decrement);
      report("rolling log decrement against the coupled mode, " + name, measured, run.coupled.decrement);
      report("rolling period, " + name, period, t_d);
      report("rolling period against the coupled mode, " + name, period, run.coupled.period);
      EXPECT_NEAR(measured, decrement, 2 * eps * decrement);
      EXPECT_NEAR(measured, run.coupled.decrement, 2e-4 * decrement);
      // Half a cycle apart the extrema alternate in sign and fall by half the decrement.
      EXPECT_NEAR(std::log(-o.peak[0] / o.peak[1]), 0.5 * run.coupled.decrement, 2e-4 * decrement);
      EXPECT_NEAR(period, t_d, eps * t_d);
      EXPECT_NEAR(period, run.coupled.period, 2e-4 * t_d);
    }
  }
}

// Above the limit (the start's spin would reach three times it): the
// couple saturates at the slider's limit mu_r R f_n, f_n = m g for the
// resting disc (1e-9: the normal spring's rounding), and the dashpot is
// off there. Once the spin stops the spring unloads elastically from the
// cap, a free oscillation starting at rest from M = mu_r R m g, so the
// next extremum is -mu_r R m g exp(-d / 2), d the decrement: within 2 eps
// of d's closed form, 2e-4 of the coupled mode's (as above). The contact
// sticks with a tenfold margin (the dashpot's switch at the cap jolts the
// tangential spring, so more than the steady M / ((1 + f) r)).
TEST(RollingSpring, SaturatesAtTheSlidersLimitAndUnloadsElastically) {
  const double mu_r = 0.02, zeta = 0.3;
  for (const MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    SCOPED_TRACE(mm == MassModel::kSphere ? "sphere" : "disc");
    Model probe;
    probe.material.mass_model = mm;
    const double f = probe.inertia_factor();
    const double eps = 2.25 * mu_r * mu_r * probe.material.k_n / ((1 + f) * probe.material.k_s);
    const RollingRun run = roll_on_floor(mm, mu_r, zeta, 3.0, 0.04);
    ASSERT_FALSE(run.couple.empty());
    const double m_lim = mu_r * test_fixtures::kR * run.m * 9.81;
    size_t capped = 0, last_capped = 0;
    double largest = 0;
    for (size_t k = 0; k < run.couple.size(); ++k) {
      largest = std::max(largest, std::abs(run.couple[k]));
      if (std::abs(run.couple[k]) > (1 - 1e-9) * m_lim) {
        ++capped;
        last_capped = k;
      }
    }
    report("rolling slider limit, f = " + std::to_string(f), largest, m_lim);
    EXPECT_NEAR(largest, m_lim, 1e-9 * m_lim);
    EXPECT_GT(capped, 100u);  // it stayed at the cap while the spin ran down
    const test_fixtures::Oscillation o = test_fixtures::oscillation(run.t, run.couple, last_capped + 1);
    ASSERT_GE(o.peak.size(), 1u);
    const double d = 2 * M_PI * zeta / std::sqrt(1 - zeta * zeta);
    const double want = -m_lim * std::exp(-d / 2), coupled = -m_lim * std::exp(-run.coupled.decrement / 2);
    report("rolling unloading from the cap, f = " + std::to_string(f), o.peak[0], want);
    report("rolling unloading from the cap against the coupled mode, f = " + std::to_string(f), o.peak[0], coupled);
    EXPECT_NEAR(o.peak[0], want, 2 * eps * d / 2 * m_lim);
    EXPECT_NEAR(o.peak[0], coupled, 2e-4 * d / 2 * m_lim);
    EXPECT_LT(run.max_spring_force, 0.1 * 0.59 * run.m * 9.81);  // the floor contact stuck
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
