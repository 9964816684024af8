#include "dem_node.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <ros/master.h>
#include <ros/this_node.h>

#include <boost/make_shared.hpp>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/WrenchStamped.h>
#include <visualization_msgs/MarkerArray.h>

#include "conversions.h"
#include "loader_dem/checkpoint.h"
#include "loader_dem/metrics.h"
#include "loader_dem/safe_file.h"
#include "markers.h"
#include "names.h"

namespace loader_dem {

namespace {

// bucket_trajectory subscriber queue [messages]. A command replaces the rest
// of the plan, so only the newest matters for control; 100 lets a 1 kHz
// flood ride out a stepping batch (up to step_budget, 10 ms) and most
// scheduling delays (docs/stability.md), and bounds what queued messages hold:
// each is kept serialized until its callback runs, 100 x 320 kB for commands
// within limits/max_waypoints. Drops beyond that are counted (dropped_commands).
constexpr uint32_t kTrajectoryQueue = 100;

std::string hex(uint64_t h) {
  std::ostringstream o;
  o << std::hex << h;
  return o.str();
}

diagnostic_msgs::KeyValue kv(const std::string& k, const std::string& v) {
  diagnostic_msgs::KeyValue out;
  out.key = k;
  out.value = v;
  return out;
}

template <class T>
diagnostic_msgs::KeyValue kv(const std::string& k, T v) {
  std::ostringstream o;
  o << v;
  return kv(k, o.str());
}

const char* const kBusy =
    "busy: another reset, save_state, load_state, predict or predict_batch call is running; try again when it "
    "is done";

}  // namespace

DemNode::DemNode(const ros::NodeHandle& nh, const ros::NodeHandle& pnh)
    : nh_(nh), pnh_(pnh), params_(read_params(pnh)), tf_buffer_(ros::Duration(30.0)) {
  namespace n = names;
  // Named one by one up to a few; anyone may set parameters in our namespace.
  const std::vector<std::string> unknown = unknown_params(pnh_);
  for (std::size_t k = 0; k < unknown.size() && k < 20; ++k)
    ROS_WARN("loader_dem: unknown parameter %s (ignored; config/node.yaml lists the known ones)",
             conv::printable(unknown[k]).c_str());
  if (unknown.size() > 20) ROS_WARN("loader_dem: %zu more unknown parameters (ignored)", unknown.size() - 20);
  // Tests and tools find the checkpoint folder here.
  pnh_.setParam(n::kParamStateDir, params_.state_dir);
  BuiltSession built = build(params_);
  ROS_INFO("loader_dem: scene %s: %d particles, dt %g s, force samples at %g Hz of sim time",
           params_.scene_path.c_str(), built.session.state().size(), built.session.model().dt,
           params_.force_rate);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    install(std::move(built));
  }

  force_pub_ = nh_.advertise<loader_dem::ResistiveForce>(n::kForceTopic, 100);
  wrench_pub_ = nh_.advertise<geometry_msgs::WrenchStamped>(n::kWrenchTopic, 100);
  marker_pub_ = nh_.advertise<visualization_msgs::MarkerArray>(n::kMarkersTopic, 2);
  diag_pub_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>(n::kDiagnosticsTopic, 10);
  scene_plan_pub_ = pnh_.advertise<loader_dem::BucketTrajectory>(n::kSceneTrajectoryTopic, 1, true);
  scene_plan_pub_.publish(conv::msg_from_plan(scene_plan_, ros::Time(0), params_.pile_frame));

  reset_srv_ = pnh_.advertiseService(n::kResetService, &DemNode::on_reset, this);
  save_srv_ = pnh_.advertiseService(n::kSaveStateService, &DemNode::on_save, this);
  load_srv_ = pnh_.advertiseService(n::kLoadStateService, &DemNode::on_load, this);
  // Read as Received*Request: an array count its bytes cannot hold is not
  // allocated for (received_requests.h).
  {
    ros::AdvertiseServiceOptions ops;
    ops.init<ReceivedPredictRequest, loader_dem::Predict::Response>(
        n::kPredictService, [this](ReceivedPredictRequest& q, loader_dem::Predict::Response& r) {
          return on_predict(q, r);
        });
    predict_srv_ = pnh_.advertiseService(ops);
  }
  state_srv_ = pnh_.advertiseService(n::kGetStateService, &DemNode::on_get_state, this);
  {
    ros::AdvertiseServiceOptions ops;
    ops.init<ReceivedPredictBatchRequest, loader_dem::PredictBatch::Response>(
        n::kPredictBatchService, [this](ReceivedPredictBatchRequest& q, loader_dem::PredictBatch::Response& r) {
          return on_predict_batch(q, r);
        });
    predict_batch_srv_ = pnh_.advertiseService(ops);
  }

