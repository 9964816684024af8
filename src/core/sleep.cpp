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
// Between checks only the rest clocks of the awake discs run: in
// integrate's loop over every disc where that loop runs, else here over
// every disc in Highway vectors, the sleepers kept by a select and vectors
// of sleepers skipped (as integrate does), which costs less than the awake
// list even when few are awake (bench/results/profile.md); the check steps
// go through the list.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "sleep.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

#include "stages.h"

HWY_BEFORE_NAMESPACE();
namespace loader_dem {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Rest clocks of discs [0, n) (a multiple of the lane count) where
// awake_flag is 1: +dt_rest [s], or 0 for a disc at least sqrt(v2) [m/s]
// fast (by its centre or its rim), the same tests as too_fast_to_rest
// (stages.h). The float sum is formed in double and rounded once, which
// gives the float sum's bits (a double holds more than twice a float's
// digits).
void RestClocksAll(State& s, const double* HWY_RESTRICT flag, int64_t n, double v2, float dt_rest) {
  const hn::ScalableTag<double> d;
  const hn::Rebind<float, decltype(d)> df;
  using V = hn::Vec<decltype(d)>;
  const int64_t lanes = int64_t(hn::Lanes(d));
  const V limit = hn::Set(d, v2), step = hn::Set(d, double(dt_rest)), zero = hn::Zero(d);
  const double* HWY_RESTRICT vx = s.vx.data();
  const double* HWY_RESTRICT vy = s.vy.data();
  const double* HWY_RESTRICT om = s.omega.data();
  const double* HWY_RESTRICT rad = s.radius.data();
  float* HWY_RESTRICT rest = s.rest_time.data();
  for (int64_t i = 0; i < n; i += lanes) {
    const auto awake = hn::Ne(hn::LoadU(d, flag + i), zero);
    if (hn::AllFalse(d, awake)) continue;  // a vector of sleepers
    const V ux = hn::LoadU(d, vx + i), uy = hn::LoadU(d, vy + i);
    const V spin = hn::Mul(hn::LoadU(d, om + i), hn::LoadU(d, rad + i));
    const auto fast =
        hn::Or(hn::Ge(hn::Add(hn::Mul(ux, ux), hn::Mul(uy, uy)), limit), hn::Ge(hn::Mul(spin, spin), limit));
    const V old = hn::PromoteTo(d, hn::LoadU(df, rest + i));
    const V ticked = hn::IfThenZeroElse(fast, hn::Add(old, step));
    const V next = hn::IfThenElse(awake, ticked, old);
    hn::StoreU(hn::DemoteTo(df, next), df, rest + i);
  }
}

size_t RestClockLanes() { return hn::Lanes(hn::ScalableTag<double>()); }

}  // namespace HWY_NAMESPACE
}  // namespace loader_dem
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "geometry.h"

namespace loader_dem {

HWY_EXPORT(RestClocksAll);
HWY_EXPORT(RestClockLanes);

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
  const int64_t n = s.size();
  if (sc.rest_clocks_step == s.step) return;  // integrate ticked them
  if (!check && int64_t(sc.awake_flag.size()) == n) {  // the flags of this step's lists (neighbours stage)
    const int64_t lanes = int64_t(HWY_DYNAMIC_DISPATCH(RestClockLanes)());
    const int64_t v_end = n / lanes * lanes;
    HWY_DYNAMIC_DISPATCH(RestClocksAll)(s, sc.awake_flag.data(), v_end, v2, dt_rest);
    for (int64_t i = v_end; i < n; ++i)
      if (sc.awake_flag[i] != 0.0)
        s.rest_time[i] =
            too_fast_to_rest(s.vx[i], s.vy[i], s.omega[i], s.radius[i], v2) ? 0.0f : s.rest_time[i] + dt_rest;
    return;
  }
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
#endif
