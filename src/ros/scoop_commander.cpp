// scoop_commander: sends the scene's own penetrate-then-lift plan (the
// node's latched ~scene_trajectory) to bucket_trajectory once, follows the
// forces, and when the scoop is done asks the nodes in `end_nodes` to shut
// down (the master's node API, as `rosnode kill`), then, with `end_launch`,
// ends the roslaunch that started it as Ctrl-C would (SIGINT), so the launch
// ends by itself with every process finishing cleanly (launch/demo.launch).
// A required node would end it too, but roslaunch reports any exit of a
// required node as "REQUIRED process has died", which reads like a failure;
// and a launch whose nodes have all exited keeps running for rosout.
//
// It starts the plan `lead` seconds after the simulation's current time (the
// stamp of the latest ResistiveForce), so it works however far the node lags
// ROS time, and it is done when a force sample is stamped past the plan's end
// plus `hold`.
//
// Params (private): plan_topic (default /loader_dem/scene_trajectory), lead [s] (0.05),
// hold [s] (0.2), timeout [s] wall (600; exit 1 when exceeded), end_nodes (list of
// node names, default none), watch_node (a node name, default none: when it
// leaves the master, the commander ends the others and exits 1), end_launch
// (false; true: SIGINT to the parent process once the end_nodes are gone,
// only when that parent is roslaunch).
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include <XmlRpcClient.h>
#include <ros/network.h>
#include <ros/ros.h>

#include "loader_dem/BucketTrajectory.h"
#include "loader_dem/ResistiveForce.h"
#include "conversions.h"
#include "names.h"

namespace {

// The XML-RPC URI of node `name`, or "" when the master does not know it.
std::string node_uri(const std::string& name) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = name;
  if (!ros::master::execute("lookupNode", args, result, payload, false) ||
      payload.getType() != XmlRpc::XmlRpcValue::TypeString)
    return "";
  return std::string(payload);
}

// Asks each node to shut down, as `rosnode kill` does; one already gone is skipped.
void end_nodes(const std::vector<std::string>& names, const std::string& why) {
  for (const std::string& name : names) {
    const std::string uri = node_uri(name);
    std::string host;
    uint32_t port = 0;
    if (uri.empty() || !ros::network::splitURI(uri, host, port)) continue;
    XmlRpc::XmlRpcClient client(host.c_str(), int(port), "/");
    XmlRpc::XmlRpcValue args, result;
    args[0] = ros::this_node::getName();
    args[1] = why;
    if (client.execute("shutdown", args, result))
      ROS_INFO("scoop_commander: asked %s to shut down", name.c_str());
    else
      ROS_WARN("scoop_commander: could not ask %s to shut down", name.c_str());
    client.close();
  }
}

