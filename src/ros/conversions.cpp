#include "conversions.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2/LinearMath/Transform.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>

namespace loader_dem {
namespace conv {

geometry_msgs::Point point(double x, double y) {
  geometry_msgs::Point p;
  p.x = x;
  p.y = 0.0;
  p.z = y;
  return p;
}

geometry_msgs::Point point(const Vec2& v) { return point(v.x(), v.y()); }

BucketPose pose_from_ros(double x, double z, double pitch) {
  return BucketPose{x, z, angle_from_pitch(pitch)};
}

geometry_msgs::TransformStamped transform_from_pose(const BucketPose& pose, const ros::Time& stamp,
                                                    const std::string& pile_frame,
                                                    const std::string& bucket_frame) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = pile_frame;
  t.child_frame_id = bucket_frame;
  t.transform.translation.x = pose.x;
  t.transform.translation.y = 0.0;
  t.transform.translation.z = pose.y;
  tf2::Quaternion q;
  q.setRPY(0.0, pitch_from_angle(pose.angle), 0.0);
  t.transform.rotation = tf2::toMsg(q);
  return t;
}

bool pose_from_transform(const geometry_msgs::Transform& t, BucketPose* pose, std::string* why) {
  const auto& tr = t.translation;
  const auto& r = t.rotation;
  for (double v : {tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w}) {
    if (!std::isfinite(v)) {
      *why = "non-finite transform";
      return false;
    }
  }
  const double n = std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w);
  if (n < 1e-6) {
    *why = "zero quaternion";
    return false;
  }
  const tf2::Matrix3x3 m(tf2::Quaternion(r.x, r.y, r.z, r.w).normalized());
  // The bucket x axis in pile coordinates is the first column.
  const double ax = m[0][0], az = m[2][0];
  if (std::hypot(ax, az) < 1e-6) {
    *why = "bucket x axis is perpendicular to the DEM plane";
    return false;
  }
  pose->x = tr.x;
  pose->y = tr.z;
  pose->angle = std::atan2(az, ax);  // DEM angle: counter-clockwise from x towards z
  return true;
}

std::string tf_input_problem(const geometry_msgs::TransformStamped& t, bool is_static, const ros::Time& now,
                             double max_future, double cache_seconds, bool* future) {
  *future = false;
  const auto& tr = t.transform.translation;
  const auto& q = t.transform.rotation;
  if (t.header.frame_id.empty() || t.child_frame_id.empty() || t.header.frame_id == t.child_frame_id)
    return "empty or equal frame ids";
  if (t.header.frame_id.size() > kTfMaxFrameIdBytes || t.child_frame_id.size() > kTfMaxFrameIdBytes)
    return "a frame id longer than " + std::to_string(kTfMaxFrameIdBytes) + " bytes";
  for (double v : {tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w})
    if (!std::isfinite(v)) return "non-finite transform";
  if (std::abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) > 0.01) return "rotation is not a unit quaternion";
  const ros::Time& stamp = t.header.stamp;
  if (stamp.nsec >= 1000000000u) return "stamp with nsec >= 1e9 (not a normalised time)";
  if (is_static) return "";  // a static transform's stamp takes part in no arithmetic
  if (double(stamp.sec) + cache_seconds + 1.0 > 4294967295.0)
    return "stamp " + num(double(stamp.sec)) + " s is within the tf cache time of the end of ROS time";
  if (now.isZero()) return "";
  const double ahead = seconds_between(now, stamp);
  if (ahead > std::min(max_future, kTfMaxPast)) {
    *future = true;
    return "stamped " + num(ahead) + " s ahead of ROS time (more than tf_max_future)";
  }
  if (ahead < -kTfMaxPast) return "stamped " + num(-ahead) + " s before ROS time (more than 2^30 s)";
  return "";
}

double seconds_between(const ros::Time& from, const ros::Time& to) {
  const int64_t ns = (int64_t(to.sec) - int64_t(from.sec)) * 1000000000LL + (int64_t(to.nsec) - int64_t(from.nsec));
  return double(ns) * 1e-9;
}

namespace {
// ros::Time's range in seconds: sec is a uint32.
constexpr double kTimeMaxSeconds = 4294967295.0;
// ros::Duration's range in seconds: sec is an int32.
constexpr double kDurationMaxSeconds = 2147483647.0;

}  // namespace

