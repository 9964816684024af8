// Forces stage through the full step: binary collisions against the closed
// forms of the linear spring-dashpot, an oblique impact with the tangential
// spring and Coulomb slider, and the reaction read back on the bucket.
//
// Normal collision with reduced mass m* (m/2 for two equal discs, m for a
// disc on a wall), overlap delta(0) = 0, d(delta)/dt(0) = v0:
//   m* delta'' + eta delta' + k delta = 0,
//   gamma = eta / (2 m*), w0^2 = k / m*, w = sqrt(w0^2 - gamma^2),
//   delta(t) = (v0 / w) e^(-gamma t) sin(w t),
//   delta'(t) = v0 e^(-gamma t) (cos(w t) - (gamma / w) sin(w t)).
// Literal rule (force until delta = 0): t_c = pi / w,
//   e = -delta'(t_c) / v0 = exp(-gamma pi / w) = exp(-zeta pi / sqrt(1 - zeta^2)).
// No tension (force until f_n = k delta + eta delta' = 0, Schwager & Poschel
// 2007): with k = m* w0^2, eta = 2 m* gamma, f_n = 0 reads
//   sin(w t) (w0^2 - 2 gamma^2) / w + 2 gamma cos(w t) = 0,
//   so w t_f = pi - atan(2 gamma w / (w0^2 - 2 gamma^2))  (w0^2 > 2 gamma^2),
// after which no force acts (f_n stays negative while delta' < 0), so
//   e = exp(-gamma t_f) |cos(w t_f) - (gamma / w) sin(w t_f)|.
#include "fixtures.h"
#include <gtest/gtest.h>

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "geometry.h"
#include "loader_dem/scene.h"
#include "loader_dem/scene_file.h"
#include "stages.h"

