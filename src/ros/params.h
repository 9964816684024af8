// The node's parameters, read in one function. config/node.yaml documents
// every key with its meaning, unit and default.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "loader_dem/command.h"

namespace loader_dem {

enum class PoseSource { kTrajectory, kTf };

// Largest marker_force_scale [m/N]: 1 mN drawn 1 m long.
constexpr double kMaxMarkerForceScale = 1e3;

struct NodeParams {
  std::string scene_path;                    // scene YAML (default: the package's config/paper.yaml)
  std::vector<std::string> scene_overrides;  // "key=value" applied on top of the scene
  std::string pile_frame = "pile";
  std::string bucket_frame = "bucket";
  PoseSource pose_source = PoseSource::kTrajectory;
  double force_rate = 100.0;       // force samples per simulated second [Hz]
  double marker_rate = 20.0;       // markers per wall second, while subscribed [Hz]
  double diagnostics_rate = 1.0;   // [Hz] wall time
  double tf_rate = 200.0;          // pose_source tf: tf samples per simulated second [Hz]
  double tf_timeout = 0.25;        // pose_source tf: wait this long for tf before holding the pose [s]
  double tf_max_future = 1.0;      // pose_source tf: a tf sample this far ahead of now poisons the buffer [s]
  int tf_max_frames = 256;         // pose_source tf: distinct frame names the tf buffer may hold [-]
  double tf_max_rate = 1000.0;     // pose_source tf: samples of one frame kept per second of stamp time [Hz]
  double filter_cutoff = 10.0;     // low-pass cutoff for the filtered force [Hz]
  CommandLimits limits;            // in DEM terms (converted from the ROS workspace)
  double max_predict_time = 30.0;  // longest prediction [s] sim time
  double max_batch_seconds = 120.0;  // ~predict_batch: simulated seconds over all candidates [s]
  double max_response_samples = 1e6;  // ~predict, ~predict_batch: samples in one response [-]
  int max_batch_candidates = 64;     // ~predict_batch: most candidates in one request [-]
  int predict_threads = 2;           // ~predict_batch: worker threads [-]
  int predict_nice = 10;             // niceness added to the threads ~predict and ~predict_batch step on [-]
  double max_lag = 0.1;            // lag past which the node reports it cannot keep up [s]
  double max_clock_jump = 10.0;    // ROS time moving forward by more than this at once is a jump [s]
  double step_budget = 0.01;       // wall time per stepping batch before services get a turn [s]
  double warn_period = 5.0;        // throttle for repeated warnings [s]
  double marker_speed_max = 0.1;   // particle speed that gets the "fast" colour [m/s]
  double marker_force_scale = 0.002;  // force arrow length per newton (width-scaled) [m/N]
  std::string state_dir;           // folder of ~save_state / ~load_state checkpoints (absolute)
  std::size_t max_state_bytes = std::size_t(1) << 30;  // largest checkpoint ~load_state reads [bytes]
  int max_saved_states = 100;      // most regular files ~save_state leaves in state_dir [-]
  uint64_t max_state_dir_bytes = uint64_t(1) << 30;  // most bytes ~save_state leaves in state_dir [bytes]
};

class ParamError : public std::runtime_error {
 public:
  ParamError(const std::string& key, const std::string& msg)
      : std::runtime_error("parameter '" + key + "': " + msg) {}
};

// What read_params reads: everything (at start), or only scene and
// scene_overrides (what ~reset reads again; the other fields keep their
// defaults).
enum class ParamScope { kAll, kScene };

// The one reader of the node's parameters. Reads them from the private node
// handle, applies the defaults and fails fast (ParamError) on a bad or
// inconsistent value, or one of the wrong type (a string where a number
// belongs). A string for scene_overrides is read as a YAML list
// ("[pile.count=60]", as rosrun stores it); anything else that is not a
// list of strings is refused. With kAll, creates state_dir.
NodeParams read_params(const ros::NodeHandle& pnh, ParamScope scope = ParamScope::kAll);
// Parameters in the private namespace the node does not know (full names).
std::vector<std::string> unknown_params(const ros::NodeHandle& pnh);
// %g-style formatting for parameter messages.
std::string conv_num(double v);

// The package's config/paper.yaml.
std::string default_scene_path();

// The sample period [s] for a rate [Hz]; ParamError (naming `key`) when it is
// shorter than the DEM step dt [s].
double sample_period(double rate, double dt, const char* key);

}  // namespace loader_dem