// Ends the roslaunch that started this process, as Ctrl-C in its terminal
// would, after the nodes asked to shut down have left the master (at most
// 10 s), so their clean ends come first in its output. Does nothing when
// the parent is not roslaunch.
void end_parent_launch(const std::vector<std::string>& names) {
  const pid_t parent = getppid();
  std::ifstream in("/proc/" + std::to_string(parent) + "/cmdline");
  const std::string cmdline((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (cmdline.find("roslaunch") == std::string::npos) {
    ROS_WARN("scoop_commander: end_launch set, but the parent process is not roslaunch");
    return;
  }
  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(10.0);
  for (const std::string& name : names)
    while (!node_uri(name).empty() && ros::WallTime::now() < give_up) ros::WallDuration(0.1).sleep();
  ROS_INFO("scoop_commander: ending the launch");
  kill(parent, SIGINT);
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "scoop_commander");
  ros::NodeHandle nh, pnh("~");
  std::string plan_topic;
  double lead, hold, timeout;
  pnh.param<std::string>("plan_topic", plan_topic, "/loader_dem/scene_trajectory");
  pnh.param("lead", lead, 0.05);
  pnh.param("hold", hold, 0.2);
  pnh.param("timeout", timeout, 600.0);
  std::vector<std::string> ends;
  std::string watch;
  pnh.param("end_nodes", ends, std::vector<std::string>{});
  pnh.param<std::string>("watch_node", watch, "");
  bool end_launch = false;
  pnh.param("end_launch", end_launch, false);
  // A NaN timeout never ran out, a NaN lead failed as "leaves ROS time's range".
  for (const auto& kv : {std::make_pair("lead", lead), std::make_pair("hold", hold)}) {
    if (!(std::isfinite(kv.second) && kv.second >= 0)) {
      ROS_ERROR("scoop_commander: parameter '%s' must be a finite number >= 0 [s], got %g", kv.first, kv.second);
      return 1;
    }
  }
  if (!(std::isfinite(timeout) && timeout > 0)) {
    ROS_ERROR("scoop_commander: parameter 'timeout' must be a finite number > 0 [s], got %g", timeout);
    return 1;
  }
  // Every way out ends the listed nodes (and the launch, when asked).
  auto finish = [&](int status, const std::string& why) {
    end_nodes(ends, why);
    if (end_launch) end_parent_launch(ends);
    return status;
  };

  loader_dem::BucketTrajectory plan;
  bool have_plan = false, sent = false, done = false;
  ros::Time last_stamp, end_stamp;
  double peak = 0;
  ros::Publisher pub = nh.advertise<loader_dem::BucketTrajectory>(loader_dem::names::kTrajectoryTopic, 1, true);
  ros::Subscriber plan_sub = nh.subscribe<loader_dem::BucketTrajectory>(
      plan_topic, 1, [&](const loader_dem::BucketTrajectory::ConstPtr& m) {
        plan = *m;
        have_plan = !plan.waypoints.empty();
      });
  ros::Subscriber force_sub = nh.subscribe<loader_dem::ResistiveForce>(
      loader_dem::names::kForceTopic, 100, [&](const loader_dem::ResistiveForce::ConstPtr& f) {
        last_stamp = f->header.stamp;
        peak = std::max(peak, std::hypot(f->filtered_force_x, f->filtered_force_z));
        ROS_INFO_THROTTLE(1.0, "scoop_commander: t = %.2f s  X/L = %.2f  F = (%.0f, %.0f) N (filtered, width)",
                          f->sim_time, f->x_over_l, f->filtered_force_x, f->filtered_force_z);
        if (sent && f->header.stamp >= end_stamp) done = true;
      });

  const ros::WallTime start = ros::WallTime::now();
  ros::WallTime next_watch = start;
  bool watched = false;  // the watched node has registered once
  ros::WallRate rate(50.0);
  while (ros::ok() && !done) {
    ros::spinOnce();
    if ((ros::WallTime::now() - start).toSec() > timeout) {
      ROS_ERROR("scoop_commander: no end of the scoop after %.0f s wall", timeout);
      return finish(1, "scoop_commander: timed out");
    }
    if (!watch.empty() && ros::WallTime::now() >= next_watch) {
      next_watch += ros::WallDuration(1.0);
      const bool known = !node_uri(watch).empty();
      if (watched && !known) {
        ROS_ERROR("scoop_commander: %s is gone before the end of the scoop", watch.c_str());
        return finish(1, "scoop_commander: " + watch + " is gone");
      }
      watched = watched || known;
    }
    if (!sent && have_plan && !last_stamp.isZero() && pub.getNumSubscribers() > 0) {
      // Stamps come from the node's messages: checked, never thrown on.
      const double span = plan.waypoints.back().time_from_start.toSec();
      if (!loader_dem::conv::checked_stamp(last_stamp, lead, &plan.header.stamp) ||
          !loader_dem::conv::checked_stamp(plan.header.stamp, span + hold, &end_stamp)) {
        ROS_ERROR("scoop_commander: the force stamp %.3f s plus the plan (%g s) leaves ROS time's range",
                  last_stamp.toSec(), span + lead + hold);
        return finish(1, "scoop_commander: the plan leaves ROS time's range");
      }
      pub.publish(plan);
      sent = true;
      ROS_INFO("scoop_commander: sent the scene's plan (%zu waypoints, %.2f s) to start at %.3f",
               plan.waypoints.size(), plan.waypoints.back().time_from_start.toSec(),
               plan.header.stamp.toSec());
    }
    rate.sleep();
  }
  if (done) ROS_INFO("scoop_commander: scoop done; peak filtered force %.0f N", peak);
  return finish(done ? 0 : 1, done ? "scoop_commander: scoop done" : "scoop_commander: ended");
}
