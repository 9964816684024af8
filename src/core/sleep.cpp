// Sleep stage: the paper's third region "which does not move" costs nothing.
// A disc that has rested for sleep.time, away from the bucket, stops being
// integrated, and contacts between two sleepers are frozen. It wakes when
// the bucket comes within bucket_margin or a moving disc presses on it.
// Falling asleep is checked every Tuning::sleep_check steps so the active
// lists are rebuilt in batches; waking is immediate.
//
// The bucket-margin scan runs only when a bucket vertex has moved a
// fraction (Tuning::wake_scan_travel) of the margin since the last scan. To
// keep "no sleeper within the margin" true in between, the scan wakes
// sleepers within margin + that travel and a disc falls asleep only that
// far from the bucket.
//
// Between checks only the rest clocks of the awake discs run, and
// integrate ticks them in its own loop from the new velocities (one pass
// over the discs instead of two); the sleep stage ticks them on the check
// steps, where it also puts discs to sleep, and when integrate did not run
// on this step's lists.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "geometry.h"
#include "stages.h"

namespace loader_dem {

namespace {

double bucket_gap(const std::vector<Vec2>& bw, double x, double y, double r) {
  double best = std::numeric_limits<double>::infinity();
  const Vec2 c(x, y);
  for (size_t k = 0; k + 1 < bw.size(); ++k) {
    const Vec2 p = closest_on_segment(bw[k], bw[k + 1], c, nullptr);
    best = std::min(best, (p - c).norm() - r);
  }
  return best;
}

}  // namespace

void stage_sleep(const Model& model, State& s, Scratch& sc) {
  const SleepParams& sp = model.sleep;
  const bool bucket = sc.bucket.present;
  const double travel = sc.tuning.wake_scan_travel * sp.bucket_margin;     // bucket travel between scans [m]
  const double margin = sp.bucket_margin + travel;  // [m]
  // Wake: pressed by a moving disc or touched by the bucket (this step), or
  // the bucket within the margin.
  const std::vector<Vec2>& outline = sc.bucket.outline;
  if (bucket && sp.enabled && !(max_vertex_shift(sc.bucket_at_wake_scan, outline) < travel)) {
    sc.bucket_at_wake_scan = outline;
    const Box& box = sc.bucket.box;
    particles_near(model, s, sc, box.x0, box.x1, box.y0, box.y1, margin, sc.near_bucket);
    for (int i : sc.near_bucket)
      if (s.asleep[i] && bucket_gap(outline, s.x[i], s.y[i], s.radius[i]) < margin) sc.wake.push_back(i);
  }
  for (int i : sc.wake) {
    if (!s.asleep[i]) continue;
    s.asleep[i] = 0;
    s.rest_time[i] = 0.0f;
    sc.lists_valid = false;
  }
  sc.wake.clear();
  if (!sp.enabled) return;

  const double v2 = sp.speed * sp.speed;
  const bool check = s.step % sc.tuning.sleep_check == 0;
  const float dt_rest = float(model.dt);
  if (sc.rest_clocks_step == s.step) return;  // integrate ticked them
  for (int i : sc.awake) {
    if (s.asleep[i]) continue;
    if (too_fast_to_rest(s.vx[i], s.vy[i], s.omega[i], s.radius[i], v2)) {
      s.rest_time[i] = 0.0f;
      continue;
    }
    s.rest_time[i] += dt_rest;
    if (!check || s.rest_time[i] < sp.time) continue;
    if (bucket && bucket_gap(outline, s.x[i], s.y[i], s.radius[i]) < margin) continue;
    s.asleep[i] = 1;
    if (model.energy.track)  // the kinetic energy a sleeper loses leaves the budget
      s.energy.sleep += 0.5 * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]) / s.inv_mass[i] +
                        0.5 * s.omega[i] * s.omega[i] / s.inv_inertia[i];
    s.vx[i] = s.vy[i] = s.omega[i] = 0.0;
    sc.lists_valid = false;
  }
}

}  // namespace loader_dem