  if (params_.pose_source == PoseSource::kTf) {
    tf_follower_ = TfFollower(params_.pile_frame, params_.bucket_frame, params_.tf_rate,
                              params_.tf_timeout, params_.limits);
    tf_bounds_ = TfBounds(std::size_t(params_.tf_max_frames), params_.tf_max_rate);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      tf_follower_.restart(session_.time(), session_.state().bucket);
    }
    // ReceivedTf: a count its bytes cannot hold is not allocated for (received_tf.h).
    tf_sub_ = nh_.subscribe<ReceivedTf>(
        n::kTfTopic, 100,
        boost::function<void(const ros::MessageEvent<const ReceivedTf>&)>(
            [this](const ros::MessageEvent<const ReceivedTf>& e) { on_tf(e, false); }),
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
    tf_static_sub_ = nh_.subscribe<ReceivedTf>(
        n::kTfStaticTopic, 100,
        boost::function<void(const ros::MessageEvent<const ReceivedTf>&)>(
            [this](const ros::MessageEvent<const ReceivedTf>& e) { on_tf(e, true); }),
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
    ROS_INFO("loader_dem: following tf %s -> %s", params_.pile_frame.c_str(),
             params_.bucket_frame.c_str());
  } else {
    // Each message is created knowing the length limit, so an oversized one is
    // never deserialized past its waypoint count (received_trajectory.h).
    const std::size_t max_waypoints = params_.limits.max_waypoints;
    ros::SubscribeOptions ops;
    ops.initByFullCallbackType<const ros::MessageEvent<const ReceivedTrajectory>&>(
        n::kTrajectoryTopic, kTrajectoryQueue,
        [this](const ros::MessageEvent<const ReceivedTrajectory>& e) { on_trajectory(e); },
        [max_waypoints]() {
          auto m = boost::make_shared<ReceivedTrajectory>();
          m->max_waypoints = max_waypoints;
          return m;
        });
    trajectory_sub_ = nh_.subscribe(ops);
  }
  // Wall timers: the picture and the health report go on while /clock is paused.
  marker_timer_ = nh_.createWallTimer(ros::WallDuration(1.0 / params_.marker_rate), &DemNode::on_markers, this);
  diag_timer_ =
      nh_.createWallTimer(ros::WallDuration(1.0 / params_.diagnostics_rate), &DemNode::on_diagnostics, this);
  thread_ = std::thread(&DemNode::sim_loop, this);
}

std::unique_lock<std::mutex> DemNode::callback_lock() {
  ++waiting_;
  std::unique_lock<std::mutex> lock(mutex_);
  --waiting_;
  return lock;
}

DemNode::~DemNode() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

BuiltSession DemNode::build(const NodeParams& scene_params) const {
  BuiltSession b = build_session(scene_params.scene_path, scene_params.scene_overrides, params_.force_rate,
                                 names::kParamForceRate, params_.filter_cutoff);
  if (!b.dt_warning.empty()) ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: %s", b.dt_warning.c_str());
  return b;
}

void DemNode::install(BuiltSession built) {
  session_ = std::move(built.session);
  scene_plan_ = std::move(built.scene_plan);
  epoch_set_ = false;
  lag_ = 0;
  window_sim_ = window_step_wall_ = 0;
  window_start_ = ros::WallTime::now();
  tf_follower_.restart(session_.time(), session_.state().bucket);
  recoveries_seen_ = 0;
  restart_clock(ros::Time::now());
}

void DemNode::restart_clock(const ros::Time& now) {
  if (now.isZero()) {
    epoch_set_ = false;  // the simulation thread sets it once /clock runs
    return;
  }
  conv::Epoch e;
  if (!conv::epoch_at(now, session_.time(), &e)) {  // only a sim time past ~290 years
    epoch_set_ = false;
    return;
  }
  epoch_ = e;
  last_now_ = now;
  epoch_set_ = true;
}

template <class F>
std::string DemNode::guarded(const char* what, F&& f) {
  try {
    f();
    return {};
  } catch (const std::exception& e) {
    const std::string why = std::string(what) + ": internal error: " + e.what();
    note_callback_error(why);
    return why;
  } catch (...) {
    const std::string why = std::string(what) + ": internal error (unknown exception)";
    note_callback_error(why);
    return why;
  }
}

void DemNode::note_callback_error(const std::string& why) {
  uint32_t count;
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    count = ++callback_errors_;
    last_callback_error_ = conv::printable(why, 1000);
  }
  ROS_ERROR_THROTTLE(params_.warn_period, "loader_dem: %s (%u callback errors so far)", why.c_str(), count);
}

