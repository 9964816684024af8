#include "loader_dem/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace loader_dem {

namespace {

// The model, refused before anything is built from it.
const Model& checked(const Model& m) {
  const std::string why = model_problem(m);
  if (!why.empty()) throw std::invalid_argument(why);
  return m;
}

}  // namespace

Session::Session(const PreparedScene& p, const SessionConfig& config, const GuardParams& guard)
    : model_(checked(p.model)), guard_params_(guard), stepper_(std::make_unique<GuardedStepper>(p.model, guard)),
      state_(p.state), sampler_(config, p.model.dt, p.state.time), toe_x_(p.plan.toe_x) {
  bottom_length_ = model_.bucket.bottom_length();
  if (!(bottom_length_ > 0)) bottom_length_ = 1.0;
  plan_ = hold_plan(state_.time, state_.bucket);
  metrics_.reset(model_, state_);
}

Session::Session(const Session& o)
    : model_(o.model_), guard_params_(o.guard_params_),
      stepper_(std::make_unique<GuardedStepper>(o.model_, o.guard_params_)), state_(o.state_),
      plan_(o.plan_), sampler_(o.sampler_), metrics_(o.metrics_), toe_x_(o.toe_x_), bottom_length_(o.bottom_length_),
      failed_copy_(o.diverged()) {}

Session Session::clone() const {
  Session c(*this);
  if (stepper_) c.stepper_ = std::make_unique<GuardedStepper>(*stepper_);
  c.failed_copy_ = failed_copy_;
  return c;
}

Session& Session::operator=(const Session& o) {
  if (this != &o) {
    Session tmp(o);
    *this = std::move(tmp);
  }
  return *this;
}

int Session::sleeping() const {
  return int(std::count(state_.asleep.begin(), state_.asleep.end(), uint8_t(1)));
}

bool Session::diverged() const { return failed_copy_ || (stepper_ && stepper_->status().failed); }

GuardStatus Session::guard_status() const { return stepper_ ? stepper_->status() : GuardStatus{}; }

std::string Session::command(const BucketCommand& cmd, const CommandLimits& limits) {
  Trajectory merged;
  std::string why = merge_command(plan_, state_.time, cmd, limits, &merged);
  if (why.empty()) plan_ = std::move(merged);
  return why;
}

void Session::set_state(State state) {
  state_ = std::move(state);
  stepper_ = std::make_unique<GuardedStepper>(model_, guard_params_);
  failed_copy_ = false;
  plan_ = hold_plan(state_.time, state_.bucket);
  sampler_.restart(state_.time);
  metrics_.reset(model_, state_);
}

void Session::set_sample_period(double period) { sampler_.set_period(period, state_.time); }

void Session::on_step(const StepRecord& s, std::vector<Sample>* samples) {
  metrics_.release(s.time);
  metrics_.add_step(s);
  if (!sampler_.add(s)) return;
  Sample out = sampler_.take(s);
  out.penetration = penetration(s.bucket);
  out.x_over_l = out.penetration / bottom_length_;
  if (!out.finite()) return;
  metrics_.add_sample(out, width_scale());
  if (samples) samples->push_back(out);
}

int64_t Session::advance(double t_target, double budget, std::vector<Sample>* samples, Release release) {
  using clock = std::chrono::steady_clock;
  if (!stepper_ || diverged()) return 0;
  const auto t0 = clock::now();
  const int64_t before = state_.step;
  const double dt = model_.dt;
  auto pose_at = [this](double t) { return plan_.pose_at(t); };
  auto seen = [this, samples](const StepRecord& r) { on_step(r, samples); };
  auto stage = [this](const State& st, const StepRecord&) {
    metrics_.stage(model_, st, sampler_.config().sample_period);
  };
  auto discard = [this](double t) { metrics_.discard_after(t); };
  // The chunks keep the steps after their last scheduled check pending (a
  // check per chunk would cost an O(N) energy sum and state copy every 64
  // steps); the final call checks once, so the samples, the state handed out
  // (markers, checkpoints, a predict copy) and the next call start from a
  // validated step.
  while (state_.time + 0.5 * dt < t_target) {
    const double chunk_end = std::min(t_target, state_.time + 64.5 * dt);
    if (!stepper_->advance(state_, chunk_end, pose_at, seen, stage, discard, Release::kAtChecks)) break;
    if (budget > 0 && std::chrono::duration<double>(clock::now() - t0).count() > budget) break;
  }
  if (release == Release::kValidated && !diverged())
    stepper_->advance(state_, state_.time, pose_at, seen, stage, discard, Release::kValidated);
  return state_.step - before;
}

}  // namespace loader_dem
