#include "loader_dem/command.h"

#include <cmath>
#include <sstream>

namespace loader_dem {

namespace {

std::string fmt(const char* what, double a) {
  std::ostringstream o;
  o << what << a;
  return o.str();
}

// Speed and angular rate of the straight move a -> b; empty when under the limits.
std::string check_move(const Waypoint& a, const Waypoint& b, const CommandLimits& lim,
                       const char* where) {
  const double dt = b.t - a.t;
  const double d = std::hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y);
  const double da = std::abs(b.pose.angle - a.pose.angle);
  std::ostringstream o;
  if (d > lim.max_speed * dt) {
    o << where << ": tip speed " << (dt > 0 ? d / dt : INFINITY) << " m/s over the limit "
      << lim.max_speed << " m/s (moves " << d << " m in " << dt << " s)";
    return o.str();
  }
  if (da > lim.max_angular_rate * dt) {
    o << where << ": angular rate " << (dt > 0 ? da / dt : INFINITY) << " rad/s over the limit "
      << lim.max_angular_rate << " rad/s";
    return o.str();
  }
  return {};
}

}  // namespace

Trajectory hold_plan(double t, const BucketPose& pose) {
  return Trajectory(std::vector<Waypoint>{{t, pose}});
}

std::string check_size(std::size_t n, const CommandLimits& lim) {
  if (n == 0) return "empty trajectory";
  if (n > lim.max_waypoints)
    return "too many waypoints: " + std::to_string(n) + " > " + std::to_string(lim.max_waypoints) +
           " (limits/max_waypoints)";
  return {};
}

std::string check_pose(const BucketPose& p, const CommandLimits& lim) {
  if (p.x < lim.x_min || p.x > lim.x_max) return fmt("x outside the workspace: ", p.x);
  if (p.y < lim.y_min || p.y > lim.y_max) return fmt("height outside the workspace: ", p.y);
  if (p.angle < lim.angle_min || p.angle > lim.angle_max)
    return fmt("angle outside the workspace: ", p.angle);
  return {};
}

std::size_t max_plan_points(const CommandLimits& limits) { return 4 * limits.max_waypoints; }

std::string merge_command(const Trajectory& current, double now, const BucketCommand& cmd,
                          const CommandLimits& lim, Trajectory* merged) {
  const auto& w = cmd.waypoints;
  const std::string size = check_size(w.size(), lim);
  if (!size.empty()) return size;
  if (!cmd.start_now && !std::isfinite(cmd.start)) return "non-finite start time";
  // A stamp far from the simulation's time is a wrong clock or a corrupted
  // field, not a plan: refused before any time arithmetic uses it.
  if (!cmd.start_now && !(std::abs(cmd.start - now) <= lim.max_horizon)) {
    std::ostringstream o;
    o << "header.stamp lies " << (cmd.start - now) << " s from the simulation's current time (more than "
      << lim.max_horizon << " s, limits/max_horizon)";
    return o.str();
  }
  for (std::size_t k = 0; k < w.size(); ++k) {
    const auto& p = w[k];
    const std::string at = "waypoint " + std::to_string(k) + ": ";
    if (!std::isfinite(p.t) || !std::isfinite(p.pose.x) || !std::isfinite(p.pose.y) ||
        !std::isfinite(p.pose.angle))
      return at + "non-finite value";
    if (p.t < 0) return at + "negative time_from_start";
    if (k > 0 && !(p.t > w[k - 1].t)) return at + "time does not strictly increase";
    const std::string outside = check_pose(p.pose, lim);
    if (!outside.empty()) return at + outside;
  }
  {
    const double end = (cmd.start_now ? now : cmd.start) + w.back().t;
    if (!(end - now <= lim.max_horizon)) {
      std::ostringstream o;
      o << "the last waypoint is " << (end - now) << " s after the simulation's current time (more than "
        << lim.max_horizon << " s, limits/max_horizon)";
      return o.str();
    }
  }
  for (std::size_t k = 1; k < w.size(); ++k) {
    const std::string why = check_move(w[k - 1], w[k], lim, ("waypoint " + std::to_string(k)).c_str());
    if (!why.empty()) return why;
  }

  const double start = cmd.start_now ? now : cmd.start;
  const double sw = std::max(start, now);  // switch time
  std::vector<Waypoint> out;
  out.push_back({now, current.pose_at(now)});
  for (const auto& p : current.points())
    if (p.t > now && p.t < sw) out.push_back(p);
  const Waypoint junction{sw, current.pose_at(sw)};
  if (sw > now) out.push_back(junction);
  const std::size_t kept = out.size();
  // Tolerance on "exactly at the switch time": a nanosecond, the stamp's resolution.
  const double t_eps = 1e-9;
  for (std::size_t k = 0; k < w.size(); ++k) {
    const double t = start + w[k].t;
    if (t < sw - t_eps) continue;  // already past: skipped, as trajectory_msgs does
    if (t <= sw + t_eps) {
      // At the switch itself: only acceptable where the bucket already is.
      const double d = std::hypot(w[k].pose.x - junction.pose.x, w[k].pose.y - junction.pose.y);
      const double da = std::abs(w[k].pose.angle - junction.pose.angle);
      if (d > lim.start_tolerance || da > lim.start_tolerance) {
        std::ostringstream o;
        o << "waypoint " << k << " starts " << d << " m / " << da
          << " rad away from the current bucket pose (a jump)";
        return o.str();
      }
      continue;
    }
    out.push_back({t, w[k].pose});
  }
  if (out.size() == kept) {
    if (start + w.back().t < sw - t_eps) return "trajectory ends before the simulation's current time";
  } else {
    const std::string why = check_move(out[kept - 1], out[kept], lim, "first waypoint");
    if (!why.empty()) return why;
  }
  // A command keeps the plan up to its stamp, so commands stamped one after
  // another in the future would each add their length to a plan that every
  // merge and every prediction copies.
  if (out.size() > max_plan_points(lim))
    return "the plan would hold " + std::to_string(out.size()) + " waypoints, more than 4 x " +
           "limits/max_waypoints (" + std::to_string(max_plan_points(lim)) +
           "): a command keeps the plan up to its header.stamp; stamp it earlier or send fewer waypoints";
  Trajectory plan(std::move(out));
  const std::string bad = plan.validate();
  if (!bad.empty()) return "merged plan invalid: " + bad;
  *merged = std::move(plan);
  return {};
}

}  // namespace loader_dem