std::string DemNode::state_path(const std::string& name, std::string* why) const {
  const std::string bad = check_plain_name(name);
  if (!bad.empty()) {
    *why = "refused: '" + conv::printable(name) + "' is not a checkpoint name (" + bad +
           "); give a plain file name, kept in ~state_dir";
    return {};
  }
  return params_.state_dir + "/" + name;
}

void DemNode::check_tf_future(const ros::Time& now) {
  // tf2 drops every sample older than the newest one by more than its cache
  // time, so one stamped far ahead makes the buffer refuse all real ones
  // (TF_OLD_DATA). Such a sample is refused here: the buffer is cleared.
  const ros::WallTime w = ros::WallTime::now();
  if ((w - last_tf_check_).toSec() < 0.05) return;
  last_tf_check_ = w;
  ros::Time latest;
  try {
    latest = tf_buffer_.lookupTransform(params_.pile_frame, params_.bucket_frame, ros::Time(0)).header.stamp;
  } catch (const std::exception&) {
    return;  // nothing there yet (or nothing tf2 can compute)
  }
  const double ahead = conv::seconds_between(now, latest);
  if (!(ahead > params_.tf_max_future)) return;
  {
    std::lock_guard<std::mutex> lock(tf_mutex_);
    tf_buffer_.clear();
    tf_bounds_.clear_samples();
  }
  ++tf_future_;
  tf_future_ahead_ = ahead;
  ROS_WARN_THROTTLE(params_.warn_period,
                    "loader_dem: tf %s -> %s stamped %s s ahead of ROS time (more than tf_max_future = %s s): "
                    "tf buffer cleared (%u so far)",
                    params_.pile_frame.c_str(), params_.bucket_frame.c_str(), conv::num(ahead).c_str(),
                    conv::num(params_.tf_max_future).c_str(), tf_future_.load());
}

void DemNode::check_master() {
  // From the diagnostics timer (a spinner thread), never the stepping thread:
  // an XML-RPC call to a dead master can take a while.
  const bool ok = ros::master::check();
  bool knows = ok;
  if (ok) {
    XmlRpc::XmlRpcValue args, result, payload;
    args[0] = ros::this_node::getName();
    args[1] = ros::this_node::getName();
    knows = ros::master::execute("lookupNode", args, result, payload, false);
  }
  if (master_ok_ && !ok) ++master_losses_;
  master_ok_ = ok;
  master_knows_us_ = knows;
  if (!ok)
    ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: the ROS master at %s is unreachable",
                      ros::master::getURI().c_str());
  else if (!knows)
    ROS_WARN_THROTTLE(params_.warn_period,
                      "loader_dem: the ROS master at %s does not know this node (was it restarted?); "
                      "restart the node to register again",
                      ros::master::getURI().c_str());
}