namespace loader_dem {
namespace {

constexpr double kR = 0.006;  // d = 12 mm

using Prediction = test_fixtures::Collision;

// The closed forms above (fixtures.h).
Prediction predict(const Material& m, double m_star) { return test_fixtures::predict_collision(m, m_star); }

// Paper material (k = 5e5 N/m, eta = 8 N*s/m, rho = 2500) with no gravity,
// no drag and no bucket, dt small enough that discretization is < 0.2 %.
Model free_model(bool no_tension) {
  Model m;
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.material.no_tension = no_tension;
  m.material.air_drag = 0.0;
  m.gravity = Vec2(0.0, 0.0);
  m.dt = 1e-7;
  m.has_bucket = false;
  return m;
}

using test_fixtures::empty_state;

// Prints a closed-form check's measured value next to its formula's: the
// numbers docs/physics.md's Validation table quotes.
void report(const std::string& what, double measured, double formula) {
  std::printf("closed form: %s: measured %.6g, formula %.6g, relative error %.2g\n", what.c_str(), measured, formula,
              measured / formula - 1.0);
}

struct Measured {
  double t_force;    // time during which the velocity changed (force acted) [s]
  double t_overlap;  // time with an active contact [s]
};

// Steps until `done` and times how long disc 0 felt a force and how long a
// contact was active. Each step is one dt, so the error is <= 2 dt.
template <class Done>
Measured run_collision(const Model& model, State& s, Done done) {
  Scratch sc;
  Measured out{0, 0};
  for (int n = 0; n < 200000 && !done(s); ++n) {
    const double vx = s.vx[0], vy = s.vy[0];
    const StepReport r = step(model, s, sc, s.bucket);
    if (s.vx[0] != vx || s.vy[0] != vy) out.t_force += model.dt;
    if (r.contacts > 0) out.t_overlap += model.dt;
  }
  return out;
}

void head_on(bool no_tension) {
  Model model = free_model(no_tension);
  State s = empty_state();
  const double v0 = 0.5;  // relative approach speed [m/s]
  s.add_particle(model, -kR - 5e-8, 0.0, kR, 0.5 * v0, 0.0);
  s.add_particle(model, kR + 5e-8, 0.0, kR, -0.5 * v0, 0.0);
  const Measured t = run_collision(model, s, [&](const State& st) {
    return st.time > 1e-6 && (st.x[1] - st.x[0]) > 2 * kR + 1e-6;
  });
  const double e = (s.vx[1] - s.vx[0]) / v0;
  const Prediction p = predict(model.material, 0.5 * model.mass(kR));
  const std::string rule = no_tension ? "no_tension" : "literal";
  report("equal pair head-on e, " + rule, e, p.e);
  report("equal pair head-on t_c, " + rule, t.t_force, p.t_contact);
  // Restitution and contact time within 1 % of the closed form.
  EXPECT_NEAR(e, p.e, 0.01 * p.e) << "no_tension " << no_tension;
  EXPECT_NEAR(t.t_force, p.t_contact, 0.01 * p.t_contact) << "no_tension " << no_tension;
  // Momentum is conserved exactly up to rounding (1e-12 of m v0): each
  // disc gets the same slot with opposite signs.
  EXPECT_NEAR(s.vx[0] + s.vx[1], 0.0, 1e-12 * v0);
  if (!no_tension) {
    EXPECT_NEAR(t.t_overlap, p.t_contact, 0.01 * p.t_contact);
  } else {
    // The force ends while the discs still overlap.
    EXPECT_GT(t.t_overlap, 1.05 * t.t_force);
  }
  // Head-on: no tangential force, no spin (exact).
  EXPECT_EQ(s.omega[0], 0.0);
  EXPECT_EQ(s.vy[0], 0.0);
}

TEST(PairCollision, LiteralRuleMatchesDampedOscillator) { head_on(false); }
TEST(PairCollision, NoTensionMatchesSchwagerPoschel) { head_on(true); }

// The two rules differ by more than the tolerance, so the tests above tell
// them apart (e: 0.585 vs 0.620, t_c: 152 vs 135 us for the paper's values).
TEST(PairCollision, RulesAreDistinguishable) {
  Model model = free_model(false);
  const Prediction lit = predict(model.material, 0.5 * model.mass(kR));
  model.material.no_tension = true;
  const Prediction clip = predict(model.material, 0.5 * model.mass(kR));
  EXPECT_GT(clip.e / lit.e, 1.04);
  EXPECT_LT(clip.t_contact / lit.t_contact, 0.95);
}

Model floor_model(bool no_tension) {
  Model m = free_model(no_tension);
  m.walls = {Polyline{{Vec2(-1.0, 0.0), Vec2(1.0, 0.0)}}};
  return m;
}

void wall_hit(bool no_tension) {
  const Model model = floor_model(no_tension);
  State s = empty_state();
  const double v0 = 0.5;
  s.add_particle(model, 0.0, kR + 5e-8, kR, 0.0, -v0);
  const Measured t = run_collision(model, s, [&](const State& st) {
    return st.time > 1e-6 && st.y[0] > kR + 1e-6;
  });
  const Prediction p = predict(model.material, model.mass(kR));
  report(std::string("wall hit e, ") + (no_tension ? "no_tension" : "literal"), s.vy[0] / v0, p.e);
  // m* = m for a wall; within 1 %.
  EXPECT_NEAR(s.vy[0] / v0, p.e, 0.01 * p.e) << "no_tension " << no_tension;
  EXPECT_NEAR(t.t_force, p.t_contact, 0.01 * p.t_contact) << "no_tension " << no_tension;
  EXPECT_EQ(s.vx[0], 0.0);
  EXPECT_EQ(s.omega[0], 0.0);
}

TEST(WallCollision, LiteralRuleMatchesDampedOscillator) { wall_hit(false); }
TEST(WallCollision, NoTensionMatchesSchwagerPoschel) { wall_hit(true); }

// The step's largest overlap ratio over wall contacts is exactly the
// largest overlap / radius of the touches (it divides only for a possible
// new maximum), whichever disc holds it: discs of different radii pressed
// into the floor to different depths, well apart (no pair touches).
TEST(WallCollision, MaxOverlapRatioIsTheLargestRatio) {
  const Model model = floor_model(true);
  for (int hold = 0; hold < 4; ++hold) {
    State s = empty_state();
    for (int k = 0; k < 4; ++k) {
      const double r = kR * (1.0 + 0.13 * k);
      const double depth = (k == hold ? 0.031 : 0.01 + 0.003 * k) * r;
      s.add_particle(model, 0.1 * k, r - depth, r);
    }
    Scratch sc;
    const StepReport rep = step(model, s, sc, s.bucket);
    ASSERT_EQ(sc.touch_walls.size(), 4u);
    double want = 0.0;
    for (const Touch& t : sc.touch_walls)
      want = std::max(want, t.overlap / s.radius[s.wall_pairs[t.k].i]);
    EXPECT_EQ(rep.max_overlap_ratio, want) << "largest at disc " << hold;
    EXPECT_NEAR(want, 0.031, 1e-9);
  }
}

// A wall at an angle: the same law along the wall normal (1 %).
TEST(WallCollision, InclinedWallSameLaw) {
  Model model = free_model(true);
  const double a = 0.7;  // wall direction [rad]
  const Vec2 dir(std::cos(a), std::sin(a)), nrm(-std::sin(a), std::cos(a));
  model.walls = {Polyline{{Vec2(-dir * 1.0), Vec2(dir * 1.0)}}};
  State s = empty_state();
  const double v0 = 0.4;
  const Vec2 c = nrm * (kR + 5e-8);
  s.add_particle(model, c.x(), c.y(), kR, -v0 * nrm.x(), -v0 * nrm.y());
  run_collision(model, s, [&](const State& st) {
    return st.time > 1e-6 && Vec2(st.x[0], st.y[0]).dot(nrm) > kR + 1e-6;
  });
  const Prediction p = predict(model.material, model.mass(kR));
  const Vec2 v(s.vx[0], s.vy[0]);
  EXPECT_NEAR(v.dot(nrm) / v0, p.e, 0.01 * p.e);
  EXPECT_NEAR(v.dot(dir), 0.0, 1e-9 * v0);
}

// Oblique impact on a floor (2D analog of Chung & Ooi 2011, test 4): the disc
// arrives with v = (v_x, -v_n) and no spin. The floor normal is +y, so the
// contact point's slip velocity along +x is u = v_x + omega r.
struct Oblique {
  double vx, vy, omega;     // after the impact
  double u_min;             // smallest slip velocity seen during contact
  double t_first_reversal;  // first time u <= 0, from first contact [s]
  double max_ratio;         // largest |f_t| / (mu f_n) seen [-]
  int contact_steps, stick_steps;
};

Oblique oblique_impact(const Model& model, double vx, double vn) {
  State s = empty_state();
  s.add_particle(model, 0.0, kR + 5e-8, kR, vx, -vn);
  Scratch sc;
  Oblique o{0, 0, 0, vx, -1.0, 0.0, 0, 0};
  const double mu = model.material.friction_wall, m = model.mass(kR), dt = model.dt;
  double t_touch = -1.0;
  for (int n = 0; n < 100000; ++n) {
    const double vx0 = s.vx[0], vy0 = s.vy[0];
    const StepReport r = step(model, s, sc, s.bucket);
    if (r.contacts > 0 && t_touch < 0) t_touch = s.time - dt;
    const double fx = m * (s.vx[0] - vx0) / dt, fy = m * (s.vy[0] - vy0) / dt;
    if (fy != 0.0 || fx != 0.0) {
      ++o.contact_steps;
      // The force of this step, read from the velocity change (no gravity,
      // no drag): f_n = fy, |f_t| = |fx|.
      o.max_ratio = std::max(o.max_ratio, std::abs(fx) / (mu * fy));
      if (std::abs(fx) < 0.99 * mu * fy) ++o.stick_steps;
      const double u = s.vx[0] + s.omega[0] * kR;
      o.u_min = std::min(o.u_min, u);
      if (u <= 0.0 && o.t_first_reversal < 0.0) o.t_first_reversal = s.time - t_touch;
    }
    if (s.time > 1e-6 && s.y[0] > kR + 1e-6) break;
  }
  o.vx = s.vx[0];
  o.vy = s.vy[0];
  o.omega = s.omega[0];
  return o;
}

// Gross sliding throughout (v_x > mu (1 + e) v_n (1 + 1/f)): f_t = mu f_n at
// every step, so with the normal impulse J_n = m (1 + e) v_n
//   v_x' = v_x - mu (1 + e) v_n,   omega' r = -mu J_n r^2 / I = -mu (1 + e) v_n / f
// (clockwise: the floor drags the bottom of the disc back). f = I/(m r^2).
// e from the no-tension closed form; values within 1 %, spin sign exact.
TEST(ObliqueImpact, GrossSlidingMatchesImpulseTheory) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model = floor_model(true);
    model.material.mass_model = mm;
    const double mu = model.material.friction_wall, f = model.inertia_factor();
    const double vn = 0.2, vx = 1.0;
    const double e = predict(model.material, model.mass(kR)).e;
    ASSERT_GT(vx, mu * (1 + e) * vn * (1 + 1 / f));  // sliding regime by construction
    const Oblique o = oblique_impact(model, vx, vn);
    const double dv = mu * (1 + e) * vn;
    report(std::string("oblique floor gross sliding v_x loss, f = ") + std::to_string(f), vx - o.vx, dv);
    report(std::string("oblique floor gross sliding omega r, f = ") + std::to_string(f), o.omega * kR, -dv / f);
    EXPECT_NEAR(o.vy, e * vn, 0.01 * e * vn);
    EXPECT_NEAR(vx - o.vx, dv, 0.01 * dv);
    EXPECT_LT(o.omega, 0.0);
    EXPECT_NEAR(o.omega * kR, -dv / f, 0.01 * dv / f);
    // Tangential impulse / normal impulse = mu to 1e-6: it slid every step.
    EXPECT_NEAR((vx - o.vx) / (o.vy + vn), mu, 1e-6 * mu);
    EXPECT_LE(o.max_ratio, 1.0 + 1e-6);
    EXPECT_GT(o.u_min, 0.0);  // never stopped slipping
  }
}

