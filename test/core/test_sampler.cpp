// The force sampler (include/loader_dem/sampler.h): interval means, sample
// times k * period while dt changes, the low-pass filter's step response,
// and copies. Fed synthetic step records: no simulation.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "loader_dem/sampler.h"

namespace loader_dem {
namespace {

StepRecord record(double t, int64_t step, double fx, double fy = 0, double tq = 0) {
  StepRecord r;
  r.time = t;
  r.step = step;
  r.report.fx = fx;
  r.report.fy = fy;
  r.report.torque = tq;
  return r;
}

TEST(Sampler, IntervalMeansAreTheMeanOfTheStepForces) {
  const double dt = 1e-5;
  ForceSampler s(SamplerConfig{1e-3, 0.0}, dt, 0.0);
  std::vector<Sample> out;
  std::vector<double> expect;
  double sum = 0;
  int n = 0;
  for (int k = 1; k <= 1000; ++k) {
    const double fx = std::sin(0.01 * k) + 0.1 * k;
    const StepRecord r = record(k * dt, k, fx, 2 * fx, -fx);
    sum += fx;
    ++n;
    if (s.add(r)) {
      out.push_back(s.take(r));
      expect.push_back(sum / n);
      sum = 0;
      n = 0;
    }
  }
  ASSERT_EQ(out.size(), 10u);
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(out[k].step, int64_t(100 * (k + 1)));
    // The same sum in the same order: equal to rounding of one division.
    EXPECT_NEAR(out[k].fx, expect[k], 1e-12 * std::abs(expect[k]));
    EXPECT_NEAR(out[k].fy, 2 * expect[k], 1e-12 * std::abs(expect[k]));
    EXPECT_NEAR(out[k].torque, -expect[k], 1e-12 * std::abs(expect[k]));
  }
}

TEST(Sampler, SamplesAtMultiplesOfThePeriodWhileTheGuardShrinksDt) {
  // A guard recovering at dt / 4 for a while, then back at dt: one sample
  // per period, each within half a model step of k * period.
  const double dt = 1e-5, period = 1e-3;
  ForceSampler s(SamplerConfig{period, 0.0}, dt, 0.0);
  std::vector<double> times;
  double t = 0;
  int64_t step = 0;
  while (t < 0.01 - 0.5 * dt) {
    const double h = (t > 0.0023 && t < 0.0061) ? 0.25 * dt : dt;
    t += h;
    const StepRecord r = record(t, ++step, 1.0);
    if (s.add(r)) times.push_back(s.take(r).time);
  }
  ASSERT_EQ(times.size(), 10u);
  for (std::size_t k = 0; k < times.size(); ++k) EXPECT_NEAR(times[k], period * double(k + 1), 0.5 * dt);
}

TEST(Sampler, FilterStepResponseIsFirstOrder) {
  // A unit step at t = 0: the filtered force follows 1 - exp(-2 pi f_c t)
  // exactly for a held input; the tolerance covers rounding over the steps.
  const double dt = 1e-5, fc = 5.0;
  ForceSampler s(SamplerConfig{1e-2, fc}, dt, 0.0);
  s.add(record(0.0, 0, 0.0));  // the filter starts at its first input
  std::vector<Sample> out;
  for (int k = 1; k <= 20000; ++k) {
    const StepRecord r = record(k * dt, k, 1.0);
    if (s.add(r)) out.push_back(s.take(r));
  }
  ASSERT_EQ(out.size(), 20u);
  for (const Sample& x : out)
    EXPECT_NEAR(x.ffx, 1.0 - std::exp(-2.0 * M_PI * fc * x.time), 1e-9) << "t = " << x.time;
  // The interval means are not filtered: the first holds the zero at t = 0.
  EXPECT_NEAR(out[0].fx, 1000.0 / 1001.0, 1e-15);
  for (std::size_t k = 1; k < out.size(); ++k) EXPECT_EQ(out[k].fx, 1.0);
}

TEST(Sampler, NoCutoffPassesTheInputThrough) {
  ForceSampler s(SamplerConfig{1e-3, 0.0}, 1e-5, 0.0);
  for (int k = 1; k <= 100; ++k) {
    const StepRecord r = record(k * 1e-5, k, double(k));
    if (s.add(r)) EXPECT_EQ(s.take(r).ffx, double(k));
  }
}

TEST(Sampler, ACopyContinuesBitIdentically) {
  const double dt = 1e-5;
  ForceSampler a(SamplerConfig{1e-3, 10.0}, dt, 0.0);
  int k = 1;
  for (; k <= 150; ++k) a.add(record(k * dt, k, std::cos(0.1 * k)));  // mid-interval
  ForceSampler b = a;
  for (; k <= 1000; ++k) {
    const StepRecord r = record(k * dt, k, std::cos(0.1 * k), std::sin(0.1 * k));
    const bool da = a.add(r), db = b.add(r);
    ASSERT_EQ(da, db);
    if (!da) continue;
    const Sample x = a.take(r), y = b.take(r);
    EXPECT_EQ(x.fx, y.fx);
    EXPECT_EQ(x.fy, y.fy);
    EXPECT_EQ(x.ffx, y.ffx);
    EXPECT_EQ(x.ffy, y.ffy);
  }
}

TEST(Sampler, RestartAndNewPeriodCountFromTheGivenTime) {
  const double dt = 1e-5;
  ForceSampler s(SamplerConfig{1e-3, 10.0}, dt, 0.5);
  // From t = 0.5 the next sample is at 0.501, not at 0.001.
  int64_t step = 0;
  double first = 0;
  for (int k = 1; k <= 200 && first == 0; ++k) {
    const StepRecord r = record(0.5 + k * dt, ++step, 1.0);
    if (s.add(r)) first = s.take(r).time;
  }
  EXPECT_NEAR(first, 0.501, 0.5 * dt);
  s.set_period(2e-3, 0.501);
  double second = 0;
  for (int k = 1; k <= 300 && second == 0; ++k) {
    const StepRecord r = record(0.501 + k * dt, ++step, 1.0);
    if (s.add(r)) second = s.take(r).time;
  }
  EXPECT_NEAR(second, 0.502, 0.5 * dt);  // the next multiple of 2 ms
  EXPECT_THROW(s.set_period(0.5 * dt, 0.502), std::invalid_argument);
  EXPECT_THROW(ForceSampler(SamplerConfig{0.5 * dt, 0.0}, dt, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace loader_dem
