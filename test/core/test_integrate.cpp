// Integrator (semi-implicit Euler) and body forces through the full step:
// one exact step, free fall with linear drag, rolling and slipping down an
// incline, and energy conservation of elastic frictionless discs in a box;
// its two loops (vectors over every disc, the awake list) bit for bit, and
// the domain flag the guard reads.
#include "fixtures.h"
#include <gtest/gtest.h>

#include <stdlib.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <random>
#include <string>
#include <utility>

#include "loader_dem/energy.h"
#include "loader_dem/scene.h"
#include "loader_dem/scene_file.h"
#include "pair_kernel.h"
#include "stages.h"

namespace loader_dem {
namespace {

constexpr double kR = 0.006;  // d = 12 mm
constexpr double kG = 9.81;

using test_fixtures::empty_state;

// Prints a closed-form check's measured value next to its formula's: the
// numbers docs/physics.md's Validation table quotes.
void report(const std::string& what, double measured, double formula) {
  std::printf("closed form: %s: measured %.6g, formula %.6g, relative error %.2g\n", what.c_str(), measured, formula,
              measured / formula - 1.0);
}

Model no_bucket_model() {
  Model m;
  m.has_bucket = false;
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  return m;
}

// The loop over every disc in vectors (on each instruction set this CPU
// has) and the loop over the awake list give the same bits; sleepers keep
// theirs; Scratch::left_domain is set exactly when an awake disc ends
// outside the domain or non-finite. 203 discs (not a multiple of any lane
// count), a third asleep and a run of 32 sleepers (whole vectors that the
// vector loop skips), random velocities and forces.
TEST(Integrate, VectorLoopEqualsAwakeListBitForBit) {
  const Model model = no_bucket_model();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s0 = empty_state();
  for (int k = 0; k < 203; ++k)
    s0.add_particle(model, 0.5 + 0.4 * u(rng), 0.5 + 0.4 * u(rng), kR, u(rng), u(rng), 30.0 * u(rng));
  for (int k = 0; k < s0.size(); ++k) {
    if (k % 3 != 0 && (k < 40 || k >= 72)) continue;
    s0.asleep[k] = 1;
    s0.vx[k] = s0.vy[k] = s0.omega[k] = 0.0;
  }
  std::vector<double> fx(s0.size()), fy(s0.size()), tq(s0.size());
  for (int k = 0; k < s0.size(); ++k) {
    fx[k] = 0.1 * u(rng);
    fy[k] = 0.1 * u(rng);
    tq[k] = 1e-4 * u(rng);
  }
  auto run = [&](State s, double all_awake, double x_of_last) {
    Scratch sc;
    stage_neighbours(model, s, sc);  // the awake list and flags
    sc.fx = fx;
    sc.fy = fy;
    sc.torque = tq;
    s.x[s.size() - 1] = x_of_last;
    sc.tuning.integrate_all_awake = all_awake;
    stage_integrate(model, s, sc);
    return std::make_pair(s, sc.left_domain);
  };
  const std::vector<std::string> targets = pair_kernel_targets();  // Highway's dispatch, shared
  for (const std::string& t : targets) {
    SCOPED_TRACE(t);
    ASSERT_TRUE(force_pair_kernel_target(t));
    for (double x_last : {0.5, 5.0, std::nan("")}) {
      const auto list = run(s0, 2.0, x_last), all = run(s0, 0.0, x_last);
      for (int k = 0; k < s0.size(); ++k) {
        const bool nan_x = std::isnan(x_last) && k == s0.size() - 1;
        if (!nan_x) EXPECT_EQ(all.first.x[k], list.first.x[k]) << k;
        EXPECT_EQ(all.first.y[k], list.first.y[k]) << k;
        EXPECT_EQ(all.first.vx[k], list.first.vx[k]) << k;
        EXPECT_EQ(all.first.vy[k], list.first.vy[k]) << k;
        EXPECT_EQ(all.first.omega[k], list.first.omega[k]) << k;
        EXPECT_EQ(all.first.angle[k], list.first.angle[k]) << k;
        if (s0.asleep[k]) EXPECT_EQ(all.first.x[k], s0.x[k]) << k;
      }
      EXPECT_EQ(list.second, x_last != 0.5);
      EXPECT_EQ(all.second, x_last != 0.5);
    }
  }
  ASSERT_TRUE(force_pair_kernel_target(""));
}

// Integrate's loops (over every disc, and over the awake list) tick the
// rest clocks between the sleep stage's checks: after integrate and the
// sleep stage each awake disc's clock is float(dt) later in float
// arithmetic (bit for bit) or +0 where its new velocity is at least
// sleep.speed (centre or rim), a sleeper's is unchanged, and both loops
// give the same state. On a check step integrate leaves the clocks to the
// sleep stage. 203 discs as above, every target.
TEST(Integrate, VectorLoopTicksTheRestClocks) {
  Model model = no_bucket_model();
  model.sleep.enabled = true;
  model.sleep.speed = 0.7;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s0 = empty_state();
  for (int k = 0; k < 203; ++k)
    s0.add_particle(model, 0.5 + 0.4 * u(rng), 0.5 + 0.4 * u(rng), kR, u(rng), u(rng), 150.0 * u(rng));
  for (int k = 0; k < s0.size(); ++k) {
    s0.rest_time[k] = float(0.01 * (1.0 + u(rng)));
    if (k % 3 != 0 && (k < 40 || k >= 72)) continue;
    s0.asleep[k] = 1;
    s0.vx[k] = s0.vy[k] = s0.omega[k] = 0.0;
  }
  std::vector<double> fx(s0.size()), fy(s0.size()), tq(s0.size());
  for (int k = 0; k < s0.size(); ++k) {
    fx[k] = 0.1 * u(rng);
    fy[k] = 0.1 * u(rng);
    tq[k] = 1e-4 * u(rng);
  }
  auto run = [&](int64_t at_step, double all_awake, int64_t* ticked_at) {
    State s = s0;
    s.step = at_step;
    Scratch sc;
    stage_neighbours(model, s, sc);
    sc.fx = fx;
    sc.fy = fy;
    sc.torque = tq;
    sc.tuning.integrate_all_awake = all_awake;
    stage_integrate(model, s, sc);
    *ticked_at = sc.rest_clocks_step;
    stage_sleep(model, s, sc);
    return s;
  };
  const double v2 = model.sleep.speed * model.sleep.speed;
  for (const std::string& t : pair_kernel_targets()) {
    SCOPED_TRACE(t);
    ASSERT_TRUE(force_pair_kernel_target(t));
    for (const int64_t at : {int64_t(1), int64_t(200)}) {  // between checks, and a check step
      int64_t by_all = 0, by_list = 0;
      const State all = run(at, 0.0, &by_all), list = run(at, 2.0, &by_list);
      EXPECT_EQ(by_all, at == 1 ? 1 : -1);
      EXPECT_EQ(by_list, at == 1 ? 1 : -1);
      EXPECT_EQ(all.hash(), list.hash());
      int fast = 0, resting = 0;
      for (int k = 0; k < s0.size(); ++k) {
        uint32_t got, want_bits;
        std::memcpy(&got, &all.rest_time[k], 4);
        float want = s0.rest_time[k];
        if (!s0.asleep[k]) {
          const double spin = all.omega[k] * all.radius[k];
          const bool moving = all.vx[k] * all.vx[k] + all.vy[k] * all.vy[k] >= v2 || spin * spin >= v2;
          want = moving ? 0.0f : s0.rest_time[k] + float(model.dt);
          (moving ? fast : resting) += 1;
        }
        std::memcpy(&want_bits, &want, 4);
        EXPECT_EQ(got, want_bits) << k;
        EXPECT_EQ(all.rest_time[k], list.rest_time[k]) << k;
      }
      EXPECT_GT(fast, 20);
      EXPECT_GT(resting, 20);
    }
  }
  ASSERT_TRUE(force_pair_kernel_target(""));
}

// v += a dt, then x += v dt with the new v (exact to rounding, 1e-15).
TEST(Integrate, SemiImplicitEulerOneStep) {
  Model model = no_bucket_model();
  model.material.air_drag = 0.0;
  State s = empty_state();
  s.add_particle(model, 0.1, 0.2, kR, 0.3, 0.4, 5.0);
  Scratch sc;
  const double dt = model.dt;
  step(model, s, sc, s.bucket);
  const double vy = 0.4 - kG * dt;
  EXPECT_DOUBLE_EQ(s.vx[0], 0.3);
  EXPECT_NEAR(s.vy[0], vy, 1e-15);
  EXPECT_NEAR(s.x[0], 0.1 + 0.3 * dt, 1e-15);
  EXPECT_NEAR(s.y[0], 0.2 + vy * dt, 1e-15);
  EXPECT_NEAR(s.angle[0], 5.0 * dt, 1e-15);
  EXPECT_DOUBLE_EQ(s.omega[0], 5.0);
  EXPECT_NEAR(s.time, dt, 1e-20);
  EXPECT_EQ(s.step, 1);
}

// Sphere mass model: m = rho 4/3 pi r^3, I = 2/5 m r^2; disc: m = rho pi r^2 t,
// I = 1/2 m r^2 (1e-12 relative).
TEST(Integrate, MassModels) {
  Model model;
  const double r = 0.006, rho = model.material.density;
  const double ms = rho * 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(model.mass(r), ms, 1e-12 * ms);
  EXPECT_NEAR(model.inertia(r), 0.4 * ms * r * r, 1e-12 * ms * r * r);
  model.material.mass_model = MassModel::kDisc;
  model.material.thickness = 0.01;
  const double md = rho * M_PI * r * r * 0.01;
  EXPECT_NEAR(model.mass(r), md, 1e-12 * md);
  EXPECT_NEAR(model.inertia(r), 0.5 * md * r * r, 1e-12 * md * r * r);
  EXPECT_DOUBLE_EQ(model.inertia_factor(), 0.5);
}

// Free fall with linear drag c (force -c v), from rest:
//   v(t) = -(m g / c) (1 - exp(-c t / m)),
//   y(t) = y0 - (m g / c) (t - (m / c) (1 - exp(-c t / m))).
// The paper's drag c = 0.1 N*s/m on a 12 mm sphere (m = 2.26 g) gives
// m / c = 23 ms, so 0.1 s spans 4.4 time constants. Semi-implicit Euler at
// dt = 1e-5 is off by O(c dt / m) = 4e-4: tolerance 1e-3 of m g / c for v and
// 1e-3 of the fallen distance plus one step of travel (v_T dt) for y. Also without drag: v = -g t exactly.
TEST(Integrate, FreeFallWithLinearDrag) {
  Model model = no_bucket_model();
  model.material.air_drag = 0.1;
  State s = empty_state();
  s.add_particle(model, 0.0, 1.0, kR);
  Scratch sc;
  const double m = model.mass(kR), c = model.material.air_drag, vt = m * kG / c;
  int checks = 0;
  for (int n = 1; n <= 10000; ++n) {
    step(model, s, sc, s.bucket);
    if (n % 1000 != 0) continue;
    const double t = s.time;
    const double ex = 1.0 - std::exp(-c * t / m);
    const double v = -vt * ex;
    const double fallen = vt * (t - m / c * ex);
    ASSERT_NEAR(s.vy[0], v, 1e-3 * vt) << "t = " << t;
    // x += v_new dt leads the exact path by up to one step of travel, v_T dt.
    ASSERT_NEAR(1.0 - s.y[0], fallen, 1e-3 * fallen + vt * model.dt) << "t = " << t;
    ++checks;
  }
  EXPECT_EQ(checks, 10);
  report("free fall with drag: v(0.1 s)", s.vy[0], -vt * (1.0 - std::exp(-c * s.time / m)));
  // The drag really matters here: at 0.1 s the disc is near terminal speed,
  // far below the drag-free g t.
  EXPECT_LT(std::abs(s.vy[0]), 0.25 * kG * 0.1);

  model.material.air_drag = 0.0;
  State f = empty_state();
  f.add_particle(model, 0.0, 1.0, kR);
  Scratch sf;
  for (int n = 0; n < 1000; ++n) step(model, f, sf, f.bucket);
  EXPECT_NEAR(f.vy[0], -kG * f.time, 1e-12);
}

// A disc released on an incline at angle theta (floor segment descending
// towards +x, gravity on, no drag), with f = I / (m r^2):
//   rolling (mu >= f tan(theta) / (1 + f)): a = g sin(theta) / (1 + f) and
//     omega r = -v (clockwise while rolling towards +x);
//   slipping (smaller mu): a = g (sin(theta) - mu cos(theta)) and the angular
//     acceleration is -mu m g cos(theta) r / I = -mu g cos(theta) / (f r).
// Accelerations are measured from velocities at 0.05 s and 0.2 s (after the
// contact-spring transient has died out); tolerance 1 %.
struct InclineResult {
  double a, alpha, v, omega_r;
};

InclineResult incline(MassModel mm, double mu, double theta) {
  Model model = no_bucket_model();
  model.material.mass_model = mm;
  model.material.air_drag = 0.0;
  model.material.friction_wall = mu;
  const Vec2 dir(std::cos(theta), -std::sin(theta)), nrm(std::sin(theta), std::cos(theta));
  model.walls = {Polyline{{Vec2(0.0, 0.0), Vec2(dir * 0.6)}}};
  State s = empty_state();
  const double m = model.mass(kR);
  const double overlap = m * kG * std::cos(theta) / model.material.k_n;  // static
  const Vec2 c = dir * 0.02 + nrm * (kR - overlap);
  s.add_particle(model, c.x(), c.y(), kR);
  Scratch sc;
  double v1 = 0, w1 = 0;
  for (int n = 1; n <= 20000; ++n) {
    const StepReport r = step(model, s, sc, s.bucket);
    EXPECT_EQ(r.contacts, 1);
    if (n == 5000) {
      v1 = Vec2(s.vx[0], s.vy[0]).dot(dir);
      w1 = s.omega[0];
    }
  }
  const double v2 = Vec2(s.vx[0], s.vy[0]).dot(dir);
  return {(v2 - v1) / 0.15, (s.omega[0] - w1) / 0.15, v2, s.omega[0] * kR};
}

TEST(Incline, RollingWithoutSlip) {
  const double theta = 20.0 * M_PI / 180.0;
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model;
    model.material.mass_model = mm;
    const double f = model.inertia_factor();
    const double mu = 0.59;
    ASSERT_GE(mu, f * std::tan(theta) / (1 + f));
    const InclineResult r = incline(mm, mu, theta);
    const double a = kG * std::sin(theta) / (1 + f);
    report("incline 20 deg rolling a, f = " + std::to_string(f), r.a, a);
    EXPECT_NEAR(r.a, a, 0.01 * a) << "f = " << f;
    EXPECT_NEAR(r.omega_r, -r.v, 0.01 * r.v) << "f = " << f;
  }
}

TEST(Incline, SlippingAtCoulombLimit) {
  const double theta = 20.0 * M_PI / 180.0;
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model;
    model.material.mass_model = mm;
    const double f = model.inertia_factor();
    const double mu = 0.05;
    ASSERT_LT(mu, f * std::tan(theta) / (1 + f));
    const InclineResult r = incline(mm, mu, theta);
    const double a = kG * (std::sin(theta) - mu * std::cos(theta));
    const double alpha = -mu * kG * std::cos(theta) / (f * kR);
    report("incline 20 deg slipping a, f = " + std::to_string(f), r.a, a);
    EXPECT_NEAR(r.a, a, 0.01 * a) << "f = " << f;
    EXPECT_NEAR(r.alpha, alpha, 0.01 * std::abs(alpha)) << "f = " << f;
    EXPECT_GT(r.v, -r.omega_r * 1.1);  // it really slips
  }
}

