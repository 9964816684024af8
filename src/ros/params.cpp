#include "params.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

#include <sys/stat.h>

#include <ros/package.h>
#include <ros/param.h>
#include <yaml-cpp/yaml.h>

#include "loader_dem/predict.h"
#include <XmlRpcValue.h>

#include "names.h"

namespace loader_dem {

namespace {

const char* type_name(const XmlRpc::XmlRpcValue& v) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean: return "a boolean";
    case XmlRpc::XmlRpcValue::TypeInt: return "an integer";
    case XmlRpc::XmlRpcValue::TypeDouble: return "a number";
    case XmlRpc::XmlRpcValue::TypeString: return "a string";
    case XmlRpc::XmlRpcValue::TypeArray: return "a list";
    case XmlRpc::XmlRpcValue::TypeStruct: return "a dictionary";
    default: return "of an unknown type";
  }
}

std::string shown(XmlRpc::XmlRpcValue v) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString) return " '" + std::string(v) + "'";
  return "";
}

// The raw value of `key`, or false when it is not set.
bool raw(const ros::NodeHandle& nh, const char* key, XmlRpc::XmlRpcValue* v) {
  return nh.hasParam(key) && nh.getParam(key, *v);
}

// A number: int or double on the parameter server; a string ('50') is refused
// by name rather than silently replaced by the default.
double number(const ros::NodeHandle& nh, const char* key, double fallback) {
  XmlRpc::XmlRpcValue v;
  if (!raw(nh, key, &v)) return fallback;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return double(int(v));
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return double(v);
  throw ParamError(key, std::string("must be a number, got ") + type_name(v) + shown(v));
}

int integer(const ros::NodeHandle& nh, const char* key, int fallback) {
  XmlRpc::XmlRpcValue v;
  if (!raw(nh, key, &v)) return fallback;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return int(v);
  throw ParamError(key, std::string("must be an integer, got ") + type_name(v) + shown(v));
}

std::string text(const ros::NodeHandle& nh, const char* key, const std::string& fallback) {
  XmlRpc::XmlRpcValue v;
  if (!raw(nh, key, &v)) return fallback;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString) return std::string(v);
  throw ParamError(key, std::string("must be a string, got ") + type_name(v));
}

double positive(const ros::NodeHandle& nh, const char* key, double fallback) {
  const double v = number(nh, key, fallback);
  if (!std::isfinite(v) || !(v > 0)) throw ParamError(key, "must be a positive number, got " + conv_num(v));
  return v;
}

// A positive number within [lo, hi] (e.g. a rate whose period must fit a
// ros::WallDuration and not spin a timer).
double bounded(const ros::NodeHandle& nh, const char* key, double fallback, double lo, double hi) {
  const double v = positive(nh, key, fallback);
  if (!(v >= lo && v <= hi))
    throw ParamError(key, "must lie in [" + conv_num(lo) + ", " + conv_num(hi) + "], got " + conv_num(v));
  return v;
}

double finite(const ros::NodeHandle& nh, const char* key, double fallback) {
  const double v = number(nh, key, fallback);
  if (!std::isfinite(v)) throw ParamError(key, "must be finite");
  return v;
}

std::string ros_home() {
  const char* home = std::getenv("ROS_HOME");
  if (home && *home) return home;
  const char* user = std::getenv("HOME");
  return std::string(user && *user ? user : "/tmp") + "/.ros";
}

// mkdir -p, each new folder 0700 (checkpoints are the node's own files).
void make_dirs(const std::string& dir) {
  for (std::size_t k = 1; k <= dir.size(); ++k) {
    if (k < dir.size() && dir[k] != '/') continue;
    const std::string part = dir.substr(0, k);
    if (::mkdir(part.c_str(), 0700) != 0 && errno != EEXIST)
      throw ParamError(names::kParamStateDir, "cannot create '" + part + "'");
  }
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw ParamError(names::kParamStateDir, "'" + dir + "' is not a directory");
}

}  // namespace

std::string conv_num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

std::string default_scene_path() {
  const std::string pkg = ros::package::getPath("loader_dem");
  return pkg.empty() ? std::string() : pkg + "/config/paper.yaml";
}

