// Sleep stage: resting discs stop being integrated and wake when the bucket
// comes near or a moving disc presses on them; the rest clocks between
// checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "stages.h"

namespace loader_dem {
namespace {

constexpr double kR = 0.006;

Model sleepy_model() {
  Model m;
  m.walls = {Polyline{{Vec2(-1, 0), Vec2(1, 0)}}};
  m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  m.sleep.enabled = true;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  return m;
}

// A disc at its static overlap on the floor, bucket parked far away.
State resting(const Model& model, double x) {
  State s;
  s.bucket = s.bucket_prev = BucketPose{-0.5, 0.3, 0.0};
  s.add_particle(model, x, kR - model.mass(kR) * 9.81 / model.material.k_n, kR);
  return s;
}

// Falls asleep after resting sleep.time (checked every 100 steps: within
// [sleep.time, sleep.time + 1 ms]); then it is not integrated at all: the
// position stays bit-identical and the step reports 0 awake.
TEST(Sleep, RestingDiscFallsAsleepAndFreezes) {
  const Model model = sleepy_model();
  State s = resting(model, 0.0);
  Scratch sc;
  double t_sleep = -1;
  for (int n = 0; n < 6000 && t_sleep < 0; ++n) {
    step(model, s, sc, s.bucket);
    if (s.asleep[0]) t_sleep = s.time;
  }
  ASSERT_GT(t_sleep, 0.0);
  EXPECT_GE(t_sleep, model.sleep.time - 1e-9);
  EXPECT_LE(t_sleep, model.sleep.time + 1e-3 + 1e-9);
  const double y = s.y[0];
  StepReport r;
  for (int n = 0; n < 1000; ++n) r = step(model, s, sc, s.bucket);
  EXPECT_EQ(r.awake, 0);
  EXPECT_EQ(s.y[0], y);
  EXPECT_EQ(s.vy[0], 0.0);
}

// The bucket coming within bucket_margin wakes the sleeper at once.
TEST(Sleep, BucketWithinMarginWakes) {
  const Model model = sleepy_model();
  State s = resting(model, 0.0);
  Scratch sc;
  for (int n = 0; n < 6000; ++n) step(model, s, sc, s.bucket);
  ASSERT_TRUE(s.asleep[0]);
  // Tip at height 0.3 moving down-right towards the disc, 0.5 m/s; the disc
  // must wake before the bucket is within the margin of its surface (the
  // scan runs every margin/10 of bucket travel and wakes within 1.1 margin).
  BucketPose b = s.bucket;
  bool woke = false;
  for (int n = 0; n < 200000 && !woke; ++n) {
    b.x = std::min(0.05, b.x + 0.5 * model.dt);
    b.y = std::max(2 * kR + 0.001, b.y - 0.5 * model.dt);
    step(model, s, sc, b);
    woke = !s.asleep[0];
    if (!woke) {
      // gap from the disc surface to the bottom plate (tip..heel)
      const double px = std::clamp(s.x[0], b.x - 0.1, b.x);
      const double gap = std::hypot(s.x[0] - px, s.y[0] - b.y) - kR;
      ASSERT_GT(gap, model.sleep.bucket_margin) << "still asleep with the bucket near";
    }
  }
  EXPECT_TRUE(woke);
}

// A resting disc falls asleep only beyond 1.1 bucket_margin of the bucket
// (so the scan, every margin/10 of travel, always finds it in time): with
// the plate's gap 1.05 margin it stays awake, with 1.15 margin it sleeps.
TEST(Sleep, FallsAsleepOnlyBeyondTheWidenedMargin) {
  const Model model = sleepy_model();
  for (const double f : {1.05, 1.15}) {
    State s = resting(model, 0.0);
    // Bucket tip to the right of the disc at the disc's height, plate
    // pointing away (-x from the tip): the gap is tip.x - x - r.
    s.bucket = s.bucket_prev = BucketPose{kR + f * model.sleep.bucket_margin, s.y[0], 0.0};
    s.bucket.x += 0.1;  // the heel end of the plate faces the disc
    s.bucket_prev = s.bucket;
    Scratch sc;
    for (int n = 0; n < 10000; ++n) step(model, s, sc, s.bucket);
    EXPECT_EQ(s.asleep[0], f > 1.1 ? 1 : 0) << "gap " << f << " x margin";
  }
}

// A fast disc hitting a sleeper wakes it, and the sleeper then moves.
TEST(Sleep, MovingDiscWakesSleeper) {
  Model model = sleepy_model();
  model.has_bucket = false;
  model.material.air_drag = 0.0;
  State s = resting(model, 0.0);
  Scratch sc;
  for (int n = 0; n < 6000; ++n) step(model, s, sc, s.bucket);
  ASSERT_TRUE(s.asleep[0]);
  // 3 mm away, rolling in at 0.5 m/s (omega r = -v: no slip on the floor).
  s.add_particle(model, -2 * kR - 0.003, s.y[0], kR, 0.5, 0.0, -0.5 / kR);
  for (int n = 0; n < 20000 && s.asleep[0]; ++n) step(model, s, sc, s.bucket);
  EXPECT_FALSE(s.asleep[0]);
  for (int n = 0; n < 2000; ++n) step(model, s, sc, s.bucket);
  EXPECT_GT(s.x[0], 1e-3);  // pushed away
}

// sleep.wake_force: a disc set at rest on a sleeper, at the static overlap
// of its weight, presses on it with f_n = m g (still so at the end, to
// 1e-6) while moving far slower than sleep.speed, so only the force can
// wake the sleeper. With wake_force 0.1 % below m g it wakes at the
// first step; 0.1 % above it sleeps on for 40 ms (short of sleep.time,
// after which the upper disc would sleep too).
TEST(Sleep, APushAboveWakeForceWakesASleeperAndOneBelowDoesNot) {
  for (const double ratio : {0.999, 1.001}) {
    SCOPED_TRACE(ratio);
    Model model = sleepy_model();
    model.has_bucket = false;
    const double m = model.mass(kR), w = m * 9.81;
    model.sleep.wake_force = ratio * w;
    State s = resting(model, 0.0);
    Scratch sc;
    for (int n = 0; n < 6000; ++n) step(model, s, sc, s.bucket);
    ASSERT_TRUE(s.asleep[0]);
    s.add_particle(model, 0.0, s.y[0] + 2 * kR - w / model.material.k_n, kR);
    int woke_at = -1;
    double fastest = 0;
    for (int n = 1; n <= 4000 && woke_at < 0; ++n) {
      step(model, s, sc, s.bucket);
      fastest = std::max(fastest, std::hypot(s.vx[1], s.vy[1]));
      if (!s.asleep[0]) woke_at = n;
    }
    const double overlap = 2 * kR - std::hypot(s.x[1] - s.x[0], s.y[1] - s.y[0]);
    EXPECT_NEAR(model.material.k_n * overlap, w, 1e-6 * w);  // still pressing with its weight
    EXPECT_LT(fastest, 1e-3 * model.sleep.speed);
    if (ratio < 1)
      EXPECT_EQ(woke_at, 1);
    else
      EXPECT_EQ(woke_at, -1);
  }
}

// Disabled sleep: nothing ever sleeps.
TEST(Sleep, DisabledNeverSleeps) {
  Model model = sleepy_model();
  model.sleep.enabled = false;
  State s = resting(model, 0.0);
  Scratch sc;
  StepReport r;
  for (int n = 0; n < 10000; ++n) r = step(model, s, sc, s.bucket);
  EXPECT_EQ(s.asleep[0], 0);
  EXPECT_EQ(r.awake, 1);
}

// Between checks, where integrate has not ticked them, the sleep stage
// ticks the rest clocks: each awake disc's clock gains float(dt) in float
// arithmetic (bit for bit) or restarts at +0 when the disc moves at least
// sleep.speed by its centre or its rim; a sleeper's clock is untouched
// (even with a speed). 51 discs, a run of 32 sleepers from disc 13.
// Integrate's own ticking is tested in test_integrate.cpp.
TEST(Sleep, RestClocksBetweenChecks) {
  Model model = sleepy_model();
  model.bucket.outline.points.clear();
  const double v = model.sleep.speed;
  const int n = 51;
  State s0;
  for (int k = 0; k < n; ++k) s0.add_particle(model, 0.1 * k, 0.5, kR);
  for (int k = 0; k < n; ++k) s0.rest_time[k] = float(0.0137 * k + 1e-7);
  s0.vx[1] = 1.5 * v;                        // moving
  s0.vy[2] = -v;                             // exactly at the limit: moving
  s0.omega[3] = 2.0 * v / kR;                // spinning fast
  s0.vx[4] = 0.5 * v; s0.vy[4] = 0.5 * v;    // slow: rests
  s0.vx[50] = 3.0 * v;                       // moving, in the tail
  s0.asleep[5] = s0.asleep[9] = 1;           // sleepers (even with a speed)
  s0.vx[9] = 5.0 * v;
  for (int k = 13; k < 45; ++k) s0.asleep[k] = 1;
  s0.vx[20] = s0.omega[30] = 5.0 * v;
  s0.step = 1;  // not a check step
  State s = s0;
  Scratch sc;
  sc.awake_flag.assign(n, 0.0);
  for (int k = 0; k < n; ++k)
    if (!s.asleep[k]) {
      sc.awake.push_back(k);
      sc.awake_flag[k] = 1.0;
    }
  stage_sleep(model, s, sc);
  for (int k = 0; k < n; ++k) {
    const bool moving = k == 1 || k == 2 || k == 3 || k == 50;
    const float want = s.asleep[k] ? s0.rest_time[k] : moving ? 0.0f : s0.rest_time[k] + float(model.dt);
    uint32_t got_bits, want_bits;
    std::memcpy(&got_bits, &s.rest_time[k], 4);
    std::memcpy(&want_bits, &want, 4);
    EXPECT_EQ(got_bits, want_bits) << "disc " << k;
  }
}

}  // namespace
}  // namespace loader_dem
