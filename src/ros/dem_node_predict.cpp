// The prediction services of DemNode (dem_node.h): ~predict and
// ~predict_batch. Each copies the live session under the lock, once, and
// steps the copies unlocked, on a thread niced below the live simulation.
#include "dem_node.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <exception>
#include <map>
#include <sstream>
#include <thread>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "conversions.h"
#include "intake.h"
#include "loader_dem/predict.h"

namespace loader_dem {

namespace {

// Empty when a response of `samples` samples is within `max`; else why not.
std::string response_size_check(double samples, double max) {
  if (samples <= max) return {};
  return "the response would hold " + conv::num(samples) + " samples, more than limits/max_response_samples (" +
         conv::num(max) + "); ask for a lower sample_rate or less time";
}

// Runs f() on a thread of its own, `nice` steps of Linux niceness below
// the caller (threads f starts inherit it), and waits for it; f's
// exception is rethrown here. A thread of its own, because an unprivileged
// thread cannot lower its niceness again, and the spinner thread must not
// stay below the live simulation. If the niceness cannot be changed, f
// runs at the node's priority.
template <class F>
void run_niced(int nice, F&& f) {
  std::exception_ptr error;
  std::thread t([&] {
    if (nice > 0) {
      const auto tid = id_t(::syscall(SYS_gettid));
      errno = 0;
      const int now = ::getpriority(PRIO_PROCESS, tid);
      if (errno == 0) ::setpriority(PRIO_PROCESS, tid, std::min(19, now + nice));
    }
    try {
      f();
    } catch (...) {
      error = std::current_exception();
    }
  });
  t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

std::string DemNode::fork_live(Session* copy, conv::Epoch* epoch) {
  {
    const auto lock = callback_lock();
    if (!epoch_set_) return "the simulation clock has not started";
    *copy = session_;  // the live session is never stepped by a prediction
    *epoch = epoch_;
  }
  if (copy->diverged()) return "the live simulation was stopped by the guard; call ~reset or ~load_state";
  return "";
}

void DemNode::predict_body(loader_dem::Predict::Request& req, loader_dem::Predict::Response& res) {
  res.success = false;
  const std::string too_long = check_size(req.trajectory.waypoints.size(), params_.limits);
  if (!too_long.empty()) {  // before copying the session or any waypoint
    res.message = "rejected: " + too_long;
    return;
  }
  Session copy;
  conv::Epoch epoch;
  res.message = fork_live(&copy, &epoch);
  if (!res.message.empty()) return;
  const std::string why = take_command(req.trajectory, epoch, params_.pile_frame, params_.limits, &copy);
  if (!why.empty()) {
    res.message = "rejected: " + why;
    return;
  }
  if (!std::isfinite(req.extra_time) || req.extra_time < 0 || !std::isfinite(req.sample_rate) ||
      req.sample_rate < 0) {
    res.message = "extra_time and sample_rate must be finite and >= 0";
    return;
  }
  const double dt = copy.model().dt;
  const double end = copy.plan().end_time() + req.extra_time;
  if (end - copy.time() > params_.max_predict_time) {
    res.message = "prediction of " + conv::num(end - copy.time()) +
                  " s is longer than limits/max_predict_time";
    return;
  }
  if ((end - copy.time()) / dt > PredictOptions{}.max_total_steps) {
    res.message = "prediction of " + conv::num(end - copy.time()) + " s takes more than " +
                  conv::num(PredictOptions{}.max_total_steps) + " steps of dt " + conv::num(dt) + " s";
    return;
  }
  double period = 0;
  try {
    period = sample_period(req.sample_rate > 0 ? req.sample_rate : params_.force_rate, dt, "sample_rate");
    copy.set_sample_period(period);
  } catch (const std::exception& e) {
    res.message = e.what();
    return;
  }
  res.message = response_size_check((end - copy.time()) / period, params_.max_response_samples);
  if (!res.message.empty()) return;
  res.start_time = copy.time();
  res.start_hash = copy.state().hash();
  std::vector<Sample> samples;
  const ros::WallTime w0 = ros::WallTime::now();
  run_niced(params_.predict_nice, [&] { copy.advance(end, 0.0, &samples); });
  res.wall_seconds = (ros::WallTime::now() - w0).toSec();
  if (copy.diverged()) {
    res.message = "the prediction was stopped by the guard: " + copy.guard_status().message;
    return;
  }
  for (const Sample& s : samples) conv::append_profile(s, copy.width_scale(), &res);
  res.predicted_seconds = copy.time() - res.start_time;
  res.lookahead_ratio = res.wall_seconds > 0 ? res.predicted_seconds / res.wall_seconds : 0.0;
  res.success = true;
  std::ostringstream o;
  o << "predicted " << res.predicted_seconds << " s in " << res.wall_seconds << " s wall ("
    << res.lookahead_ratio << " s ahead per wall second), " << samples.size() << " samples";
  res.message = o.str();
  {
    const auto lock = callback_lock();
    last_lookahead_ = res.lookahead_ratio;
  }
  ROS_INFO_THROTTLE(params_.warn_period, "loader_dem: %s", res.message.c_str());
}

void DemNode::predict_batch_body(loader_dem::PredictBatch::Request& req, loader_dem::PredictBatch::Response& res) {
  res.success = false;
  const std::size_t k = req.trajectories.size();
  // What can be refused from the request's shape alone, before the session
  // or any waypoint is copied.
  if (k == 0) {
    res.message = "refused: no trajectories";
    return;
  }
  if (k > std::size_t(params_.max_batch_candidates)) {
    res.message = "refused: " + std::to_string(k) + " candidates, more than limits/max_batch_candidates (" +
                  std::to_string(params_.max_batch_candidates) + ")";
    return;
  }
  if (!req.ids.empty() && req.ids.size() != k) {
    res.message = "refused: " + std::to_string(req.ids.size()) + " ids for " + std::to_string(k) +
                  " trajectories (give one per trajectory, or none)";
    return;
  }
  if (!std::isfinite(req.extra_time) || req.extra_time < 0 || !std::isfinite(req.sample_rate) ||
      req.sample_rate < 0) {
    res.message = "refused: extra_time and sample_rate must be finite and >= 0";
    return;
  }
  if (!(req.share_tolerance >= 0 && req.share_tolerance <= kMaxShareTolerance)) {
    res.message = "refused: share_tolerance must be finite, >= 0 and at most " + conv::num(kMaxShareTolerance) +
                  " (m, rad)";
    return;
  }
  std::vector<std::string> ids(k);
  std::map<std::string, std::size_t> seen;
  for (std::size_t i = 0; i < k; ++i) {
    ids[i] = req.ids.empty() ? std::to_string(i) : conv::printable(req.ids[i], 100);
    const auto taken = seen.emplace(ids[i], i);
    if (!taken.second) {
      res.message = "refused: ids " + std::to_string(taken.first->second) + " and " + std::to_string(i) +
                    " are both '" + ids[i] + "'";
      return;
    }
  }
  Session start;  // the fork every candidate starts from
  conv::Epoch epoch;
  res.message = fork_live(&start, &epoch);
  if (!res.message.empty()) return;
  PredictOptions options;
  try {
    options.sample_period =
        sample_period(req.sample_rate > 0 ? req.sample_rate : params_.force_rate, start.model().dt, "sample_rate");
  } catch (const std::exception& e) {
    res.message = std::string("refused: ") + e.what();
    return;
  }
  options.extra_time = req.extra_time;
  options.share_tolerance = req.share_tolerance;
  options.threads = params_.predict_threads;
  options.limits = params_.limits;
  options.max_total_seconds = params_.max_batch_seconds;

  // Each candidate through the bucket_trajectory intake; the rejected ones
  // keep their index and reason, the others run.
  std::vector<Candidate> run;
  std::vector<std::size_t> index_of;  // run[j] is request index index_of[j]
  std::vector<std::string> rejected(k);
  double total = 0;
  for (std::size_t i = 0; i < k; ++i) {
    Candidate c;
    c.id = ids[i];
    double plan_end = 0;
    std::string why =
        check_candidate(req.trajectories[i], epoch, params_.pile_frame, params_.limits, start, &c.command, &plan_end);
    const double seconds = plan_end + req.extra_time - start.time();
    if (why.empty() && !(seconds <= params_.max_predict_time))
      why = "prediction of " + conv::num(seconds) + " s is longer than limits/max_predict_time (" +
            conv::num(params_.max_predict_time) + " s)";
    if (!why.empty()) {
      rejected[i] = "candidate " + std::to_string(i) + " ('" + ids[i] + "') rejected: " + why;
      continue;
    }
    total += std::max(0.0, seconds);
    run.push_back(std::move(c));
    index_of.push_back(i);
  }
  if (total > params_.max_batch_seconds) {
    res.message = "refused: the candidates would simulate " + conv::num(total) +
                  " s together, more than limits/max_batch_seconds (" + conv::num(params_.max_batch_seconds) +
                  " s); send fewer or shorter ones";
    return;
  }
  res.message = response_size_check(total / options.sample_period, params_.max_response_samples);
  if (!res.message.empty()) {
    res.message = "refused: " + res.message;
    return;
  }
  res.start_time = start.time();
  res.start_hash = start.state().hash();
  BatchResult batch;
  if (!run.empty()) run_niced(params_.predict_nice, [&] { batch = predict_batch(start, run, options); });
  if (!batch.error.empty()) {
    res.message = "refused: " + batch.error;
    return;
  }
  res.candidates.resize(k);
  for (std::size_t i = 0; i < k; ++i) {
    if (!rejected[i].empty()) res.candidates[i] = conv::rejected_candidate(ids[i], rejected[i]);
  }
  const double scale = start.width_scale();
  std::size_t ran = 0;
  for (std::size_t j = 0; j < batch.candidates.size() && j < index_of.size(); ++j) {
    const CandidateResult& r = batch.candidates[j];
    const std::size_t i = index_of[j];
    if (!r.error.empty()) {
      // The core refused it (its own validation, nothing ran) or it failed:
      // rejected by its index in the request, not in the subset that ran.
      std::string why = r.error;
      const std::string core_prefix = "candidate " + std::to_string(j) + " (" + r.id + "): ";
      if (why.compare(0, core_prefix.size(), core_prefix) == 0) why.erase(0, core_prefix.size());
      res.candidates[i] =
          conv::rejected_candidate(ids[i], "candidate " + std::to_string(i) + " ('" + ids[i] + "') rejected: " + why);
      continue;
    }
    res.candidates[i] = conv::candidate_msg(r, scale);
    ++ran;
  }
  auto finite_or_zero = [](double v) { return std::isfinite(v) ? v : 0.0; };
  res.predicted_seconds = finite_or_zero(batch.sim_seconds_total);
  res.wall_seconds = finite_or_zero(batch.wall_seconds);
  res.candidate_seconds_per_wall_second = finite_or_zero(batch.candidate_seconds_per_wall_second);
  res.cpu_seconds = finite_or_zero(batch.cpu_seconds);
  res.threads = uint32_t(std::max(0, batch.threads));
  res.success = true;
  std::ostringstream o;
  o << "predicted " << ran << " of " << k << " candidates (" << res.predicted_seconds << " s) in "
    << res.wall_seconds << " s wall on " << res.threads << (res.threads == 1 ? " thread (" : " threads (")
    << res.candidate_seconds_per_wall_second << " candidate seconds per wall second)";
  if (ran < k) o << "; " << (k - ran) << " rejected";
  res.message = o.str();
  {
    const auto lock = callback_lock();
    last_batch_throughput_ = res.candidate_seconds_per_wall_second;
  }
  ROS_INFO_THROTTLE(params_.warn_period, "loader_dem: predict_batch: %s", res.message.c_str());
}

}  // namespace loader_dem
