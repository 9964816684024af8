// Reading a bag that is hostile input, for bag_predict. Its structure is
// checked against the file size first, and rosbag reads it in a child
// process that sends the extracted messages back over a pipe, so a crash or
// a hang inside rosbag becomes "corrupted bag" instead of taking the caller
// down.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>

#include "loader_dem/BucketTrajectory.h"

namespace loader_dem {
namespace bag {

// Bad input: bag_predict exits 2. Anything else thrown is a failure: exit 1.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

constexpr const char* kTrajectoryType = "loader_dem/BucketTrajectory";
constexpr const char* kTfType = "tf2_msgs/TFMessage";

struct ReadOptions {
  std::string path;     // the bag's name, for messages (and rosbag when /proc is missing)
  bool tf = false;      // extract tf (/tf, /tf_static) instead of BucketTrajectory messages
  std::string topic;    // only BucketTrajectory messages on this topic; empty = any
  double timeout = 60;  // longest time the reader may take [s]
};

// What the reader process extracts, in the parent's hands.
struct BagContents {
  uint64_t messages = 0;
  ros::Time begin, end;                                    // receive times of the first and last message
  std::vector<std::pair<ros::Time, BucketTrajectory>> commands;  // (receive time, message)
  std::vector<std::pair<bool, geometry_msgs::TransformStamped>> transforms;  // (static, transform)
  std::vector<std::pair<std::string, std::string>> connections;  // (topic, type)
  uint64_t wrong_definition = 0;  // messages of the right type name but another md5sum
};
// Reads the bag open at in_fd (`size` bytes) in a child process; throws
// BadInput when the bag is corrupted, unreadable, or the reader crashes or
// times out.
BagContents read_bag(int in_fd, uint64_t size, const ReadOptions& opt);

// "/a (type), /b (type)", at most `limit` entries.
std::string topic_list(const BagContents& c, std::size_t limit = 10);

// Why the bag gives no trajectory to replay (`topic`: the one asked for, or empty).
std::string no_commands_reason(const BagContents& c, const std::string& topic);

}  // namespace bag
}  // namespace loader_dem
