// Every conversion between ROS messages and the core, in one file (as
// cartographer_ros' msg_conversion). Unit-tested without a master
// (test/ros/test_conversions.cpp).
//
// Frames. The DEM works in a vertical x-y plane with gravity along -y. The
// pile frame follows REP 103 (x forward, z up), so the DEM plane is its x-z
// plane: DEM (x, y) -> pile (x, 0, z = y).
//
// Angles. A DEM angle a turns the bucket counter-clockwise in the x-y plane:
// its x axis goes to (cos a, sin a), i.e. pile (cos a, 0, sin a). A pitch p
// about the pile frame's +y axis sends x to (cos p, 0, -sin p). Equal axes
// need sin p = -sin a and cos p = cos a, so pitch = -angle. (The DEM's
// out-of-plane axis x_dem cross y_dem maps to x cross z = -y.) The same
// sign flip applies to torques: a DEM counter-clockwise torque T is -T about +y.
#pragma once

#include <cstdint>
#include <string>

#include <geometry_msgs/Point.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <ros/time.h>

#include "loader_dem/BucketTrajectory.h"
#include "loader_dem/CandidatePrediction.h"
#include "loader_dem/GetState.h"
#include "loader_dem/Predict.h"
#include "loader_dem/ResistiveForce.h"
#include "loader_dem/metrics.h"
#include "loader_dem/model.h"
#include "loader_dem/state.h"
#include "loader_dem/trajectory.h"
#include "loader_dem/command.h"
#include "loader_dem/predict.h"
#include "loader_dem/sampler.h"