bool checked_stamp(const ros::Time& epoch, double sim_time, ros::Time* out) {
  if (!std::isfinite(sim_time)) return false;
  const double t = double(epoch.sec) + sim_time + double(epoch.nsec) * 1e-9;
  if (!(t >= 0.0) || !(t <= kTimeMaxSeconds)) return false;
  // Whole seconds in integer arithmetic keep nanosecond accuracy near 1e9 s.
  const double whole = std::floor(sim_time);
  const int64_t sec = int64_t(epoch.sec) + int64_t(whole);
  int64_t nsec = int64_t(epoch.nsec) + std::llround((sim_time - whole) * 1e9);
  const int64_t s = sec + nsec / 1000000000LL;
  nsec %= 1000000000LL;
  if (s < 0 || s > int64_t(UINT32_MAX)) return false;
  *out = ros::Time(uint32_t(s), uint32_t(nsec));
  return true;
}

ros::Time stamp_of(const ros::Time& epoch, double sim_time) {
  ros::Time t;
  if (checked_stamp(epoch, sim_time, &t)) return t;
  return sim_time > 0 ? ros::TIME_MAX : ros::Time(0, 0);
}

bool checked_duration(double seconds, ros::Duration* out) {
  if (!std::isfinite(seconds) || std::abs(seconds) > kDurationMaxSeconds) return false;
  *out = ros::Duration(seconds);
  return true;
}

namespace {
// Largest |sim time| turned into nanoseconds: now (up to 4.3e9 s) minus it
// stays inside int64's 9.2e9 s.
constexpr double kEpochMaxSeconds = 4.5e9;
}  // namespace

bool epoch_at(const ros::Time& now, double sim_time, Epoch* out) {
  if (!std::isfinite(sim_time) || std::abs(sim_time) > kEpochMaxSeconds) return false;
  const double whole = std::floor(sim_time);
  const int64_t ns = int64_t(whole) * 1000000000LL + std::llround((sim_time - whole) * 1e9);
  out->ns = nanoseconds(now) - ns;
  return true;
}

double seconds_since(const Epoch& epoch, const ros::Time& t) {
  // 128-bit: exact for any epoch, however it was made.
  return double(__int128(nanoseconds(t)) - __int128(epoch.ns)) * 1e-9;
}

bool checked_stamp(const Epoch& epoch, double sim_time, ros::Time* out) {
  if (!std::isfinite(sim_time) || std::abs(sim_time) > kEpochMaxSeconds) return false;
  const double whole = std::floor(sim_time);
  const __int128 t = __int128(epoch.ns) + __int128(int64_t(whole)) * 1000000000 +
                     std::llround((sim_time - whole) * 1e9);
  if (t < 0 || t / 1000000000 > __int128(UINT32_MAX)) return false;
  *out = ros::Time(uint32_t(t / 1000000000), uint32_t(t % 1000000000));
  return true;
}

