// Conversions between ROS messages and the core (src/ros/conversions.h) and
// the bounded bucket_trajectory deserializer (src/ros/received_trajectory.h),
// with no master.
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <tf2/buffer_core.h>
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>

#include "conversions.h"
#include "markers.h"
#include "received_trajectory.h"

namespace loader_dem {
namespace {

constexpr double kEps = 1e-12;

// The bucket x axis in pile coordinates for a pile -> bucket transform.
tf2::Vector3 bucket_x_axis(const geometry_msgs::TransformStamped& t) {
  tf2::Quaternion q;
  tf2::fromMsg(t.transform.rotation, q);
  return tf2::Matrix3x3(q) * tf2::Vector3(1, 0, 0);
}

TEST(Conversions, PitchIsMinusTheDemAngle) {
  // A DEM angle a turns the bucket x axis to (cos a, sin a) in the DEM plane,
  // which is (cos a, 0, sin a) in the pile frame. The transform built from
  // the pose must put the axis exactly there.
  for (double a : {-1.2, -0.3, 0.0, 0.25, 1.0}) {
    const auto t = conv::transform_from_pose(BucketPose{0.1, 0.2, a}, ros::Time(1), "pile", "bucket");
    const tf2::Vector3 x = bucket_x_axis(t);
    EXPECT_NEAR(x.x(), std::cos(a), 1e-12);
    EXPECT_NEAR(x.y(), 0.0, 1e-12);
    EXPECT_NEAR(x.z(), std::sin(a), 1e-12);
    // and that rotation is a pitch of -a about +y
    double roll, pitch, yaw;
    tf2::Quaternion q;
    tf2::fromMsg(t.transform.rotation, q);
    tf2::Matrix3x3(q).getRPY(roll, pitch, yaw);
    EXPECT_NEAR(pitch, -a, 1e-12);
    EXPECT_NEAR(roll, 0.0, 1e-12);
    EXPECT_NEAR(yaw, 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(conv::pitch_from_angle(a), -a);
    EXPECT_DOUBLE_EQ(conv::angle_from_pitch(conv::pitch_from_angle(a)), a);
  }
  // Positive pitch = tip down: the bucket x axis points below the horizon.
  const auto down = conv::transform_from_pose(conv::pose_from_ros(0, 0, 0.3), ros::Time(1), "p", "b");
  EXPECT_LT(bucket_x_axis(down).z(), 0.0);
  // No negative zero in messages.
  EXPECT_FALSE(std::signbit(conv::pitch_from_angle(0.0)));
}

TEST(Conversions, DemYIsPileZ) {
  const auto p = conv::point(Vec2(0.3, 0.7));
  EXPECT_DOUBLE_EQ(p.x, 0.3);
  EXPECT_DOUBLE_EQ(p.y, 0.0);
  EXPECT_DOUBLE_EQ(p.z, 0.7);
  const auto t = conv::transform_from_pose(BucketPose{0.3, 0.7, 0.1}, ros::Time(2), "pile", "bucket");
  EXPECT_EQ(t.header.frame_id, "pile");
  EXPECT_EQ(t.child_frame_id, "bucket");
  EXPECT_DOUBLE_EQ(t.transform.translation.x, 0.3);
  EXPECT_DOUBLE_EQ(t.transform.translation.y, 0.0);
  EXPECT_DOUBLE_EQ(t.transform.translation.z, 0.7);
}

TEST(Conversions, TransformRoundTripAndProjection) {
  for (double a : {-1.5, -0.4, 0.0, 0.7, 1.5}) {
    const BucketPose in{-0.2, 0.05, a};
    const auto t = conv::transform_from_pose(in, ros::Time(3), "pile", "bucket");
    BucketPose out;
    std::string why;
    ASSERT_TRUE(conv::pose_from_transform(t.transform, &out, &why)) << why;
    EXPECT_NEAR(out.x, in.x, kEps);
    EXPECT_NEAR(out.y, in.y, kEps);
    EXPECT_NEAR(out.angle, in.angle, 1e-12);
  }
  // A small yaw out of the plane: the pitch is that of the x axis projected
  // onto the x-z plane.
  geometry_msgs::Transform t;
  tf2::Quaternion q;
  q.setRPY(0.0, -0.5, 0.1);
  t.rotation = tf2::toMsg(q);
  BucketPose out;
  std::string why;
  ASSERT_TRUE(conv::pose_from_transform(t, &out, &why));
  const tf2::Vector3 x = tf2::Matrix3x3(q) * tf2::Vector3(1, 0, 0);
  EXPECT_NEAR(out.angle, std::atan2(x.z(), x.x()), 1e-12);
  // Degenerate input is refused.
  t.translation.x = NAN;
  EXPECT_FALSE(conv::pose_from_transform(t, &out, &why));
  t.translation.x = 0;
  t.rotation = geometry_msgs::Quaternion();
  t.rotation.w = 0;
  EXPECT_FALSE(conv::pose_from_transform(t, &out, &why));
}

TEST(Conversions, CommandFromMessage) {
  loader_dem::BucketTrajectory msg;
  msg.header.frame_id = "pile";
  msg.header.stamp = ros::Time(100, 500000000);
  loader_dem::BucketWaypoint w;
  w.time_from_start = ros::Duration(0.25);
  w.x = 0.1;
  w.z = 0.02;
  w.pitch = 0.2;
  msg.waypoints.push_back(w);
  BucketCommand cmd;
  std::string why;
  ASSERT_TRUE(conv::command_from_msg(msg, ros::Time(100), "pile", &cmd, &why)) << why;
  EXPECT_FALSE(cmd.start_now);
  EXPECT_NEAR(cmd.start, 0.5, 1e-9);
  ASSERT_EQ(cmd.waypoints.size(), 1u);
  EXPECT_NEAR(cmd.waypoints[0].t, 0.25, 1e-9);
  EXPECT_DOUBLE_EQ(cmd.waypoints[0].pose.x, 0.1);
  EXPECT_DOUBLE_EQ(cmd.waypoints[0].pose.y, 0.02);
  EXPECT_DOUBLE_EQ(cmd.waypoints[0].pose.angle, -0.2);
  // zero stamp = now
  msg.header.stamp = ros::Time();
  ASSERT_TRUE(conv::command_from_msg(msg, ros::Time(100), "pile", &cmd, &why));
  EXPECT_TRUE(cmd.start_now);
  // wrong frame
  msg.header.frame_id = "map";
  EXPECT_FALSE(conv::command_from_msg(msg, ros::Time(100), "pile", &cmd, &why));
  EXPECT_NE(why.find("map"), std::string::npos);
  msg.header.frame_id = "";
  EXPECT_FALSE(conv::command_from_msg(msg, ros::Time(100), "pile", &cmd, &why));
}

std::vector<uint8_t> serialized(const loader_dem::BucketTrajectory& msg) {
  namespace ser = ros::serialization;
  std::vector<uint8_t> buf(ser::serializationLength(msg));
  ser::OStream out(buf.data(), uint32_t(buf.size()));
  ser::serialize(out, msg);
  return buf;
}

ReceivedTrajectory received(std::vector<uint8_t> buf, std::size_t max_waypoints) {
  namespace ser = ros::serialization;
  ReceivedTrajectory r;
  r.max_waypoints = max_waypoints;
  ser::IStream in(buf.data(), uint32_t(buf.size()));
  ser::deserialize(in, r);
  return r;
}

// Time arithmetic on stamps from outside never throws: every value ros::Time
// can hold, every epoch, every sim time, including a clock restarted below
// the sim time (a negative epoch) and non-finite inputs.
TEST(Conversions, TimeArithmeticIsCheckedAndNeverThrows) {
  const ros::Time zero(0, 0), max = ros::TIME_MAX, mid(2000000000, 5);
  EXPECT_DOUBLE_EQ(conv::seconds_between(zero, max), 4294967295.999999999);
  EXPECT_DOUBLE_EQ(conv::seconds_between(max, zero), -4294967295.999999999);
  EXPECT_NEAR(conv::seconds_between(mid, ros::Time(2000000001, 0)), 1.0 - 5e-9, 1e-12);
  ros::Time t;
  EXPECT_TRUE(conv::checked_stamp(ros::Time(100, 0), -100.0, &t));
  EXPECT_EQ(t, zero);
  EXPECT_FALSE(conv::checked_stamp(ros::Time(100, 0), -100.5, &t));
  EXPECT_FALSE(conv::checked_stamp(max, 1.0, &t));
  EXPECT_FALSE(conv::checked_stamp(zero, NAN, &t));
  EXPECT_FALSE(conv::checked_stamp(zero, 1e300, &t));
  ros::Duration d;
  EXPECT_FALSE(conv::checked_duration(1e10, &d));
  EXPECT_FALSE(conv::checked_duration(-1e10, &d));
  EXPECT_FALSE(conv::checked_duration(NAN, &d));
  EXPECT_TRUE(conv::checked_duration(-2.5, &d));
  EXPECT_EQ(d, ros::Duration(-2.5));

  // A clock restarted at 1 s with the simulation at 3 s: sim time 0 is ROS
  // time -2 s, and the sim time 3 s is stamped 1 s.
  conv::Epoch e;
  ASSERT_TRUE(conv::epoch_at(ros::Time(1, 0), 3.0, &e));
  EXPECT_EQ(e.ns, -2000000000LL);
  EXPECT_DOUBLE_EQ(conv::seconds_since(e, ros::Time(1, 0)), 3.0);
  EXPECT_DOUBLE_EQ(conv::seconds_since(e, ros::Time(1, 500000000)), 3.5);
  ASSERT_TRUE(conv::checked_stamp(e, 3.25, &t));
  EXPECT_EQ(t, ros::Time(1, 250000000));
  EXPECT_FALSE(conv::checked_stamp(e, 1.0, &t));     // before ROS time 0
  EXPECT_EQ(conv::stamp_of(e, 1.0), zero);            // clamped for outputs
  EXPECT_EQ(conv::stamp_of(e, 1e300), max);
  EXPECT_EQ(conv::stamp_of(e, NAN), zero);
  EXPECT_FALSE(conv::epoch_at(ros::Time(1, 0), NAN, &e));
  EXPECT_FALSE(conv::epoch_at(ros::Time(1, 0), 1e300, &e));
  // Extremes: the largest stamp against the most negative epoch the node
  // can make, and nanosecond accuracy near 1e9 s.
  ASSERT_TRUE(conv::epoch_at(zero, 4.5e9, &e));
  EXPECT_NEAR(conv::seconds_since(e, max), 4.5e9 + 4294967295.999999999, 1e-3);
  ASSERT_TRUE(conv::epoch_at(max, -4.5e9, &e));
  EXPECT_NEAR(conv::seconds_since(e, zero), -4.5e9 - 4294967295.999999999, 1e-3);
  EXPECT_FALSE(conv::epoch_at(zero, 5e9, &e));
  EXPECT_NEAR(conv::seconds_since(conv::Epoch{INT64_MIN}, max), 9223372036.854775808 + 4294967295.999999999, 1e-3);
  EXPECT_EQ(conv::stamp_of(conv::Epoch{INT64_MAX}, 4.4e9), max);
  EXPECT_EQ(conv::stamp_of(conv::Epoch{INT64_MIN}, -4.4e9), zero);
  ASSERT_TRUE(conv::epoch_at(ros::Time(1000000000, 0), 0.123456789, &e));
  ASSERT_TRUE(conv::checked_stamp(e, 0.123456789, &t));
  EXPECT_EQ(t, ros::Time(1000000000, 0));

  // Commands stamped anywhere convert without throwing; the start is the
  // exact difference (the horizon check in merge_command refuses it later).
  loader_dem::BucketTrajectory msg;
  msg.header.frame_id = "pile";
  loader_dem::BucketWaypoint w;
  w.time_from_start = ros::Duration(0.5);
  msg.waypoints.push_back(w);
  BucketCommand cmd;
  std::string why;
  msg.header.stamp = ros::Time(4000000000u, 0);
  ASSERT_TRUE(conv::command_from_msg(msg, conv::Epoch{-2000000000LL}, "pile", &cmd, &why));
  EXPECT_DOUBLE_EQ(cmd.start, 4000000002.0);
  ASSERT_TRUE(conv::command_from_msg(msg, ros::Time(100, 0), "pile", &cmd, &why));
  EXPECT_DOUBLE_EQ(cmd.start, 4000000000.0 - 100.0);
  msg.header.stamp = ros::Time(1, 0);
  ASSERT_TRUE(conv::command_from_msg(msg, ros::TIME_MAX, "pile", &cmd, &why));
  EXPECT_LT(cmd.start, -4.2e9);
}

TEST(Conversions, StringsFromOutsideArePrintableInMessages) {
  EXPECT_EQ(conv::printable("pile"), "pile");
  EXPECT_EQ(conv::printable(std::string("a\nb\x01\xff", 5)), "a\\x0ab\\x01\\xff");
  EXPECT_EQ(conv::printable(std::string(1000000, 'x'), 10), "xxxxxxxxxx...");
  loader_dem::BucketTrajectory msg;
  msg.header.frame_id = std::string(100000, 'f') + "\n";
  BucketCommand cmd;
  std::string why;
  EXPECT_FALSE(conv::command_from_msg(msg, ros::Time(0, 0), "pile", &cmd, &why));
  EXPECT_LT(why.size(), 200u);
}

TEST(Conversions, NumbersInMessagesArePrintfG) {
  EXPECT_EQ(conv::num(1e300), "1e+300");
  EXPECT_EQ(conv::num(0.25), "0.25");
  EXPECT_EQ(conv::num(-3.0), "-3");
  EXPECT_EQ(conv::num(123456789.0), "1.23457e+08");
  EXPECT_EQ(conv::num(NAN).find("nan") != std::string::npos, true);
}

TEST(ReceivedTrajectory, SameTypeOnTheWire) {
  namespace mt = ros::message_traits;
  EXPECT_STREQ(mt::md5sum<ReceivedTrajectory>(), mt::md5sum<loader_dem::BucketTrajectory>());
  EXPECT_STREQ(mt::datatype<ReceivedTrajectory>(), mt::datatype<loader_dem::BucketTrajectory>());
  EXPECT_STREQ(mt::definition<ReceivedTrajectory>(), mt::definition<loader_dem::BucketTrajectory>());
}

TEST(ReceivedTrajectory, ReadsWaypointsOnlyWithinTheLimit) {
  loader_dem::BucketTrajectory msg;
  msg.header.seq = 42;
  msg.header.stamp = ros::Time(3, 4);
  msg.header.frame_id = "pile";
  for (int k = 0; k < 6; ++k) {
    loader_dem::BucketWaypoint w;
    w.time_from_start = ros::Duration(0.1 * (k + 1));
    w.x = 0.01 * k;
    w.z = -0.02 * k;
    w.pitch = 0.03 * k;
    msg.waypoints.push_back(w);
  }
  const auto buf = serialized(msg);

  const ReceivedTrajectory all = received(buf, 6);
  EXPECT_FALSE(all.truncated);
  EXPECT_EQ(all.waypoint_count, 6u);
  EXPECT_EQ(all.msg, msg);

  const ReceivedTrajectory over = received(buf, 5);
  EXPECT_FALSE(over.truncated);
  EXPECT_EQ(over.waypoint_count, 6u);
  EXPECT_TRUE(over.msg.waypoints.empty());
  EXPECT_EQ(over.msg.header, msg.header);

  // A count that announces more than was sent is never allocated.
  auto lying = buf;
  const std::size_t count_at = buf.size() - 6 * 32 - 4;
  const uint32_t huge = 100000000u;
  std::memcpy(&lying[count_at], &huge, 4);
  const ReceivedTrajectory big = received(lying, 10000);
  EXPECT_EQ(big.waypoint_count, huge);
  EXPECT_FALSE(big.truncated);  // over the limit: the rest is not even looked at
  EXPECT_TRUE(big.msg.waypoints.empty());
  const ReceivedTrajectory short_one = received(lying, huge);
  EXPECT_TRUE(short_one.truncated);
  EXPECT_TRUE(short_one.msg.waypoints.empty());

  // Cut inside the header or the waypoints.
  EXPECT_TRUE(received(std::vector<uint8_t>(buf.begin(), buf.begin() + 10), 10).truncated);
  EXPECT_TRUE(received(std::vector<uint8_t>(buf.begin(), buf.end() - 1), 10).truncated);
}

TEST(Conversions, PlanToMessageAndBack) {
  const Trajectory plan({{0.0, {0.0, 0.0, 0.0}}, {1.5, {0.1, 0.0, -0.1}}, {2.0, {0.1, 0.05, -0.1}}});
  const auto msg = conv::msg_from_plan(plan, ros::Time(0), "pile");
  ASSERT_EQ(msg.waypoints.size(), 3u);
  EXPECT_TRUE(msg.header.stamp.isZero());
  EXPECT_DOUBLE_EQ(msg.waypoints[1].pitch, 0.1);
  EXPECT_DOUBLE_EQ(msg.waypoints[2].z, 0.05);
  BucketCommand cmd;
  std::string why;
  ASSERT_TRUE(conv::command_from_msg(msg, ros::Time(5), "pile", &cmd, &why));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(cmd.waypoints[k].t, plan.points()[k].t, 1e-9);
    EXPECT_DOUBLE_EQ(cmd.waypoints[k].pose.angle, plan.points()[k].pose.angle);
  }
}

Sample make_sample() {
  Sample s;
  s.time = 1.25;
  s.step = 125000;
  s.pose = {0.05, 0.01, 0.2};
  s.penetration = 0.05;
  s.x_over_l = 0.5;
  s.fx = -2.0;
  s.fy = 1.0;
  s.torque = 0.03;
  s.ffx = -1.5;
  s.ffy = 0.5;
  s.ftorque = 0.02;
  s.contacts = 40;
  s.bucket_contacts = 5;
  s.awake = 60;
  s.particles = 60;
  return s;
}

TEST(Conversions, ForceMessageScalesAndStamps) {
  const Sample s = make_sample();
  conv::ForceContext c;
  c.epoch = ros::Time(10);
  c.pile_frame = "pile";
  c.width_scale = 0.2 / 0.012;
  c.filter_cutoff = 10;
  c.real_time_factor = 0.5;
  const auto m = conv::force_msg(s, c);
  EXPECT_EQ(m.header.frame_id, "pile");
  EXPECT_NEAR((m.header.stamp - ros::Time(10)).toSec(), 1.25, 1e-9);
  EXPECT_DOUBLE_EQ(m.sim_time, 1.25);
  EXPECT_DOUBLE_EQ(m.slice_force_x, -2.0);
  EXPECT_DOUBLE_EQ(m.slice_force_z, 1.0);
  EXPECT_DOUBLE_EQ(m.slice_torque_y, -0.03);
  EXPECT_NEAR(m.force_x, -2.0 * 0.2 / 0.012, 1e-12);
  EXPECT_NEAR(m.force_z, 1.0 * 0.2 / 0.012, 1e-12);
  EXPECT_NEAR(m.torque_y, -0.03 * 0.2 / 0.012, 1e-12);
  EXPECT_NEAR(m.filtered_force_x, -1.5 * 0.2 / 0.012, 1e-12);
  EXPECT_NEAR(m.filtered_torque_y, -0.02 * 0.2 / 0.012, 1e-12);
  EXPECT_DOUBLE_EQ(m.bucket_z, 0.01);
  EXPECT_DOUBLE_EQ(m.bucket_pitch, -0.2);
  EXPECT_EQ(m.contacts, 40u);
  EXPECT_EQ(m.bucket_contacts, 5u);
  EXPECT_EQ(m.active_particles, 60u);
  EXPECT_EQ(m.sleeping_particles, 0u);
  // Both counts are the sample's own step's.
  Sample t = s;
  t.awake = 57;
  t.particles = 63;
  const auto n = conv::force_msg(t, c);
  EXPECT_EQ(n.active_particles, 57u);
  EXPECT_EQ(n.sleeping_particles, 6u);
  EXPECT_DOUBLE_EQ(m.real_time_factor, 0.5);
}

TEST(Conversions, WrenchInBucketFrameRotatesOnly) {
  const Sample s = make_sample();
  const double k = 2.0;
  const auto tf = conv::transform_from_pose(s.pose, ros::Time(7), "pile", "bucket");
  const auto w = conv::wrench_in_bucket(s, k, tf);
  EXPECT_EQ(w.header.frame_id, "bucket");
  EXPECT_EQ(w.header.stamp, ros::Time(7));
  // Rotating back into the pile frame gives the pile-frame wrench.
  tf2::Quaternion q;
  tf2::fromMsg(tf.transform.rotation, q);
  const tf2::Vector3 f = tf2::Matrix3x3(q) * tf2::Vector3(w.wrench.force.x, w.wrench.force.y, w.wrench.force.z);
  EXPECT_NEAR(f.x(), s.fx * k, 1e-12);
  EXPECT_NEAR(f.y(), 0.0, 1e-12);
  EXPECT_NEAR(f.z(), s.fy * k, 1e-12);
  // The torque is about the y axis, which a pitch leaves alone.
  EXPECT_NEAR(w.wrench.torque.x, 0.0, 1e-12);
  EXPECT_NEAR(w.wrench.torque.y, -s.torque * k, 1e-12);
  EXPECT_NEAR(w.wrench.torque.z, 0.0, 1e-12);
  // Magnitude is preserved.
  EXPECT_NEAR(std::hypot(w.wrench.force.x, w.wrench.force.z), std::hypot(s.fx, s.fy) * k, 1e-12);
}

TEST(Conversions, SampleMessagesShareTheStampAndPose) {
  // What the node publishes and bag_predict records for one sample: the
  // force stamped `stamp` (not the context's epoch), the transform of the
  // sample's pose and the wrench expressed through that transform.
  const Sample s = make_sample();
  conv::ForceContext c;
  c.pile_frame = "pile";
  c.width_scale = 2.0;
  const ros::Time stamp(42, 5);
  const conv::SampleMessages m = conv::sample_messages(s, stamp, c, "bucket");
  EXPECT_EQ(m.force.header.stamp, stamp);
  EXPECT_EQ(m.force.header.frame_id, "pile");
  EXPECT_DOUBLE_EQ(m.force.force_x, s.fx * 2.0);
  EXPECT_EQ(m.transform.header.stamp, stamp);
  EXPECT_EQ(m.transform.header.frame_id, "pile");
  EXPECT_EQ(m.transform.child_frame_id, "bucket");
  EXPECT_DOUBLE_EQ(m.transform.transform.translation.x, s.pose.x);
  EXPECT_DOUBLE_EQ(m.transform.transform.translation.z, s.pose.y);
  const auto w = conv::wrench_in_bucket(s, 2.0, conv::transform_from_pose(s.pose, stamp, "pile", "bucket"));
  EXPECT_EQ(m.wrench.header.stamp, stamp);
  EXPECT_EQ(m.wrench.header.frame_id, "bucket");
  EXPECT_EQ(m.wrench.wrench.force.x, w.wrench.force.x);
  EXPECT_EQ(m.wrench.wrench.force.z, w.wrench.force.z);
  EXPECT_EQ(m.wrench.wrench.torque.y, w.wrench.torque.y);
}

TEST(Conversions, ProfileAppends) {
  loader_dem::Predict::Response r;
  Sample s = make_sample();
  conv::append_profile(s, 3.0, &r);
  s.time = 1.26;
  conv::append_profile(s, 3.0, &r);
  ASSERT_EQ(r.time.size(), 2u);
  EXPECT_EQ(r.x_over_l.size(), 2u);
  EXPECT_DOUBLE_EQ(r.force_x[0], -6.0);
  EXPECT_DOUBLE_EQ(r.force_z[1], 3.0);
  EXPECT_DOUBLE_EQ(r.torque_y[0], -0.09);
  EXPECT_DOUBLE_EQ(r.filtered_force_x[0], -4.5);
}

TEST(Conversions, BatchCandidateProfileEqualsPredictsAndMetricsPassThrough) {
  CandidateResult r;
  r.id = "deep";
  r.guard_ok = true;
  Sample s = make_sample();
  r.samples = {s, s};
  r.samples[1].time = 1.26;
  r.metrics.peak_resistive_force = 12.0;
  r.metrics.mean_resistive_force = 6.0;
  r.metrics.max_torque = 0.5;
  r.metrics.work = 3.0;
  r.metrics.payload = 2.0;
  r.metrics.fill_ratio = 0.25;
  r.metrics.spilled_mass = 0.125;
  r.sim_seconds = 0.35;
  r.wall_seconds = 0.1;
  r.cpu_seconds = 0.09;
  const loader_dem::CandidatePrediction c = conv::candidate_msg(r, 3.0);
  loader_dem::Predict::Response p;
  for (const Sample& x : r.samples) conv::append_profile(x, 3.0, &p);
  EXPECT_EQ(c.id, "deep");
  EXPECT_TRUE(c.accepted);
  EXPECT_TRUE(c.guard_ok);
  EXPECT_EQ(c.error, "");
  EXPECT_EQ(c.time, p.time);
  EXPECT_EQ(c.x_over_l, p.x_over_l);
  EXPECT_EQ(c.force_x, p.force_x);
  EXPECT_EQ(c.force_z, p.force_z);
  EXPECT_EQ(c.torque_y, p.torque_y);
  EXPECT_EQ(c.filtered_force_x, p.filtered_force_x);
  EXPECT_EQ(c.filtered_force_z, p.filtered_force_z);
  // The metrics are the core's, already width-scaled: not scaled again.
  EXPECT_EQ(c.peak_resistive_force, 12.0);
  EXPECT_EQ(c.mean_resistive_force, 6.0);
  EXPECT_EQ(c.max_torque, 0.5);
  EXPECT_EQ(c.work, 3.0);
  EXPECT_EQ(c.payload, 2.0);
  EXPECT_EQ(c.fill_ratio, 0.25);
  EXPECT_EQ(c.spilled_mass, 0.125);
  EXPECT_EQ(c.predicted_seconds, 0.35);
  EXPECT_EQ(c.wall_seconds, 0.1);
  EXPECT_EQ(c.cpu_seconds, 0.09);
}

// Every metric of kMetricFields (metrics.h) is a float64 field of the same
// name in CandidatePrediction and in ~get_state's response, whose comment
// gives its unit, and the conversions fill each from its own metric.
TEST(Conversions, EveryMetricIsTheFieldOfItsNameAndUnitInBothMessages) {
  const std::string defs[] = {ros::message_traits::definition<loader_dem::CandidatePrediction>(),
                              ros::message_traits::definition<loader_dem::GetState::Response>()};
  for (const std::string& def : defs) {
    for_each_metric([&](const MetricField& f) {
      std::istringstream lines(def);
      std::string line, found;
      while (std::getline(lines, line)) {
        std::istringstream words(line);
        std::string type, name;
        words >> type >> name;
        if (name == f.name) found = line;
        if (name == f.name) EXPECT_EQ(type, "float64") << line;
      }
      EXPECT_NE(found, "") << f.name << " missing in\n" << def;
      EXPECT_NE(found.find(std::string("[") + f.unit + "]"), std::string::npos) << found;
    });
  }
  // Distinct values: each field gets its own metric's.
  CandidateResult r;
  r.guard_ok = true;
  double v = 1;
  for_each_metric([&](const MetricField& f) { r.metrics.*f.value = v++; });
  const loader_dem::CandidatePrediction c = conv::candidate_msg(r, 2.0);
  loader_dem::GetState::Response g;
  EXPECT_EQ(conv::set_metrics(r.metrics, &g), "");
  const double got_c[] = {c.peak_resistive_force, c.mean_resistive_force, c.work, c.payload,
                          c.fill_ratio, c.spilled_mass, c.max_torque};
  const double got_g[] = {g.peak_resistive_force, g.mean_resistive_force, g.work, g.payload,
                          g.fill_ratio, g.spilled_mass, g.max_torque};
  ASSERT_EQ(std::size(got_c), kMetricCount);
  for (std::size_t k = 0; k < kMetricCount; ++k) {
    EXPECT_EQ(got_c[k], r.metrics.*kMetricFields[k].value) << kMetricFields[k].name;
    EXPECT_EQ(got_g[k], r.metrics.*kMetricFields[k].value) << kMetricFields[k].name;
  }
  // ~get_state never carries NaN either.
  r.metrics.max_torque = NAN;
  EXPECT_EQ(conv::set_metrics(r.metrics, &g), "max_torque");
  EXPECT_EQ(g.max_torque, 0.0);
}

TEST(Conversions, BatchCandidateNeverCarriesNaN) {
  CandidateResult r;
  r.guard_ok = true;
  r.samples = {make_sample(), make_sample()};
  r.samples[1].fx = NAN;
  r.metrics.work = NAN;
  r.metrics.payload = INFINITY;
  const loader_dem::CandidatePrediction c = conv::candidate_msg(r, 2.0);
  EXPECT_EQ(c.time.size(), 1u);  // the non-finite sample is left out
  EXPECT_EQ(c.work, 0.0);
  EXPECT_EQ(c.payload, 0.0);
  EXPECT_FALSE(c.guard_ok);
  EXPECT_NE(c.error.find("work"), std::string::npos);
  EXPECT_NE(c.error.find("payload"), std::string::npos);

  CandidateResult stopped;
  stopped.guard_ok = false;
  stopped.guard.message = "repeated blow-ups";
  const loader_dem::CandidatePrediction g = conv::candidate_msg(stopped, 2.0);
  EXPECT_TRUE(g.accepted);
  EXPECT_FALSE(g.guard_ok);
  EXPECT_NE(g.error.find("repeated blow-ups"), std::string::npos);

  const loader_dem::CandidatePrediction bad = conv::rejected_candidate("7", "candidate 7 ('7') rejected: x");
  EXPECT_FALSE(bad.accepted);
  EXPECT_FALSE(bad.guard_ok);
  EXPECT_EQ(bad.id, "7");
  EXPECT_TRUE(bad.time.empty());
  EXPECT_EQ(bad.error, "candidate 7 ('7') rejected: x");
}

TEST(Markers, ParticlesSizedColouredAndBucketOutlined) {
  Model model;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)};
  model.walls = {Polyline{{Vec2(-0.5, 0), Vec2(0.4, 0), Vec2(0.4, 0.5)}}};
  State st;
  st.add_particle(model, 0.10, 0.006, 0.006);
  st.add_particle(model, 0.112, 0.006, 0.006, 0.2, 0.0);  // fast
  st.add_particle(model, 0.20, 0.010, 0.010);              // another size class
  st.asleep[2] = 1;
  st.bucket = {0.0, 0.0, 0.0};
  const MarkerSnapshot snap = take_snapshot(model, st, ros::Time(4), -10.0, 5.0);
  MarkerStyle style;
  const auto arr = build_markers(snap, style);
  int spheres = 0, points = 0;
  bool bucket = false, arrow = false, surface = false;
  for (const auto& m : arr.markers) {
    if (m.action != visualization_msgs::Marker::ADD) continue;
    EXPECT_EQ(m.header.frame_id, "pile");
    EXPECT_EQ(m.header.stamp, ros::Time(4));
    if (m.type == visualization_msgs::Marker::SPHERE_LIST) {
      ++spheres;
      points += int(m.points.size());
      ASSERT_EQ(m.colors.size(), m.points.size());
      if (m.points.size() == 2) {
        EXPECT_NEAR(m.scale.x, 0.012, 1e-12);
        EXPECT_NEAR(m.colors[0].r, kColourSlow[0], 1e-6);  // at rest
        EXPECT_NEAR(m.colors[1].g, kColourFast[1], 1e-6);  // over speed_max
        EXPECT_DOUBLE_EQ(m.points[0].z, 0.006);          // DEM y -> z
      } else {
        EXPECT_NEAR(m.scale.x, 0.020, 1e-12);
        EXPECT_NEAR(m.colors[0].b, kColourAsleep[2], 1e-6);
      }
    }
    if (m.ns == names::kMarkerNsBucket) {
      bucket = true;
      EXPECT_EQ(m.type, visualization_msgs::Marker::LINE_STRIP);
      EXPECT_EQ(m.points.size(), 4u);
    }
    if (m.ns == names::kMarkerNsForce) {
      arrow = true;
      ASSERT_EQ(m.points.size(), 2u);
      EXPECT_NEAR(m.points[1].x - m.points[0].x, -10.0 * style.force_scale, 1e-12);
      EXPECT_NEAR(m.points[1].z - m.points[0].z, 5.0 * style.force_scale, 1e-12);
    }
    if (m.ns == names::kMarkerNsSurface) surface = m.points.size() >= 2;
  }
  EXPECT_EQ(spheres, 2);
  EXPECT_EQ(points, 3);
  EXPECT_TRUE(bucket);
  EXPECT_TRUE(arrow);
  EXPECT_TRUE(surface);
}

