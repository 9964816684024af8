// The step pipeline (step.h, stages.h): the stages' order and names, step()
// equal bit for bit to its stages run by hand, the public Stepper equal to
// step(), and a reset stepper continuing on the same bits.
#include <gtest/gtest.h>

#include <string>

#include "fixtures.h"
#include "loader_dem/step.h"
#include "stages.h"

namespace loader_dem {
namespace {

using test_fixtures::floor_model;
using test_fixtures::kR;
using test_fixtures::lattice;

// A lattice on the floor with a flat-bottomed bucket driven into its side
// and sleep on, so every stage has work.
Model scoop_model() {
  Model m = floor_model();
  m.has_bucket = true;
  m.bucket.outline.points = {Vec2(0.0, 0.0), Vec2(-0.06, 0.0), Vec2(-0.06, 0.05)};
  m.sleep.enabled = true;
  return m;
}

State scoop_state(const Model& m) {
  State s = lattice(m, 8, 4);
  s.bucket = s.bucket_prev = BucketPose{-1.5 * kR, 0.001, 0.0};
  return s;
}

BucketPose pose_at(const State& s, const Model& m) {
  return BucketPose{s.bucket.x + 0.5 * m.dt, s.bucket.y, s.bucket.angle + 0.2 * m.dt};
}

bool same_report(const StepReport& a, const StepReport& b) {
  return a.fx == b.fx && a.fy == b.fy && a.torque == b.torque && a.contacts == b.contacts &&
         a.bucket_contacts == b.bucket_contacts && a.awake == b.awake && a.max_overlap_ratio == b.max_overlap_ratio;
}

TEST(Step, StagesInPipelineOrder) {
  const char* expected[] = {"bucket", "neighbours", "contacts", "forces", "integrate", "sleep"};
  ASSERT_EQ(kStageCount, 6);
  for (int k = 0; k < kStageCount; ++k) EXPECT_EQ(std::string(stage_name(k)), expected[k]);
  EXPECT_EQ(std::string(stage_name(kStageCount)), "?");
  EXPECT_EQ(std::string(stage_name(-1)), "?");
}

// step() is exactly its stages in order, then the clock: the same state
// hash and report after every one of 2000 steps.
TEST(Step, StepEqualsItsStagesRunByHand) {
  const Model m = scoop_model();
  State a = scoop_state(m), b = a;
  Scratch sa, sb;
  int bucket_steps = 0;
  for (int k = 0; k < 2000; ++k) {
    const StepReport ra = step(m, a, sa, pose_at(a, m));
    StepReport rb;
    if (sb.last_step != b.step) {
      sb.grid_valid = sb.lists_valid = false;
      sb.wake.clear();
      sb.bucket_at_wake_scan.clear();
    }
    stage_bucket(m, b, sb, pose_at(b, m));
    stage_neighbours(m, b, sb);
    stage_contacts(m, b, sb);
    stage_forces(m, b, sb, rb);
    stage_integrate(m, b, sb);
    stage_sleep(m, b, sb);
    b.time += m.dt;
    ++b.step;
    sb.last_step = b.step;
    rb.awake = int(sb.awake.size());
    ASSERT_TRUE(same_report(ra, rb)) << "step " << k;
    ASSERT_EQ(a.hash(), b.hash()) << "step " << k;
    bucket_steps += ra.bucket_contacts > 0;
  }
  EXPECT_GT(bucket_steps, 100);  // the bucket did push
}

// The public Stepper is step() on its own scratch; after reset() (or as a
// fresh Stepper) it rebuilds what it needs and continues on the same bits.
// Profiling times every stage without changing a bit.
TEST(Step, StepperEqualsStepAndResetKeepsTheBits) {
  const Model m = scoop_model();
  State a = scoop_state(m), b = a, c = a;
  Scratch sa;
  sa.profile = true;
  Stepper sb, sc;
  for (int k = 0; k < 1500; ++k) {
    const StepReport ra = step(m, a, sa, pose_at(a, m));
    const StepReport rb = sb.step(m, b, pose_at(b, m));
    if (k == 700) sc = Stepper{};
    if (k == 400) sc.reset();
    const StepReport rc = sc.step(m, c, pose_at(c, m));
    ASSERT_TRUE(same_report(ra, rb)) << "step " << k;
    ASSERT_TRUE(same_report(ra, rc)) << "step " << k;
    ASSERT_EQ(a.hash(), b.hash()) << "step " << k;
    ASSERT_EQ(a.hash(), c.hash()) << "step " << k;
  }
  EXPECT_GE(sb.rebuilds(), 1);
  EXPECT_LE(sc.rebuilds(), sb.rebuilds());  // counted since the last start only
  double total = 0;
  for (int k = 0; k < kStageCount; ++k) {
    EXPECT_GE(sa.stage_seconds[k], 0.0) << stage_name(k);
    total += sa.stage_seconds[k];
  }
  EXPECT_GT(total, 0.0);
}

}  // namespace
}  // namespace loader_dem