// At the roll/slip threshold: a free disc on an incline rolls without
// slipping while the friction rolling needs, m g sin(theta) f / (1 + f),
// stays under the Coulomb cap mu m g cos(theta), i.e. below
//   tan(theta*) = mu (1 + f) / f
// (64.2 deg for spheres, 60.5 deg for discs at mu = 0.59), and slips above.
// 2 deg either side. At the threshold the two accelerations meet, so the
// spin tells the regimes apart. Tolerance 1e-6 (of g, of v): measured from
// 0.05 s on, when the start's tangential transient has decayed (e^-300),
// rolling keeps the spring's deflection constant (omega r = -v) and sliding
// holds f_t at mu f_n.
TEST(Incline, RollsBelowAndSlipsAboveTheThreshold) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model;
    model.material.mass_model = mm;
    const double f = model.inertia_factor(), mu = 0.59;
    const double star = std::atan(mu * (1 + f) / f), two = 2.0 * M_PI / 180.0;
    const InclineResult roll = incline(mm, mu, star - two);
    EXPECT_NEAR(roll.a, kG * std::sin(star - two) / (1 + f), 1e-6 * kG) << "f = " << f;
    EXPECT_NEAR(roll.omega_r, -roll.v, 1e-6 * roll.v) << "f = " << f;
    const double up = star + two;
    const InclineResult slip = incline(mm, mu, up);
    report("incline threshold - 2 deg rolling omega r / -v, f = " + std::to_string(f), -roll.omega_r, roll.v);
    report("incline threshold + 2 deg slipping a, f = " + std::to_string(f), slip.a,
           kG * (std::sin(up) - mu * std::cos(up)));
    EXPECT_NEAR(slip.a, kG * (std::sin(up) - mu * std::cos(up)), 1e-6 * kG) << "f = " << f;
    const double alpha = -mu * kG * std::cos(up) / (f * kR);
    EXPECT_NEAR(slip.alpha, alpha, 1e-6 * std::abs(alpha)) << "f = " << f;
    EXPECT_GT(slip.v, -slip.omega_r * 1.05) << "f = " << f;  // it really slips
  }
}

