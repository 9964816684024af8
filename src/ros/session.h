// One live simulation as the ROS wrapper drives it: the prepared scene's
// model and state, the bucket plan, the force filter and the sampler, on top
// of the core's GuardedStepper (blow-up recovery, escaped discs, a bucket
// that never teleports). ROS-free, so the node, the predict service (on a
// copy) and bag_predict share exactly the same stepping code.
//
// A Session copies like a value: the copy gets the state, the plan, the
// filter and the sampler, and a fresh stepper (the core's scratch follows
// one state's history and is rebuilt for the copy). That copy is what
// predict runs on. Samples are taken at fixed sim times k / rate, so the live
// node, a copy and a bag replay sample at the same times, and keep doing so
// when the guard shrinks dt while recovering.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "loader_dem/guard.h"
#include "loader_dem/scene.h"
#include "loader_dem/step.h"
#include "plan.h"

namespace loader_dem {

struct SessionConfig {
  double sample_period = 0.01;  // sim time between force samples [s]
  double filter_cutoff = 10.0;  // low-pass cutoff f_c [Hz]; <= 0 disables the filter
};

// One force sample, in DEM terms and for the 2D slice.
struct Sample {
  double time = 0;          // sim time [s]
  int64_t step = 0;         // DEM steps taken [-]
  BucketPose pose;          // bucket tip pose [m], [rad]
  double penetration = 0;   // X [m]
  double x_over_l = 0;      // X / L [-]
  double fx = 0, fy = 0, torque = 0;     // force ON the bucket and its torque about the tip,
                                         //   mean over the interval [N], [N*m] (DEM axes, CCW)
  double ffx = 0, ffy = 0, ftorque = 0;  // the same, low-pass filtered [N], [N*m]
  int contacts = 0, bucket_contacts = 0;
  int awake = 0, particles = 0;
  double max_overlap_ratio = 0;  // largest overlap / radius over the interval [-]
  bool finite() const;
};

class Session {
 public:
  Session() = default;
  Session(const PreparedScene& prepared, const SessionConfig& config, const GuardParams& guard = {});
  Session(const Session& other);
  Session& operator=(const Session& other);
  Session(Session&&) = default;
  Session& operator=(Session&&) = default;

  const Model& model() const { return model_; }
  const State& state() const { return state_; }
  const Trajectory& plan() const { return plan_; }
  const SessionConfig& config() const { return config_; }
  double time() const { return state_.time; }
  int64_t steps() const { return state_.step; }
  double toe_x() const { return toe_x_; }
  // F_W / F_slice = W / t [-].
  double width_scale() const { return width_scale_; }
  double penetration(const BucketPose& p) const;
  double bottom_length() const { return bottom_length_; }
  int sleeping() const;
  // The guard stopped the run (repeated blow-ups); the state is the last good one.
  bool diverged() const;
  // Recoveries, removed discs, limited bucket steps, dt in use.
  GuardStatus guard_status() const;

  void set_plan(Trajectory plan) { plan_ = std::move(plan); }
  // Replaces the state (a loaded checkpoint). The plan holds the loaded
  // bucket pose, the filter and the interval mean restart.
  void set_state(State state);
  void set_sample_period(double period);

  // Steps until the sim time reaches `t_target` (to half a step), or
  // `wall_budget` seconds of wall time pass (checked every 64 steps; <= 0 =
  // no budget), or the guard stops the run. Appends the samples taken;
  // returns the steps taken. Samples come from steps the guard has validated
  // only (guard.h), and on return every step up to time() has been validated
  // and sampled: none from a pass the guard rolled back.
  int64_t advance(double t_target, double wall_budget, std::vector<Sample>* samples);

 private:
  void restart_sampler();
  void on_step(const StepRecord& s, std::vector<Sample>* samples);

  Model model_;
  GuardParams guard_params_;
  std::unique_ptr<GuardedStepper> stepper_;
  State state_;
  Trajectory plan_;
  SessionConfig config_;
  double toe_x_ = 0, bottom_length_ = 1, width_scale_ = 1;
  bool filter_started_ = false;
  double ffx_ = 0, ffy_ = 0, ftq_ = 0;
  double afx_ = 0, afy_ = 0, atq_ = 0, aover_ = 0;
  int64_t acc_ = 0;
  int64_t next_sample_ = 1;   // index k of the next sample time k * sample_period
  double last_time_ = 0;      // sim time of the previous step released [s]
  bool failed_copy_ = false;  // copied from a session whose guard had stopped
};

}  // namespace loader_dem
