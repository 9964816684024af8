// The bucket (bucket.h): outline and box at a pose, the velocity of its
// material points over a step, the pose limit and the work it does, and
// the bucket stage filling them once per step; a moving plate's contacts
// against their closed forms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "bucket.h"
#include "fixtures.h"
#include "loader_dem/step.h"
#include "stages.h"

namespace loader_dem {
namespace {

Model bucket_model() {
  Model m;
  m.has_bucket = true;
  m.bucket.outline.points = {Vec2(0.0, 0.0), Vec2(-0.1, 0.0), Vec2(-0.1, 0.08)};
  return m;
}

// The outline is the shape turned by the pose's angle about the tip and
// moved to it (1e-15); the box bounds its vertices exactly.
TEST(Bucket, OutlineAndBoxAtAPose) {
  const Model m = bucket_model();
  const BucketPose pose{0.3, 0.1, 0.5 * M_PI};
  const std::vector<Vec2> w = bucket_world(m.bucket, pose);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NEAR((w[0] - Vec2(0.3, 0.1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((w[1] - Vec2(0.3, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((w[2] - Vec2(0.22, 0.0)).norm(), 0.0, 1e-15);
  Box b{9, 9, 9, 9};  // every field written
  bounding_box(w, b);
  EXPECT_EQ(b.x0, std::min({w[0].x(), w[1].x(), w[2].x()}));
  EXPECT_EQ(b.x1, std::max({w[0].x(), w[1].x(), w[2].x()}));
  EXPECT_EQ(b.y0, std::min({w[0].y(), w[1].y(), w[2].y()}));
  EXPECT_EQ(b.y1, std::max({w[0].y(), w[1].y(), w[2].y()}));
}

// The bucket stage moves the pose and computes the step's outline, box and
// turn; without a bucket (or with an empty outline) nothing is present.
TEST(Bucket, StageFillsTheStepOnce) {
  Model m = bucket_model();
  State s = test_fixtures::empty_state();
  s.bucket = s.bucket_prev = BucketPose{0.0, 0.0, 0.0};
  Scratch sc;
  const BucketPose next{0.01, 0.02, 0.03};
  stage_bucket(m, s, sc, next);
  EXPECT_EQ(s.bucket_prev.x, 0.0);
  EXPECT_EQ(s.bucket.x, next.x);
  ASSERT_TRUE(sc.bucket.present);
  EXPECT_EQ(sc.bucket.outline, bucket_world(m.bucket, next));
  Box box{9, 9, 9, 9};
  bounding_box(sc.bucket.outline, box);
  EXPECT_EQ(sc.bucket.box.x0, box.x0);
  EXPECT_EQ(sc.bucket.box.x1, box.x1);
  EXPECT_EQ(sc.bucket.box.y0, box.y0);
  EXPECT_EQ(sc.bucket.box.y1, box.y1);
  EXPECT_EQ(sc.bucket.turn, 0.03);
  m.has_bucket = false;
  stage_bucket(m, s, sc, next);
  EXPECT_FALSE(sc.bucket.present);
  EXPECT_TRUE(sc.bucket.outline.empty());
  m = bucket_model();
  m.bucket.outline.points.clear();
  stage_bucket(m, s, sc, next);
  EXPECT_FALSE(sc.bucket.present);
}

// One BucketStep over poses that move, turn, stop turning, turn back and
// cross from +0 to -0: each step's outline equals bucket_world's and
// cos/sin of -turn equal fresh ones, bit for bit (the stage reuses them
// while the angle keeps its bits).
TEST(Bucket, ReusedTrigIsFreshTrig) {
  const Model m = bucket_model();
  State s = test_fixtures::empty_state();
  const std::vector<BucketPose> poses = {{0.0, 0.0, 0.0},   {0.01, 0.0, 0.0}, {0.02, 0.0, 0.1},  {0.03, 0.01, 0.1},
                                         {0.03, 0.02, 0.1}, {0.03, 0.02, 0.0}, {0.03, 0.02, -0.0}, {0.04, 0.02, -0.0}};
  s.bucket = poses[0];
  Scratch sc;
  for (const BucketPose& next : poses) {
    stage_bucket(m, s, sc, next);
    EXPECT_EQ(sc.bucket.outline, bucket_world(m.bucket, next));
    const double turn = next.angle - s.bucket_prev.angle;
    EXPECT_EQ(std::signbit(sc.bucket.back_trig.s), std::signbit(std::sin(-turn)));
    EXPECT_EQ(sc.bucket.back_trig.s, std::sin(-turn));
    EXPECT_EQ(sc.bucket.back_trig.c, std::cos(-turn));
    EXPECT_EQ(std::signbit(sc.bucket.angle_trig.s), std::signbit(std::sin(next.angle)));
  }
}

// Velocity of a bucket material point: a pure translation moves every point
// by the tip's displacement; a pure turn by theta about the tip moves a point
// at distance r along the chord 2 r sin(theta / 2), perpendicular to the
// bisector (1e-9 relative: the velocity is a difference of nearly equal
// positions).
TEST(Bucket, MaterialPointVelocity) {
  const Model m = bucket_model();
  const double dt = 1e-5;
  State s = test_fixtures::empty_state();
  s.bucket_prev = BucketPose{0.2, 0.1, 0.3};
  s.bucket = BucketPose{0.2 + 3e-6, 0.1 - 4e-6, 0.3};
  BucketStep b;
  update_bucket_step(m, s, b);
  double vx, vy;
  b.velocity_at(0.15, 0.12, dt, &vx, &vy);
  EXPECT_NEAR(vx, 0.3, 1e-9 * 0.3);
  EXPECT_NEAR(vy, -0.4, 1e-9 * 0.4);

  const double theta = 2e-4, r = 0.05;
  s.bucket_prev = BucketPose{0.2, 0.1, 0.3};
  s.bucket = BucketPose{0.2, 0.1, 0.3 + theta};
  update_bucket_step(m, s, b);
  const double px = 0.2 + r, py = 0.1;  // a point now r to the right of the tip
  b.velocity_at(px, py, dt, &vx, &vy);
  const double chord = 2.0 * r * std::sin(0.5 * theta);
  EXPECT_NEAR(std::hypot(vx, vy) * dt, chord, 1e-9 * chord);
  // The point came from angle -theta: the chord points along (sin(theta/2), cos(theta/2)).
  EXPECT_NEAR(vx / std::hypot(vx, vy), std::sin(0.5 * theta), 1e-9);
  EXPECT_NEAR(vy / std::hypot(vx, vy), std::cos(0.5 * theta), 1e-9);
  EXPECT_EQ(b.turn, (0.3 + theta) - 0.3);
}

TEST(Bucket, PoseLimitCapsMoveAndTurn) {
  bool limited = true;
  const BucketPose from{0.0, 0.0, 0.0};
  const BucketPose near{3e-6, 4e-6, 1e-5};
  BucketPose out = limit_bucket_pose(from, near, 1e-5, 1e-4, &limited);
  EXPECT_FALSE(limited);
  EXPECT_EQ(out.x, near.x);
  EXPECT_EQ(out.angle, near.angle);
  // A jump of 0.5 m and 1 rad: 1e-5 m along the jump, 1e-4 rad of the turn.
  out = limit_bucket_pose(from, BucketPose{0.3, 0.4, -1.0}, 1e-5, 1e-4, &limited);
  EXPECT_TRUE(limited);
  EXPECT_NEAR(out.x, 0.6e-5, 1e-18);
  EXPECT_NEAR(out.y, 0.8e-5, 1e-18);
  EXPECT_EQ(out.angle, -1e-4);
  // A turn alone is capped without moving the tip.
  out = limit_bucket_pose(from, BucketPose{0.0, 0.0, 0.5}, 1e-5, 1e-4, &limited);
  EXPECT_TRUE(limited);
  EXPECT_EQ(out.x, 0.0);
  EXPECT_EQ(out.angle, 1e-4);
  // A non-finite command is limited, never passed on.
  out = limit_bucket_pose(from, BucketPose{NAN, 0.0, 0.0}, 1e-5, 1e-4, &limited);
  EXPECT_TRUE(limited);
}

// Near the move limit, at a turn just under or over its limit, and with
// limits down at underflow, the pose and the flag are those of the rule
// written with hypot: limited unless hypot(dx, dy) <= max_move and
// |da| <= max_turn.
TEST(Bucket, PoseLimitAnswersAsTheHypotRuleAtItsEdges) {
  for (const double scale : {1.0, 1e-150, 1e-160, 1e150}) {
    const double max_move = 1e-5 * scale, max_turn = 1e-4;
    const BucketPose from{0.25 * scale, -0.5 * scale, 0.1};
    for (int dir = 0; dir < 16; ++dir)
      for (const double f : {0.0, 0.5, 0.999998, 0.9999995, 1.0 - 1e-9, 1.0, 1.0 + 1e-12, 1.000001, 2.0})
        for (const double turn : {0.0, 0.99 * max_turn, max_turn, 1.01 * max_turn}) {
          const double a = 0.39 * dir;
          const BucketPose target{from.x + f * max_move * std::cos(a), from.y + f * max_move * std::sin(a),
                                  from.angle + turn};
          const double dx = target.x - from.x, dy = target.y - from.y, da = target.angle - from.angle;
          const bool rule = !(std::hypot(dx, dy) <= max_move && std::abs(da) <= max_turn);
          bool limited = !rule;
          const BucketPose out = limit_bucket_pose(from, target, max_move, max_turn, &limited);
          EXPECT_EQ(limited, rule) << "scale " << scale << " dir " << dir << " f " << f << " turn " << turn;
          if (!rule) {
            EXPECT_EQ(out.x, target.x);
            EXPECT_EQ(out.y, target.y);
            EXPECT_EQ(out.angle, target.angle);
          }
        }
  }
}

// Work on the discs: the bucket moving at v against a force F of the discs
// on it does -F . v dt; turning at w against a torque T, -T w dt (1e-15 J).
TEST(Bucket, WorkOnTheDiscs) {
  State s = test_fixtures::empty_state();
  s.bucket_prev = BucketPose{0.0, 0.0, 0.0};
  s.bucket = BucketPose{1e-6, 0.0, 0.0};
  const double dt = 1e-5;
  EXPECT_NEAR(bucket_work(s, dt, -20.0, 5.0, 0.0), 20.0 * 1e-6, 1e-15);
  s.bucket = BucketPose{0.0, 2e-6, 1e-5};
  EXPECT_NEAR(bucket_work(s, dt, 0.0, -10.0, -0.5), 10.0 * 2e-6 + 0.5 * 1e-5, 1e-15);
}

// The bucket's walls move: a contact's dashpot and friction see the
// velocity of the bucket's material point at the contact. A bottom plate
// hitting a free disc at rest (no gravity, no drag) is a disc hitting a
// wall in the plate's frame, so the disc leaves at (1 + e) times the
// plate's normal speed there, e the no-tension restitution of m* = m
// (fixtures.h; 1 %, as the static-wall collisions at dt = 1e-7). Translating
// up at V = 0.5 m/s: (1 + e) V straight up. Turning about the tip at
// omega_b = -5 rad/s under a disc 5 cm from it: the plate point there moves
// normal to the plate at |omega_b| 0.05 m/s (it turns 1e-3 rad in the
// contact), so the disc leaves at (1 + e) |omega_b| 0.05 m/s along the
// plate's normal, with next to no spin (no slip to resist: 1e-3 of the
// speed over r). The bucket's reaction then pushed it: the force on the
// bucket points down in both.
TEST(Bucket, MovingPlateHitsADiscAtOnePlusETimesItsSpeed) {
  Model m = bucket_model();
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.gravity = Vec2(0.0, 0.0);
  m.material.air_drag = 0.0;
  m.dt = 1e-7;
  const double r = test_fixtures::kR, e = test_fixtures::predict_collision(m.material, m.mass(r)).e;
  for (const bool turn : {false, true}) {
    SCOPED_TRACE(turn ? "turning" : "translating");
    State s = test_fixtures::empty_state();
    BucketPose pose{0.3, 0.2, 0.0};
    s.bucket = s.bucket_prev = pose;
    s.add_particle(m, pose.x - 0.05, pose.y + r + 1e-7, r);
    const double speed = turn ? 5.0 * 0.05 : 0.5;
    Stepper stepper;
    bool pushed_down = false;
    for (int n = 1; n <= 10000; ++n) {
      if (turn) pose.angle = -5.0 * n * m.dt;
      else pose.y = 0.2 + 0.5 * n * m.dt;
      const StepReport rep = stepper.step(m, s, pose);
      if (rep.bucket_contacts > 0 && rep.fy < 0.0) pushed_down = true;
    }
    EXPECT_TRUE(pushed_down);
    const Vec2 normal(-std::sin(pose.angle), std::cos(pose.angle));  // the plate's, at the end
    const Vec2 v(s.vx[0], s.vy[0]);
    std::printf("closed form: moving plate hits a disc, %s: measured %.6g, formula %.6g, relative error %.2g\n",
                turn ? "turning" : "translating", v.norm(), (1 + e) * speed, v.norm() / ((1 + e) * speed) - 1.0);
    EXPECT_NEAR(v.norm(), (1 + e) * speed, 0.01 * (1 + e) * speed);
    EXPECT_NEAR(v.normalized().dot(normal), 1.0, 1e-4);
    EXPECT_LT(std::abs(s.omega[0]) * r, 1e-3 * speed);
  }
}

// The rolling couple of a bucket contact sees the bucket's turn:
// omega_rel = omega - omega_b. A disc resting on the plate 5 cm from the
// tip, rolling resistance mu_r = 0.2, while the bucket turns about the tip
// at +-0.05 rad/s for 1 s (to 0.05 rad, below atan(mu_r)): the disc turns
// with the plate, held on the slope a by friction m g sin(a) up the plate
// and, about its centre, by the rolling spring, so M = m g r sin(a) with
// the turn's sign (a rolling spring fed omega + omega_b would wind up to
// its cap mu_r r m g cos(a), 4 times more). The bucket's reported torque
// about the tip, the contact force's moment plus the couple, is the
// weight's moment -m g (x_c - x_tip) (without the couple it would be
// 0.6 % off). 1e-3 and 1e-4: the carried disc's centripetal m omega_b^2 d
// (1.3e-5 of m g) and the springs' quasi-static lag.
TEST(Bucket, TurningPlateHoldsADiscByTheRollingCoupleOfItsWeight) {
  Model m = bucket_model();
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.material.air_drag = 0.0;
  m.material.rolling_friction = 0.2;
  const double r = test_fixtures::kR, g = 9.81, mass = m.mass(r), w_b = 0.05;
  double couple[2] = {0, 0};
  for (const int sign : {1, -1}) {
    SCOPED_TRACE(sign);
    State s = test_fixtures::empty_state();
    BucketPose pose{0.3, 0.2, 0.0};
    s.bucket = s.bucket_prev = pose;
    s.add_particle(m, pose.x - 0.05, pose.y + r - mass * g / m.material.k_n, r);
    Stepper stepper;
    StepReport rep;
    const int n = int(std::llround(1.0 / m.dt));
    for (int k = 1; k <= n; ++k) {
      pose.angle = sign * w_b * k * m.dt;
      rep = stepper.step(m, s, pose);
    }
    ASSERT_EQ(rep.bucket_contacts, 1);
    const auto c = std::find_if(s.bucket_contacts.begin(), s.bucket_contacts.end(),
                                [](const WallContact& h) { return h.segment == 0; });  // the plate
    ASSERT_NE(c, s.bucket_contacts.end());
    couple[sign > 0 ? 0 : 1] = c->rolling_m;
    const double want = mass * g * r * std::sin(pose.angle);
    std::printf("closed form: rolling couple on a turning plate, sign %d: measured %.6g, formula %.6g\n", sign,
                std::abs(c->rolling_m), std::abs(want));
    EXPECT_NEAR(std::abs(c->rolling_m), std::abs(want), 1e-3 * std::abs(want));
    EXPECT_NEAR(s.omega[0], sign * w_b, 1e-3 * w_b);  // turning with the plate
    const double weight_moment = -mass * g * (s.x[0] - pose.x);
    std::printf("closed form: bucket torque holding a disc on a turning plate: measured %.6g, formula %.6g\n",
                rep.torque, weight_moment);
    EXPECT_NEAR(rep.torque, weight_moment, 1e-4 * std::abs(weight_moment));
  }
  EXPECT_NEAR(couple[0], -couple[1], 1e-3 * std::abs(couple[0]));  // the turn's sign
  EXPECT_NE(couple[0], 0.0);
}

// The bucket contact's tangential spring over a steady slip-stick cycle:
// the plate slides back and forth under a disc held still (inv_mass 1e-16
// 1/kg, no gravity, it cannot turn) at a fixed overlap delta, u = U sin(w t),
// U = 5 F_c / k_s, F_c = friction_bucket k_n delta, eta_s = 0, 20000 steps
// a cycle. The contact sees the plate's material-point velocity, so its
// spring follows the elastic-perfectly plastic branch from the last
// reversal u_rev (as ContactLaw.SteadySlipStickCycleFollowsTheElasticPlasticLoop):
// s = clamp(+-F_c / k_s + u - u_rev, -F_c / k_s, F_c / k_s), and the force
// the bucket reports is -k_s s along x and -k_n delta along y (1e-7 of F_c:
// the rounding of the pose differences the plate's velocity is taken from,
// over 60000 steps). The work the plate does per cycle is the loop's area
// 4 F_c (U - F_c / k_s) (1e-3, the steps' increments as there).
TEST(Bucket, PlateSlidingUnderAHeldDiscFollowsTheSlipStickLoop) {
  Model m = bucket_model();
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.gravity = Vec2(0.0, 0.0);
  m.material.air_drag = 0.0;
  m.material.eta_s = 0.0;
  const double r = test_fixtures::kR, delta = 1e-5, k_s = m.material.k_s;
  const double f_c = m.material.friction_bucket * m.material.k_n * delta, s_c = f_c / k_s, amp = 5 * s_c;
  const int per_cycle = 20000;
  const double w = 2 * M_PI / (per_cycle * m.dt), x0 = 0.3;
  State s = test_fixtures::empty_state();
  BucketPose pose{x0, 0.2, 0.0};
  s.bucket = s.bucket_prev = pose;
  s.add_particle(m, x0 - 0.05, 0.2 + r - delta, r);
  s.inv_mass[0] = 1e-16;
  s.inv_inertia[0] = 0.0;
  Stepper stepper;
  double u_prev = 0, u_rev = 0, s_rev = 0, work[3] = {0, 0, 0};
  int dir = 0;
  for (int n = 1; n <= 3 * per_cycle; ++n) {
    pose.x = x0 + amp * std::sin(w * n * m.dt);
    const double u = pose.x - x0, du = u - u_prev;
    const int d = du > 0 ? 1 : -1;
    if (d != dir) {  // a reversal at u_prev
      if (dir != 0) {
        u_rev = u_prev;
        s_rev = dir * s_c;
      }
      dir = d;
    }
    const StepReport rep = stepper.step(m, s, pose);
    ASSERT_EQ(rep.bucket_contacts, 1) << n;
    ASSERT_NEAR(rep.fy, -m.material.k_n * delta, 1e-9 * f_c) << n;
    if (u_rev != 0.0) {
      ASSERT_NEAR(rep.fx, -k_s * std::clamp(s_rev + (u - u_rev), -s_c, s_c), 1e-7 * f_c) << n;
    }
    work[(n - 1) / per_cycle] += -rep.fx * du;
    u_prev = u;
  }
  const double area = 4 * f_c * (amp - s_c);
  std::printf("closed form: plate slip-stick loop work per cycle: measured %.6g, formula %.6g, relative error %.2g\n",
              work[2], area, work[2] / area - 1);
  EXPECT_NEAR(work[1], area, 1e-3 * area);
  EXPECT_NEAR(work[2], area, 1e-3 * area);
  EXPECT_LT(std::hypot(s.x[0] - (x0 - 0.05), s.y[0] - (0.2 + r - delta)), 1e-12);  // the disc held still
}

}  // namespace
}  // namespace loader_dem