// A disc that cannot turn (inv_inertia = 0, as a block would) on an incline
// at theta, wall friction mu = 0.59, released at its static normal overlap:
//   below atan(mu) = 30.5 deg it sticks: from 0.05 s on it does not move
//   (1e-12 m) and the tangential spring holds the weight's component,
//   k_s |s| = m g sin(theta) (1e-6; the transient is gone, e^-350). Where
//   even the release's overshoot stays under the cap (the underdamped
//   tangential spring peaks at 1 + exp(-pi zeta / sqrt(1 - zeta^2)) times
//   its static load, zeta = eta_s / (2 sqrt(k_s m))), it never slips, so the
//   disc crept exactly m g sin(theta) / k_s down the slope (1e-3); nearer
//   atan(mu) the overshoot slips it a little further first.
//   Above atan(mu) it slides with a = g (sin(theta) - mu cos(theta)): while
//   it slides f_t is the cap mu f_n exactly and f_n = m g cos(theta), so a is
//   measured between 0.05 and 0.2 s to 1e-6 of g.
// At 10 deg, atan(mu) -+ 1 deg and atan(mu) + 10 deg.
struct BlockResult {
  double creep;   // displacement down the slope [m]
  double moved;   // from 0.05 s to 0.2 s [m]
  double v, a;    // speed [m/s] and acceleration [m/s^2] down the slope
  double spring;  // the wall contact's tangential spring at the end [m]
};

