// Command validation and merging (include/loader_dem/command.h): a new
// command replaces the rest of the plan, limits and the horizon are
// checked before the plan is touched.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loader_dem/command.h"

namespace loader_dem {
namespace {

BucketCommand command(std::vector<Waypoint> w, bool now = true, double start = 0) {
  BucketCommand c;
  c.start_now = now;
  c.start = start;
  c.waypoints = std::move(w);
  return c;
}

const BucketPose kHome{-0.03, 0.0, 0.0};

TEST(Plan, AcceptsAGoodCommandAndStartsFromTheCurrentPose) {
  const Trajectory cur = hold_plan(0.0, kHome);
  Trajectory out;
  const auto why = merge_command(cur, 2.0, command({{0.5, {0.0, 0.0, 0.0}}, {1.0, {0.05, 0.0, 0.0}}}),
                                 CommandLimits{}, &out);
  ASSERT_EQ(why, "");
  ASSERT_EQ(out.points().size(), 3u);
  EXPECT_DOUBLE_EQ(out.points()[0].t, 2.0);
  EXPECT_DOUBLE_EQ(out.points()[0].pose.x, kHome.x);
  EXPECT_DOUBLE_EQ(out.points()[1].t, 2.5);
  EXPECT_DOUBLE_EQ(out.points()[2].t, 3.0);
  EXPECT_DOUBLE_EQ(out.pose_at(2.25).x, 0.5 * (kHome.x + 0.0));
}

TEST(Plan, ReplacesTheRestOfTheOldPlanFromTheStamp) {
  // Old: move 0 -> 0.1 over [0, 2]. New, stamped at t = 1: hold 0.05 then go up.
  const Trajectory old({{0.0, {0.0, 0.0, 0.0}}, {2.0, {0.1, 0.0, 0.0}}});
  Trajectory out;
  const auto why = merge_command(
      old, 0.5, command({{0.0, {0.05, 0.0, 0.0}}, {1.0, {0.05, 0.05, 0.0}}}, false, 1.0),
      CommandLimits{}, &out);
  ASSERT_EQ(why, "");
  // now (0.5), the switch (1.0, where the old plan is), then the new ones after it
  EXPECT_NEAR(out.pose_at(0.75).x, 0.0375, 1e-12);  // still the old plan
  EXPECT_NEAR(out.pose_at(1.0).x, 0.05, 1e-12);
  EXPECT_NEAR(out.pose_at(1.5).y, 0.025, 1e-12);    // the new one
  EXPECT_NEAR(out.pose_at(9.0).y, 0.05, 1e-12);     // holds the last
  EXPECT_DOUBLE_EQ(out.end_time(), 2.0);
}

TEST(Plan, SkipsWaypointsAlreadyPast) {
  const Trajectory cur = hold_plan(0.0, kHome);
  Trajectory out;
  // stamped at 1.0, now is 1.6: the 0.5 s waypoint is past
  const auto why = merge_command(
      cur, 1.6, command({{0.5, {-0.03, 0.0, 0.0}}, {1.0, {-0.01, 0.0, 0.0}}}, false, 1.0), CommandLimits{},
      &out);
  ASSERT_EQ(why, "");
  ASSERT_EQ(out.points().size(), 2u);
  EXPECT_DOUBLE_EQ(out.points()[1].t, 2.0);
  // entirely in the past: rejected
  EXPECT_NE(merge_command(cur, 5.0, command({{0.5, {-0.03, 0.0, 0.0}}}, false, 1.0), CommandLimits{}, &out),
            "");
}

TEST(Plan, RejectsBadCommandsAndLeavesThePlan) {
  const Trajectory cur = hold_plan(0.0, kHome);
  CommandLimits lim;
  lim.max_speed = 0.5;
  lim.max_waypoints = 5;
  const Trajectory before(std::vector<Waypoint>{{0.0, {1.0, 1.0, 1.0}}});
  struct Case {
    const char* name;
    BucketCommand cmd;
  };
  const std::vector<Case> bad = {
      {"empty", command({})},
      {"nan", command({{0.5, {NAN, 0.0, 0.0}}})},
      {"inf", command({{0.5, {0.0, INFINITY, 0.0}}})},
      {"nan angle", command({{0.5, {0.0, 0.0, NAN}}})},
      {"time backwards", command({{0.5, {0.0, 0.0, 0.0}}, {0.4, {0.0, 0.0, 0.0}}})},
      {"time repeated", command({{0.5, {0.0, 0.0, 0.0}}, {0.5, {0.0, 0.0, 0.0}}})},
      {"negative time", command({{-0.1, {0.0, 0.0, 0.0}}})},
      {"too fast", command({{0.5, {-0.03, 0.0, 0.0}}, {0.6, {0.3, 0.0, 0.0}}})},
      {"too fast from current", command({{0.1, {0.5, 0.0, 0.0}}})},
      {"jump at start", command({{0.0, {0.1, 0.0, 0.0}}})},
      {"spins", command({{0.1, {-0.03, 0.0, 1.0}}})},
      {"outside x", command({{10.0, {1.6, 0.0, 0.0}}})},
      {"outside z", command({{10.0, {0.0, -0.3, 0.0}}})},
      {"outside angle", command({{10.0, {0.0, 0.0, 1.7}}})},
      {"too many", command({{1, kHome}, {2, kHome}, {3, kHome}, {4, kHome}, {5, kHome}, {6, kHome}})},
      {"nan start", command({{0.5, kHome}}, false, NAN)},
  };
  for (const auto& c : bad) {
    Trajectory out = before;
    const auto why = merge_command(cur, 1.0, c.cmd, lim, &out);
    EXPECT_NE(why, "") << c.name;
    EXPECT_DOUBLE_EQ(out.points()[0].pose.x, 1.0) << c.name << ": plan touched";
  }
  // A first waypoint exactly at the switch and at the current pose is fine.
  Trajectory out;
  EXPECT_EQ(merge_command(cur, 1.0, command({{0.0, kHome}, {1.0, {0.0, 0.0, 0.0}}}), lim, &out), "");
}

// A start stamp far from the simulation's time (a wrong clock, a corrupted
// field) or an end far ahead is refused by limits/max_horizon, naming it; a
// start within the horizon either side is fine.
TEST(Plan, StampsBeyondTheHorizonAreRejected) {
  const Trajectory cur = hold_plan(5.0, kHome);
  CommandLimits lim;
  lim.max_horizon = 100.0;
  const std::vector<Waypoint> w = {{0.1, kHome}, {0.2, {-0.02, 0.0, 0.0}}};
  Trajectory out;
  for (double start : {5.0 + 100.5, 5.0 - 100.5, 4e9, -4e9, 1e300, -1e300}) {
    const std::string why = merge_command(cur, 5.0, command(w, false, start), lim, &out);
    EXPECT_NE(why.find("limits/max_horizon"), std::string::npos) << start << ": " << why;
  }
  EXPECT_EQ(merge_command(cur, 5.0, command(w, false, 5.0 + 99.0), lim, &out), "");
  // Far past but within the horizon: refused for ending before now, not for the horizon.
  const std::string past = merge_command(cur, 5.0, command(w, false, 5.0 - 99.0), lim, &out);
  EXPECT_NE(past.find("ends before"), std::string::npos) << past;
  // The last waypoint too far ahead, from now or from a stamp.
  const std::vector<Waypoint> far = {{0.1, kHome}, {150.0, kHome}};
  EXPECT_NE(merge_command(cur, 5.0, command(far), lim, &out).find("limits/max_horizon"), std::string::npos);
  EXPECT_NE(merge_command(cur, 5.0, command(w, false, 5.0 + 99.9), lim, &out), "");
  // The messages print large numbers compactly.
  const std::string big = merge_command(cur, 5.0, command(w, false, 1e300), lim, &out);
  EXPECT_NE(big.find("1e+300"), std::string::npos) << big;
  EXPECT_LT(big.size(), 200u);
}

// Commands stamped back to back in the future each keep the plan up to
// their stamp; the merged plan holds at most max_plan_points (4 x
// max_waypoints), and the command that would pass it is refused with the
// plan untouched.
TEST(Plan, CommandsQueuedAheadDoNotGrowThePlanWithoutBound) {
  CommandLimits lim;
  lim.max_waypoints = 50;
  ASSERT_EQ(max_plan_points(lim), 200u);
  Trajectory plan = hold_plan(0.0, kHome);
  std::string why;
  int accepted = 0;
  for (int k = 0; k < 10 && why.empty(); ++k) {
    std::vector<Waypoint> w;
    for (std::size_t i = 0; i < lim.max_waypoints; ++i) w.push_back({0.02 * double(i + 1), kHome});
    Trajectory merged;
    why = merge_command(plan, 0.0, command(w, false, 1.0 + k), lim, &merged);  // each 1 s long, back to back
    if (why.empty()) {
      ++accepted;
      EXPECT_LE(merged.points().size(), max_plan_points(lim));
      plan = std::move(merged);
    } else {
      EXPECT_TRUE(merged.points().empty());  // untouched
    }
  }
  EXPECT_GE(accepted, 3);  // 52, 103, 154 waypoints, then 205 > 200
  EXPECT_LT(accepted, 10);
  EXPECT_NE(why.find("more than 4 x limits/max_waypoints (200)"), std::string::npos) << why;
  // The same command stamped now replaces the queue and is accepted.
  std::vector<Waypoint> w;
  for (std::size_t i = 0; i < lim.max_waypoints; ++i) w.push_back({0.02 * double(i + 1), kHome});
  Trajectory merged;
  EXPECT_EQ(merge_command(plan, 0.0, command(w), lim, &merged), "");
}

TEST(Plan, SizeCheckNamesTheLimit) {
  CommandLimits lim;
  lim.max_waypoints = 5;
  EXPECT_EQ(check_size(1, lim), "");
  EXPECT_EQ(check_size(5, lim), "");
  EXPECT_EQ(check_size(0, lim), "empty trajectory");
  EXPECT_EQ(check_size(1000000, lim), "too many waypoints: 1000000 > 5 (limits/max_waypoints)");
  // merge_command gives the same reason.
  Trajectory out;
  EXPECT_EQ(merge_command(hold_plan(0.0, kHome), 0.0,
                          command({{1, kHome}, {2, kHome}, {3, kHome}, {4, kHome}, {5, kHome}, {6, kHome}}),
                          lim, &out),
            check_size(6, lim));
}

}  // namespace
}  // namespace loader_dem