double sample_period(double rate, double dt, const char* key) {
  if (!(rate > 0) || !std::isfinite(rate)) throw ParamError(key, "must be a positive rate");
  if (rate * dt > 1.0) throw ParamError(key, "faster than the DEM step");
  // A denormal rate's period 1/rate is inf, which the sampler would refuse
  // as "below dt".
  if (!std::isfinite(1.0 / rate))
    throw ParamError(key, "too slow: its period 1/rate is not a finite number of seconds, got " + conv_num(rate) + " Hz");
  return 1.0 / rate;
}

namespace {

// The scene path and overrides. A string for scene_overrides is read as a
// YAML list ("[pile.count=60]", as rosrun stores it); anything else that is
// not a list of strings is refused.
void read_scene_params(const ros::NodeHandle& nh, std::string* path, std::vector<std::string>* overrides) {
  namespace n = names;
  *path = text(nh, n::kParamScene, default_scene_path());
  if (path->empty()) throw ParamError(n::kParamScene, "empty, and the package path is unknown");
  overrides->clear();
  XmlRpc::XmlRpcValue v;
  if (!raw(nh, n::kParamSceneOverrides, &v)) return;
  const char* how =
      "must be a list of \"key=value\" strings, e.g. in a launch file <rosparam param=\"scene_overrides\">"
      "['pile.count=60']</rosparam>, or on the command line _scene_overrides:=\"['pile.count=60']\"";
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString) {
    // rosrun stores _scene_overrides:="[pile.count=60]" as a string: read it
    // as the YAML list it spells.
    const std::string s = v;
    YAML::Node list;
    try {
      list = YAML::Load(s);
    } catch (const YAML::Exception& e) {
      throw ParamError(n::kParamSceneOverrides, std::string("the string '") + s + "' is not YAML (" + e.what() +
                                                    "); " + how);
    }
    if (!list.IsSequence())
      throw ParamError(n::kParamSceneOverrides, "the string '" + s + "' is not a YAML list; " + how);
    for (const auto& item : list) {
      if (!item.IsScalar()) throw ParamError(n::kParamSceneOverrides, "an item of '" + s + "' is not a string; " + how);
      overrides->push_back(item.as<std::string>());
    }
    return;
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeArray)
    throw ParamError(n::kParamSceneOverrides, std::string("is ") + type_name(v) + "; " + how);
  for (int k = 0; k < v.size(); ++k) {
    if (v[k].getType() != XmlRpc::XmlRpcValue::TypeString)
      throw ParamError(n::kParamSceneOverrides,
                       "item " + std::to_string(k) + " is " + type_name(v[k]) + ", not a string; " + how);
    overrides->push_back(std::string(v[k]));
  }
}

}  // namespace

std::vector<std::string> unknown_params(const ros::NodeHandle& nh) {
  namespace n = names;
  static const std::set<std::string> known = {
      n::kParamScene, n::kParamSceneOverrides, n::kParamPileFrame, n::kParamBucketFrame, n::kParamPoseSource,
      n::kParamForceRate, n::kParamMarkerRate, n::kParamDiagnosticsRate, n::kParamTfRate, n::kParamTfTimeout,
      n::kParamTfMaxFuture, n::kParamFilterCutoff, n::kParamMaxSpeed, n::kParamMaxAngularRate,
      n::kParamMaxWaypoints, n::kParamMaxPredict, n::kParamStartTolerance, n::kParamMaxHorizon,
      n::kParamWorkspaceXMin, n::kParamWorkspaceXMax, n::kParamWorkspaceZMin, n::kParamWorkspaceZMax,
      n::kParamWorkspacePitchMin, n::kParamWorkspacePitchMax, n::kParamMaxLag, n::kParamMaxClockJump,
      n::kParamStepBudget, n::kParamWarnPeriod, n::kParamMarkerSpeedMax, n::kParamMarkerForceScale,
      n::kParamStateDir, n::kParamMaxStateBytes, n::kParamMaxBatchSeconds, n::kParamMaxResponseSamples, n::kParamMaxBatchCandidates,
      n::kParamPredictThreads, n::kParamPredictNice, n::kParamTfMaxFrames, n::kParamTfMaxRate,
      n::kParamMaxSavedStates, n::kParamMaxStateDirBytes};
  std::vector<std::string> all, out;
  if (!ros::param::getParamNames(all)) return out;
  const std::string prefix = nh.getNamespace() + "/";
  for (const std::string& name : all) {
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string key = name.substr(prefix.size());
    if (!known.count(key)) out.push_back(name);
  }
  return out;
}

