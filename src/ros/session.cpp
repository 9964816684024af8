#include "session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace loader_dem {

bool Sample::finite() const {
  for (double v : {time, pose.x, pose.y, pose.angle, penetration, x_over_l, fx, fy, torque, ffx, ffy,
                   ftorque, max_overlap_ratio})
    if (!std::isfinite(v)) return false;
  return true;
}

Session::Session(const PreparedScene& p, const SessionConfig& config, const GuardParams& guard)
    : model_(p.model), guard_params_(guard), stepper_(std::make_unique<GuardedStepper>(p.model, guard)),
      state_(p.state), config_(config), toe_x_(p.plan.toe_x) {
  bottom_length_ = model_.bucket.bottom_length();
  if (!(bottom_length_ > 0)) bottom_length_ = 1.0;
  width_scale_ = model_.bucket.width / model_.slice_thickness;
  if (!(config_.sample_period >= model_.dt)) throw std::invalid_argument("sample period below dt");
  plan_ = hold_plan(state_.time, state_.bucket);
  restart_sampler();
}

Session::Session(const Session& o)
    : model_(o.model_), guard_params_(o.guard_params_),
      stepper_(std::make_unique<GuardedStepper>(o.model_, o.guard_params_)), state_(o.state_),
      plan_(o.plan_), config_(o.config_), toe_x_(o.toe_x_), bottom_length_(o.bottom_length_),
      width_scale_(o.width_scale_), filter_started_(o.filter_started_), ffx_(o.ffx_), ffy_(o.ffy_),
      ftq_(o.ftq_), afx_(o.afx_), afy_(o.afy_), atq_(o.atq_), aover_(o.aover_), acc_(o.acc_),
      next_sample_(o.next_sample_), last_time_(o.last_time_), failed_copy_(o.diverged()) {}

Session& Session::operator=(const Session& o) {
  if (this != &o) {
    Session tmp(o);
    *this = std::move(tmp);
  }
  return *this;
}

double Session::penetration(const BucketPose& b) const {
  const double x = b.x - toe_x_;
  return x > 0 ? x : 0.0;
}

int Session::sleeping() const {
  return int(std::count(state_.asleep.begin(), state_.asleep.end(), uint8_t(1)));
}

bool Session::diverged() const { return failed_copy_ || (stepper_ && stepper_->status().failed); }

GuardStatus Session::guard_status() const { return stepper_ ? stepper_->status() : GuardStatus{}; }

void Session::restart_sampler() {
  filter_started_ = false;
  afx_ = afy_ = atq_ = aover_ = 0;
  acc_ = 0;
  next_sample_ = int64_t(std::floor(state_.time / config_.sample_period + 1e-6)) + 1;
  last_time_ = state_.time;
}

void Session::set_state(State state) {
  state_ = std::move(state);
  stepper_ = std::make_unique<GuardedStepper>(model_, guard_params_);
  failed_copy_ = false;
  plan_ = hold_plan(state_.time, state_.bucket);
  restart_sampler();
}

void Session::set_sample_period(double period) {
  if (!(period >= model_.dt)) throw std::invalid_argument("sample period below dt");
  config_.sample_period = period;
  afx_ = afy_ = atq_ = aover_ = 0;
  acc_ = 0;
  next_sample_ = int64_t(std::floor(state_.time / period + 1e-6)) + 1;
}

void Session::on_step(const StepRecord& s, std::vector<Sample>* samples) {
  const StepReport& r = s.report;
  const double h = s.time - last_time_;  // the step just taken (smaller while recovering)
  last_time_ = s.time;
  if (!filter_started_) {
    ffx_ = r.fx; ffy_ = r.fy; ftq_ = r.torque;
    filter_started_ = true;
  } else {
    // First-order low-pass y' = 2 pi f_c (x - y), exact for an input held
    // over the step: y += (1 - exp(-2 pi f_c h)) (x - y).
    const double a = config_.filter_cutoff > 0 ? 1.0 - std::exp(-2.0 * M_PI * config_.filter_cutoff * h) : 1.0;
    ffx_ += a * (r.fx - ffx_);
    ffy_ += a * (r.fy - ffy_);
    ftq_ += a * (r.torque - ftq_);
  }
  afx_ += r.fx; afy_ += r.fy; atq_ += r.torque; ++acc_;
  aover_ = std::max(aover_, r.max_overlap_ratio);
  if (s.time < double(next_sample_) * config_.sample_period - 0.5 * model_.dt) return;
  while (double(next_sample_) * config_.sample_period <= s.time + 0.5 * model_.dt) ++next_sample_;
  Sample out;
  out.time = s.time;
  out.step = s.step;
  out.pose = s.bucket;
  out.penetration = penetration(s.bucket);
  out.x_over_l = out.penetration / bottom_length_;
  out.fx = afx_ / acc_; out.fy = afy_ / acc_; out.torque = atq_ / acc_;
  out.ffx = ffx_; out.ffy = ffy_; out.ftorque = ftq_;
  out.contacts = r.contacts;
  out.bucket_contacts = r.bucket_contacts;
  out.awake = r.awake;
  out.particles = s.particles;
  out.max_overlap_ratio = aover_;
  afx_ = afy_ = atq_ = aover_ = 0;
  acc_ = 0;
  if (samples && out.finite()) samples->push_back(out);
}

int64_t Session::advance(double t_target, double budget, std::vector<Sample>* samples) {
  using clock = std::chrono::steady_clock;
  if (!stepper_ || diverged()) return 0;
  const auto t0 = clock::now();
  const int64_t before = state_.step;
  const double dt = model_.dt;
  auto pose_at = [this](double t) { return plan_.pose_at(t); };
  auto seen = [this, samples](const StepRecord& r) { on_step(r, samples); };
  // The chunks keep the steps after their last scheduled check pending (a
  // check per chunk would cost an O(N) energy sum and state copy every 64
  // steps); the final call checks once, so the samples, the state handed out
  // (markers, checkpoints, a predict copy) and the next call start from a
  // validated step.
  while (state_.time + 0.5 * dt < t_target) {
    const double chunk_end = std::min(t_target, state_.time + 64.5 * dt);
    if (!stepper_->advance(state_, chunk_end, pose_at, seen, Release::kAtChecks)) break;
    if (budget > 0 && std::chrono::duration<double>(clock::now() - t0).count() > budget) break;
  }
  if (!diverged()) stepper_->advance(state_, state_.time, pose_at, seen, Release::kValidated);
  return state_.step - before;
}

}  // namespace loader_dem