void DemNode::sim_loop() {
  const bool follow_tf = params_.pose_source == PoseSource::kTf;
  while (running_ && ros::ok()) {
    bool pause = false;
    const std::string error = guarded("stepping thread", [&] {
    const ros::Time now = ros::Time::now();
    if (now.isZero()) {  // use_sim_time and no /clock yet
      pause = true;
      return;
    }
    if (follow_tf) check_tf_future(now);
    std::vector<Sample> samples;
    conv::Epoch epoch;
    double rtf = 0, lag = 0, scale = 1;
    bool idle = false, diverged = false;
    double jumped = 0;
    std::string tf_problem, recovery, stop_message;
    // Callbacks waiting for the session go first: the stepping thread would
    // otherwise win the mutex back at once and starve them while it lags.
    for (int k = 0; waiting_.load() > 0 && k < 5000; ++k) std::this_thread::yield();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const double dt = session_.model().dt;
      if (!epoch_set_) restart_clock(now);
      const double step = conv::seconds_between(last_now_, now);
      if (step < -0.001 || step > params_.max_clock_jump) {
        // ROS time went backwards (a bag loop, a restarted simulator) or
        // leapt ahead: keep the DEM continuous and map its current time
        // onto the new clock instead of simulating the gap.
        restart_clock(now);
        ++(step < 0 ? time_jumps_backward_ : time_jumps_forward_);
        last_time_jump_ = step;
        jumped = step;
      }
      last_now_ = now;
      if (!epoch_set_) {
        pause = true;
        return;
      }
      const double elapsed = conv::seconds_since(epoch_, now);
      double target = elapsed;
      if (follow_tf) {
        Trajectory plan;
        if (tf_follower_.extend(tf_buffer_, epoch_.ns, session_.time(), elapsed, now, &plan)) session_.set_plan(std::move(plan));
        target = std::min(target, tf_follower_.known_until());
        tf_problem = tf_follower_.take_problem();
      }
      const double before = session_.time();
      const ros::WallTime w0 = ros::WallTime::now();
      session_.advance(target, params_.step_budget, &samples);
      const ros::WallTime w1 = ros::WallTime::now();
      window_sim_ += session_.time() - before;
      window_step_wall_ += (w1 - w0).toSec();
      const double window = (w1 - window_start_).toSec();
      if (window >= 1.0 || (rtf_ == 0 && window_step_wall_ > 0.05)) {
        if (window_step_wall_ > 0) rtf_ = window_sim_ / window_step_wall_;
        window_sim_ = window_step_wall_ = 0;
        window_start_ = w1;
      }
      lag_ = elapsed - session_.time();
      diverged = session_.diverged();
      idle = session_.time() + 0.5 * dt >= target || diverged;
      const GuardStatus g = session_.guard_status();
      if (g.recoveries > recoveries_seen_) {
        recoveries_seen_ = g.recoveries;
        recovery = g.message;
      }
      if (diverged) {
        recovery.clear();
        stop_message = g.message;
      }
      epoch = epoch_;
      rtf = rtf_;
      lag = lag_;
      scale = session_.width_scale();
      if (!samples.empty()) {
        for (const Sample& s : samples) window_overlap_ = std::max(window_overlap_, s.max_overlap_ratio);
        filtered_fx_ = samples.back().ffx * session_.width_scale();
        filtered_fz_ = samples.back().ffy * session_.width_scale();
      }
    }
    publish(samples, epoch, rtf, scale);
    if (!tf_problem.empty())
      ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: tf %s -> %s: %s (pose held or limited)",
                        params_.pile_frame.c_str(), params_.bucket_frame.c_str(), tf_problem.c_str());
    if (!recovery.empty())
      ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: guard: %s", recovery.c_str());
    if (jumped != 0)
      ROS_WARN_THROTTLE(params_.warn_period,
                        "loader_dem: ROS time jumped %s by %s s; simulation clock re-anchored "
                        "(sim time goes on from where it was)",
                        jumped < 0 ? "backwards" : "forward", conv::num(jumped).c_str());
    if (lag > params_.max_lag && !diverged)
      ROS_WARN_THROTTLE(params_.warn_period,
                        "loader_dem: cannot keep up with ROS time: %.3f s behind, real-time factor "
                        "%.2f; force stamps carry the sim time they belong to",
                        lag, rtf);
    if (diverged)
      ROS_ERROR_THROTTLE(params_.warn_period,
                         "loader_dem: the guard stopped the simulation (%s); call ~reset or ~load_state",
                         stop_message.c_str());
    if (idle) ros::WallDuration(0.001).sleep();
    });
    if (pause || !error.empty()) ros::WallDuration(error.empty() ? 0.002 : 0.01).sleep();
  }
}

void DemNode::publish(const std::vector<Sample>& samples, const conv::Epoch& epoch, double rtf,
                      double width_scale) {
  if (samples.empty()) return;
  conv::ForceContext ctx;
  ctx.pile_frame = params_.pile_frame;
  ctx.width_scale = width_scale;
  ctx.filter_cutoff = params_.filter_cutoff;
  ctx.real_time_factor = rtf;
  const bool broadcast = params_.pose_source == PoseSource::kTrajectory;
  const ros::Time now = ros::Time::now();
  for (const Sample& s : samples) {
    if (!s.finite()) continue;  // never publish NaN (Session also stops on one)
    const ros::Time stamp = conv::stamp_of(epoch, s.time);
    ctx.lag = conv::seconds_since(epoch, now) - s.time;
    const conv::SampleMessages m = conv::sample_messages(s, stamp, ctx, params_.bucket_frame);
    force_pub_.publish(m.force);
    if (broadcast) tf_broadcaster_.sendTransform(m.transform);
    wrench_pub_.publish(m.wrench);
  }
}

void DemNode::reject(const std::string& why) {
  ++rejected_;
  last_rejection_ = why.size() > 1000 ? why.substr(0, 1000) + "..." : why;
  ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: rejected %s (%u so far): %s",
                    names::kTrajectoryTopic, rejected_, last_rejection_.c_str());
}

void DemNode::on_trajectory(const ros::MessageEvent<const ReceivedTrajectory>& event) {
  const std::string error = guarded("bucket_trajectory", [&] { trajectory_body(event); });
  if (!error.empty()) {
    const auto lock = callback_lock();
    reject(error);
  }
}