// Small incidence (u0 = v_x = 0.1 v_n): the contact sticks, the tangential
// spring loads and then drives the contact point backwards. While it sticks
// the slip obeys m_t u' = -(k_s s + eta_s u), m_t = m f / (1 + f) (the floor
// normal is fixed, so normal and tangential motion decouple), hence with
// gamma_t = eta_s / (2 m_t), w_t = sqrt(k_s / m_t - gamma_t^2)
//   u(t) = u0 e^(-gamma_t t) (cos(w_t t) - (gamma_t / w_t) sin(w_t t)),
// which first reaches zero at t0 = atan(w_t / gamma_t) / w_t (within 2 %).
// |f_t| <= mu f_n at every step (1e-6 relative, the force is read back from
// the velocity change), and no energy is created: |u_end| < u0.
TEST(ObliqueImpact, StickingReversesContactVelocity) {
  const Model model = floor_model(true);
  const double vn = 0.2, u0 = 0.02, m = model.mass(kR), f = model.inertia_factor();
  const Oblique o = oblique_impact(model, u0, vn);
  const double mt = m * f / (1 + f);
  const double gt = model.material.eta_s / (2 * mt);
  const double wt = std::sqrt(model.material.k_s / mt - gt * gt);
  const double t0 = std::atan(wt / gt) / wt;
  report("oblique floor sticking: first reversal time", o.t_first_reversal, t0);
  EXPECT_LT(o.u_min, -0.1 * u0);  // the contact point really runs backwards
  EXPECT_NEAR(o.t_first_reversal, t0, 0.02 * t0);
  EXPECT_LE(o.max_ratio, 1.0 + 1e-6);
  EXPECT_GT(o.stick_steps, o.contact_steps / 2);  // mostly stuck
  const double u_end = o.vx + o.omega * kR;
  EXPECT_LT(std::abs(u_end), u0);
}

// The bucket readout: a disc resting on the bottom plate (tip at the origin,
// heel at (-0.1, 0)) pushes down with its weight, so the force ON the bucket
// is (0, -m g) and its torque about the tip is (p - tip) x F = x_p * (-m g).
// Within 1e-4 of m g after 0.05 s of settling.
TEST(BucketReaction, RestingDiscWeighsOnBucket) {
  Model model;
  model.sleep.enabled = false;
  model.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  model.material.air_drag = 0.1;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  const double k = model.material.k_n, m = model.mass(kR), g = 9.81;
  State s;
  const BucketPose pose{0.3, 0.2, 0.0};
  s.bucket = s.bucket_prev = pose;
  const double xp = -0.05;
  s.add_particle(model, pose.x + xp, pose.y + kR - m * g / k, kR);
  Scratch sc;
  StepReport r;
  for (int n = 0; n < 5000; ++n) r = step(model, s, sc, pose);
  EXPECT_EQ(r.bucket_contacts, 1);
  report("disc resting on the bucket plate: force on it", -r.fy, m * g);
  EXPECT_NEAR(r.fy, -m * g, 1e-4 * m * g);
  EXPECT_NEAR(r.fx, 0.0, 1e-4 * m * g);
  EXPECT_NEAR(r.torque, xp * -m * g, 1e-4 * m * g * std::abs(xp));
}

// The same, with the bucket rotated by 90 deg (bottom plate vertical, the
// disc to its +x side under zero gravity pushed by a set velocity): the
// reaction is along the plate normal, and the torque is about the tip.
TEST(BucketReaction, RotatedBucketTorqueAboutTip) {
  Model model = free_model(true);
  model.has_bucket = true;
  model.dt = 1e-6;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  State s;
  const BucketPose pose{0.0, 0.0, -M_PI / 2};  // heel now at (0, 0.1)
  s.bucket = s.bucket_prev = pose;
  // The plate normal on the disc's side is +x in the world frame (bucket +y
  // rotated by -90 deg). Disc centre at (r - delta, 0.04): contact point (0, 0.04).
  const double delta = 1e-5;
  s.add_particle(model, kR - delta, 0.04, kR);
  Scratch sc;
  const StepReport r = step(model, s, sc, pose);
  ASSERT_EQ(r.bucket_contacts, 1);
  const double fn = model.material.k_n * delta;  // at rest: spring only
  EXPECT_NEAR(r.fx, -fn, 1e-9 * fn);
  EXPECT_NEAR(r.fy, 0.0, 1e-9 * fn);
  // (p - tip) x F = 0 * 0 - 0.04 * (-fn)
  EXPECT_NEAR(r.torque, 0.04 * fn, 1e-9 * fn);
}

// A moving bucket sets a resting disc rolling: the plate jumps to speed v,
// friction (applied at the velocity of the bucket material point) makes the
// contact point co-move, u = v_x + omega r = v. The friction impulse J gives
// m v_x = J and I omega = J r, so without drag
//   v_x = v f / (1 + f),   omega r = v / (1 + f),   f = I / (m r^2)
// (within 1 %), and the bucket feels the friction backwards (fx < 0).
TEST(BucketReaction, MovingBucketSetsDiscRolling) {
  Model model;
  model.sleep.enabled = false;
  model.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  model.material.air_drag = 0.0;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  const double m = model.mass(kR), g = 9.81, k = model.material.k_n, f = model.inertia_factor();
  State s;
  BucketPose pose{0.0, 0.0, 0.0};
  s.bucket = s.bucket_prev = pose;
  s.add_particle(model, -0.08, kR - m * g / k, kR);
  Scratch sc;
  const double v = 0.05;
  bool dragged = false;
  for (int n = 0; n < 20000; ++n) {
    pose.x += v * model.dt;
    const StepReport r = step(model, s, sc, pose);
    ASSERT_EQ(r.bucket_contacts, 1);
    if (n < 100 && r.fx < 0.0) dragged = true;
  }
  EXPECT_TRUE(dragged);
  report("moving bucket sets a disc rolling: v_x", s.vx[0], v * f / (1 + f));
  EXPECT_NEAR(s.vx[0], v * f / (1 + f), 0.01 * v * f / (1 + f));
  EXPECT_NEAR(s.omega[0] * kR, v / (1 + f), 0.01 * v / (1 + f));
}