NodeParams read_params(const ros::NodeHandle& nh, ParamScope scope) {
  namespace n = names;
  NodeParams p;
  read_scene_params(nh, &p.scene_path, &p.scene_overrides);
  if (scope == ParamScope::kScene) return p;
  p.pile_frame = text(nh, n::kParamPileFrame, n::kDefaultPileFrame);
  p.bucket_frame = text(nh, n::kParamBucketFrame, n::kDefaultBucketFrame);
  if (p.pile_frame.empty()) throw ParamError(n::kParamPileFrame, "empty");
  if (p.bucket_frame.empty() || p.bucket_frame == p.pile_frame)
    throw ParamError(n::kParamBucketFrame, "empty or equal to the pile frame");
  // tf2 refuses such a frame in every lookup (InvalidArgumentException), so
  // pose_source tf would hold the bucket for good, warning each period.
  auto no_slash = [](const char* key, const std::string& f) {
    if (f[0] == '/') throw ParamError(key, "'" + f + "' starts with '/', which tf2 frame ids may not");
  };
  no_slash(n::kParamPileFrame, p.pile_frame);
  no_slash(n::kParamBucketFrame, p.bucket_frame);

  const std::string source = text(nh, n::kParamPoseSource, n::kPoseSourceTrajectory);
  if (source == n::kPoseSourceTrajectory) p.pose_source = PoseSource::kTrajectory;
  else if (source == n::kPoseSourceTf) p.pose_source = PoseSource::kTf;
  else throw ParamError(n::kParamPoseSource, "'" + source + "' is not 'trajectory' or 'tf'");

  p.force_rate = positive(nh, n::kParamForceRate, p.force_rate);
  p.marker_rate = bounded(nh, n::kParamMarkerRate, p.marker_rate, 1e-3, 1e3);
  p.diagnostics_rate = bounded(nh, n::kParamDiagnosticsRate, p.diagnostics_rate, 1e-3, 1e3);
  p.tf_rate = bounded(nh, n::kParamTfRate, p.tf_rate, 1e-3, 1e5);
  p.tf_timeout = positive(nh, n::kParamTfTimeout, p.tf_timeout);
  p.tf_max_future = positive(nh, n::kParamTfMaxFuture, p.tf_max_future);
  p.tf_max_frames = integer(nh, n::kParamTfMaxFrames, p.tf_max_frames);
  // pile_frame and bucket_frame at least, and a tree of a loader with room to spare.
  if (p.tf_max_frames < 2 || p.tf_max_frames > 1000000) throw ParamError(n::kParamTfMaxFrames, "must lie in [2, 1e6]");
  p.tf_max_rate = bounded(nh, n::kParamTfMaxRate, p.tf_max_rate, 1.0, 1e6);
  p.filter_cutoff = number(nh, n::kParamFilterCutoff, p.filter_cutoff);
  if (!std::isfinite(p.filter_cutoff) || p.filter_cutoff < 0)
    throw ParamError(n::kParamFilterCutoff, "must be >= 0 (0 disables the filter)");

  CommandLimits& l = p.limits;
  l.max_speed = positive(nh, n::kParamMaxSpeed, l.max_speed);
  l.max_angular_rate = positive(nh, n::kParamMaxAngularRate, l.max_angular_rate);
  const int max_wp = integer(nh, n::kParamMaxWaypoints, int(l.max_waypoints));
  if (max_wp < 1) throw ParamError(n::kParamMaxWaypoints, "must be >= 1");
  l.max_waypoints = std::size_t(max_wp);
  l.start_tolerance = positive(nh, n::kParamStartTolerance, l.start_tolerance);
  l.max_horizon = positive(nh, n::kParamMaxHorizon, l.max_horizon);
  l.x_min = finite(nh, n::kParamWorkspaceXMin, l.x_min);
  l.x_max = finite(nh, n::kParamWorkspaceXMax, l.x_max);
  l.y_min = finite(nh, n::kParamWorkspaceZMin, l.y_min);
  l.y_max = finite(nh, n::kParamWorkspaceZMax, l.y_max);
  // The ROS workspace bounds pitch; the DEM angle is its negative.
  const double pitch_min = finite(nh, n::kParamWorkspacePitchMin, -l.angle_max);
  const double pitch_max = finite(nh, n::kParamWorkspacePitchMax, -l.angle_min);
  l.angle_min = -pitch_max;
  l.angle_max = -pitch_min;
  if (!(l.x_min < l.x_max)) throw ParamError(n::kParamWorkspaceXMax, "must exceed workspace/x_min");
  if (!(l.y_min < l.y_max)) throw ParamError(n::kParamWorkspaceZMax, "must exceed workspace/z_min");
  if (!(pitch_min < pitch_max))
    throw ParamError(n::kParamWorkspacePitchMax, "must exceed workspace/pitch_min");
  p.max_predict_time = positive(nh, n::kParamMaxPredict, p.max_predict_time);
  p.max_batch_seconds = positive(nh, n::kParamMaxBatchSeconds, p.max_batch_seconds);
  p.max_response_samples = positive(nh, n::kParamMaxResponseSamples, p.max_response_samples);
  p.max_batch_candidates = integer(nh, n::kParamMaxBatchCandidates, p.max_batch_candidates);
  if (p.max_batch_candidates < 1 || std::size_t(p.max_batch_candidates) > kMaxPredictCandidates)
    throw ParamError(n::kParamMaxBatchCandidates,
                     "must lie in [1, " + std::to_string(kMaxPredictCandidates) + "] (predict_batch's cap)");
  p.predict_threads = integer(nh, n::kParamPredictThreads, p.predict_threads);
  if (p.predict_threads < 1 || p.predict_threads > 256)
    throw ParamError(n::kParamPredictThreads, "must lie in [1, 256]");
  p.predict_nice = integer(nh, n::kParamPredictNice, p.predict_nice);
  if (p.predict_nice < 0 || p.predict_nice > 19) throw ParamError(n::kParamPredictNice, "must lie in [0, 19]");
  p.max_lag = positive(nh, n::kParamMaxLag, p.max_lag);
  p.max_clock_jump = positive(nh, n::kParamMaxClockJump, p.max_clock_jump);
  p.step_budget = bounded(nh, n::kParamStepBudget, p.step_budget, 1e-4, 1.0);
  // Below a few stepping batches, every reading of the clock would count as a jump.
  if (p.max_clock_jump < 10 * p.step_budget)
    throw ParamError(n::kParamMaxClockJump, "must be at least 10 x step_budget (" + conv_num(10 * p.step_budget) + " s)");
  p.warn_period = positive(nh, n::kParamWarnPeriod, p.warn_period);
  p.marker_speed_max = positive(nh, n::kParamMarkerSpeedMax, p.marker_speed_max);
  p.marker_force_scale = positive(nh, n::kParamMarkerForceScale, p.marker_force_scale);
  if (p.marker_force_scale > kMaxMarkerForceScale)
    throw ParamError(n::kParamMarkerForceScale, "must be at most " + conv_num(kMaxMarkerForceScale) +
                                                    " m/N (1 mN drawn 1 m long), got " + conv_num(p.marker_force_scale));

  p.state_dir = text(nh, n::kParamStateDir, "");
  if (p.state_dir.empty()) p.state_dir = ros_home() + "/loader_dem/states";
  if (p.state_dir[0] != '/') throw ParamError(n::kParamStateDir, "'" + p.state_dir + "' is not an absolute path");
  while (p.state_dir.size() > 1 && p.state_dir.back() == '/') p.state_dir.pop_back();
  const double max_bytes = positive(nh, n::kParamMaxStateBytes, double(p.max_state_bytes));
  if (max_bytes > 1e15) throw ParamError(n::kParamMaxStateBytes, "must be at most 1e15");
  p.max_state_bytes = std::size_t(max_bytes);
  p.max_saved_states = integer(nh, n::kParamMaxSavedStates, p.max_saved_states);
  if (p.max_saved_states < 1) throw ParamError(n::kParamMaxSavedStates, "must be >= 1");
  const double dir_bytes = positive(nh, n::kParamMaxStateDirBytes, double(p.max_state_dir_bytes));
  if (dir_bytes > 1e15) throw ParamError(n::kParamMaxStateDirBytes, "must be at most 1e15");
  p.max_state_dir_bytes = uint64_t(dir_bytes);
  make_dirs(p.state_dir);
  return p;
}

}  // namespace loader_dem
