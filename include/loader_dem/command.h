// Bucket commands and how they become the plan the simulation follows.
// Everything here works in DEM coordinates (x, y up, counter-clockwise
// angle) and simulated seconds; the ROS wrapper turns a BucketTrajectory
// message into a BucketCommand (src/ros/conversions.h) and hands it to
// Session::command (session.h), the one intake.
//
// The plan is a core Trajectory whose times are absolute sim times. A new
// command replaces the rest of the plan from its start time, the way
// trajectory_msgs replaces a joint trajectory: waypoints already in the past
// are skipped, and the bucket moves in a straight line from the old plan's
// pose at the switch time to the first remaining waypoint. Every check
// happens in merge_command, before the simulation is touched, so a rejected
// command leaves the plan exactly as it was.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "loader_dem/trajectory.h"

namespace loader_dem {

// What a command must respect. The workspace is the box the tip must stay
// in; the plan interpolates linearly, so checking the waypoints checks the path.
struct CommandLimits {
  double max_speed = 1.0;          // tip speed between waypoints [m/s]
  double max_angular_rate = 2.0;   // |d angle / dt| between waypoints [rad/s]
  std::size_t max_waypoints = 10000;  // longest accepted command [-]
  double start_tolerance = 1e-3;   // a waypoint exactly at the switch time may differ from the
                                   //   current pose by this much (and is then skipped) [m], [rad]
  double max_horizon = 3600.0;     // a command's start may lie this far before or after the
                                   //   simulation's current time, and its end this far after [s]
  double x_min = -0.5, x_max = 1.5;      // tip x [m]
  double y_min = -0.2, y_max = 1.5;      // tip height [m]
  double angle_min = -1.6, angle_max = 1.6;  // DEM angle [rad]
};

// A command in DEM terms.
struct BucketCommand {
  bool start_now = true;     // start at the simulation's current time
  double start = 0.0;        // sim time of t = 0 when !start_now [s]
  std::vector<Waypoint> waypoints;  // t from the start [s], tip poses
};

// A plan that holds `pose` from time t on.
Trajectory hold_plan(double t, const BucketPose& pose);

// Most waypoints a plan merged from a command may hold [-]: 4 x
// limits.max_waypoints, the command and what it keeps of the current plan
// (up to its stamp) with room for a few full commands queued ahead.
std::size_t max_plan_points(const CommandLimits& limits);

// Merges `cmd` into `current` at sim time `now` [s]. Returns an empty string
// and sets *merged when the command is acceptable, else the reason (and
// *merged is untouched). The merged plan starts at `now` and holds at most
// max_plan_points.
std::string merge_command(const Trajectory& current, double now, const BucketCommand& cmd,
                          const CommandLimits& limits, Trajectory* merged);

// Checks a command's length alone, from its waypoint count: empty when
// acceptable, else the reason, which names limits/max_waypoints. O(1), so a
// caller can run it on a message before converting or copying anything.
std::string check_size(std::size_t waypoints, const CommandLimits& limits);

// Checks one pose against the workspace; empty when inside.
std::string check_pose(const BucketPose& pose, const CommandLimits& limits);

}  // namespace loader_dem