// A rotating bucket: the contact uses the velocity of the bucket material
// point at the contact, omega_b x (p - tip). The bottom plate turns
// clockwise about the fixed tip at 1 rad/s, so at 5 cm from the tip it rises
// into a disc resting above it at 0.05 m/s, and in the first step the
// dashpot adds eta_n * 0.05 m/s to the spring k_n * delta:
//   |F| = k_n delta + eta_n omega_b |p - tip|   (1e-4 relative; the discrete
// rotation differs from omega x q by O(omega dt) = 1e-5), and the torque
// about the tip is (p - tip) x F (1e-4 relative).
TEST(BucketReaction, RotatingPlateDashpotSeesWallVelocity) {
  Model model = free_model(true);
  model.has_bucket = true;
  model.dt = 1e-5;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  const double w_b = -1.0, dth = w_b * model.dt;
  State s;
  s.bucket = s.bucket_prev = BucketPose{0.0, 0.0, 0.0};
  s.add_particle(model, -0.05, kR - 1e-6, kR);
  Scratch sc;
  const BucketPose next{0.0, 0.0, dth};
  // Overlap with the plate at its new pose, from the geometry alone.
  const std::vector<Vec2> plate = bucket_world(model.bucket, next);
  const Vec2 c(s.x[0], s.y[0]);
  const Vec2 q = closest_on_segment(plate[0], plate[1], c, nullptr);
  const double delta = kR - (c - q).norm();
  const StepReport r = step(model, s, sc, next);
  ASSERT_EQ(r.bucket_contacts, 1);
  const double fn = model.material.k_n * delta + model.material.eta_n * std::abs(w_b) * q.norm();
  EXPECT_NEAR(std::hypot(r.fx, r.fy), fn, 1e-4 * fn);
  EXPECT_LT(r.fy, 0.0);  // pushed down by the disc
  EXPECT_NEAR(r.torque, q.x() * r.fy - q.y() * r.fx, 1e-4 * std::abs(q.x() * r.fy));
  EXPECT_NEAR(r.torque, -0.05 * -fn, 1e-4 * 0.05 * fn);
}

// ------------------------------------------------------------ unequal pair

// Head-on collision of unequal discs (radii 6 and 9 mm, so the masses
// differ by (3/2)^3 for spheres, (3/2)^2 for discs): the closed forms of
// the header with the reduced mass m* = m0 m1 / (m0 + m1). Disc 1 starts at
// rest and disc 0 approaches at v0; e is the relative separation speed over
// v0 and t_c the time disc 0 felt a force, both to 3e-3: the discrete
// oscillator's O(omega dt) = 1.7e-3 at dt = 1e-7, and t_c counted in whole
// steps (two steps are 1.2e-3 of it).
// Momentum m0 v0 + m1 v1 is conserved to rounding (1e-12 of m0 v0: each
// disc gets the same slot with opposite signs). No tension: in every step
// the pair impulse pushes the discs apart, so the relative velocity
// v1 - v0 never decreases (exact, 1e-15 m/s of rounding); the literal rule's
// dashpot pulls them together in the last steps of the contact, which the
// same check sees.
struct UnequalResult {
  double e, t_force, momentum_error;
  int pulled_steps;  // steps in which v1 - v0 decreased
};

UnequalResult unequal_head_on(bool no_tension, MassModel mm) {
  Model model = free_model(no_tension);
  model.material.mass_model = mm;
  State s = empty_state();
  const double r0 = kR, r1 = 1.5 * kR, v0 = 0.5;
  s.add_particle(model, -r0 - 5e-8, 0.0, r0, v0, 0.0);
  s.add_particle(model, r1, 0.0, r1, 0.0, 0.0);
  const double m0 = model.mass(r0), m1 = model.mass(r1), p0 = m0 * v0;
  Scratch sc;
  UnequalResult out{0, 0, 0, 0};
  for (int n = 0; n < 200000; ++n) {
    const double u = s.vx[1] - s.vx[0], vx0 = s.vx[0];
    step(model, s, sc, s.bucket);
    if (s.vx[0] != vx0) out.t_force += model.dt;
    if (s.vx[1] - s.vx[0] < u - 1e-15) ++out.pulled_steps;
    out.momentum_error = std::max(out.momentum_error, std::abs(m0 * s.vx[0] + m1 * s.vx[1] - p0));
    if (s.time > 1e-6 && s.x[1] - s.x[0] > r0 + r1 + 1e-6) break;
  }
  out.e = (s.vx[1] - s.vx[0]) / v0;
  out.momentum_error /= p0;
  return out;
}

TEST(PairCollision, UnequalDiscsUseTheReducedMass) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    for (bool no_tension : {true, false}) {
      SCOPED_TRACE(std::string(mm == MassModel::kSphere ? "sphere" : "disc") +
                   (no_tension ? " no_tension" : " literal"));
      Model model = free_model(no_tension);
      model.material.mass_model = mm;
      const double m0 = model.mass(kR), m1 = model.mass(1.5 * kR);
      const Prediction p = predict(model.material, m0 * m1 / (m0 + m1));
      const UnequalResult r = unequal_head_on(no_tension, mm);
      const std::string what = std::string(mm == MassModel::kSphere ? "sphere" : "disc") +
                               (no_tension ? " no_tension" : " literal");
      report("unequal pair e, " + what, r.e, p.e);
      report("unequal pair t_c, " + what, r.t_force, p.t_contact);
      EXPECT_NEAR(r.e, p.e, 3e-3 * p.e);
      EXPECT_NEAR(r.t_force, p.t_contact, 3e-3 * p.t_contact);
      EXPECT_LT(r.momentum_error, 1e-12);
      if (no_tension) {
        EXPECT_EQ(r.pulled_steps, 0);
      } else {
        EXPECT_GT(r.pulled_steps, 10);
      }
      // The reduced mass matters: with m0 alone (a wall) e differs by far more than the tolerance.
      EXPECT_GT(std::abs(predict(model.material, m0).e - p.e), 0.01 * p.e);
    }
  }
}

// ------------------------------------------------------------ at rest

