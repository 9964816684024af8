// Small fixtures shared by the core tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "loader_dem/model.h"
#include "loader_dem/state.h"
#include "loader_dem/step.h"

namespace loader_dem::test_fixtures {

// A state with no discs and the bucket parked far from everything.
inline State empty_state() {
  State s;
  s.bucket = s.bucket_prev = BucketPose{-10.0, -10.0, 0.0};
  return s;
}

// The guard tests' stack: paper-sized discs on a floor, sleep off.
inline constexpr double kR = 0.006;  // d = 12 mm, the paper's discs

// A hexagonal lattice of touching discs on a floor, `cols` x `rows`, centre
// spacing 2 kR (1 - f): f > 0 starts it with overlaps (a jammed start).
inline State lattice(const Model& m, int cols, int rows, double f = 0.0) {
  State s;
  s.bucket = s.bucket_prev = BucketPose{-10.0, -10.0, 0.0};
  const double a = 2.0 * kR * (1.0 - f), h = a * std::sqrt(3.0) / 2.0;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) s.add_particle(m, i * a + (j % 2) * 0.5 * a, kR + j * h, kR);
  return s;
}

// The linear spring-dashpot's normal collision with reduced mass m_star
// [kg] from touching at some approach speed: contact time [s] and
// restitution [-], for the literal rule (force until the overlap closes)
// and for no tension (until f_n = 0, Schwager & Poschel 2007), whichever
// m.no_tension says. test_forces.cpp derives both.
struct Collision {
  double t_contact, e;
};

inline Collision predict_collision(const Material& m, double m_star) {
  const double g = m.eta_n / (2.0 * m_star), w0sq = m.k_n / m_star;
  const double w = std::sqrt(w0sq - g * g);
  if (!m.no_tension) return {M_PI / w, std::exp(-g * M_PI / w)};
  const double tf = (M_PI - std::atan(2.0 * g * w / (w0sq - 2.0 * g * g))) / w;
  return {tf, std::exp(-g * tf) * std::abs(std::cos(w * tf) - g / w * std::sin(w * tf))};
}

inline Model floor_model() {
  Model m;
  m.has_bucket = false;
  m.walls = {Polyline{{Vec2(-0.5, 0.0), Vec2(0.5, 0.0)}}};
  m.domain = Domain{-1.0, 1.0, -0.5, 1.0};
  m.sleep.enabled = false;
  return m;
}

inline bool finite(const State& s) {
  for (int i = 0; i < s.size(); ++i)
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || !std::isfinite(s.vx[i]) || !std::isfinite(s.vy[i]) ||
        !std::isfinite(s.omega[i]))
      return false;
  return true;
}

inline double max_speed(const State& s) {
  double v = 0;
  for (int i = 0; i < s.size(); ++i) v = std::max(v, std::hypot(s.vx[i], s.vy[i]));
  return v;
}

// Raw step() for `t` seconds: false once anything blows up.
inline bool stays_sane(const Model& m, State s, double t) {
  Stepper stepper;
  const int64_t n = int64_t(std::llround(t / m.dt));
  for (int64_t k = 0; k < n; ++k) {
    const StepReport r = stepper.step(m, s, s.bucket);
    if (!(r.max_overlap_ratio < 0.5)) return false;
    if (k % 50 == 0 && (!finite(s) || max_speed(s) > 5.0)) return false;
  }
  return finite(s);
}

// Extrema of a sampled oscillation y(t) (each value from the parabola
// through three samples, so the sampling's error is O((omega dt)^3)) and
// the times it crosses zero upwards (linear interpolation), from sample
// `from` on.
struct Oscillation {
  std::vector<double> peak;      // signed extreme values, in order [the unit of y]
  std::vector<double> up_cross;  // [s]
};

inline Oscillation oscillation(const std::vector<double>& t, const std::vector<double>& y, size_t from = 0) {
  Oscillation o;
  for (size_t k = std::max<size_t>(from, 1); k + 1 < y.size(); ++k) {
    const double a = y[k - 1], b = y[k], d = y[k + 1];
    if ((b > a && b >= d) || (b < a && b <= d)) {
      const double den = a - 2 * b + d;
      o.peak.push_back(den != 0.0 ? b - (a - d) * (a - d) / (8 * den) : b);
    }
    if (y[k] < 0.0 && y[k + 1] >= 0.0) o.up_cross.push_back(t[k] + (t[k + 1] - t[k]) * (-y[k]) / (y[k + 1] - y[k]));
  }
  return o;
}

#ifdef LOADER_DEM_DEM_RUN
// Writes `yaml` as a scene into a fresh folder under /tmp and runs dem_run
// on it: the run's --out folder, or "" when the scene could not be written
// or dem_run did not exit 0.
inline std::string dem_run_on(const std::string& yaml) {
  char dir[] = "/tmp/loader_dem_phys_XXXXXX";
  if (mkdtemp(dir) == nullptr) return {};
  const std::string scene = std::string(dir) + "/scene.yaml", out = std::string(dir) + "/out";
  std::FILE* fp = std::fopen(scene.c_str(), "w");
  if (fp == nullptr) return {};
  const bool written = std::fputs(yaml.c_str(), fp) >= 0;
  if (std::fclose(fp) != 0 || !written) return {};
  const std::string cmd = "'" + std::string(LOADER_DEM_DEM_RUN) + "' " + scene + " --out " + out + " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0 ? out : std::string();
}
#endif

}  // namespace loader_dem::test_fixtures
