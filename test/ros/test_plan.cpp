// The session builder and command intake (src/ros/intake.h), the tf
// follower (src/ros/tf_follow.h) and the header.seq gap count
// (src/ros/seq_gaps.h), with no master. Commands and the session are core
// modules: test/core/test_command.cpp and test_session.cpp.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <tf2/buffer_core.h>

#include "conversions.h"
#include "intake.h"
#include "loader_dem/command.h"
#include "params.h"
#include "seq_gaps.h"
#include "tf_follow.h"

namespace loader_dem {
namespace {

BuiltSession small_built(double rate = 1000.0) {
  return build_session(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                       {"pile.count=30", "pile.settle_time=0.1"}, rate, "force_rate", 10.0);
}

TEST(Intake, BuildsTheSessionTheSceneDescribes) {
  const BuiltSession b = small_built();
  EXPECT_EQ(b.session.state().size(), 30);
  EXPECT_DOUBLE_EQ(b.session.config().sample_period, 1e-3);
  EXPECT_DOUBLE_EQ(b.session.config().filter_cutoff, 10.0);
  EXPECT_FALSE(b.scene_plan.points().empty());
  // A rate faster than the DEM step is refused, naming the key given.
  try {
    small_built(1e9);
    ADD_FAILURE() << "no error for a rate above 1 / dt";
  } catch (const ParamError& e) {
    EXPECT_NE(std::string(e.what()).find("force_rate"), std::string::npos) << e.what();
  }
}

TEST(Intake, TakesACommandOrLeavesThePlan) {
  BuiltSession b = small_built();
  Session& s = b.session;
  const BucketPose p = s.state().bucket;
  loader_dem::BucketTrajectory msg;
  msg.header.frame_id = "pile";  // zero stamp: starts now
  loader_dem::BucketWaypoint w;
  w.time_from_start = ros::Duration(0.2);
  w.x = p.x + 0.01;
  w.z = p.y;
  w.pitch = conv::pitch_from_angle(p.angle);
  msg.waypoints.push_back(w);
  const conv::Epoch epoch{0};
  // The wrong frame: refused before any merge, plan untouched.
  msg.header.frame_id = "map";
  EXPECT_NE(take_command(msg, epoch, "pile", CommandLimits{}, &s).find("not the pile frame"), std::string::npos);
  EXPECT_EQ(s.plan().points().size(), 1u);
  // Too fast for the limits: refused, plan untouched.
  msg.header.frame_id = "pile";
  CommandLimits slow;
  slow.max_speed = 0.01;
  EXPECT_NE(take_command(msg, epoch, "pile", slow, &s).find("tip speed"), std::string::npos);
  EXPECT_EQ(s.plan().points().size(), 1u);
  // Accepted: the plan ends at the waypoint, 0.2 s after the session's time.
  EXPECT_EQ(take_command(msg, epoch, "pile", CommandLimits{}, &s), "");
  EXPECT_NEAR(s.plan().end_time(), s.time() + 0.2, 1e-9);
  EXPECT_NEAR(s.plan().pose_at(s.plan().end_time()).x, p.x + 0.01, 1e-12);
}

// Commands stamped one after another in the future each keep the plan up to
// their stamp: without a bound the plan, which every merge and every
// prediction copies under the session lock, grew by a command's length with
// each one. The merged plan holds at most max_plan_points (4 x
// limits/max_waypoints).
TEST(Intake, ThePlanDoesNotGrowWithoutBound) {
  BuiltSession b = small_built();
  Session& s = b.session;
  const BucketPose p = s.state().bucket;
  CommandLimits lim;
  lim.max_waypoints = 50;
  ASSERT_EQ(max_plan_points(lim), 200u);
  const conv::Epoch epoch{0};
  auto future_command = [&](int k) {
    loader_dem::BucketTrajectory msg;
    msg.header.frame_id = "pile";
    msg.header.stamp = ros::Time(1.0 + k);  // back to back, each 1 s long, all ahead of the session
    for (std::size_t i = 0; i < lim.max_waypoints; ++i) {
      loader_dem::BucketWaypoint w;
      w.time_from_start = ros::Duration(0.02 * double(i + 1));
      w.x = p.x;
      w.z = p.y;
      w.pitch = conv::pitch_from_angle(p.angle);
      msg.waypoints.push_back(w);
    }
    return msg;
  };
  int accepted = 0;
  std::string why;
  for (int k = 0; k < 10 && why.empty(); ++k) {
    const std::size_t held = s.plan().points().size();
    const double end = s.plan().end_time();
    why = take_command(future_command(k), epoch, "pile", lim, &s);
    if (why.empty()) {
      ++accepted;
      EXPECT_LE(s.plan().points().size(), max_plan_points(lim));
    } else {
      EXPECT_EQ(s.plan().points().size(), held);  // refused: the plan untouched
      EXPECT_EQ(s.plan().end_time(), end);
      // A candidate (~predict_batch) is held to the same bound.
      BucketCommand cmd;
      double plan_end = 0;
      EXPECT_NE(check_candidate(future_command(k), epoch, "pile", lim, s, &cmd, &plan_end)
                    .find("limits/max_waypoints"), std::string::npos);
    }
  }
  EXPECT_EQ(accepted, 3);  // three full commands queued, the fourth would pass 200 waypoints
  EXPECT_NE(why.find("4 x limits/max_waypoints (200)"), std::string::npos) << why;
  // One stamped now replaces what lies ahead and is accepted again.
  loader_dem::BucketTrajectory now = future_command(0);
  now.header.stamp = ros::Time(0);
  EXPECT_EQ(take_command(now, epoch, "pile", lim, &s), "");
  EXPECT_LE(s.plan().points().size(), lim.max_waypoints + 2);
}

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
  for (uint32_t k = 0; k < 3 * SeqGaps::kMaxPublishers; ++k) {
    EXPECT_EQ(g.observe("/anon_" + std::to_string(k), 1), 0u);
    EXPECT_LE(g.publishers(), SeqGaps::kMaxPublishers);
  }
  // Names of any length (a connection header's callerid) are kept by their
  // hash, and told apart by their last byte.
  const std::string a(1000000, 'n'), b = a.substr(1) + "m";
  EXPECT_EQ(g.observe(a, 1), 0u);
  EXPECT_EQ(g.observe(b, 10), 0u);
  EXPECT_EQ(g.observe(a, 3), 1u);
  EXPECT_EQ(g.observe(b, 11), 0u);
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
  ASSERT_TRUE(f.extend(buffer, epoch, 0.0, 0.5, epoch + ros::Duration(0.5), &plan));
  EXPECT_NEAR(f.known_until(), 0.5, 1e-9);
  EXPECT_NEAR(plan.pose_at(0.5).x, -0.05 + 0.05, 1e-9);
  EXPECT_NEAR(plan.pose_at(0.5).y, 0.02, 1e-9);
  // Data beyond the buffer: waits while within the timeout ...
  EXPECT_TRUE(f.extend(buffer, epoch, 0.7, 1.2, epoch + ros::Duration(1.1), &plan));
  const double waited = f.known_until();
  EXPECT_LT(waited, 1.05);
  // the glitch is rate-limited to max_speed
  EXPECT_LE(plan.pose_at(1.01).x - plan.pose_at(1.0).x, lim.max_speed * 0.01 + 1e-12);
  EXPECT_GT(f.problems(), 0u);
  EXPECT_NE(f.take_problem(), "");
  // ... and holds once it has passed
  EXPECT_TRUE(f.extend(buffer, epoch, 1.0, 1.2, epoch + ros::Duration(5.0), &plan));
  EXPECT_NEAR(f.known_until(), 1.2, 1e-9);
}

// A session stepping a long chunk at a time (bag_predict's 50 ms, a live
// node behind its clock) gets every sample between its time and the newest:
// the bucket follows tf through the chunk instead of jumping to its end.
TEST(TfFollower, PlanCoversTheSessionsTimeToTheNewestSample) {
  tf2::BufferCore buffer(ros::Duration(100));
  const ros::Time epoch(50);
  for (int k = 0; k <= 300; ++k)
    buffer.setTransform(conv::transform_from_pose(BucketPose{-0.05 + 0.0005 * k, 0.0, 0.0},
                                                  epoch + ros::Duration(0.01 * k), "pile", "bucket"),
                        "test");  // 0.05 m/s
  TfFollower f("pile", "bucket", 200.0, 0.0, CommandLimits{});
  f.restart(0.0, BucketPose{-0.05, 0.0, 0.0});
  Trajectory plan;
  for (double t_now = 0.0; t_now < 2.0; t_now += 0.05) {
    ASSERT_TRUE(f.extend(buffer, epoch, t_now, t_now + 0.05, ros::TIME_MAX, &plan));
    ASSERT_NEAR(f.known_until(), t_now + 0.05, 1e-9);
    // Every pose the session asks for in the chunk is tf's, to rounding.
    for (double t = t_now; t <= t_now + 0.05 + 1e-12; t += 1e-3)
      ASSERT_NEAR(plan.pose_at(t).x, -0.05 + 0.05 * t, 1e-9) << "t = " << t << " from " << t_now;
  }
  // Far behind the clock: sampled kAhead past the session, not to the end.
  EXPECT_TRUE(f.extend(buffer, epoch, 2.0, 100.0, ros::TIME_MAX, &plan));
  EXPECT_NEAR(f.known_until(), 2.0 + TfFollower::kAhead, 1e-9);
  EXPECT_LE(plan.points().size(), std::size_t(TfFollower::kAhead * 200.0) + 2);
}

// A tf_rate whose period is longer than kAhead: the session steps only as
// far as tf is known, so a stretch shorter than one period never reached the
// next sample and the node stood still.
TEST(TfFollower, SlowRateStillReachesTheNextSample) {
  tf2::BufferCore buffer(ros::Duration(100));
  const ros::Time epoch(50);
  for (int k = 0; k <= 10; ++k)
    buffer.setTransform(conv::transform_from_pose(BucketPose{-0.05 + 0.001 * k, 0.0, 0.0},
                                                  epoch + ros::Duration(0.5 * k), "pile", "bucket"),
                        "test");
  TfFollower f("pile", "bucket", 1.0, 0.25, CommandLimits{});  // 1 Hz: a period of 1 s > kAhead
  f.restart(0.0, BucketPose{-0.05, 0.0, 0.0});
  Trajectory plan;
  ASSERT_TRUE(f.extend(buffer, epoch, 0.0, 3.0, epoch + ros::Duration(3.0), &plan));
  EXPECT_NEAR(f.known_until(), 1.0, 1e-9);  // one period, not kAhead's 0.5 s short of it
  EXPECT_NEAR(plan.pose_at(1.0).x, -0.05 + 0.002, 1e-12);
  ASSERT_TRUE(f.extend(buffer, epoch, 1.0, 3.0, epoch + ros::Duration(3.0), &plan));
  EXPECT_NEAR(f.known_until(), 2.0, 1e-9);
}

// tf's angle wraps at +-pi: a bucket turning through it (a workspace wider
// than +-pi) turns on; the raw difference of -2 pi was rate-limited the
// other way, back the long way round.
TEST(TfFollower, TurnsOnThroughPlusMinusPi) {
  tf2::BufferCore buffer(ros::Duration(100));
  const ros::Time epoch(50);
  for (int k = 0; k <= 20; ++k)
    buffer.setTransform(conv::transform_from_pose(BucketPose{0.0, 0.0, 3.0 + 0.02 * k},
                                                  epoch + ros::Duration(0.01 * k), "pile", "bucket"),
                        "test");  // 2 rad/s through pi
  CommandLimits lim;
  lim.angle_min = -4.0;
  lim.angle_max = 4.0;
  lim.max_angular_rate = 10.0;
  TfFollower f("pile", "bucket", 100.0, 0.25, lim);
  f.restart(0.0, BucketPose{0.0, 0.0, 3.0});
  Trajectory plan;
  ASSERT_TRUE(f.extend(buffer, epoch, 0.0, 0.2, epoch + ros::Duration(0.2), &plan));
  for (int k = 0; k <= 20; ++k) EXPECT_NEAR(plan.pose_at(0.01 * k).angle, 3.0 + 0.02 * k, 1e-9) << k;
  EXPECT_EQ(f.problems(), 0u);
}

// A rate whose period 1/rate is not finite (a denormal) is refused by its
// key as too slow, not passed on for the sampler to call "below dt".
TEST(SamplePeriod, RefusesRatesWithoutAFinitePeriod) {
  EXPECT_DOUBLE_EQ(sample_period(100.0, 1e-5, "force_rate"), 0.01);
  for (double rate : {5e-324, 1e-310}) {
    try {
      sample_period(rate, 1e-5, "sample_rate");
      ADD_FAILURE() << rate << " accepted";
    } catch (const ParamError& e) {
      EXPECT_NE(std::string(e.what()).find("'sample_rate': too slow"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(sample_period(1e6, 1e-5, "force_rate"), ParamError);  // faster than the step
  EXPECT_THROW(sample_period(std::nan(""), 1e-5, "force_rate"), ParamError);
}

}  // namespace
}  // namespace loader_dem