// A column of discs of mixed radii stacked on the floor, centres on one
// vertical line (so no tangential force ever arises): at rest every
// contact carries the weight of the discs above it, so the floor's overlap
// is g sum(m) / k_n and the overlap of discs k and k + 1 (from the bottom)
// is g sum_{j > k} m_j / k_n. The discrete equilibrium is exact (v = 0
// makes every force balance), and after 0.3 s the slowest mode of the
// column has decayed by e^-20 through the dashpots and the drag, so each
// overlap is within 1e-6 of its closed form; N = 1 is the static overlap
// m g / k_n of one disc.
TEST(Stack, ContactsCarryTheWeightAbove) {
  for (int n : {1, 8}) {
    SCOPED_TRACE(n);
    Model model = floor_model(true);
    model.gravity = Vec2(0.0, -9.81);
    model.material.air_drag = 0.1;
    model.dt = 1e-5;
    State s = empty_state();
    double y = 0.0;
    for (int k = 0; k < n; ++k) {
      const double r = kR * (1.0 + 0.15 * (k % 3));
      s.add_particle(model, 0.0, y + r, r);  // touching, no overlap
      y += 2.0 * r;
    }
    Scratch sc;
    for (int k = 0; k < 30000; ++k) step(model, s, sc, s.bucket);
    const double g = 9.81, kn = model.material.k_n;
    auto above = [&](int k) {  // weight of the discs above disc k, k excluded [N]
      double w = 0.0;
      for (int j = k + 1; j < n; ++j) w += g / s.inv_mass[j];
      return w;
    };
    const double floor_load = above(-1);
    report("column of " + std::to_string(n) + ": floor overlap", s.radius[0] - s.y[0], floor_load / kn);
    EXPECT_NEAR(s.radius[0] - s.y[0], floor_load / kn, 1e-6 * floor_load / kn);
    for (int k = 0; k + 1 < n; ++k) {
      const double overlap = s.radius[k] + s.radius[k + 1] - (s.y[k + 1] - s.y[k]);
      EXPECT_NEAR(overlap, above(k) / kn, 1e-6 * above(k) / kn) << "contact " << k << "-" << k + 1;
    }
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(s.x[k], 0.0);
      EXPECT_EQ(s.omega[k], 0.0);
    }
  }
}

// A disc dropped from a gap h onto the floor (gravity, no drag) rebounds to
// e^2 h, e the no-tension restitution of m* = m: the impact speed
// v = sqrt(2 g h) comes back as e v. Gravity acting through the 0.14 ms
// contact and the static overlap m g / k_n it shifts the oscillator by make
// the ratio of apexes differ from e^2 by O(g t_c / v): 1.3e-3 at the first
// impact from h = 5 cm, growing as 1 / v, so 1 % for the first three
// bounces, each from the apex before.
TEST(WallCollision, DropReboundsToESquaredTimesTheHeight) {
  Model model = floor_model(true);
  model.gravity = Vec2(0.0, -9.81);
  model.dt = 1e-7;
  const double h = 0.05, e = predict(model.material, model.mass(kR)).e;
  State s = empty_state();
  s.add_particle(model, 0.0, kR + h, kR);
  Scratch sc;
  std::vector<double> apex;
  double top = -1.0;
  bool rising = false;
  for (int n = 0; n < 6000000 && apex.size() < 3; ++n) {
    step(model, s, sc, s.bucket);
    if (s.vy[0] > 0.0 && s.y[0] > kR) {
      rising = true;
      top = std::max(top, s.y[0] - kR);
    } else if (rising && s.vy[0] <= 0.0) {
      apex.push_back(top);
      rising = false;
      top = -1.0;
    }
  }
  ASSERT_EQ(apex.size(), 3u);
  double before = h;
  for (double a : apex) {
    report("drop rebound apex ratio", a / before, e * e);
    EXPECT_NEAR(a / before, e * e, 0.01 * e * e);
    before = a;
  }
}

// ------------------------------------------------------------ oblique impacts

// Angular momentum about the contact point, L = I omega - m r v_x (the floor
// normal is +y, the contact r below the centre), is conserved through an
// oblique impact in both regimes: the floor's force acts at the contact
// point, and the engine applies the friction force f_t to v_x and the
// torque r f_t to omega from the same number, so L changes only by
// rounding (1e-11 of m r v_x over the ~1500 steps of contact).
TEST(ObliqueImpact, AngularMomentumAboutTheContactPointIsConserved) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    Model model = floor_model(true);
    model.material.mass_model = mm;
    const double m = model.mass(kR), inertia = model.inertia(kR);
    for (double vx : {1.0, 0.02}) {  // gross sliding, sticking
      const Oblique o = oblique_impact(model, vx, 0.2);
      const double l0 = -m * kR * vx, l1 = inertia * o.omega - m * kR * o.vx;
      report("oblique impact L about the contact point, v_x " + std::to_string(vx), l1, l0);
      EXPECT_NEAR(l1, l0, 1e-11 * std::abs(l0)) << "v_x " << vx;
      EXPECT_NE(o.omega, 0.0);  // friction did act
    }
  }
}

