// The vectorized wall and bucket law (wall_kernel.h) with Google Highway:
// compiled once per instruction set (foreach_target), the law from
// pair_law-inl.h in each target's namespace, as in pair_kernel.cpp.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "wall_kernel.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

#include "wall_kernel.h"

#include <cstddef>

HWY_BEFORE_NAMESPACE();
namespace loader_dem {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Lanes (contact_law.h) over a Highway vector of doubles.
template <class D>
struct WallLanes {
  using V = hn::Vec<D>;
  using M = hn::Mask<D>;
  static V constant(double c) { return hn::Set(D(), c); }
  static M lt(V a, V b) { return hn::Lt(a, b); }
  static M gt(V a, V b) { return hn::Gt(a, b); }
  static M both(M a, M b) { return hn::And(a, b); }
  static V select(M m, V a, V b) { return hn::IfThenElse(m, a, b); }
  static V sqrt(V a) { return hn::Sqrt(a); }
  static V neg(V a) { return hn::Neg(a); }
  static V abs(V a) { return hn::Abs(a); }
  static V copysign(V mag, V sign) { return hn::CopySign(mag, sign); }
};

#include "pair_law-inl.h"

// One vector of touches: lane l is touch idx[l]. The operations are the
// scalar law's (wall_law in wall_kernel.h, BucketStep::velocity_at) in
// its order, so each lane's bits are the scalar ones.
template <class D>
HWY_INLINE void touch_vector(D d, const WallKernelArgs& a, const ContactParamsT<hn::Vec<D>>& par, hn::Vec<D> fn_floor,
                             hn::Vec<D> dt, const int64_t* HWY_RESTRICT idx, Scratch::WallForce* HWY_RESTRICT out) {
  using L = WallLanes<D>;
  using V = hn::Vec<D>;
  constexpr size_t kMax = hn::MaxLanes(D());
  HWY_ALIGN double nx_[kMax], ny_[kMax], ov_[kMax], px_[kMax], py_[kMax], vx_[kMax], vy_[kMax], om_[kMax], r_[kMax],
      sp_[kMax];
  for (size_t l = 0; l < hn::Lanes(d); ++l) {
    const Touch& t = a.touch[idx[l]];
    const WallContact& h = a.hist[t.k];
    const int i = h.i;
    nx_[l] = t.nx;
    ny_[l] = t.ny;
    ov_[l] = t.overlap;
    px_[l] = t.px;
    py_[l] = t.py;
    vx_[l] = a.vx[i];
    vy_[l] = a.vy[i];
    om_[l] = a.om[i];
    r_[l] = a.rad[i];
    sp_[l] = h.spring_t;
  }
  const V nx = hn::Load(d, nx_), ny = hn::Load(d, ny_), tx = hn::Neg(ny), ty = nx, ri = hn::Load(d, r_);
  V wvx = hn::Zero(d), wvy = hn::Zero(d);
  if (a.bucket) {
    const BucketStep& b = *a.bucket;
    const V px = hn::Load(d, px_), py = hn::Load(d, py_);
    const V qx = hn::Sub(px, hn::Set(d, b.tip_x)), qy = hn::Sub(py, hn::Set(d, b.tip_y));
    const V c = hn::Set(d, b.back_trig.c), s = hn::Set(d, b.back_trig.s);
    wvx = hn::Div(hn::Sub(px, hn::Sub(hn::Add(hn::Set(d, b.prev_x), hn::Mul(c, qx)), hn::Mul(s, qy))), dt);
    wvy = hn::Div(hn::Sub(py, hn::Add(hn::Add(hn::Set(d, b.prev_y), hn::Mul(s, qx)), hn::Mul(c, qy))), dt);
  }
  const V w = hn::Mul(hn::Load(d, om_), ri);
  const V vrx = hn::Sub(hn::Sub(hn::Load(d, vx_), hn::Mul(w, tx)), wvx);
  const V vry = hn::Sub(hn::Sub(hn::Load(d, vy_), hn::Mul(w, ty)), wvy);
  const V v_n = hn::Add(hn::Mul(vrx, nx), hn::Mul(vry, ny));
  const V v_t = hn::Add(hn::Mul(vrx, tx), hn::Mul(vry, ty));
  const NormalTangentialT<L> law =
      HWY_NAMESPACE::normal_tangential<L>(par, fn_floor, hn::Load(d, ov_), v_n, v_t, dt, hn::Load(d, sp_));
  const V gx = hn::Sub(hn::Mul(law.f_n, nx), hn::Mul(law.f_t, tx));
  const V gy = hn::Sub(hn::Mul(law.f_n, ny), hn::Mul(law.f_t, ty));
  // ri f_t - m_roll with the scalar law's m_roll of +0.
  const V tq = hn::Sub(hn::Mul(ri, law.f_t), hn::Zero(d));
  hn::StoreInterleaved4(gx, gy, tq, law.spring, d, reinterpret_cast<double*>(out));
}

void WallKernel(WallKernelArgs& a) {
  using D = hn::ScalableTag<double>;
  const D d;
  using V = hn::Vec<D>;
  constexpr size_t kMax = hn::MaxLanes(d);
  const size_t lanes = hn::Lanes(d);
  static_assert(sizeof(Scratch::WallForce) == 4 * sizeof(double), "WallForce layout");
  const ContactParamsT<V> par{hn::Set(d, a.par.k_n), hn::Set(d, a.par.k_s),  hn::Set(d, a.par.eta_n),
                              hn::Set(d, a.par.eta_s), hn::Set(d, a.par.mu),  a.par.no_tension,
                              hn::Set(d, a.par.mu_r),  hn::Set(d, a.par.rolling_damping_ratio)};
  const V fn_floor = hn::Set(d, a.fn_floor), dt = hn::Set(d, a.dt);
  int64_t idx[kMax];
  int64_t q = 0;
  for (; q + int64_t(lanes) <= a.n; q += int64_t(lanes)) {
    for (size_t l = 0; l < lanes; ++l) idx[l] = q + int64_t(l);
    touch_vector(d, a, par, fn_floor, dt, idx, a.out + q);
  }
  // The touches that fill no whole vector: one more vector, its spare
  // lanes repeating touch q, and only the real lanes kept.
  const size_t rest = size_t(a.n - q);
  if (rest > 0) {
    HWY_ALIGN Scratch::WallForce out[kMax];
    for (size_t l = 0; l < lanes; ++l) idx[l] = l < rest ? q + int64_t(l) : q;
    touch_vector(d, a, par, fn_floor, dt, idx, out);
    for (size_t l = 0; l < rest; ++l) a.out[q + int64_t(l)] = out[l];
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace loader_dem
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace loader_dem {

HWY_EXPORT(WallKernel);

void wall_kernel(WallKernelArgs& a) { HWY_DYNAMIC_DISPATCH(WallKernel)(a); }

}  // namespace loader_dem
#endif
