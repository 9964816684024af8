// The ROS node: bucket commands in; forces, wrench, markers, tf and
// diagnostics out; reset, save/load and predict as services (the two
// prediction services in dem_node_predict.cpp).
//
// Threads. A simulation thread advances the DEM in step with ROS time (wall
// or /clock) and publishes each force sample. Subscriber, service and timer
// callbacks run on an AsyncSpinner. One mutex guards the live session; the
// simulation thread releases it after every batch (param step_budget), and
// predict, predict_batch and save_state only copy the session under it,
// then work unlocked.
//
// Time. Sim time 0 corresponds to the ROS time `epoch_` (taken when the pile
// was built, loaded or reset), kept in signed nanoseconds (conv::Epoch) so a
// clock restarted below the sim time still maps onto it. The thread steps until epoch_ + sim time
// reaches ROS now. Each sample is stamped epoch_ + its sim time, so a force
// always carries the time it belongs to. When the CPU cannot keep up, the
// sim falls behind: lag = now - (epoch_ + sim time) grows, and the node
// reports it (diagnostics WARN, throttled log, ResistiveForce.lag) rather
// than skipping time or stretching it. ROS time going backwards, or forward
// by more than max_clock_jump between two readings, re-anchors the epoch.
//
// Hostile input. Every callback runs inside a catch-all that answers or
// rejects with the reason and counts it (callback_errors), so no exception
// reaches roscpp. The slow services (reset, save_state, load_state,
// predict, predict_batch) take `busy_` with a try-lock and answer "busy" while another
// one runs, so they hold at most one spinner thread between them.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/transform_broadcaster.h>

#include "loader_dem/BucketTrajectory.h"
#include "loader_dem/GetState.h"
#include "loader_dem/LoadState.h"
#include "loader_dem/Predict.h"
#include "loader_dem/PredictBatch.h"
#include "loader_dem/SaveState.h"
#include "conversions.h"
#include "params.h"
#include "received_requests.h"
#include "received_tf.h"
#include "received_trajectory.h"
#include "seq_gaps.h"
#include "intake.h"
#include "loader_dem/session.h"
#include "tf_follow.h"
#include "bounds.h"

namespace loader_dem {

class DemNode {
 public:
  // Reads the parameters and builds the pile; throws on a bad parameter or scene.
  DemNode(const ros::NodeHandle& nh, const ros::NodeHandle& pnh);
  ~DemNode();
  DemNode(const DemNode&) = delete;
  DemNode& operator=(const DemNode&) = delete;

 private:
  // Loads the scene named by scene_params (scene, scene_overrides) and settles the pile.
  BuiltSession build(const NodeParams& scene_params) const;
  void install(BuiltSession built);  // under mutex_
  // Maps the session's current sim time onto ROS time `now`; under mutex_.
  void restart_clock(const ros::Time& now);
  // Runs `f`, a callback body; an exception becomes a counted error with its
  // reason (returned; empty when none).
  template <class F>
  std::string guarded(const char* what, F&& f);
  void note_callback_error(const std::string& what);
  // A slow service: "busy" while another holds busy_, else body() guarded.
  template <class Res>
  bool slow_service(const char* what, Res& res, const std::function<void()>& body);
  // state_dir + "/" + name, or "" and *why when the name is not a plain name.
  std::string state_path(const std::string& name, std::string* why) const;
  void check_tf_future(const ros::Time& now);
  void check_master();
  void sim_loop();
  void publish(const std::vector<Sample>& samples, const conv::Epoch& epoch, double rtf, double width_scale);
  void reject(const std::string& why);
  // The session lock for callbacks: the simulation thread lets them in
  // between batches.
  std::unique_lock<std::mutex> callback_lock();

  // The callbacks as roscpp sees them: each runs its body below inside
  // guarded(), and the slow services under busy_.
  void on_trajectory(const ros::MessageEvent<const ReceivedTrajectory>& event);
  bool on_reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response&);
  bool on_save(loader_dem::SaveState::Request&, loader_dem::SaveState::Response&);
  bool on_load(loader_dem::LoadState::Request&, loader_dem::LoadState::Response&);
  bool on_predict(ReceivedPredictRequest&, loader_dem::Predict::Response&);
  bool on_predict_batch(ReceivedPredictBatchRequest&, loader_dem::PredictBatch::Response&);
  bool on_get_state(loader_dem::GetState::Request&, loader_dem::GetState::Response&);
  // /tf and /tf_static (pose_source tf): each transform checked by
  // conv::tf_input_problem before it enters tf_buffer_, as
  // tf2_ros::TransformListener would add it otherwise.
  void on_tf(const ros::MessageEvent<const ReceivedTf>& event, bool is_static);
  void on_markers(const ros::WallTimerEvent&);
  void on_diagnostics(const ros::WallTimerEvent&);