// Two discs (6 and 9 mm) in an oblique impact with gross sliding throughout,
// the pair friction mu_p = 0.93 (Table 1). Disc 0 approaches disc 1 (at
// rest) along the line of centres at v_n with a tangential v_t. Each step's
// force on disc 0 is read from its velocity change (no gravity, no drag)
// and split along that step's contact normal n (from disc 1 to disc 0, at
// the positions the force was computed from) and t = perp(n):
//   - every step slides: |F . t| = mu_p F . n (1e-9 relative plus the
//     rounding of a force read back from a velocity change, 8 ulp of m |v| / dt),
//     and F . t opposes the contact's slip;
//   - the impulses: J_n = m* (1 + e) v_n (1 %, e of m*), J_t = mu_p J_n;
//     the discs slide past each other by v_t t_c = 5 um, which opens the
//     gap by (v_t t_c)^2 / (2 d) = 0.3 % of the largest overlap, so the
//     speeds are kept small (the effect grows as v_t^2 / v_n);
//   - the torques r f_t on each disc: I_0 dw_0 / r_0 = I_1 dw_1 / r_1 = J_t
//     in magnitude (1e-8), with the same sign (the contact drags both
//     rims the same way);
//   - momentum conserved to rounding (1e-12 of m0 |v|).
// Gross sliding needs v_t > mu_p (1 + e) v_n (1 + 1/f) (the slip's change
// over the impact), true by construction.
TEST(ObliqueImpact, PairGrossSlidingTransfersMuTimesTheNormalImpulse) {
  for (MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    SCOPED_TRACE(mm == MassModel::kSphere ? "sphere" : "disc");
    Model model = free_model(true);
    model.material.mass_model = mm;
    const double mu = model.material.friction_particle, f = model.inertia_factor();
    const double r0 = kR, r1 = 1.5 * kR, vn = 0.005, vt = 0.04;
    const double m0 = model.mass(r0), m1 = model.mass(r1), ms = m0 * m1 / (m0 + m1);
    const double e = predict(model.material, ms).e;
    ASSERT_GT(vt, mu * (1 + e) * vn * (1 + 1 / f));
    State s = empty_state();
    s.add_particle(model, -r0 - 5e-8, 0.0, r0, vn, vt);
    s.add_particle(model, r1, 0.0, r1, 0.0, 0.0);
    Scratch sc;
    // The rounding of a force read back from one step's velocity change [N].
    const double eps = 8 * m0 * std::numeric_limits<double>::epsilon() * std::hypot(vn, vt) / model.dt;
    double jn = 0, jt = 0, worst = 0, p_err = 0;
    int force_steps = 0, stuck = 0, wrong_way = 0;
    for (int n = 0; n < 200000; ++n) {
      const double x0 = s.x[0], y0 = s.y[0], x1 = s.x[1], y1 = s.y[1];
      const double vx = s.vx[0], vy = s.vy[0];
      const double ux = vx - s.vx[1], uy = vy - s.vy[1], w = s.omega[0] * r0 + s.omega[1] * r1;
      step(model, s, sc, s.bucket);
      const double fx = m0 * (s.vx[0] - vx) / model.dt, fy = m0 * (s.vy[0] - vy) / model.dt;
      p_err = std::max(p_err, std::hypot(m0 * s.vx[0] + m1 * s.vx[1] - m0 * vn, m0 * s.vy[0] + m1 * s.vy[1] - m0 * vt));
      if (fx != 0.0 || fy != 0.0) {
        ++force_steps;
        const double d = std::hypot(x0 - x1, y0 - y1), nx = (x0 - x1) / d, ny = (y0 - y1) / d;
        const double f_n = fx * nx + fy * ny, f_t = -fx * ny + fy * nx;
        const double slip = -ux * ny + uy * nx - w;  // the contact's slip along t [m/s]
        jn += f_n * model.dt;
        jt += std::abs(f_t) * model.dt;
        const double off = std::abs(std::abs(f_t) - mu * f_n);
        worst = std::max(worst, off / (1e-9 * mu * f_n + eps));
        if (std::abs(f_t) < mu * f_n && off > 1e-9 * mu * f_n + eps) ++stuck;
        if (!(f_t * slip < 0.0)) ++wrong_way;
      }
      if (s.time > 1e-6 && std::hypot(s.x[1] - s.x[0], s.y[1] - s.y[0]) > r0 + r1 + 1e-6) break;
    }
    ASSERT_GT(force_steps, 500);
    EXPECT_EQ(stuck, 0);
    EXPECT_EQ(wrong_way, 0);
    EXPECT_LE(worst, 1.0);
    EXPECT_NEAR(jn, ms * (1 + e) * vn, 0.01 * ms * (1 + e) * vn);
    EXPECT_NEAR(jt, mu * jn, 1e-9 * mu * jn);
    report(std::string("pair gross sliding J_n, ") + (mm == MassModel::kSphere ? "sphere" : "disc"), jn,
           ms * (1 + e) * vn);
    report(std::string("pair gross sliding J_t / J_n, ") + (mm == MassModel::kSphere ? "sphere" : "disc"), jt / jn,
           mu);
    const double spin0 = model.inertia(r0) * s.omega[0] / r0, spin1 = model.inertia(r1) * s.omega[1] / r1;
    EXPECT_NEAR(spin0, spin1, 1e-8 * jt);
    EXPECT_NEAR(std::abs(spin0), jt, 1e-8 * jt);
    EXPECT_LT(p_err, 1e-12 * m0 * std::hypot(vn, vt));
  }
}

// ------------------------------------------------------------ bucket: carrying, Newton's third law

// A bucket lifting at constant speed v carries the disc resting on its
// bottom plate: once the start's transient has died (0.1 s, e^-170), the
// disc moves with the plate (v_y = v, 1e-9 relative) and the plate holds
// its weight and its drag, so the force on the bucket is (0, -(m g + c v))
// (1e-9 of m g) and its torque about the tip x_p (-(m g + c v)), x_p the
// contact's offset from the tip.
TEST(BucketReaction, LiftingBucketCarriesARestingDisc) {
  Model model;
  model.sleep.enabled = false;
  model.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  const double m = model.mass(kR), g = 9.81, c = model.material.air_drag, v = 0.05;
  BucketPose pose{0.3, 0.2, 0.0};
  State s;
  s.bucket = s.bucket_prev = pose;
  const double xp = -0.05;
  s.add_particle(model, pose.x + xp, pose.y + kR - m * g / model.material.k_n, kR);
  Scratch sc;
  StepReport r;
  const int steps = 10000;
  for (int n = 1; n <= steps; ++n) {
    pose.y = 0.2 + v * model.dt * n;
    r = step(model, s, sc, pose);
  }
  ASSERT_EQ(r.bucket_contacts, 1);
  const double load = m * g + c * v;
  report("lifting bucket: force on it", -r.fy, load);
  EXPECT_NEAR(s.vy[0], v, 1e-9 * v);
  EXPECT_NEAR(r.fy, -load, 1e-9 * m * g);
  EXPECT_NEAR(r.fx, 0.0, 1e-9 * m * g);
  EXPECT_NEAR(r.torque, xp * -load, 1e-9 * m * g * std::abs(xp));
  EXPECT_NEAR(s.x[0], pose.x + xp, 1e-12);  // carried straight up
}

// A turned bucket (0.3 rad about its tip) and a disc pressed delta into
// the interior of its back wall (heel to back top): the force is k_n delta
// along that wall's normal, here the bucket frame's +x turned by the angle,
// acting at the foot of the perpendicular p (heel + 0.04 m up the wall), so
// the torque about the tip is (p - tip) x F (1e-9 relative: delta is a
// difference of nearly equal lengths). A disc pressed onto the tip vertex
// from in front and below feels k_n delta along (centre - tip), and its
// force has no torque about the tip (exactly 0: the contact point is the tip).
TEST(BucketReaction, BackWallAndTipPushAlongTheirNormals) {
  Model model = free_model(true);
  model.has_bucket = true;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  const double a = 0.3, delta = 1e-5, k = model.material.k_n;
  const BucketPose pose{0.3, 0.2, a};
  const Vec2 tip(pose.x, pose.y);
  auto world = [&](double bx, double by) {
    return Vec2(tip.x() + std::cos(a) * bx - std::sin(a) * by, tip.y() + std::sin(a) * bx + std::cos(a) * by);
  };
  {
    State s;
    s.bucket = s.bucket_prev = pose;
    const Vec2 c = world(-0.1 + kR - delta, 0.04), p = world(-0.1, 0.04);
    s.add_particle(model, c.x(), c.y(), kR);
    Scratch sc;
    const StepReport r = step(model, s, sc, pose);
    ASSERT_EQ(r.bucket_contacts, 1);
    const Vec2 n(std::cos(a), std::sin(a));  // the back wall's normal towards the opening
    const Vec2 f = -k * delta * n;           // on the bucket
    EXPECT_NEAR(r.fx, f.x(), 1e-9 * k * delta);
    EXPECT_NEAR(r.fy, f.y(), 1e-9 * k * delta);
    const Vec2 q = p - tip;
    EXPECT_NEAR(r.torque, q.x() * f.y() - q.y() * f.x(), 1e-9 * k * delta * q.norm());
  }
  {
    State s;
    s.bucket = s.bucket_prev = pose;
    const double phi = a - 0.5;  // in front of the tip and below the plate's line
    const Vec2 u(std::cos(phi), std::sin(phi)), c = tip + (kR - delta) * u;
    s.add_particle(model, c.x(), c.y(), kR);
    Scratch sc;
    const StepReport r = step(model, s, sc, pose);
    ASSERT_EQ(r.bucket_contacts, 1);
    EXPECT_NEAR(r.fx, -k * delta * u.x(), 1e-9 * k * delta);
    EXPECT_NEAR(r.fy, -k * delta * u.y(), 1e-9 * k * delta);
    EXPECT_EQ(r.torque, 0.0);
  }
}