template <class Res>
bool DemNode::slow_service(const char* what, Res& res, const std::function<void()>& body) {
  std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
  if (!busy.owns_lock()) {
    res.success = false;
    res.message = kBusy;
    return true;
  }
  const std::string error = guarded(what, body);
  if (!error.empty()) {
    res.success = false;
    res.message = error;
  }
  return true;
}

bool DemNode::on_reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  return slow_service("reset", res, [&] { reset_body(res); });
}

bool DemNode::on_save(loader_dem::SaveState::Request& req, loader_dem::SaveState::Response& res) {
  return slow_service("save_state", res, [&] { save_body(req, res); });
}

bool DemNode::on_load(loader_dem::LoadState::Request& req, loader_dem::LoadState::Response& res) {
  return slow_service("load_state", res, [&] { load_body(req, res); });
}

namespace {

template <class Res>
bool malformed(const std::string& why, Res& res) {
  res.success = false;
  res.message = "refused: a malformed request (" + why + ")";
  return true;
}

}  // namespace

bool DemNode::on_predict(ReceivedPredictRequest& req, loader_dem::Predict::Response& res) {
  if (!req.malformed.empty()) return malformed(req.malformed, res);
  return slow_service("predict", res, [&] { predict_body(req.req, res); });
}

bool DemNode::on_predict_batch(ReceivedPredictBatchRequest& req, loader_dem::PredictBatch::Response& res) {
  if (!req.malformed.empty()) return malformed(req.malformed, res);
  return slow_service("predict_batch", res, [&] { predict_batch_body(req.req, res); });
}

bool DemNode::on_get_state(loader_dem::GetState::Request&, loader_dem::GetState::Response& res) {
  // No success field: a failure fails the call (the client sees it), counted.
  return guarded("get_state", [&] { get_state_body(res); }).empty();
}

void DemNode::on_tf(const ros::MessageEvent<const ReceivedTf>& event, bool is_static) {
  guarded("tf", [&] {
    const ros::Time now = ros::Time::now();
    // tf2 keeps a frame's last authority with it: cut, as a publisher names
    // itself at any length.
    const std::string authority = conv::printable(event.getPublisherName(), 100);
    std::string why;
    uint32_t rejected = 0;
    {
      std::lock_guard<std::mutex> lock(tf_mutex_);
      // As tf2_ros::TransformListener: a clock gone back (a bag loop)
      // leaves samples from the future in the buffer.
      if (now < tf_last_update_) {
        ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: ROS time went back; tf buffer cleared");
        tf_buffer_.clear();
        tf_bounds_.clear_samples();
      }
      tf_last_update_ = now;
    }
    const ReceivedTf& in = *event.getConstMessage();
    if (in.truncated) {
      why = "a malformed message from " + authority + ": " + std::to_string(in.count) +
            " transforms announced, more than its bytes hold; ignored whole";
      {
        std::lock_guard<std::mutex> lock(tf_mutex_);
        rejected = ++tf_rejected_;
        last_tf_rejection_ = why;
      }
      ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: transform ignored (%u so far): %s", rejected, why.c_str());
      return;
    }
    for (const geometry_msgs::TransformStamped& t : in.msg.transforms) {
      bool future = false;
      std::string problem = conv::tf_input_problem(t, is_static, now, params_.tf_max_future,
                                                   tf_buffer_.getCacheLength().toSec(), &future);
      if (future) {
        ++tf_future_;
        tf_future_ahead_ = conv::seconds_between(now, t.header.stamp);
      }
      const int64_t stamp = conv::nanoseconds(t.header.stamp);
      // Per transform: the bounds' view of the buffer and the buffer change
      // together (/tf and /tf_static run on different threads), and a long
      // message holds the lock only a transform at a time.
      std::lock_guard<std::mutex> lock(tf_mutex_);
      if (problem.empty()) {
        const TfBounds::Verdict v = tf_bounds_.check(t.header.frame_id, t.child_frame_id, stamp, is_static, &problem);
        if (v == TfBounds::Verdict::kTooFast) {
          // A publisher faster than tf_max_rate: thinned, counted, not warned about.
          ++tf_thinned_;
          continue;
        }
        if (v == TfBounds::Verdict::kTooManyFrames) ++tf_frames_refused_;
      }
      if (problem.empty()) {
        try {
          // false: old or repeated data, which tf2 logs itself; counted only
          const bool stored = tf_buffer_.setTransform(t, authority, is_static);
          tf_bounds_.note(t.header.frame_id, t.child_frame_id, stamp, is_static, stored);
          if (!stored) ++tf_rejected_;
          continue;
        } catch (const std::exception& e) {
          problem = std::string("tf2: ") + e.what();
        }
      }
      why = "'" + conv::printable(t.header.frame_id, 100) + "' -> '" + conv::printable(t.child_frame_id, 100) +
            "' from " + authority + ": " + conv::printable(problem, 300);
      rejected = ++tf_rejected_;
      last_tf_rejection_ = why;
    }
    if (!why.empty())
      ROS_WARN_THROTTLE(params_.warn_period, "loader_dem: transform ignored (%u so far): %s", rejected, why.c_str());
  });
}