namespace loader_dem {
namespace conv {

inline double pitch_from_angle(double angle) { return 0.0 - angle; }  // 0 - a: no -0.0
inline double angle_from_pitch(double pitch) { return 0.0 - pitch; }
// DEM torque (counter-clockwise) -> torque about the pile frame's +y axis.
inline double torque_y_from_dem(double torque) { return 0.0 - torque; }

// A DEM point in the pile frame.
geometry_msgs::Point point(const Vec2& p);
geometry_msgs::Point point(double x, double y);

BucketPose pose_from_ros(double x, double z, double pitch);

// pile -> bucket transform for a tip pose: translation (x, 0, y), rotation
// pitch about +y. header.frame_id = pile, child_frame_id = bucket.
geometry_msgs::TransformStamped transform_from_pose(const BucketPose& pose, const ros::Time& stamp,
                                                    const std::string& pile_frame,
                                                    const std::string& bucket_frame);
// The pose a pile -> bucket transform puts the tip at, projected onto the
// DEM plane: x, z, and the pitch of the bucket's x axis in the x-z plane.
// Returns false (and says why) for a non-finite or degenerate transform.
bool pose_from_transform(const geometry_msgs::Transform& t, BucketPose* pose, std::string* why);

// Why a transform from /tf or /tf_static must not go into the node's tf2
// buffer, or "" when it may. tf2 adds its cache time (`cache_seconds`) to
// stamps and subtracts them in 32-bit ros::Time / ros::Duration, which throw
// out of their range and end the process from the listener's callback: so
// a stamp must be normalised (nsec < 1e9), at least cache_seconds + 1 s
// before the end of ros::Time, and (once `now` is not zero) no more than
// `max_future` [s] ahead of now (*future set: it would make tf2 drop every
// later, real sample) nor more than kTfMaxPast behind. Also refused: empty
// or equal frame ids, a frame id longer than kTfMaxFrameIdBytes (tf2 keeps
// every name for good), a non-finite number, a rotation that is not a unit
// quaternion (tf2's own tolerance, 0.01 on its squared norm).
constexpr double kTfMaxPast = 1073741824.0;  // 2^30 s: differences stay inside ros::Duration [s]
constexpr std::size_t kTfMaxFrameIdBytes = 256;  // longest frame id taken [bytes]
std::string tf_input_problem(const geometry_msgs::TransformStamped& t, bool is_static, const ros::Time& now,
                             double max_future, double cache_seconds, bool* future);

// A BucketTrajectory -> BucketCommand. The header stamp becomes a sim time
// through `epoch`, the ROS time of sim time 0; a zero stamp means "now".
// Returns false (and why) for the wrong frame.
bool command_from_msg(const loader_dem::BucketTrajectory& msg, const ros::Time& epoch,
                      const std::string& pile_frame, BucketCommand* cmd, std::string* why);
// A plan in sim time -> BucketTrajectory stamped at epoch (times unchanged).
loader_dem::BucketTrajectory msg_from_plan(const Trajectory& plan, const ros::Time& epoch,
                                           const std::string& pile_frame);

// Time arithmetic on stamps from outside never throws. ros::Time and
// ros::Duration throw std::runtime_error when a result leaves their 32-bit
// range (a stamp of 4e9 s minus an epoch, a sim time past 2038 added to one),
// so every difference and sum goes through these.
//
// Seconds from `from` to `to`, computed in 64-bit integer nanoseconds
// (exact for any two ros::Time values) [s].
double seconds_between(const ros::Time& from, const ros::Time& to);
// epoch + sim_time, or false (and *out untouched) when it is not a finite
// time inside ros::Time's range.
bool checked_stamp(const ros::Time& epoch, double sim_time, ros::Time* out);
// The ROS time of a sim time, clamped to ros::Time's range (for stamping
// outputs, whose sim time is always within that range in practice).
ros::Time stamp_of(const ros::Time& epoch, double sim_time);
// A duration of `seconds`, or false when outside ros::Duration's range.
bool checked_duration(double seconds, ros::Duration* out);

// The ROS time of sim time 0, in signed nanoseconds since ROS time 0. It is
// not a ros::Time because it may be negative: a clock restarted at 1 s while
// the simulation is at 3 s maps sim time 0 onto ROS time -2 s, and the
// stamps of the outputs (epoch + sim time) are still right.
struct Epoch {
  int64_t ns = 0;
};
inline int64_t nanoseconds(const ros::Time& t) { return int64_t(t.sec) * 1000000000LL + int64_t(t.nsec); }
inline Epoch epoch_of(const ros::Time& t) { return Epoch{nanoseconds(t)}; }
// The epoch that maps `sim_time` onto `now`: now - sim_time. False (and *out
// untouched) when sim_time is not finite or beyond about 290 years.
bool epoch_at(const ros::Time& now, double sim_time, Epoch* out);
// Seconds from the epoch to t: the sim time t corresponds to [s].
double seconds_since(const Epoch& epoch, const ros::Time& t);
bool checked_stamp(const Epoch& epoch, double sim_time, ros::Time* out);
ros::Time stamp_of(const Epoch& epoch, double sim_time);
bool command_from_msg(const loader_dem::BucketTrajectory& msg, const Epoch& epoch,
                      const std::string& pile_frame, BucketCommand* cmd, std::string* why);

// A number for a message a person reads: printf's %g (six significant
// digits, exponent when large or small), so 1e300 is "1e+300".
std::string num(double v);
// A string from outside for a message: control and non-ASCII bytes as \xNN,
// cut to max_chars with "...".
std::string printable(const std::string& s, std::size_t max_chars = 200);

// What a force message needs beyond the sample.
struct ForceContext {
  ros::Time epoch;           // ROS time of sim time 0
  std::string pile_frame;
  double width_scale = 1;    // W / t [-]
  double filter_cutoff = 0;  // [Hz]
  double real_time_factor = 0;
  double lag = 0;            // [s]
};
loader_dem::ResistiveForce force_msg(const Sample& s, const ForceContext& ctx);

// The width-scaled wrench about the tip in the pile frame's axes, and the
// same expressed in the bucket frame through tf2 (rotation only: the torque
// is already about the tip, the bucket frame's origin). `pile_to_bucket` is
// the pile -> bucket transform (header pile, child bucket).
geometry_msgs::WrenchStamped wrench_in_pile(const Sample& s, double width_scale, const ros::Time& stamp,
                                            const std::string& pile_frame);
geometry_msgs::WrenchStamped wrench_in_bucket(const Sample& s, double width_scale,
                                              const geometry_msgs::TransformStamped& pile_to_bucket);

// The messages of one sample stamped `stamp`: the force, the pile -> bucket
// transform of its pose and the wrench in the bucket frame. The node
// publishes them, bag_predict writes them to its bag.
struct SampleMessages {
  loader_dem::ResistiveForce force;
  geometry_msgs::TransformStamped transform;
  geometry_msgs::WrenchStamped wrench;
};
SampleMessages sample_messages(const Sample& s, const ros::Time& stamp, const ForceContext& ctx,
                               const std::string& bucket_frame);

// Appends one sample to a predict profile (width-scaled, pile axes).
void append_profile(const Sample& s, double width_scale, loader_dem::Predict::Response* res);
void append_profile(const Sample& s, double width_scale, loader_dem::CandidatePrediction* res);

// One candidate of ~predict_batch that ran (r.error empty): the profile of
// its samples as ~predict gives it (width_scale = W / t), the core's
// metrics (already width-scaled), and in error the guard's message when it
// stopped the run. A non-finite metric is never sent: it becomes 0 and the
// candidate is marked guard_ok false with the reason in error.
loader_dem::CandidatePrediction candidate_msg(const CandidateResult& r, double width_scale);
// A candidate rejected before it ran.
// The live scoop metrics into ~get_state's response, every one of
// kMetricFields (metrics.h) into its field of the same name; a non-finite
// metric is sent as 0 and named in the returned list ("" when none).
std::string set_metrics(const ScoopMetrics& m, loader_dem::GetState::Response* r);

loader_dem::CandidatePrediction rejected_candidate(const std::string& id, const std::string& why);

}  // namespace conv
}  // namespace loader_dem