// Each surface takes its own friction: a block (a disc that cannot turn)
// sliding at 0.1 m/s on the floor decelerates at material.friction_wall
// times g, on a parked bucket's plate at material.friction_bucket times g
// (f_t is the cap mu f_n while it slides, f_n = m g), with the two
// coefficients swapped between runs and friction_particle a third value.
// Measured from 1 to 10 ms, before it stops; 1e-6 of g as the block on
// the incline (test_integrate).
TEST(Friction, StaticWallsUseFrictionWallAndTheBucketFrictionBucket) {
  const double g = 9.81;
  for (const bool swap : {false, true}) {
    for (const bool on_bucket : {false, true}) {
      Model model = free_model(true);
      model.gravity = Vec2(0.0, -g);
      model.dt = 1e-5;
      model.material.friction_wall = swap ? 0.8 : 0.3;
      model.material.friction_bucket = swap ? 0.3 : 0.8;
      model.material.friction_particle = 0.1;
      State s = empty_state();
      const double m = model.mass(kR), y0 = on_bucket ? 0.2 : 0.0;
      model.has_bucket = on_bucket;
      if (on_bucket) {
        model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
        s.bucket = s.bucket_prev = BucketPose{0.3, y0, 0.0};
      } else {
        model.walls = {Polyline{{Vec2(-0.5, 0.0), Vec2(0.5, 0.0)}}};
      }
      s.add_particle(model, on_bucket ? 0.21 : 0.0, y0 + kR - m * g / model.material.k_n, kR, 0.1, 0.0);
      s.inv_inertia[0] = 0.0;
      Scratch sc;
      double v1 = 0;
      for (int n = 1; n <= 1000; ++n) {
        step(model, s, sc, s.bucket);
        if (n == 100) v1 = s.vx[0];
      }
      const double mu = on_bucket ? model.material.friction_bucket : model.material.friction_wall;
      const double a = (s.vx[0] - v1) / (900 * model.dt);
      report(std::string("sliding block on the ") + (on_bucket ? "bucket" : "floor") + ", mu " + std::to_string(mu), a,
             -mu * g);
      EXPECT_NEAR(a, -mu * g, 1e-6 * g) << (on_bucket ? "bucket" : "floor") << ", mu " << mu;
      EXPECT_GT(s.vx[0], 0.0);  // still sliding
    }
  }
}

// What dem_run writes for it: a disc resting on the bottom plate of a
// parked bucket (a scene file with one listed disc, no walls, default sleep
// and guard) puts its weight on the bucket, so forces.csv's last row has
// fy = -m g, fx = 0 and torque = x_p (-m g) about the tip (x_p the contact's
// offset, -0.05 m), and the width-scaled columns are those times W / t.
// Three slices: spheres with t auto (the listed discs' mean diameter);
// spheres with material.slice_thickness 0.05; discs of thickness 0.012 and
// 0.03 with t auto (= the thickness), whose F_W = rho pi r^2 t g W / t =
// rho pi r^2 W g does not depend on t. 1e-6 of m g: the file's 9 digits,
// and the settling (0.2 s, e^-350) is long over.
TEST(SceneFile, DemRunReportsARestingDiscsWeightWidthScaled) {
  const double g = 9.81, k = 5e5, sphere = 2500.0 * 4.0 / 3.0 * M_PI * kR * kR * kR;
  struct Slice {
    const char* material;  // the scene's material block
    double m, t;           // the disc's mass [kg], the slice thickness [m]
  };
  const Slice slices[] = {
      {"{}", sphere, 2 * kR},
      {"{slice_thickness: 0.05}", sphere, 0.05},
      {"{mass_model: disc, thickness: 0.012}", 2500.0 * M_PI * kR * kR * 0.012, 0.012},
      {"{mass_model: disc, thickness: 0.03}", 2500.0 * M_PI * kR * kR * 0.03, 0.03},
  };
  for (const Slice& sl : slices) {
    SCOPED_TRACE(sl.material);
    const double m = sl.m;
    char yaml[1024];
    std::snprintf(yaml, sizeof yaml, R"(
walls: []
material: %s
bucket: {shape: [[0, 0], [-0.1, 0], [-0.1, 0.08]], width: 0.2}
motion: {plan: waypoints, waypoints: [[0, 0.3, 0.2, 0]]}
time: {duration: 0.2}
particles: {source: list, list: [[0.25, %.17g, %.17g, 0, 0, 0]]}
)",
                  sl.material, 0.2 + kR - m * g / k, kR);
    const std::string out = test_fixtures::dem_run_on(yaml);
    ASSERT_NE(out, "") << yaml;
    std::ifstream csv(out + "/forces.csv");
    std::string header, line, last;
    std::getline(csv, header);
    EXPECT_EQ(header, "t,x_over_L,bucket_x,bucket_y,bucket_angle,fx,fy,torque,fx_width,fy_width");
    int rows = 0;
    while (std::getline(csv, line)) {
      last = line;
      ++rows;
    }
    EXPECT_GE(rows, 199);
    std::vector<double> v;
    std::stringstream ss(last);
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 10u);
    const double w = m * g, scale = 0.2 / sl.t;
    report(std::string("dem_run forces.csv fy_width, material ") + sl.material, -v[9], w * scale);
    EXPECT_NEAR(v[0], 0.2, 1e-6);
    EXPECT_NEAR(v[5], 0.0, 1e-6 * w);
    EXPECT_NEAR(v[6], -w, 1e-6 * w);
    EXPECT_NEAR(v[7], -0.05 * -w, 1e-6 * w * 0.05);
    EXPECT_NEAR(v[8], 0.0, 1e-6 * w * scale);
    EXPECT_NEAR(v[9], -w * scale, 1e-6 * w * scale);
    if (sl.t == 0.03) {  // a disc slice's F_W is rho pi r^2 W g, whatever its thickness
      EXPECT_NEAR(-v[9], 2500.0 * M_PI * kR * kR * 0.2 * g, 1e-6 * w * scale);
    }
    std::filesystem::remove_all(std::filesystem::path(out).parent_path());
  }
}