void DemNode::on_markers(const ros::WallTimerEvent&) {
  guarded("markers", [&] { markers_body(); });
}

void DemNode::on_diagnostics(const ros::WallTimerEvent&) {
  guarded("diagnostics", [&] { diagnostics_body(); });
}

void DemNode::trajectory_body(const ros::MessageEvent<const ReceivedTrajectory>& event) {
  const ReceivedTrajectory& in = *event.getConstMessage();
  const loader_dem::BucketTrajectory& msg = in.msg;
  // The length first, from the count alone: an oversized message is rejected
  // without any per-waypoint work or copy (its waypoints were never
  // deserialized).
  std::string early = check_size(in.waypoint_count, params_.limits);
  if (early.empty() && in.truncated)
    early = "malformed message: shorter than its header and " + std::to_string(in.waypoint_count) +
            " waypoints need";
  const auto lock = callback_lock();
  dropped_ += trajectory_seq_.observe(event.getPublisherName(), msg.header.seq);
  if (!early.empty()) return reject(early);
  if (!epoch_set_) return reject("the simulation clock has not started (no /clock yet?)");
  const std::string why = take_command(msg, epoch_, params_.pile_frame, params_.limits, &session_);
  if (!why.empty()) return reject(why);
  ++accepted_;
  ROS_DEBUG("loader_dem: accepted a trajectory of %zu waypoints", msg.waypoints.size());
}

void DemNode::reset_body(std_srvs::Trigger::Response& res) {
  try {
    // ~reset reads scene and scene_overrides again; the other parameters
    // stay as read at start.
    const NodeParams scene_params = read_params(pnh_, ParamScope::kScene);
    BuiltSession built = build(scene_params);  // slow (settles the pile): done before taking the lock
    const int n = built.session.state().size();
    Trajectory plan = built.scene_plan;
    {
      const auto lock = callback_lock();
      install(std::move(built));
    }
    scene_plan_pub_.publish(conv::msg_from_plan(plan, ros::Time(0), params_.pile_frame));
    res.success = true;
    res.message = "new pile of " + std::to_string(n) + " particles";
    ROS_INFO_THROTTLE(params_.warn_period, "loader_dem: reset: %s", res.message.c_str());
  } catch (const std::exception& e) {
    res.success = false;
    res.message = std::string("reset failed, simulation unchanged: ") + e.what();
    ROS_ERROR_THROTTLE(params_.warn_period, "loader_dem: %s", res.message.c_str());
  }
}

void DemNode::save_body(loader_dem::SaveState::Request& req, loader_dem::SaveState::Response& res) {
  res.success = false;
  std::string why;
  const std::string path = state_path(req.path, &why);
  if (path.empty()) {
    res.message = why;
    return;
  }
  Model model;
  State state;
  {
    const auto lock = callback_lock();
    model = session_.model();
    state = session_.state();
  }
  res.sim_time = state.time;
  res.state_hash = state.hash();
  try {
    // Its size first: the folder's budget counts the new file at that size.
    std::ostringstream bytes;
    write_checkpoint(bytes, model, state);
    const std::string over = check_state_budget(params_.state_dir, req.path, uint64_t(bytes.tellp()),
                                                std::size_t(params_.max_saved_states), params_.max_state_dir_bytes);
    if (!over.empty()) {
      res.message = "refused: checkpoint '" + conv::printable(req.path) + "' not saved: " + over;
      return;
    }
    save_checkpoint(path, model, state);  // AtomicFile: no links, no special files, all or nothing
  } catch (const std::exception& e) {
    res.message = "save failed: checkpoint '" + conv::printable(req.path) + "' in state_dir: " + e.what();
    return;
  }
  res.success = true;
  res.message = "saved " + std::to_string(state.size()) + " particles at t = " + conv::num(state.time) +
                " s as '" + conv::printable(req.path) + "' in state_dir";
}

