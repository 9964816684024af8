// Integrate stage: semi-implicit Euler (see step.h for why), awake discs
// only. The same loop notes whether a moved disc left the domain or is no
// longer finite (Scratch::left_domain), so the guard scans only then.
//
// Two loops give the same bits: one over the awake list (indexed), and
// one over every disc in Highway vectors that keeps the sleepers' values
// by a select (contiguous, no indexing) and skips vectors of sleepers
// (the awake discs lie in runs of indices, around the bucket). The second
// runs when at least Tuning::integrate_all_awake of the discs are awake
// (bench/results/profile.md). Either ticks the rest clocks on the sleep
// stage's behalf between its checks, from the new velocities it holds.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "integrate.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

#include "stages.h"

HWY_BEFORE_NAMESPACE();
namespace loader_dem {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Discs [b, e) (a multiple of the lane count from b), awake where
// awake_flag is 1; returns whether an awake one is outside the domain.
// With `clocks`, also the awake discs' rest clocks from their new
// velocities, as RestClocksAll (sleep.cpp) does after the step: the same
// operations on the same values (v2 [m^2/s^2], dt_rest [s]).
bool IntegrateAll(const Model& model, State& s, Scratch& sc, int64_t b, int64_t e, bool clocks, double v2,
                  float dt_rest) {
  const hn::ScalableTag<double> d;
  using V = hn::Vec<decltype(d)>;
  const int64_t lanes = int64_t(hn::Lanes(d));
  const V dt = hn::Set(d, model.dt), zero = hn::Zero(d);
  const V x0 = hn::Set(d, model.domain.x_min), x1 = hn::Set(d, model.domain.x_max);
  const V y0 = hn::Set(d, model.domain.y_min), y1 = hn::Set(d, model.domain.y_max);
  double* HWY_RESTRICT x = s.x.data();
  double* HWY_RESTRICT y = s.y.data();
  double* HWY_RESTRICT vx = s.vx.data();
  double* HWY_RESTRICT vy = s.vy.data();
  double* HWY_RESTRICT om = s.omega.data();
  double* HWY_RESTRICT ang = s.angle.data();
  const double* HWY_RESTRICT im = s.inv_mass.data();
  const double* HWY_RESTRICT ii = s.inv_inertia.data();
  const double* HWY_RESTRICT fx = sc.fx.data();
  const double* HWY_RESTRICT fy = sc.fy.data();
  const double* HWY_RESTRICT tq = sc.torque.data();
  const double* HWY_RESTRICT flag = sc.awake_flag.data();
  const double* HWY_RESTRICT rad = s.radius.data();
  float* HWY_RESTRICT rest = s.rest_time.data();
  const hn::Rebind<float, decltype(d)> df;
  const V limit = hn::Set(d, v2), tick = hn::Set(d, double(dt_rest));
  auto outside = hn::FirstN(d, 0);
  for (int64_t i = b; i < e; i += lanes) {
    const auto m = hn::Ne(hn::LoadU(d, flag + i), zero);
    if (hn::AllFalse(d, m)) continue;  // a vector of sleepers
    const V im_i = hn::LoadU(d, im + i);
    // The same operations as the indexed loop: v += (f * inv_mass) * dt, then x += v * dt.
    const V vxn = hn::Add(hn::LoadU(d, vx + i), hn::Mul(hn::Mul(hn::LoadU(d, fx + i), im_i), dt));
    const V vyn = hn::Add(hn::LoadU(d, vy + i), hn::Mul(hn::Mul(hn::LoadU(d, fy + i), im_i), dt));
    const V omn = hn::Add(hn::LoadU(d, om + i), hn::Mul(hn::Mul(hn::LoadU(d, tq + i), hn::LoadU(d, ii + i)), dt));
    const V xn = hn::Add(hn::LoadU(d, x + i), hn::Mul(vxn, dt));
    const V yn = hn::Add(hn::LoadU(d, y + i), hn::Mul(vyn, dt));
    const V angn = hn::Add(hn::LoadU(d, ang + i), hn::Mul(omn, dt));
    hn::StoreU(hn::IfThenElse(m, vxn, hn::LoadU(d, vx + i)), d, vx + i);
    hn::StoreU(hn::IfThenElse(m, vyn, hn::LoadU(d, vy + i)), d, vy + i);
    hn::StoreU(hn::IfThenElse(m, omn, hn::LoadU(d, om + i)), d, om + i);
    hn::StoreU(hn::IfThenElse(m, xn, hn::LoadU(d, x + i)), d, x + i);
    hn::StoreU(hn::IfThenElse(m, yn, hn::LoadU(d, y + i)), d, y + i);
    hn::StoreU(hn::IfThenElse(m, angn, hn::LoadU(d, ang + i)), d, ang + i);
    const auto inside = hn::And(hn::And(hn::Ge(xn, x0), hn::Le(xn, x1)), hn::And(hn::Ge(yn, y0), hn::Le(yn, y1)));
    outside = hn::Or(outside, hn::AndNot(inside, m));  // NaN: not inside
    if (clocks) {
      const V spin = hn::Mul(omn, hn::LoadU(d, rad + i));
      const auto fast =
          hn::Or(hn::Ge(hn::Add(hn::Mul(vxn, vxn), hn::Mul(vyn, vyn)), limit), hn::Ge(hn::Mul(spin, spin), limit));
      const V old = hn::PromoteTo(d, hn::LoadU(df, rest + i));
      const V ticked = hn::IfThenZeroElse(fast, hn::Add(old, tick));
      hn::StoreU(hn::DemoteTo(df, hn::IfThenElse(m, ticked, old)), df, rest + i);
    }
  }
  return !hn::AllFalse(d, outside);
}

size_t IntegrateLanes() { return hn::Lanes(hn::ScalableTag<double>()); }

}  // namespace HWY_NAMESPACE
}  // namespace loader_dem
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace loader_dem {

HWY_EXPORT(IntegrateAll);
HWY_EXPORT(IntegrateLanes);

namespace {

// Awake discs a[b..e) through the awake list; whether one is outside the
// domain. With `clocks`, also their rest clocks, as the sleep stage ticks
// them (too_fast_to_rest with v2 [m^2/s^2], + dt_rest [s] in float).
bool integrate_listed(const Model& model, State& s, Scratch& sc, const int32_t* __restrict awake, int64_t b,
                      int64_t e, bool clocks, double v2, float dt_rest) {
  const double dt = model.dt;
  double* __restrict x = s.x.data();
  double* __restrict y = s.y.data();
  double* __restrict vx = s.vx.data();
  double* __restrict vy = s.vy.data();
  double* __restrict om = s.omega.data();
  double* __restrict ang = s.angle.data();
  const double* __restrict im = s.inv_mass.data();
  const double* __restrict ii = s.inv_inertia.data();
  const double* __restrict fx = sc.fx.data();
  const double* __restrict fy = sc.fy.data();
  const double* __restrict tq = sc.torque.data();
  const double* __restrict rad = s.radius.data();
  float* __restrict rest = s.rest_time.data();
  const Domain& dom = model.domain;
  const double x0 = dom.x_min, x1 = dom.x_max, y0 = dom.y_min, y1 = dom.y_max;
  bool outside = false;
  for (int64_t q = b; q < e; ++q) {
    const int i = awake[q];
    // In locals, so that nothing is read back from the arrays just written.
    const double vxi = vx[i] + fx[i] * im[i] * dt, vyi = vy[i] + fy[i] * im[i] * dt;
    const double omi = om[i] + tq[i] * ii[i] * dt;
    const double xi = x[i] + vxi * dt, yi = y[i] + vyi * dt;
    vx[i] = vxi;
    vy[i] = vyi;
    om[i] = omi;
    x[i] = xi;
    y[i] = yi;
    ang[i] += omi * dt;
    outside |= !((xi >= x0) & (xi <= x1) & (yi >= y0) & (yi <= y1));  // NaN: outside
    if (clocks) rest[i] = too_fast_to_rest(vxi, vyi, omi, rad[i], v2) ? 0.0f : rest[i] + dt_rest;
  }
  return outside;
}

}  // namespace

void stage_integrate(const Model& model, State& s, Scratch& sc) {
  const int64_t n = s.size(), n_awake = int64_t(sc.awake.size());
  const bool all = n > 0 && double(n_awake) >= sc.tuning.integrate_all_awake * double(n);
  // Either loop also ticks the awake discs' rest clocks where the sleep
  // stage would tick them all (no check step, this step's lists): one pass
  // over the discs instead of two. Nothing between here and the sleep
  // stage reads or writes a clock, and the sleepers it wakes (not on this
  // step's awake list, flag 0) keep theirs here as there.
  const SleepParams& sp = model.sleep;
  const bool clocks = sp.enabled && s.step % sc.tuning.sleep_check != 0 && int64_t(sc.awake_flag.size()) == n;
  const double v2 = sp.speed * sp.speed;
  const float dt_rest = float(model.dt);
  const int chunks = for_chunks(model, sc, all ? n : n_awake, [&](int c, int64_t b, int64_t e) {
    if (!all) {
      sc.chunk_outside[c] = integrate_listed(model, s, sc, sc.awake.data(), b, e, clocks, v2, dt_rest);
      return;
    }
    // Whole vectors from b, the rest through the list of the awake discs there.
    const int64_t lanes = int64_t(HWY_DYNAMIC_DISPATCH(IntegrateLanes)());
    const int64_t v_end = b + (e - b) / lanes * lanes;
    bool out = HWY_DYNAMIC_DISPATCH(IntegrateAll)(model, s, sc, b, v_end, clocks, v2, dt_rest);
    for (int64_t i = v_end; i < e; ++i) {
      const int32_t k = int32_t(i);
      if (s.asleep[k]) continue;
      out |= integrate_listed(model, s, sc, &k, 0, 1, clocks && sc.awake_flag[k] != 0.0, v2, dt_rest);
    }
    sc.chunk_outside[c] = out;
  });
  sc.rest_clocks_step = clocks ? s.step : -1;
  sc.left_domain = false;
  for (int c = 0; c < chunks; ++c) sc.left_domain |= sc.chunk_outside[c] != 0;
}

}  // namespace loader_dem
#endif