BlockResult block_on_incline(double theta) {
  Model model = no_bucket_model();
  model.material.air_drag = 0.0;
  const Vec2 dir(std::cos(theta), -std::sin(theta)), nrm(std::sin(theta), std::cos(theta));
  model.walls = {Polyline{{Vec2(0.0, 0.0), Vec2(dir * 0.6)}}};
  State s = empty_state();
  const double m = model.mass(kR);
  const Vec2 c0 = dir * 0.02 + nrm * (kR - m * kG * std::cos(theta) / model.material.k_n);
  s.add_particle(model, c0.x(), c0.y(), kR);
  s.inv_inertia[0] = 0.0;
  Scratch sc;
  double v1 = 0;
  Vec2 c1;
  for (int n = 1; n <= 20000; ++n) {
    step(model, s, sc, s.bucket);
    if (n == 5000) {
      v1 = Vec2(s.vx[0], s.vy[0]).dot(dir);
      c1 = Vec2(s.x[0], s.y[0]);
    }
  }
  EXPECT_EQ(s.omega[0], 0.0);
  EXPECT_EQ(s.wall_pairs.size(), 1u);
  const Vec2 c(s.x[0], s.y[0]);
  const double v2 = Vec2(s.vx[0], s.vy[0]).dot(dir);
  return {(c - c0).dot(dir), (c - c1).norm(), v2, (v2 - v1) / 0.15, s.wall_pairs[0].spring_t};
}