void DemNode::load_body(loader_dem::LoadState::Request& req, loader_dem::LoadState::Response& res) {
  res.success = false;
  std::string why;
  const std::string path = state_path(req.path, &why);
  if (path.empty()) {
    res.message = "load failed, simulation unchanged: " + why;
    return;
  }
  Model model;
  {
    const auto lock = callback_lock();
    model = session_.model();
  }
  State state;
  try {
    state = load_checkpoint(path, model, params_.max_state_bytes);  // fully validated before anything changes
  } catch (const FileError&) {
    // Missing, unreadable, a link, a FIFO, too large: one answer for all, so
    // the service tells nobody what exists.
    res.message = "load failed, simulation unchanged: no readable checkpoint named '" + conv::printable(req.path) +
                  "' in state_dir";
    return;
  } catch (const std::exception& e) {
    res.message = "load failed, simulation unchanged: checkpoint '" + conv::printable(req.path) + "': " + e.what();
    return;
  }
  // Everything that can fail is computed before the swap: the epoch of the
  // loaded time on the current clock, and the stamps it leads to.
  const ros::Time now = ros::Time::now();
  conv::Epoch epoch;
  ros::Time stamp;
  if (!conv::epoch_at(now, state.time, &epoch) || !conv::checked_stamp(epoch, state.time, &stamp)) {
    res.message = "load failed, simulation unchanged: checkpoint '" + conv::printable(req.path) + "' time " + conv::num(state.time) +
                  " s cannot be mapped onto ROS time";
    return;
  }
  res.sim_time = state.time;
  res.state_hash = state.hash();
  {
    const auto lock = callback_lock();
    session_.set_state(std::move(state));
    tf_follower_.restart(session_.time(), session_.state().bucket);
    recoveries_seen_ = 0;
    lag_ = 0;
    restart_clock(now);
  }
  res.success = true;
  res.message = "loaded '" + conv::printable(req.path) + "' from state_dir";
}

void DemNode::get_state_body(loader_dem::GetState::Response& res) {
  const auto lock = callback_lock();
  const State& st = session_.state();
  res.sim_time = st.time;
  res.step = st.step;
  res.state_hash = st.hash();
  res.particles = uint32_t(st.size());
  res.sleeping_particles = uint32_t(session_.sleeping());
  res.ros_now = ros::Time::now();
  res.lag = epoch_set_ ? conv::seconds_since(epoch_, res.ros_now) - st.time : 0.0;
  res.real_time_factor = rtf_;
  res.accepted_commands = accepted_;
  res.rejected_commands = rejected_;
  res.last_rejection = last_rejection_;
  res.plan_end_time = session_.plan().end_time();
  res.diverged = session_.diverged();
  res.time_jumps_backward = time_jumps_backward_;
  res.time_jumps_forward = time_jumps_forward_;
  // The service never carries NaN; the metrics of a finite run are finite.
  conv::set_metrics(session_.metrics(), &res);
}

void DemNode::markers_body() {
  if (marker_pub_.getNumSubscribers() == 0) return;  // nobody looks: build nothing
  MarkerSnapshot snap;
  {
    const auto lock = callback_lock();
    if (!epoch_set_) return;
    ++markers_built_;
    snap = take_snapshot(session_.model(), session_.state(), conv::stamp_of(epoch_, session_.time()),
                         filtered_fx_, filtered_fz_);
  }
  MarkerStyle style;
  style.frame = params_.pile_frame;
  style.speed_max = params_.marker_speed_max;
  style.force_scale = params_.marker_force_scale;
  marker_pub_.publish(build_markers(snap, style));
}