// Whatever the style, no marker carries a non-finite number: a force times
// a scale past a double's range sent inf as the arrow's tip.
TEST(Markers, NoNonFiniteNumberAtAnyScale) {
  Model model;
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  State st;
  st.add_particle(model, 0.10, 0.006, 0.006, 0.2, 0.0);
  st.bucket = {0.0, 0.0, 0.0};
  const MarkerSnapshot snap = take_snapshot(model, st, ros::Time(4), -300.0, 50.0);
  MarkerStyle style;
  style.force_scale = 1e308;  // 300 N x 1e308 m/N overflows
  style.speed_max = 5e-324;
  bool arrow_drawn = false;
  for (const auto& m : build_markers(snap, style).markers) {
    for (const auto& p : m.points) {
      EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) << m.ns;
    }
    for (double v : {m.scale.x, m.scale.y, m.scale.z}) EXPECT_TRUE(std::isfinite(v)) << m.ns;
    for (const auto& c : m.colors) EXPECT_TRUE(std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b));
    if (m.ns == names::kMarkerNsForce) arrow_drawn = m.action == visualization_msgs::Marker::ADD;
  }
  EXPECT_FALSE(arrow_drawn);  // no arrow rather than one to infinity
}

geometry_msgs::TransformStamped tf_at(const ros::Time& stamp) {
  return conv::transform_from_pose(BucketPose{0.1, 0.02, 0.3}, stamp, "pile", "bucket");
}