// Newton's third law for the bucket: the discs' other external forces are
// gravity and the drag -c v (at the step's start velocities), so over every
// step the discs' momentum changes by those less the reported force:
//   sum m_i dv_i = (sum (m_i g - c v_i) - F_bucket) dt
// (1e-9 of the largest |F_bucket| dt; the forces are read back from
// velocity changes, which carries rounding). Frictionless, the same holds
// for the angular momentum about the tip,
//   sum ((c_i - tip) x m_i dv_i + I_i dw_i) = (sum (c_i - tip) x (m_i g - c v_i) - T_bucket) dt,
// c_i at the step's start (where the forces were computed), the tip at the
// step's end (where the contacts were); pair forces are central and cancel.
// With friction the engine applies each tangential force with the lever
// r_i (the paper's), not |c - p| = r_i - delta, so the angular balance is
// off by delta f_t per contact, delta / r ~ 1e-5 of the contact's torque
// here; the linear balance stays exact. Rolling resistance (mu_r = 0.2)
// adds couples: a pair's cancel, and the bucket takes the opposite of each
// couple it puts on a disc, so the frictionless angular balance holds with
// it too (1e-9). Nine discs resting on the bottom plate against the back
// wall, the bucket driven into them at 0.2 m/s and rocking by 0.02 rad for
// 20 ms.
void third_law(bool friction, double mu_r, double* worst_f, double* worst_t, int* contact_steps) {
  Model model = free_model(true);
  model.material.rolling_friction = mu_r;
  model.has_bucket = true;
  model.dt = 1e-6;
  model.gravity = Vec2(0.0, -9.81);
  model.material.air_drag = 0.1;
  if (!friction) model.material.friction_particle = model.material.friction_bucket = 0.0;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  BucketPose pose{0.3, 0.2, 0.0};
  State s;
  s.bucket = s.bucket_prev = pose;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      s.add_particle(model, pose.x - 0.1 + kR + 2 * kR * i + 1e-4 * j, pose.y + kR + 2 * kR * j + 1e-6, kR,
                     0.01 * (j - 1), 0.02 * (i - 1));
  Scratch sc;
  const double g = 9.81, c = model.material.air_drag;
  double fmax = 0, tmax = 0;
  *worst_f = *worst_t = 0;
  *contact_steps = 0;
  for (int n = 1; n <= 20000; ++n) {
    pose.x += 0.2 * model.dt;
    pose.angle = 0.02 * std::sin(100.0 * n * model.dt);
    const State before = s;
    const StepReport r = step(model, s, sc, pose);
    if (r.bucket_contacts == 0) continue;
    ++*contact_steps;
    const double dt = model.dt;
    double px = 0, py = 0, l = 0;
    for (int i = 0; i < s.size(); ++i) {
      const double m = 1.0 / s.inv_mass[i], inertia = 1.0 / s.inv_inertia[i];
      const double ex = -c * before.vx[i], ey = -m * g - c * before.vy[i];  // gravity and drag [N]
      const double dpx = m * (s.vx[i] - before.vx[i]) - ex * dt, dpy = m * (s.vy[i] - before.vy[i]) - ey * dt;
      px += dpx;
      py += dpy;
      l += (before.x[i] - pose.x) * dpy - (before.y[i] - pose.y) * dpx + inertia * (s.omega[i] - before.omega[i]);
    }
    fmax = std::max(fmax, std::hypot(r.fx, r.fy) * dt);
    tmax = std::max(tmax, std::abs(r.torque) * dt);
    *worst_f = std::max(*worst_f, std::hypot(px + r.fx * dt, py + r.fy * dt));
    *worst_t = std::max(*worst_t, std::abs(l + r.torque * dt));
  }
  *worst_f /= fmax;
  *worst_t /= tmax;
}

TEST(BucketReaction, DiscsFeelMinusTheBucketForce) {
  double wf, wt;
  int steps;
  third_law(false, 0.0, &wf, &wt, &steps);
  EXPECT_GT(steps, 2000);
  EXPECT_LT(wf, 1e-9);
  EXPECT_LT(wt, 1e-9);
  third_law(false, 0.2, &wf, &wt, &steps);
  EXPECT_GT(steps, 2000);
  EXPECT_LT(wf, 1e-9);
  EXPECT_LT(wt, 1e-9) << "rolling resistance";
  third_law(true, 0.0, &wf, &wt, &steps);
  EXPECT_GT(steps, 2000);
  EXPECT_LT(wf, 1e-9);
  std::printf("closed form: third law with friction: angular balance off by %.3g of the largest torque\n", wt);
  EXPECT_LT(wt, 1e-4);
}

// ------------------------------------------------------------ through a scene file

// The same closed forms through the path dem_run takes: a scene's YAML
// (listed discs, no walls, no bucket, motion none), prepare_scene and the
// guarded stepper. Two equal discs head on at 0.5 m/s relative, dt 1e-7:
// e of the no-tension rule with m* = m / 2 (1 %), momentum conserved
// (1e-12 of m v0), nothing else touched (no spin, no vertical motion).
TEST(SceneFile, HeadOnPairFromAListedScene) {
  const std::string yaml = R"(
gravity: 0
material: {air_drag: 0}
walls: []
bucket: {enabled: false}
motion: {plan: none}
time: {dt: 1.0e-7, duration: 4.0e-4}
sleep: {enabled: false}
particles:
  source: list
  list: [[0.2, 0.5, 0.006, 0.25, 0, 0], [0.21200005, 0.5, 0.006, -0.25, 0, 0]]
)";
  const Scene scene = load_scene_text(yaml);
  PreparedScene p = prepare_scene(scene);
  ASSERT_EQ(p.state.size(), 2);
  ASSERT_FALSE(p.relax.relaxed);
  GuardedStepper g(p.model, scene.guard);
  ASSERT_TRUE(g.advance(p.state, p.duration, p.trajectory));
  const State& s = p.state;
  EXPECT_NEAR(s.time, 4e-4, 1e-9);
  const double v0 = 0.5, e = predict(p.model.material, 0.5 * p.model.mass(kR)).e;
  report("scene file head-on e", (s.vx[1] - s.vx[0]) / v0, e);
  EXPECT_NEAR((s.vx[1] - s.vx[0]) / v0, e, 0.01 * e);
  EXPECT_NEAR(s.vx[0] + s.vx[1], 0.0, 1e-12 * v0);
  EXPECT_EQ(s.vy[0], 0.0);
  EXPECT_EQ(s.omega[0], 0.0);
}

}  // namespace
}  // namespace loader_dem
