// The tf follower (src/ros/tf_follow.h) and the header.seq gap count
// (src/ros/seq_gaps.h), with no master. Commands and the session are core
// modules: test/core/test_command.cpp and test_session.cpp.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <tf2/buffer_core.h>

#include "conversions.h"
#include "loader_dem/command.h"
#include "seq_gaps.h"
#include "tf_follow.h"

namespace loader_dem {
namespace {

TEST(SeqGaps, CountsMissingNumbersPerPublisher) {
  SeqGaps g;
  EXPECT_EQ(g.observe("/a", 7), 0u);  // the first one only sets the baseline
  EXPECT_EQ(g.observe("/a", 8), 0u);
  EXPECT_EQ(g.observe("/a", 11), 2u);  // 9 and 10 missing
  EXPECT_EQ(g.observe("/b", 100), 0u);  // another publisher, its own numbers
  EXPECT_EQ(g.observe("/b", 101), 0u);
  EXPECT_EQ(g.observe("/a", 12), 0u);
  EXPECT_EQ(g.observe("/a", 12), 0u);  // repeated (latched re-send): a new baseline
  EXPECT_EQ(g.observe("/a", 3), 0u);   // restarted publisher: a new baseline
  EXPECT_EQ(g.observe("/a", 5), 1u);
  EXPECT_EQ(g.observe("/w", 0xfffffffeu), 0u);
  EXPECT_EQ(g.observe("/w", 1), 2u);   // wraps around: 0xffffffff and 0 missing
  // Publishers that come and go do not grow it without bound.
  for (uint32_t k = 0; k < 3 * SeqGaps::kMaxPublishers; ++k)
    EXPECT_EQ(g.observe("/anon_" + std::to_string(k), 1), 0u);
}

TEST(TfFollower, SamplesLimitsAndHolds) {
  tf2::BufferCore buffer(ros::Duration(100));
  const ros::Time epoch(50);
  auto put = [&](double t, double x) {
    buffer.setTransform(conv::transform_from_pose(BucketPose{x, 0.02, 0.0}, epoch + ros::Duration(t),
                                                  "pile", "bucket"),
                        "test");
  };
  for (int k = 0; k <= 100; ++k) put(0.01 * k, -0.05 + 0.001 * k);  // 0.1 m/s
  put(1.01, 0.5);  // a glitch: 50 m/s
  CommandLimits lim;
  TfFollower f("pile", "bucket", 100.0, 0.25, lim);
  f.restart(0.0, BucketPose{-0.05, 0.0, 0.0});
  Trajectory plan;
  ASSERT_TRUE(f.extend(buffer, epoch, 0.5, epoch + ros::Duration(0.5), &plan));
  EXPECT_NEAR(f.known_until(), 0.5, 1e-9);
  EXPECT_NEAR(plan.pose_at(0.5).x, -0.05 + 0.05, 1e-9);
  EXPECT_NEAR(plan.pose_at(0.5).y, 0.02, 1e-9);
  // Data beyond the buffer: waits while within the timeout ...
  EXPECT_TRUE(f.extend(buffer, epoch, 1.2, epoch + ros::Duration(1.1), &plan));
  const double waited = f.known_until();
  EXPECT_LT(waited, 1.05);
  // the glitch is rate-limited to max_speed
  EXPECT_LE(plan.pose_at(1.01).x - plan.pose_at(1.0).x, lim.max_speed * 0.01 + 1e-12);
  EXPECT_GT(f.problems(), 0u);
  EXPECT_NE(f.take_problem(), "");
  // ... and holds once it has passed
  EXPECT_TRUE(f.extend(buffer, epoch, 1.2, epoch + ros::Duration(5.0), &plan));
  EXPECT_NEAR(f.known_until(), 1.2, 1e-9);
}

}  // namespace
}  // namespace loader_dem
