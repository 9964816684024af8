// dem_node: the loader_dem ROS node (see dem_node.h and config/node.yaml).
#include <malloc.h>

#include <iostream>

#include <ros/ros.h>

#include "dem_node.h"

int main(int argc, char** argv) {
  // Blocks of 4 MiB and more come from the kernel and go back to it when
  // freed. By default glibc raises this threshold (up to 32 MiB) after the
  // first large block is freed, and the buffers of an oversized message (a
  // 1e6-waypoint bucket_trajectory is 32 MB, serialized and again
  // deserialized) would then stay in the heap after it is rejected. Setting
  // it turns the adjustment off. Valid commands (limits/max_waypoints: 10000
  // waypoints, 320 kB) stay far below it.
  mallopt(M_MMAP_THRESHOLD, 4 << 20);
  ros::init(argc, argv, "loader_dem");
  // Held for the whole of main: roscpp shuts down when its last NodeHandle
  // goes, and a startup error must still reach the log after the node's
  // own handles are gone.
  ros::NodeHandle keep_alive;
  int status = 0;
  try {
    loader_dem::DemNode node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::AsyncSpinner spinner(4);  // slow services hold at most one thread (DemNode::busy_)
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    // On stderr whatever the log configuration says, and in the log.
    std::cerr << "dem_node: startup failed: " << e.what() << std::endl;
    ROS_FATAL("loader_dem: startup failed: %s", e.what());
    status = 1;
  }
  ros::shutdown();
  return status;
}