TEST(Incline, ABlockSticksBelowAtanMuAndSlidesAbove) {
  const Model model = no_bucket_model();
  const Material& mat = model.material;
  const double mu = mat.friction_wall, m = model.mass(kR);
  const double limit = std::atan(mu), deg = M_PI / 180.0;
  const double zeta = mat.eta_s / (2 * std::sqrt(mat.k_s * m));
  const double overshoot = 1 + std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta));
  for (double theta : {10 * deg, limit - deg}) {
    SCOPED_TRACE(theta / deg);
    const BlockResult b = block_on_incline(theta);
    const double load = m * kG * std::sin(theta);
    EXPECT_LT(b.moved, 1e-12);
    EXPECT_LT(std::abs(b.v), 1e-9);
    EXPECT_NEAR(mat.k_s * std::abs(b.spring), load, 1e-6 * load);
    report("block at " + std::to_string(theta / deg) + " deg: friction force", mat.k_s * std::abs(b.spring), load);
    if (overshoot * std::tan(theta) < mu) {
      report("block at " + std::to_string(theta / deg) + " deg: creep", b.creep, load / mat.k_s);
      EXPECT_NEAR(b.creep, load / mat.k_s, 1e-3 * load / mat.k_s);
    } else {
      EXPECT_GT(b.creep, load / mat.k_s);
    }
  }
  ASSERT_LT(overshoot * std::tan(10 * deg), mu);  // the first case never slips
  ASSERT_GT(overshoot * std::tan(limit - deg), mu);  // the second slips in the transient
  for (double theta : {limit + deg, limit + 10 * deg}) {
    SCOPED_TRACE(theta / deg);
    const BlockResult b = block_on_incline(theta);
    const double a = kG * (std::sin(theta) - mu * std::cos(theta));
    report("block at " + std::to_string(theta / deg) + " deg: sliding a", b.a, a);
    EXPECT_NEAR(b.a, a, 1e-6 * kG);
    EXPECT_GT(b.creep, 0.4 * a * 0.2 * 0.2);  // it really moved
  }
}

