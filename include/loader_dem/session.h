// One live simulation: the prepared scene's model and state, the bucket
// plan and the force sampler (sampler.h), on top of GuardedStepper
// (blow-up recovery, escaped discs, a bucket that never teleports). The
// ROS node, its predict service (on a copy), bag_predict and a C++
// controller without ROS share exactly this stepping code.
//
// A Session copies like a value: the copy gets the state, the plan and the
// sampler, and a fresh stepper (the core's scratch follows one state's
// history and is rebuilt for the copy). That copy is what predict runs on.
// Samples are taken at fixed sim times k * period, so the live node, a copy
// and a bag replay sample at the same times, and keep doing so when the
// guard shrinks dt while recovering.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "loader_dem/command.h"
#include "loader_dem/guard.h"
#include "loader_dem/metrics.h"
#include "loader_dem/sampler.h"
#include "loader_dem/scene.h"

namespace loader_dem {

using SessionConfig = SamplerConfig;

class Session {
 public:
  Session() = default;
  // Throws std::invalid_argument when config.sample_period is below the
  // model's dt, or when the model cannot be stepped (model_problem, model.h).
  Session(const PreparedScene& prepared, const SessionConfig& config, const GuardParams& guard = {});
  Session(const Session& other);
  Session& operator=(const Session& other);
  Session(Session&&) = default;
  Session& operator=(Session&&) = default;
  // An exact copy: the stepper too (its lists and buffers, the guard's
  // checkpoint, check schedule and pending steps), so stepping the clone
  // gives bit for bit what stepping this one would. A plain copy rebuilds
  // the stepper, which may wake discs or check the guard at other steps
  // than this session would; predict_batch clones at a shared prefix's end.
  Session clone() const;

  const Model& model() const { return model_; }
  const State& state() const { return state_; }
  const Trajectory& plan() const { return plan_; }
  const SessionConfig& config() const { return sampler_.config(); }
  double time() const { return state_.time; }
  int64_t steps() const { return state_.step; }
  double toe_x() const { return toe_x_; }
  // F_W / F_slice = W / t [-].
  double width_scale() const { return loader_dem::width_scale(model_); }
  // Horizontal penetration X [m] of the tip past the toe.
  double penetration(const BucketPose& p) const { return loader_dem::penetration(toe_x_, p); }
  double bottom_length() const { return bottom_length_; }
  int sleeping() const;
  // The guard stopped the run (repeated blow-ups); the state is the last good one.
  bool diverged() const;
  // Recoveries, removed discs, limited bucket steps, dt in use.
  GuardStatus guard_status() const;

  void set_plan(Trajectory plan) { plan_ = std::move(plan); }
  // The one command intake: merges `cmd` into the plan at the session's
  // time (merge_command, command.h) and sets it. Returns an empty string
  // when accepted, else the reason, and the plan is then untouched.
  std::string command(const BucketCommand& cmd, const CommandLimits& limits);
  // Replaces the state (a loaded checkpoint). The plan holds the loaded
  // bucket pose, the filter and the interval mean restart.
  void set_state(State state);
  // Throws std::invalid_argument when below the model's dt.
  void set_sample_period(double period);

  // The run's scoop metrics (metrics.h, width-scaled) since the session was
  // built, set_state or reset_metrics, with the payload of the current state.
  // A copy carries them on; predict_batch resets them at its fork.
  ScoopMetrics metrics() const { return metrics_.metrics(model_, state_); }
  void reset_metrics() { metrics_.reset(model_, state_); }

  // Steps until the sim time reaches `t_target` (to half a step), or
  // `wall_budget` seconds of wall time pass (checked every 64 steps; <= 0 =
  // no budget), or the guard stops the run. Appends the samples taken;
  // returns the steps taken. Samples come from steps the guard has validated
  // only (guard.h), and on return every step up to time() has been validated
  // and sampled: none from a pass the guard rolled back. With
  // Release::kAtChecks the steps after the guard's last scheduled check stay
  // pending instead (their samples come with a later call): the run is then
  // stepped, checked and sampled as if it had never stopped here.
  int64_t advance(double t_target, double wall_budget, std::vector<Sample>* samples,
                  Release release = Release::kValidated);

 private:
  void on_step(const StepRecord& s, std::vector<Sample>* samples);

  Model model_;
  GuardParams guard_params_;
  std::unique_ptr<GuardedStepper> stepper_;
  State state_;
  Trajectory plan_;
  ForceSampler sampler_;
  MetricsTracker metrics_;
  double toe_x_ = 0, bottom_length_ = 1;
  bool failed_copy_ = false;  // copied from a session whose guard had stopped
};

}  // namespace loader_dem