ros::Time stamp_of(const Epoch& epoch, double sim_time) {
  ros::Time t;
  if (checked_stamp(epoch, sim_time, &t)) return t;
  // Out of range: the end it left by (NaN counts as below).
  return double(epoch.ns) * 1e-9 + sim_time > 0 ? ros::TIME_MAX : ros::Time(0, 0);
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string printable(const std::string& s, std::size_t max_chars) {
  std::string out;
  for (unsigned char c : s) {
    if (out.size() >= max_chars) return out + "...";
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  return out;
}

bool command_from_msg(const loader_dem::BucketTrajectory& msg, const ros::Time& epoch,
                      const std::string& pile_frame, BucketCommand* cmd, std::string* why) {
  return command_from_msg(msg, epoch_of(epoch), pile_frame, cmd, why);
}

bool command_from_msg(const loader_dem::BucketTrajectory& msg, const Epoch& epoch,
                      const std::string& pile_frame, BucketCommand* cmd, std::string* why) {
  if (msg.header.frame_id != pile_frame) {
    *why = "frame_id '" + printable(msg.header.frame_id, 100) + "' is not the pile frame '" + pile_frame + "'";
    return false;
  }
  cmd->start_now = msg.header.stamp.isZero();
  cmd->start = cmd->start_now ? 0.0 : seconds_since(epoch, msg.header.stamp);
  cmd->waypoints.clear();
  cmd->waypoints.reserve(msg.waypoints.size());
  for (const auto& w : msg.waypoints)
    cmd->waypoints.push_back({w.time_from_start.toSec(), pose_from_ros(w.x, w.z, w.pitch)});
  return true;
}

loader_dem::BucketTrajectory msg_from_plan(const Trajectory& plan, const ros::Time& epoch,
                                           const std::string& pile_frame) {
  loader_dem::BucketTrajectory msg;
  msg.header.stamp = epoch;
  msg.header.frame_id = pile_frame;
  for (const auto& p : plan.points()) {
    loader_dem::BucketWaypoint w;
    // Plan times are sim times (checkpoints bound them far inside the range).
    if (!checked_duration(p.t, &w.time_from_start)) w.time_from_start = p.t > 0 ? ros::DURATION_MAX : ros::Duration(0);
    w.x = p.pose.x;
    w.z = p.pose.y;
    w.pitch = pitch_from_angle(p.pose.angle);
    msg.waypoints.push_back(w);
  }
  return msg;
}

loader_dem::ResistiveForce force_msg(const Sample& s, const ForceContext& c) {
  loader_dem::ResistiveForce m;
  m.header.stamp = stamp_of(c.epoch, s.time);
  m.header.frame_id = c.pile_frame;
  m.sim_time = s.time;
  m.lag = c.lag;
  m.x_over_l = s.x_over_l;
  m.penetration = s.penetration;
  m.bucket_x = s.pose.x;
  m.bucket_z = s.pose.y;
  m.bucket_pitch = pitch_from_angle(s.pose.angle);
  m.slice_force_x = s.fx;
  m.slice_force_z = s.fy;
  m.slice_torque_y = torque_y_from_dem(s.torque);
  m.force_x = s.fx * c.width_scale;
  m.force_z = s.fy * c.width_scale;
  m.torque_y = torque_y_from_dem(s.torque) * c.width_scale;
  m.filtered_force_x = s.ffx * c.width_scale;
  m.filtered_force_z = s.ffy * c.width_scale;
  m.filtered_torque_y = torque_y_from_dem(s.ftorque) * c.width_scale;
  m.filter_cutoff = c.filter_cutoff;
  m.contacts = uint32_t(std::max(0, s.contacts));
  m.bucket_contacts = uint32_t(std::max(0, s.bucket_contacts));
  m.active_particles = uint32_t(std::max(0, s.awake));
  // At the sample's step, as active_particles: the two add up to its particles.
  m.sleeping_particles = uint32_t(std::max(0, s.particles - s.awake));
  m.real_time_factor = c.real_time_factor;
  return m;
}

SampleMessages sample_messages(const Sample& s, const ros::Time& stamp, const ForceContext& ctx,
                               const std::string& bucket_frame) {
  SampleMessages m;
  m.force = force_msg(s, ctx);
  m.force.header.stamp = stamp;
  m.transform = transform_from_pose(s.pose, stamp, ctx.pile_frame, bucket_frame);
  m.wrench = wrench_in_bucket(s, ctx.width_scale, m.transform);
  return m;
}

geometry_msgs::WrenchStamped wrench_in_pile(const Sample& s, double k, const ros::Time& stamp,
                                            const std::string& pile_frame) {
  geometry_msgs::WrenchStamped w;
  w.header.stamp = stamp;
  w.header.frame_id = pile_frame;
  w.wrench.force.x = s.fx * k;
  w.wrench.force.z = s.fy * k;
  w.wrench.torque.y = torque_y_from_dem(s.torque) * k;
  return w;
}

geometry_msgs::WrenchStamped wrench_in_bucket(const Sample& s, double k,
                                              const geometry_msgs::TransformStamped& pile_to_bucket) {
  const geometry_msgs::WrenchStamped in =
      wrench_in_pile(s, k, pile_to_bucket.header.stamp, pile_to_bucket.header.frame_id);
  // doTransform with a (target <- source) transform: bucket <- pile is the
  // inverse of the pile -> bucket transform.
  tf2::Transform t;
  tf2::fromMsg(pile_to_bucket.transform, t);
  geometry_msgs::TransformStamped inv;
  inv.header.stamp = pile_to_bucket.header.stamp;
  inv.header.frame_id = pile_to_bucket.child_frame_id;
  inv.child_frame_id = pile_to_bucket.header.frame_id;
  inv.transform = tf2::toMsg(t.inverse());
  geometry_msgs::WrenchStamped out;
  tf2::doTransform(in, out, inv);
  return out;
}

namespace {

// Predict's response and a batch candidate carry the same profile arrays.
template <class Profile>
void append_to(const Sample& s, double k, Profile* r) {
  r->time.push_back(s.time);
  r->x_over_l.push_back(s.x_over_l);
  r->force_x.push_back(s.fx * k);
  r->force_z.push_back(s.fy * k);
  r->torque_y.push_back(torque_y_from_dem(s.torque) * k);
  r->filtered_force_x.push_back(s.ffx * k);
  r->filtered_force_z.push_back(s.ffy * k);
}

}  // namespace

void append_profile(const Sample& s, double k, loader_dem::Predict::Response* r) { append_to(s, k, r); }
void append_profile(const Sample& s, double k, loader_dem::CandidatePrediction* r) { append_to(s, k, r); }

namespace {

// A message's metric field, by the name the message gives it. The messages'
// fields are fixed at build time, so each is listed by hand; the
// static_asserts below hold each list to kMetricFields (metrics.h): the same
// metrics, the same names, the same order.
template <class Msg>
struct MsgMetric {
  const char* name;
  double Msg::*field;
};
#define LOADER_DEM_MSG_METRIC(Msg, f) MsgMetric<Msg>{#f, &Msg::f}
using CandidateMsg = loader_dem::CandidatePrediction;
using StateMsg = loader_dem::GetState::Response;
constexpr MsgMetric<CandidateMsg> kCandidateMetrics[] = {
    LOADER_DEM_MSG_METRIC(CandidateMsg, peak_resistive_force),
    LOADER_DEM_MSG_METRIC(CandidateMsg, mean_resistive_force),
    LOADER_DEM_MSG_METRIC(CandidateMsg, work),
    LOADER_DEM_MSG_METRIC(CandidateMsg, payload),
    LOADER_DEM_MSG_METRIC(CandidateMsg, fill_ratio),
    LOADER_DEM_MSG_METRIC(CandidateMsg, spilled_mass),
    LOADER_DEM_MSG_METRIC(CandidateMsg, max_torque),
};
constexpr MsgMetric<StateMsg> kStateMetrics[] = {
    LOADER_DEM_MSG_METRIC(StateMsg, peak_resistive_force),
    LOADER_DEM_MSG_METRIC(StateMsg, mean_resistive_force),
    LOADER_DEM_MSG_METRIC(StateMsg, work),
    LOADER_DEM_MSG_METRIC(StateMsg, payload),
    LOADER_DEM_MSG_METRIC(StateMsg, fill_ratio),
    LOADER_DEM_MSG_METRIC(StateMsg, spilled_mass),
    LOADER_DEM_MSG_METRIC(StateMsg, max_torque),
};
#undef LOADER_DEM_MSG_METRIC

template <class Msg, std::size_t N>
constexpr bool same_metrics(const MsgMetric<Msg> (&fields)[N]) {
  if (N != kMetricCount) return false;
  for (std::size_t k = 0; k < N; ++k)
    if (metric_index(fields[k].name) != k) return false;
  return true;
}
static_assert(same_metrics(kCandidateMetrics), "CandidatePrediction's metric fields are not kMetricFields");
static_assert(same_metrics(kStateMetrics), "GetState's metric fields are not kMetricFields");

// Copies every metric into its field; a non-finite one is sent as 0 and its
// name appended to *bad.
template <class Msg, std::size_t N>
void copy_metrics(const ScoopMetrics& m, const MsgMetric<Msg> (&fields)[N], Msg* out, std::string* bad) {
  for (std::size_t k = 0; k < N; ++k) {
    const double v = m.*kMetricFields[k].value;
    out->*fields[k].field = std::isfinite(v) ? v : 0.0;
    if (!std::isfinite(v)) *bad += (bad->empty() ? "" : ", ") + std::string(fields[k].name);
  }
}

}  // namespace

std::string set_metrics(const ScoopMetrics& m, loader_dem::GetState::Response* r) {
  std::string bad;
  copy_metrics(m, kStateMetrics, r, &bad);
  return bad;
}

loader_dem::CandidatePrediction rejected_candidate(const std::string& id, const std::string& why) {
  loader_dem::CandidatePrediction m;
  m.id = id;
  m.accepted = false;
  m.error = why;
  m.guard_ok = false;
  return m;
}

loader_dem::CandidatePrediction candidate_msg(const CandidateResult& r, double k) {
  loader_dem::CandidatePrediction m;
  m.id = r.id;
  m.accepted = true;
  m.guard_ok = r.guard_ok;
  if (!r.guard_ok)
    m.error = "stopped by the guard: " + (r.guard.message.empty() ? std::string("no message") : r.guard.message);
  for (const Sample& s : r.samples) {
    if (s.finite()) append_to(s, k, &m);
  }
  std::string bad;
  copy_metrics(r.metrics, kCandidateMetrics, &m, &bad);
  auto metric = [&bad](double v, const char* name) {
    if (std::isfinite(v)) return v;
    bad += bad.empty() ? name : std::string(", ") + name;
    return 0.0;
  };
  m.predicted_seconds = metric(r.sim_seconds, "predicted_seconds");
  m.wall_seconds = metric(r.wall_seconds, "wall_seconds");
  m.cpu_seconds = metric(r.cpu_seconds, "cpu_seconds");
  if (!bad.empty()) {
    m.guard_ok = false;
    m.error += (m.error.empty() ? "" : "; ") + std::string("non-finite ") + bad + " (sent as 0)";
  }
  return m;
}

}  // namespace conv
}  // namespace loader_dem