// A disc rolling on a level floor with no rolling resistance and no drag
// rolls on forever: v = -omega r is kept and nothing slows it, so after
// 1 s its speed and spin are the start's to 1e-9 (rounding of the contact's
// ~1e-17 m/s slip) and it travelled v t (1e-9 m). With air drag c on the
// centre, the rolling contact makes the whole inertia m (1 + f) resist it:
//   v(t) = v0 exp(-c t / (m (1 + f))),  f = I / (m r^2),
// still rolling (omega r = -v); 1e-3 at t = 0.02 s (0.6 to 0.9 time
// constants): the scheme's O(c dt / m) per unit of c t / m, and the
// tangential spring's lag (c v f / (1 + f) / k_s).
TEST(Rolling, RollsForeverWithoutDragAndDecaysWithTheRollingMass) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    for (double c : {0.0, 0.1}) {
      Model model = test_fixtures::floor_model();
      model.material.mass_model = mm;
      model.material.air_drag = c;
      const double m = model.mass(kR), f = model.inertia_factor(), v0 = 0.2;
      State s = empty_state();
      s.add_particle(model, -0.3, kR - m * kG / model.material.k_n, kR, v0, 0.0, -v0 / kR);
      Scratch sc;
      const double t = c == 0.0 ? 1.0 : 0.02;
      const int n = int(std::llround(t / model.dt));
      for (int k = 0; k < n; ++k) step(model, s, sc, s.bucket);
      SCOPED_TRACE(std::string("f = ") + std::to_string(f) + ", c = " + std::to_string(c));
      if (c == 0.0) {
        report("rolling 1 s without drag: v, f = " + std::to_string(f), s.vx[0], v0);
        EXPECT_NEAR(s.vx[0], v0, 1e-9 * v0);
        EXPECT_NEAR(s.omega[0] * kR, -v0, 1e-9 * v0);
        EXPECT_NEAR(s.x[0], -0.3 + v0 * t, 1e-9);
      } else {
        const double v = v0 * std::exp(-c * t / (m * (1 + f)));
        report("rolling with drag: v(0.02 s), f = " + std::to_string(f), s.vx[0], v);
        EXPECT_NEAR(s.vx[0], v, 1e-3 * v);
        EXPECT_NEAR(s.omega[0] * kR, -s.vx[0], 1e-3 * v);
        // Not the sliding disc's decay exp(-c t / m): the rolling mass matters.
        EXPECT_GT(std::abs(v0 * std::exp(-c * t / m) - v), 0.05 * v);
      }
    }
  }
}

// Rolling resistance (Ai et al. 2011, model C) on a disc rolling on the
// floor, no drag: once the rolling spring has reached its plastic limit
// (within a fraction of a millisecond) the floor resists the spin with the
// constant torque M = mu_r r m g, and with the contact sticking (v = -omega r)
//   (m + I / r^2) dv/dt = -M / r,  so  dv/dt = -mu_r g / (1 + f),
// a constant deceleration until it stops at t = v0 (1 + f) / (mu_r g).
// Measured between 10 and 40 ms (v0 = 0.1 m/s, mu_r = 0.2: it stops after
// 71 ms for a sphere); 1e-3: the rolling spring's oscillation about the
// limit and the friction contact's lag are far smaller than the torque.
TEST(Rolling, RollingResistanceDeceleratesAtMuRGOverOnePlusF) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model = test_fixtures::floor_model();
    model.material.mass_model = mm;
    model.material.air_drag = 0.0;
    model.material.rolling_friction = 0.2;
    const double m = model.mass(kR), f = model.inertia_factor(), v0 = 0.1, mu_r = 0.2;
    State s = empty_state();
    s.add_particle(model, -0.3, kR - m * kG / model.material.k_n, kR, v0, 0.0, -v0 / kR);
    Scratch sc;
    double v1 = 0;
    for (int n = 1; n <= 4000; ++n) {
      step(model, s, sc, s.bucket);
      if (n == 1000) v1 = s.vx[0];
    }
    const double a = (s.vx[0] - v1) / 0.03, want = -mu_r * kG / (1 + f);
    report("rolling resistance deceleration, f = " + std::to_string(f), a, want);
    EXPECT_NEAR(a, want, 1e-3 * std::abs(want)) << "f = " << f;
    EXPECT_NEAR(s.omega[0] * kR, -s.vx[0], 1e-3 * v0) << "f = " << f;  // still rolling
  }
}