// The transforms tf2's 32-bit time arithmetic cannot hold are refused before
// they reach a buffer (from the listener's callback tf2's exception ended the
// node); a good one passes.
TEST(Conversions, TfInputsTf2CannotHoldAreRefused) {
  const ros::Time now(1000);
  const double cache = 30.0, future = 1.0;
  bool ahead = true;
  EXPECT_EQ(conv::tf_input_problem(tf_at(now), false, now, future, cache, &ahead), "");
  EXPECT_FALSE(ahead);
  // What the check saves the node from: tf2 adds the cache time in ros::Time.
  tf2::BufferCore core{ros::Duration(cache)};
  core.setTransform(tf_at(ros::Time(100)), "test");
  EXPECT_ANY_THROW(core.setTransform(tf_at(ros::Time(4294967280)), "test"));

  // near the end of ros::Time, whatever now is
  for (const ros::Time& t : {ros::Time(4294967295, 999999999), ros::Time(4294967280)}) {
    EXPECT_NE(conv::tf_input_problem(tf_at(t), false, ros::Time(4294967290), 1e300, cache, &ahead), "");
    EXPECT_NE(conv::tf_input_problem(tf_at(t), false, ros::Time(0), future, cache, &ahead), "");
  }
  EXPECT_EQ(conv::tf_input_problem(tf_at(ros::Time(4294967263)), false, ros::Time(4294967263), future, cache, &ahead),
            "");
  // an unnormalised stamp
  geometry_msgs::TransformStamped t = tf_at(now);
  t.header.stamp.nsec = 4294967295u;
  EXPECT_NE(conv::tf_input_problem(t, false, now, future, cache, &ahead).find("nsec"), std::string::npos);
  // from the future: refused and flagged; far in the past: refused
  EXPECT_NE(conv::tf_input_problem(tf_at(now + ros::Duration(1.5)), false, now, future, cache, &ahead), "");
  EXPECT_TRUE(ahead);
  EXPECT_EQ(conv::tf_input_problem(tf_at(now + ros::Duration(0.5)), false, now, future, cache, &ahead), "");
  EXPECT_NE(conv::tf_input_problem(tf_at(ros::Time(4e9)), false, ros::Time(4e9 - 2e9), 1e300, cache, &ahead), "");
  EXPECT_NE(conv::tf_input_problem(tf_at(ros::Time(10)), false, ros::Time(3e9), future, cache, &ahead), "");
  EXPECT_FALSE(ahead);
  // before /clock (now zero) only the stamp's own range counts
  EXPECT_EQ(conv::tf_input_problem(tf_at(ros::Time(3e9)), false, ros::Time(0), future, cache, &ahead), "");
  // a static transform's stamp is never used in arithmetic
  EXPECT_EQ(conv::tf_input_problem(tf_at(ros::Time(4294967295)), true, now, future, cache, &ahead), "");
  // what tf2 would refuse with a message of its own
  t = tf_at(now);
  t.transform.rotation.w = 7.0;
  EXPECT_NE(conv::tf_input_problem(t, false, now, future, cache, &ahead), "");
  t = tf_at(now);
  t.transform.translation.x = std::nan("");
  EXPECT_NE(conv::tf_input_problem(t, true, now, future, cache, &ahead), "");
  t = tf_at(now);
  t.child_frame_id = "pile";
  EXPECT_NE(conv::tf_input_problem(t, false, now, future, cache, &ahead), "");
  t.child_frame_id = "";
  EXPECT_NE(conv::tf_input_problem(t, false, now, future, cache, &ahead), "");
  // a frame id tf2 would keep for good, however long: up to 256 bytes
  t.child_frame_id = std::string(conv::kTfMaxFrameIdBytes, 'b');
  EXPECT_EQ(conv::tf_input_problem(t, true, now, future, cache, &ahead), "");
  t.child_frame_id += "b";
  EXPECT_NE(conv::tf_input_problem(t, true, now, future, cache, &ahead).find("256 bytes"), std::string::npos);
  t.child_frame_id = "bucket";
  t.header.frame_id = std::string(1000000, 'p');
  EXPECT_NE(conv::tf_input_problem(t, false, now, future, cache, &ahead), "");
}

}  // namespace
}  // namespace loader_dem
