<?xml version="1.0"?>
<package format="2">
  <name>loader_dem</name>
  <version>0.1.0</version>
  <description>2D DEM prediction of the resistive forces on a wheel loader bucket scooping a rock pile, with a ROS node, offline runner and bag replay.</description>
  <maintainer email="loader_dem@example.com">loader_dem maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>rosbag</depend>
  <depend>roslib</depend>
  <depend>tf2_msgs</depend>
  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>rospy</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>python3-pil</test_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_depend>python3-dev</build_depend>
  <test_depend>python3-numpy</test_depend>
</package>