// The scheme's own answers. Air drag alone (no gravity, no contact):
// v_{n+1} = v_n + (-c v_n / m) dt, so v_n = v0 (1 - c dt / m)^n (1e-11:
// rounding of n steps), which approaches v0 exp(-c t / m) with the
// relative error -n a^2 / 2, a = c dt / m (to 2e-3 of itself: the next
// orders add n a^2 / 4 + 2 a / 3 = 8e-4 of it): the decay's time constant
// is m / c. Gravity alone: v_n = -g n dt and x += v dt with the new v gives
// y_n = y0 - g dt^2 n (n + 1) / 2, ahead of the exact y0 - g t^2 / 2 by
// g t dt / 2 (first order); both to 1e-12 m, n ulps of y0.
TEST(Integrate, DragAndGravityFollowTheSchemesExactAnswer) {
  Model model = no_bucket_model();
  model.gravity = Vec2(0.0, 0.0);
  model.material.air_drag = 0.1;
  const double v0 = 0.3, dt = model.dt;
  State s = empty_state();
  s.add_particle(model, 0.0, 0.5, kR, v0, 0.0);
  Scratch sc;
  const int n = 10000;
  for (int k = 0; k < n; ++k) step(model, s, sc, s.bucket);
  const double m = model.mass(kR), c = model.material.air_drag, a = c * s.inv_mass[0] * dt;
  const double discrete = v0 * std::pow(1.0 - a, n), exact = v0 * std::exp(-c * s.time / m);
  report("drag decay v(0.1 s) against exp(-c t / m)", s.vx[0], exact);
  EXPECT_NEAR(s.vx[0], discrete, 1e-11 * v0);
  EXPECT_NEAR((discrete - exact) / exact, -n * a * a / 2, 2e-3 * n * a * a / 2);
  EXPECT_GT(c * s.time / m, 4.0);  // over four time constants
  // x_n = x0 + dt sum_{k=1..n} v_k = dt v0 (1 - a) (1 - (1 - a)^n) / a.
  EXPECT_NEAR(s.x[0], dt * v0 * (1 - a) * (1 - std::pow(1 - a, n)) / a, 1e-12);

  model.gravity = Vec2(0.0, -kG);
  model.material.air_drag = 0.0;
  State f = empty_state();
  const double y0 = 1.0;
  f.add_particle(model, 0.0, y0, kR);
  Scratch sf;
  for (int k = 0; k < n; ++k) step(model, f, sf, f.bucket);
  const double t = f.time;
  EXPECT_NEAR(f.y[0], y0 - kG * dt * dt * double(n) * (n + 1) / 2, 1e-12);
  EXPECT_NEAR((y0 - kG * t * t / 2) - f.y[0], kG * t * dt / 2, 2e-12);
}

// Through the path dem_run takes (a scene's YAML with a listed disc and a
// listed wall, prepare_scene, the guarded stepper): a sphere released at
// rest on a 20 deg incline rolls down it at a = g sin(theta) / (1 + 2/5),
// so after 0.2 s its speed is a t (1 %: the start's contact transient lasts
// a millisecond) and its spin -v / r (1 %).
TEST(Incline, RollingThroughASceneFile) {
  const double theta = 20.0 * M_PI / 180.0;
  const Vec2 dir(std::cos(theta), -std::sin(theta)), nrm(std::sin(theta), std::cos(theta));
  const Vec2 end = dir * 0.6, c = dir * 0.02 + nrm * kR;
  char yaml[1024];
  std::snprintf(yaml, sizeof yaml, R"(
material: {air_drag: 0}
walls: [[[0, 0], [%.17g, %.17g]]]
bucket: {enabled: false}
motion: {plan: none}
time: {duration: 0.2}
sleep: {enabled: false}
particles: {source: list, list: [[%.17g, %.17g, %.17g, 0, 0, 0]]}
)",
                end.x(), end.y(), c.x(), c.y(), kR);
  const Scene scene = load_scene_text(yaml);
  PreparedScene p = prepare_scene(scene);
  GuardedStepper g(p.model, scene.guard);
  ASSERT_TRUE(g.advance(p.state, p.duration, p.trajectory));
  const State& s = p.state;
  const double a = kG * std::sin(theta) / 1.4, v = Vec2(s.vx[0], s.vy[0]).dot(dir);
  EXPECT_NEAR(s.time, 0.2, 1e-9);
  report("scene file incline rolling v(0.2 s)", v, a * 0.2);
  EXPECT_NEAR(v, a * 0.2, 0.01 * a * 0.2);
  EXPECT_NEAR(s.omega[0] * kR, -v, 0.01 * v);
}

