#include "loader_dem/sampler.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace loader_dem {

bool Sample::finite() const {
  for (double v : {time, pose.x, pose.y, pose.angle, penetration, x_over_l, fx, fy, torque, ffx, ffy,
                   ftorque, max_overlap_ratio})
    if (!std::isfinite(v)) return false;
  return true;
}

void LowPass::add(double x, double y, double tq, double h) {
  if (!started) {
    fx = x; fy = y; torque = tq;
    started = true;
    return;
  }
  const double a = cutoff > 0 ? 1.0 - std::exp(-2.0 * M_PI * cutoff * h) : 1.0;
  fx += a * (x - fx);
  fy += a * (y - fy);
  torque += a * (tq - torque);
}

ForceSampler::ForceSampler(const SamplerConfig& config, double dt, double time) : config_(config), dt_(dt) {
  check_period(config.sample_period);
  restart(time);
}

void ForceSampler::check_period(double period) const {
  if (!(period >= dt_) || !std::isfinite(period)) throw std::invalid_argument("sample period below dt");
}

void ForceSampler::restart(double time) {
  filter_ = LowPass{config_.filter_cutoff};
  afx_ = afy_ = atq_ = aover_ = 0;
  acc_ = 0;
  next_sample_ = int64_t(std::floor(time / config_.sample_period + 1e-6)) + 1;
  last_time_ = time;
}

void ForceSampler::set_period(double period, double time) {
  check_period(period);
  config_.sample_period = period;
  afx_ = afy_ = atq_ = aover_ = 0;
  acc_ = 0;
  next_sample_ = int64_t(std::floor(time / period + 1e-6)) + 1;
}

bool ForceSampler::add(const StepRecord& s) {
  const StepReport& r = s.report;
  // The step just taken, from the sim times (smaller while recovering).
  const double h = s.time - last_time_;
  last_time_ = s.time;
  filter_.add(r.fx, r.fy, r.torque, h);
  afx_ += r.fx; afy_ += r.fy; atq_ += r.torque; ++acc_;
  aover_ = std::max(aover_, r.max_overlap_ratio);
  if (s.time < double(next_sample_) * config_.sample_period - 0.5 * dt_) return false;
  while (double(next_sample_) * config_.sample_period <= s.time + 0.5 * dt_) ++next_sample_;
  return true;
}

Sample ForceSampler::take(const StepRecord& s) {
  const StepReport& r = s.report;
  Sample out;
  out.time = s.time;
  out.step = s.step;
  out.pose = s.bucket;
  if (acc_ > 0) {
    out.fx = afx_ / acc_; out.fy = afy_ / acc_; out.torque = atq_ / acc_;
  }
  out.ffx = filter_.fx; out.ffy = filter_.fy; out.ftorque = filter_.torque;
  out.contacts = r.contacts;
  out.bucket_contacts = r.bucket_contacts;
  out.awake = r.awake;
  out.particles = s.particles;
  out.max_overlap_ratio = aover_;
  afx_ = afy_ = atq_ = aover_ = 0;
  acc_ = 0;
  return out;
}

}  // namespace loader_dem
