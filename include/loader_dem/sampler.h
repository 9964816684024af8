// The force sampler: the bucket force as interval means at fixed sim times
// k * period, and a first-order low-pass filter of it. The one sampler of
// the package: dem_run's forces.csv, the node's topics, ~predict and
// bag_predict all take their samples from it, so they agree to the bit.
//
// It is fed the steps the guard has released (guard.h), in order. The
// sample times are sim times, so they hold while the guard shrinks dt: a
// step ending within half a (model) step of k * period takes sample k.
#pragma once

#include <cstdint>

#include "loader_dem/guard.h"
#include "loader_dem/trajectory.h"

namespace loader_dem {

struct SamplerConfig {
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
  int contacts = 0, bucket_contacts = 0;  // at the sample's step [-]
  int awake = 0, particles = 0;           // at the sample's step [-]
  double max_overlap_ratio = 0;  // largest overlap / radius over the interval [-]
  bool finite() const;
};

// First-order low-pass y' = 2 pi f_c (x - y), exact for an input held over
// each step: y += (1 - exp(-2 pi f_c h)) (x - y). Starts at its first input.
struct LowPass {
  double cutoff = 0;  // f_c [Hz]; <= 0 passes the input through
  bool started = false;
  double fx = 0, fy = 0, torque = 0;  // output [N], [N*m]
  // Feeds an input held over the last h seconds.
  void add(double x, double y, double tq, double h);
};

class ForceSampler {
 public:
  ForceSampler() = default;
  // Samples every config.sample_period from sim time `time` on; dt is the
  // model's step [s], the tolerance of a sample time. Throws
  // std::invalid_argument when the period is below dt or not finite.
  ForceSampler(const SamplerConfig& config, double dt, double time);

  const SamplerConfig& config() const { return config_; }
  // Starts again at sim time `time`: the interval mean and the filter.
  void restart(double time);
  // A new period from sim time `time` on; the filter keeps its state, the
  // interval mean starts again. Throws like the constructor.
  void set_period(double period, double time);

  // Adds a released step; true when a sample time falls at it. Then take()
  // gives the sample (a caller may take one at any step, e.g. a run's end).
  bool add(const StepRecord& s);
  // The interval's means and the filter at the step last added, and starts
  // the next interval. Leaves penetration and x_over_l zero (the scoop's, not
  // the force's).
  Sample take(const StepRecord& s);
  // Steps in the interval so far [-].
  int64_t interval_steps() const { return acc_; }

 private:
  void check_period(double period) const;

  SamplerConfig config_;
  double dt_ = 0;
  LowPass filter_;
  double afx_ = 0, afy_ = 0, atq_ = 0, aover_ = 0;
  int64_t acc_ = 0;
  int64_t next_sample_ = 1;  // index k of the next sample time k * sample_period
  double last_time_ = 0;     // sim time of the previous step added [s]
};

}  // namespace loader_dem