// What dem_run writes for a projectile: one listed disc thrown at (1, 2)
// m/s with spin 3 rad/s, no drag, no walls, no bucket. particles.csv's
// snapshots every 0.05 s hold the scheme's exact answer: x = v_x t,
// v_y = v_y0 - g t, y = y0 + v_y0 t - g t^2 / 2 - g t dt / 2 (the first-order
// lead pinned above), omega unchanged, to 1e-7 (the file's 9 digits). With
// the default gravity (9.81) and with the scene's `gravity: 3.71`.
TEST(Integrate, DemRunWritesTheProjectilesPath) {
  for (const double g : {kG, 3.71}) {
    SCOPED_TRACE(g);
    const std::string yaml = std::string(g == kG ? "" : "gravity: 3.71\n") + R"(
material: {air_drag: 0}
walls: []
bucket: {enabled: false}
motion: {plan: none}
time: {duration: 0.2}
output: {particle_rate: 20}
particles: {source: list, list: [[0, 1, 0.006, 1, 2, 3]]}
)";
    const std::string out = test_fixtures::dem_run_on(yaml);
    ASSERT_NE(out, "") << yaml;
    std::ifstream csv(out + "/particles.csv");
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line, "t,id,x,y,vx,vy,omega,radius");
    const double dt = 1e-5;
    int rows = 0;
    while (std::getline(csv, line)) {
      std::vector<double> v;
      std::stringstream ss(line);
      for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
      ASSERT_EQ(v.size(), 8u);
      const double t = v[0];
      EXPECT_NEAR(t, 0.05 * rows, 1e-9);
      EXPECT_NEAR(v[2], 1.0 * t, 1e-7) << "t = " << t;
      EXPECT_NEAR(v[3], 1.0 + 2.0 * t - g * t * t / 2 - g * t * dt / 2, 1e-7) << "t = " << t;
      EXPECT_NEAR(v[4], 1.0, 1e-7) << "t = " << t;
      EXPECT_NEAR(v[5], 2.0 - g * t, 1e-7) << "t = " << t;
      EXPECT_NEAR(v[6], 3.0, 1e-7) << "t = " << t;
      ++rows;
    }
    EXPECT_EQ(rows, 5);
    std::filesystem::remove_all(std::filesystem::path(out).parent_path());
  }
}

// Elastic (eta = 0), frictionless (mu = 0), drag-free discs bouncing in a
// closed square box under gravity. The conserved energy is
//   E = sum(1/2 m v^2 + 1/2 I omega^2 + m g y) + sum over contacts 1/2 k_n delta^2.
// Semi-implicit Euler is symplectic, so E only fluctuates (no drift); with
// dt = 1e-6 (omega_n dt = 0.02) E stays within 0.5 % of its start over
// 0.5 s and some hundreds of collisions.
TEST(Energy, ElasticFrictionlessBoxConservesEnergy) {
  Model model = no_bucket_model();
  Material& mat = model.material;
  mat.eta_n = mat.eta_s = 0.0;
  mat.friction_particle = mat.friction_wall = mat.friction_bucket = 0.0;
  mat.air_drag = 0.0;
  model.dt = 1e-6;
  const double L = 0.1;
  model.walls = {Polyline{{Vec2(0, 0), Vec2(L, 0), Vec2(L, L), Vec2(0, L), Vec2(0, 0)}}};
  State s = empty_state();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // 5 x 4 discs on a grid, random velocities up to 0.7 m/s.
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j)
      s.add_particle(model, 0.012 + i * 0.019, 0.012 + j * 0.022, kR, 0.7 * u(rng), 0.7 * u(rng));
  // Spring energy from the current positions (the contacts of the box are
  // all on segment interiors, so the perpendicular distance is the gap).
  auto energy = [&](const State& st) {
    double e = kinetic_energy(st);
    for (int i = 0; i < st.size(); ++i) {
      e += -model.gravity.y() / st.inv_mass[i] * st.y[i];
      for (int j = i + 1; j < st.size(); ++j) {
        const double d = std::hypot(st.x[i] - st.x[j], st.y[i] - st.y[j]);
        const double ov = st.radius[i] + st.radius[j] - d;
        if (ov > 0) e += 0.5 * mat.k_n * ov * ov;
      }
      const double gaps[4] = {st.x[i], L - st.x[i], st.y[i], L - st.y[i]};
      for (double g : gaps) {
        const double ov = st.radius[i] - g;
        if (ov > 0) e += 0.5 * mat.k_n * ov * ov;
      }
    }
    return e;
  };
  Scratch sc;
  const double e0 = energy(s);
  // Kinetic energy is a sizeable part of E, so 0.5 % of E is a real test.
  ASSERT_GT(kinetic_energy(s), 0.2 * e0);
  double worst = 0;
  int contact_steps = 0;
  for (int n = 0; n < 500000; ++n) {
    const StepReport r = step(model, s, sc, s.bucket);
    contact_steps += r.contacts;
    if (n % 100 == 0) worst = std::max(worst, std::abs(energy(s) - e0) / e0);
  }
  std::printf("energy: worst relative error %.3g, contact steps %d\n", worst, contact_steps);
  EXPECT_LT(worst, 5e-3);
  // Many collisions happened: each lasts ~150-210 steps at this dt.
  EXPECT_GT(contact_steps, 200 * 200);
  EXPECT_NEAR(s.time, 0.5, 1e-6);
  // Nothing left the box.
  for (int i = 0; i < s.size(); ++i) {
    EXPECT_GT(s.x[i], 0.0);
    EXPECT_LT(s.x[i], L);
    EXPECT_GT(s.y[i], 0.0);
    EXPECT_LT(s.y[i], L);
  }
}

}  // namespace
}  // namespace loader_dem