  void trajectory_body(const ros::MessageEvent<const ReceivedTrajectory>& event);
  void reset_body(std_srvs::Trigger::Response&);
  void save_body(loader_dem::SaveState::Request&, loader_dem::SaveState::Response&);
  void load_body(loader_dem::LoadState::Request&, loader_dem::LoadState::Response&);
  // Copies the live session and its clock epoch under the lock for a
  // prediction; empty when usable, else why not.
  std::string fork_live(Session* copy, conv::Epoch* epoch);
  void predict_body(loader_dem::Predict::Request&, loader_dem::Predict::Response&);
  void predict_batch_body(loader_dem::PredictBatch::Request&, loader_dem::PredictBatch::Response&);
  void get_state_body(loader_dem::GetState::Response&);
  void markers_body();
  void diagnostics_body();

  ros::NodeHandle nh_, pnh_;
  NodeParams params_;

  ros::Publisher force_pub_, wrench_pub_, marker_pub_, diag_pub_, scene_plan_pub_;
  ros::Subscriber trajectory_sub_;
  ros::ServiceServer reset_srv_, save_srv_, load_srv_, predict_srv_, state_srv_,
      predict_batch_srv_;
  ros::WallTimer marker_timer_, diag_timer_;
  tf2_ros::Buffer tf_buffer_;
  ros::Subscriber tf_sub_, tf_static_sub_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;

  std::mutex mutex_;  // guards everything below
  Session session_;
  Trajectory scene_plan_;
  bool epoch_set_ = false;
  conv::Epoch epoch_;     // ROS time of sim time 0, signed
  ros::Time last_now_;
  double lag_ = 0;        // [s]
  double rtf_ = 0;        // [-]
  double window_sim_ = 0, window_step_wall_ = 0;
  ros::WallTime window_start_;
  double window_overlap_ = 0;   // largest overlap ratio since the last diagnostics
  uint32_t accepted_ = 0, rejected_ = 0, markers_built_ = 0;
  uint32_t time_jumps_backward_ = 0, time_jumps_forward_ = 0;
  double last_time_jump_ = 0;   // size of the last re-anchored jump [s], signed
  uint64_t dropped_ = 0;  // bucket_trajectory messages that never reached on_trajectory
  SeqGaps trajectory_seq_;
  int64_t recoveries_seen_ = 0;  // guard recoveries already reported
  std::string last_rejection_;
  double last_lookahead_ = 0;   // predict: sim seconds per wall second [-]
  double last_batch_throughput_ = 0;  // predict_batch: candidate seconds per wall second [-]
  double filtered_fx_ = 0, filtered_fz_ = 0;  // last sample, width-scaled [N]
  TfFollower tf_follower_;  // pose_source tf

  std::mutex busy_;  // one slow service at a time (try-lock)

  std::mutex error_mutex_;  // guards the two below
  uint32_t callback_errors_ = 0;
  std::string last_callback_error_;

  // tf samples stamped more than tf_max_future ahead of now (dropped, or the buffer cleared)
  std::atomic<uint32_t> tf_future_{0};
  std::atomic<double> tf_future_ahead_{0};  // how far ahead the last one was [s]
  std::mutex tf_mutex_;  // guards the ones below, and tf_buffer_'s contents changing with tf_bounds_
  uint32_t tf_rejected_ = 0;     // transforms kept out of tf_buffer_ [-]
  uint32_t tf_frames_refused_ = 0;  // of those, refused for naming a frame beyond tf_max_frames [-]
  uint32_t tf_thinned_ = 0;      // samples dropped for coming faster than tf_max_rate [-]
  std::string last_tf_rejection_;
  TfBounds tf_bounds_;
  ros::Time tf_last_update_;     // ROS time of the last /tf message, to see the clock go back
  ros::WallTime last_tf_check_;
  // Master: reachable, and still knows this node (a restarted one does not).
  std::atomic<bool> master_ok_{true}, master_knows_us_{true};
  std::atomic<uint32_t> master_losses_{0};

  std::atomic<int> waiting_{0};  // callbacks waiting for mutex_
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace loader_dem