void DemNode::diagnostics_body() {
  check_master();
  diagnostic_msgs::DiagnosticStatus st;
  st.name = names::kDiagnosticsName;
  st.hardware_id = params_.scene_path;
  double dt, dt_crit, overlap, lag, rtf, sim_time, dt_now;
  std::string guard_message;
  bool diverged;
  {
    const auto lock = callback_lock();
    const Model& m = session_.model();
    const State& s = session_.state();
    dt = m.dt;
    const double r_min = smallest_radius(s);
    dt_crit = std::isfinite(r_min) ? timestep_limits(m, r_min).critical : INFINITY;
    const GuardStatus g = session_.guard_status();
    guard_message = g.message;
    dt_now = g.dt;
    overlap = window_overlap_;
    window_overlap_ = 0;
    lag = lag_;
    rtf = rtf_;
    sim_time = s.time;
    diverged = session_.diverged();
    st.values.push_back(kv("sim_time_s", sim_time));
    st.values.push_back(kv("step", s.step));
    st.values.push_back(kv("state_hash", hex(s.hash())));
    st.values.push_back(kv("particles", s.size()));
    st.values.push_back(kv("sleeping_particles", session_.sleeping()));
    st.values.push_back(kv("removed_particles", s.removed));
    st.values.push_back(kv("guard_recoveries", g.recoveries));
    st.values.push_back(kv("guard_bucket_limited_steps", g.bucket_limited));
    st.values.push_back(kv("guard_message", g.message));
    st.values.push_back(kv("markers_built", markers_built_));
    st.values.push_back(kv("accepted_commands", accepted_));
    st.values.push_back(kv("rejected_commands", rejected_));
    st.values.push_back(kv("dropped_commands", dropped_));
    st.values.push_back(kv("last_rejection", last_rejection_));
    st.values.push_back(kv("tf_problems", tf_follower_.problems()));
    st.values.push_back(kv("time_jumps", time_jumps_backward_ + time_jumps_forward_));
    st.values.push_back(kv("time_jumps_backward", time_jumps_backward_));
    st.values.push_back(kv("time_jumps_forward", time_jumps_forward_));
    st.values.push_back(kv("last_time_jump_s", last_time_jump_));
    st.values.push_back(kv("predict_lookahead_ratio", last_lookahead_));
    st.values.push_back(kv("predict_batch_candidate_seconds_per_wall_second", last_batch_throughput_));
    st.values.push_back(kv("tf_future_stamps", tf_future_.load()));
    st.values.push_back(kv("tf_last_future_ahead_s", tf_future_ahead_.load()));
    {
      std::lock_guard<std::mutex> tf_lock(tf_mutex_);
      st.values.push_back(kv("tf_rejected", tf_rejected_));
      st.values.push_back(kv("last_tf_rejection", last_tf_rejection_));
      st.values.push_back(kv("tf_frames", tf_bounds_.frames()));
      st.values.push_back(kv("tf_frames_refused", tf_frames_refused_));
      st.values.push_back(kv("tf_thinned", tf_thinned_));
    }
    st.values.push_back(kv("plan_end_time_s", session_.plan().end_time()));
  }
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    st.values.push_back(kv("callback_errors", callback_errors_));
    st.values.push_back(kv("last_callback_error", last_callback_error_));
  }
  const bool master_ok = master_ok_, master_knows = master_knows_us_;
  st.values.push_back(
      kv("master", !master_ok ? "unreachable" : master_knows ? "reachable" : "does not know this node (restarted?)"));
  st.values.push_back(kv("master_losses", master_losses_.load()));
  const bool keeping_up = lag <= params_.max_lag;
  // Stable: dt within the guard's safe fraction of the critical step, overlaps
  // small, and the guard running at the configured dt (not recovering).
  const bool stable = !diverged && dt <= kSafeFraction * dt_crit && overlap < 0.2 && dt_now >= dt;
  st.values.insert(st.values.begin(),
                   {kv("real_time_factor", rtf), kv("lag_s", lag), kv("keeping_up", keeping_up ? "true" : "false"),
                    kv("dt_s", dt), kv("dt_in_use_s", dt_now), kv("dt_over_critical", dt / dt_crit),
                    kv("max_overlap_ratio", overlap), kv("stable", stable ? "true" : "false"),
                    kv("pose_source", params_.pose_source == PoseSource::kTf ? "tf" : "trajectory")});
  if (diverged) {
    st.level = diagnostic_msgs::DiagnosticStatus::ERROR;
    st.message = "stopped by the guard: " + guard_message;
  } else if (!stable) {
    st.level = diagnostic_msgs::DiagnosticStatus::WARN;
    st.message = "stability: " + (guard_message.empty() ? std::string("dt near critical or large overlaps")
                                                         : guard_message);
  } else if (!master_ok || !master_knows) {
    st.level = diagnostic_msgs::DiagnosticStatus::WARN;
    st.message = master_ok ? "the ROS master does not know this node (restarted?); restart the node"
                           : "the ROS master is unreachable";
  } else if (tf_future_ > 0 && params_.pose_source == PoseSource::kTf) {
    st.level = diagnostic_msgs::DiagnosticStatus::WARN;
    st.message = "tf stamped " + conv::num(tf_future_ahead_) + " s ahead of ROS time seen (" +
                 std::to_string(tf_future_.load()) + " times); tf buffer cleared";
  } else if (!keeping_up) {
    st.level = diagnostic_msgs::DiagnosticStatus::WARN;
    std::ostringstream o;
    o << "cannot keep up: " << lag << " s behind ROS time (real-time factor " << rtf << ")";
    st.message = o.str();
  } else {
    st.level = diagnostic_msgs::DiagnosticStatus::OK;
    st.message = "running in step with ROS time";
  }
  diagnostic_msgs::DiagnosticArray arr;
  arr.header.stamp = ros::Time::now();
  arr.status.push_back(st);
  diag_pub_.publish(arr);
}

}  // namespace loader_dem
