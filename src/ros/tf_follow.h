// pose_source tf: turns the pile -> bucket transform, as published by the
// loader's own kinematics, into the plan the DEM follows. Shared by the node
// (a live tf2_ros::Buffer) and bag_predict (a BufferCore filled from a bag).
//
// tf is sampled every 1/rate seconds of sim time at the ROS time that sim
// time belongs to, and the bucket moves linearly between samples. A sample
// outside the workspace is replaced by the previous pose; one moving faster
// than the limits is rate-limited, so a tf glitch cannot fling the bucket
// through the pile in one step. The first good sample places the bucket
// without a speed limit (the loader's pose at start-up is what it is).
#pragma once

#include <cstdint>
#include <deque>
#include <string>

#include <ros/time.h>
#include <tf2/buffer_core.h>

#include "loader_dem/command.h"

namespace loader_dem {

class TfFollower {
 public:
  TfFollower() = default;
  TfFollower(std::string pile_frame, std::string bucket_frame, double rate, double timeout,
             const CommandLimits& limits);

  // Starts over from `pose` at sim time t (a new or loaded pile).
  void restart(double t, const BucketPose& pose);
  // Samples tf up to sim time t_max. `epoch` is the ROS time of sim time 0;
  // a sample not yet in the buffer is waited for (the call stops there) until
  // `latest` is `timeout` past it, then the pose is held. Sets *plan and
  // returns true when new samples were added; the plan holds every sample
  // from the last one at or before t_now (the session's time, which the
  // plan must cover from) on.
  bool extend(const tf2::BufferCore& buffer, const ros::Time& epoch, double t_now, double t_max,
              const ros::Time& latest, Trajectory* plan);
  // The same with the epoch in signed nanoseconds (conv::Epoch: it may lie
  // before ROS time 0 after the clock restarted).
  bool extend(const tf2::BufferCore& buffer, int64_t epoch_ns, double t_now, double t_max,
              const ros::Time& latest, Trajectory* plan);
  double known_until() const { return known_until_; }  // sim time [s]
  // Sampled at most this far (or one period, if longer) past t_now, so the
  // plan stays short [s].
  static constexpr double kAhead = 0.5;
  uint32_t problems() const { return problems_; }       // held or limited samples [-]
  // The last problem since the previous call, then cleared; empty if none.
  std::string take_problem();

 private:
  std::string pile_, bucket_;
  double period_ = 0.005, timeout_ = 0.25;
  CommandLimits limits_;
  std::deque<Waypoint> samples_;
  double known_until_ = 0;
  bool have_pose_ = false;
  uint32_t problems_ = 0;
  std::string problem_;
};

}  // namespace loader_dem
