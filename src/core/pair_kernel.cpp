// The vectorized pair pass (pair_kernel.h) with Google Highway: this file
// is compiled once per instruction set (foreach_target) and the law comes
// from pair_law-inl.h, included into each target's namespace.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "pair_kernel.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

#include "pair_kernel.h"

#include <cmath>
#include <cstddef>

HWY_BEFORE_NAMESPACE();
namespace loader_dem {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Lanes (contact_law.h) over a Highway vector of doubles.
template <class D>
struct HwyLanes {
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

// base[idx[l] * stride] in lane l, from scalar loads: the CPU's gather
// instruction is slower here (bench/results/pair_kernel.md), and the
// compiler builds the vector from the loads in registers.
template <class D>
HWY_INLINE hn::Vec<D> load_at(D d, const double* HWY_RESTRICT base, const int32_t* HWY_RESTRICT idx,
                              int64_t stride = 1) {
  HWY_ALIGN double lanes[hn::MaxLanes(d)];
  for (size_t l = 0; l < hn::Lanes(d); ++l) lanes[l] = base[int64_t(idx[l]) * stride];
  return hn::Load(d, lanes);
}

#if HWY_TARGET != HWY_SCALAR
// The rows (x, y, vx, vy) of four discs as four vectors, one per column: a
// 4 x 4 transpose in registers (D of four lanes).
template <class D>
HWY_INLINE void transpose_rows(D d, const double* HWY_RESTRICT rows, const int32_t* HWY_RESTRICT idx, hn::Vec<D>& x,
                               hn::Vec<D>& y, hn::Vec<D>& vx, hn::Vec<D>& vy) {
  const auto a = hn::Load(d, rows + 4 * int64_t(idx[0])), b = hn::Load(d, rows + 4 * int64_t(idx[1]));
  const auto c = hn::Load(d, rows + 4 * int64_t(idx[2])), e = hn::Load(d, rows + 4 * int64_t(idx[3]));
  const auto t0 = hn::InterleaveLower(d, a, b), t1 = hn::InterleaveUpper(d, a, b);  // a0 b0 a2 b2, a1 b1 a3 b3
  const auto t2 = hn::InterleaveLower(d, c, e), t3 = hn::InterleaveUpper(d, c, e);
  x = hn::ConcatLowerLower(d, t2, t0);
  y = hn::ConcatLowerLower(d, t3, t1);
  vx = hn::ConcatUpperUpper(d, t2, t0);
  vy = hn::ConcatUpperUpper(d, t3, t1);
}
#endif

// Lane l gets the row of disc idx[l]: by 4 x 4 transposes where the
// vector has four or eight lanes, otherwise by load_at.
template <class D>
HWY_INLINE void load_rows(D d, const double* HWY_RESTRICT rows, const int32_t* HWY_RESTRICT idx, hn::Vec<D>& x,
                          hn::Vec<D>& y, hn::Vec<D>& vx, hn::Vec<D>& vy) {
#if HWY_TARGET != HWY_SCALAR
  constexpr size_t kLanes = hn::MaxLanes(D());
  if constexpr (kLanes == 4) {
    transpose_rows(d, rows, idx, x, y, vx, vy);
  } else if constexpr (kLanes == 8) {
    const hn::Half<D> dh;
    hn::Vec<decltype(dh)> xl, yl, vxl, vyl, xh, yh, vxh, vyh;
    transpose_rows(dh, rows, idx, xl, yl, vxl, vyl);
    transpose_rows(dh, rows, idx + 4, xh, yh, vxh, vyh);
    x = hn::Combine(d, xh, xl);
    y = hn::Combine(d, yh, yl);
    vx = hn::Combine(d, vxh, vxl);
    vy = hn::Combine(d, vyh, vyl);
  } else
#endif
  {
    x = load_at(d, rows, idx, 4);
    y = load_at(d, rows + 1, idx, 4);
    vx = load_at(d, rows + 2, idx, 4);
    vy = load_at(d, rows + 3, idx, 4);
  }
}

// The history of the lanes' pairs back to State::pairs (scalar stores, as
// load_at): the spring after the step, and separation clears it.
template <class D>
HWY_INLINE void store_history(D d, hn::Vec<D> spring, hn::Mask<D> touching, PairContact* HWY_RESTRICT hist,
                              const int32_t* HWY_RESTRICT act) {
  HWY_ALIGN double s[hn::MaxLanes(d)];
  HWY_ALIGN double keep[hn::MaxLanes(d)];
  hn::Store(hn::IfThenElseZero(touching, spring), d, s);
  hn::Store(hn::IfThenElseZero(touching, hn::Set(d, 1.0)), d, keep);
  for (size_t l = 0; l < hn::Lanes(d); ++l) {
    PairContact& c = hist[act[l]];
    c.spring_t = s[l];
    c.rolling_m = keep[l] != 0.0 ? c.rolling_m : 0.0;
  }
}

// Slots [b, e) one at a time, with the same law on plain doubles (the tail
// that fills no whole vector).
void scalar_slots(PairKernelArgs& a, int64_t b, int64_t e) {
  using L = ScalarLanes;
  for (int64_t q = b; q < e; ++q) {
    const int i = a.pi[q], j = a.pj[q];
    const double ri = a.rad[i], rj = a.rad[j];
    const PairFrameT<L> f = HWY_NAMESPACE::pair_frame<L>(a.x[i], a.y[i], a.vx[i], a.vy[i], a.om[i], ri, a.x[j], a.y[j], a.vx[j],
                                          a.vy[j], a.om[j], rj);
    const bool t = f.touching;
    const NormalTangentialT<L> law =
        HWY_NAMESPACE::normal_tangential<L>(a.par, a.fn_floor, f.overlap, f.v_n, f.v_t, a.dt, a.hist[a.act[q]].spring_t);
    const PairSlotT<L> s = HWY_NAMESPACE::pair_slot<L>(f, ri, rj, law.f_n, law.f_t, 0.0);
    a.out[q] = t ? Scratch::PairForce{s.fx, s.fy, s.ti, s.tj} : Scratch::PairForce{0.0, 0.0, 0.0, 0.0};
    PairContact& h = a.hist[a.act[q]];
    h.spring_t = t ? law.spring : 0.0;
    h.rolling_m = t ? h.rolling_m : 0.0;
    a.fn[q] = t ? law.f_n : -HUGE_VAL;
    const double ratio = t ? f.overlap / (ri < rj ? ri : rj) : 0.0;
    a.worst = ratio > a.worst ? ratio : a.worst;
    a.touching += t;
  }
}

void PairKernel(PairKernelArgs& a) {
  const hn::ScalableTag<double> d;
  using L = HwyLanes<decltype(d)>;
  using V = L::V;
  const size_t lanes = hn::Lanes(d);
  const ContactParamsT<V> par{hn::Set(d, a.par.k_n), hn::Set(d, a.par.k_s), hn::Set(d, a.par.eta_n),
                              hn::Set(d, a.par.eta_s), hn::Set(d, a.par.mu), a.par.no_tension,
                              hn::Set(d, a.par.mu_r), hn::Set(d, a.par.rolling_damping_ratio)};
  const V fn_floor = hn::Set(d, a.fn_floor), dt = hn::Set(d, a.dt), zero = hn::Zero(d);
  const V not_touching = hn::Set(d, -HUGE_VAL);
  // The spring of pair k is the double at index 3 k + 1 from the array's
  // start (PairContact is two int32 and two doubles).
  static_assert(sizeof(PairContact) == 3 * sizeof(double) && offsetof(PairContact, spring_t) == sizeof(double),
                "PairContact layout");
  // No pairs: no history array (and no pointer arithmetic on a null one).
  if (a.n <= 0) {
    a.worst = 0.0;
    a.touching = 0;
    return;
  }
  const double* hist = reinterpret_cast<const double*>(a.hist) + 1;
  const double* rows = a.rows->v;
  V worst = zero;
  int64_t touching = 0;
  int64_t q = 0;
  for (; q + int64_t(lanes) <= a.n; q += int64_t(lanes)) {
    const int32_t* i = a.pi + q;
    const int32_t* j = a.pj + q;
    const V ri = load_at(d, a.rad, i), rj = load_at(d, a.rad, j);
    V xi, yi, vxi, vyi, xj, yj, vxj, vyj;
    load_rows(d, rows, i, xi, yi, vxi, vyi);
    load_rows(d, rows, j, xj, yj, vxj, vyj);
    const PairFrameT<L> f = HWY_NAMESPACE::pair_frame<L>(xi, yi, vxi, vyi, load_at(d, a.om, i), ri, xj, yj, vxj, vyj,
                                                         load_at(d, a.om, j), rj);
    const V spring = load_at(d, hist, a.act + q, 3);
    const NormalTangentialT<L> law = HWY_NAMESPACE::normal_tangential<L>(par, fn_floor, f.overlap, f.v_n, f.v_t, dt, spring);
    const PairSlotT<L> s = HWY_NAMESPACE::pair_slot<L>(f, ri, rj, law.f_n, law.f_t, zero);
    const auto t = f.touching;
    hn::StoreInterleaved4(hn::IfThenElseZero(t, s.fx), hn::IfThenElseZero(t, s.fy), hn::IfThenElseZero(t, s.ti),
                          hn::IfThenElseZero(t, s.tj), d, reinterpret_cast<double*>(a.out + q));
    store_history(d, law.spring, t, a.hist, a.act + q);
    hn::StoreU(hn::IfThenElse(t, law.f_n, not_touching), d, a.fn + q);
    worst = hn::Max(worst, hn::IfThenElseZero(t, hn::Div(f.overlap, hn::Min(ri, rj))));
    touching += int64_t(hn::CountTrue(d, t));
  }
  a.worst = hn::GetLane(hn::MaxOfLanes(d, worst));
  a.touching = touching;
  scalar_slots(a, q, a.n);
}

void PackDiscRows(const double* HWY_RESTRICT x, const double* HWY_RESTRICT y, const double* HWY_RESTRICT vx,
                  const double* HWY_RESTRICT vy, int64_t n, DiscRow* HWY_RESTRICT out) {
  const hn::ScalableTag<double> d;
  if (n <= 0) return;  // no discs: no rows (and no member access through a null one)
  const int64_t lanes = int64_t(hn::Lanes(d));
  double* rows = out->v;
  int64_t k = 0;
  for (; k + lanes <= n; k += lanes)
    hn::StoreInterleaved4(hn::LoadU(d, x + k), hn::LoadU(d, y + k), hn::LoadU(d, vx + k), hn::LoadU(d, vy + k), d,
                          rows + 4 * k);
  for (; k < n; ++k) out[k] = DiscRow{{x[k], y[k], vx[k], vy[k]}};
}

bool AnyMovedPast(const double* HWY_RESTRICT x, const double* HWY_RESTRICT y, const double* HWY_RESTRICT x0,
                  const double* HWY_RESTRICT y0, int64_t n, double lim) {
  const hn::ScalableTag<double> d;
  const int64_t lanes = int64_t(hn::Lanes(d));
  const auto l = hn::Set(d, lim);
  auto moved = hn::Zero(d);
  int64_t k = 0;
  for (; k + lanes <= n; k += lanes) {
    const auto dx = hn::Sub(hn::LoadU(d, x + k), hn::LoadU(d, x0 + k));
    const auto dy = hn::Sub(hn::LoadU(d, y + k), hn::LoadU(d, y0 + k));
    moved = hn::Or(moved, hn::VecFromMask(d, hn::Gt(hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy)), l)));
  }
  bool any = !hn::AllFalse(d, hn::MaskFromVec(moved));
  for (; k < n; ++k) {
    const double dx = x[k] - x0[k], dy = y[k] - y0[k];
    any |= dx * dx + dy * dy > lim;
  }
  return any;
}

double MaxMovedSq(const double* HWY_RESTRICT x, const double* HWY_RESTRICT y, const double* HWY_RESTRICT x0,
                  const double* HWY_RESTRICT y0, int64_t n) {
  const hn::ScalableTag<double> d;
  const int64_t lanes = int64_t(hn::Lanes(d));
  // Two running maxima, so that consecutive Max do not wait on each other,
  // and two sums: each distance is >= 0 or NaN, so a sum is NaN exactly
  // when one of its terms is (where Max may have dropped it).
  auto most0 = hn::Zero(d), most1 = hn::Zero(d), sum0 = hn::Zero(d), sum1 = hn::Zero(d);
  const auto dist2 = [&](int64_t k) {
    const auto dx = hn::Sub(hn::LoadU(d, x + k), hn::LoadU(d, x0 + k));
    const auto dy = hn::Sub(hn::LoadU(d, y + k), hn::LoadU(d, y0 + k));
    return hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy));
  };
  int64_t k = 0;
  for (; k + 2 * lanes <= n; k += 2 * lanes) {
    const auto a = dist2(k), b = dist2(k + lanes);
    most0 = hn::Max(most0, a);
    most1 = hn::Max(most1, b);
    sum0 = hn::Add(sum0, a);
    sum1 = hn::Add(sum1, b);
  }
  for (; k + lanes <= n; k += lanes) {
    const auto a = dist2(k);
    most0 = hn::Max(most0, a);
    sum0 = hn::Add(sum0, a);
  }
  HWY_ALIGN double lane[hn::MaxLanes(d)];
  HWY_ALIGN double total[hn::MaxLanes(d)];
  hn::Store(hn::Max(most0, most1), d, lane);
  hn::Store(hn::Add(sum0, sum1), d, total);
  double out = 0.0;
  bool any_nan = false;
  for (int64_t l = 0; l < lanes; ++l) {
    out = lane[l] > out ? lane[l] : out;
    any_nan |= std::isnan(total[l]);
  }
  for (; k < n; ++k) {
    const double dx = x[k] - x0[k], dy = y[k] - y0[k], d2 = dx * dx + dy * dy;
    out = d2 > out ? d2 : out;
    any_nan |= std::isnan(d2);
  }
  return any_nan ? NAN : out;
}

}  // namespace HWY_NAMESPACE
}  // namespace loader_dem
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <atomic>

namespace loader_dem {

HWY_EXPORT(PairKernel);
HWY_EXPORT(PackDiscRows);
HWY_EXPORT(AnyMovedPast);
HWY_EXPORT(MaxMovedSq);

void pair_kernel(PairKernelArgs& a) { HWY_DYNAMIC_DISPATCH(PairKernel)(a); }

void pack_disc_rows(const State& s, std::vector<DiscRow>& rows) {
  rows.resize(s.x.size());
  HWY_DYNAMIC_DISPATCH(PackDiscRows)(s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), int64_t(s.x.size()),
                                     rows.data());
}

bool any_moved_past(const double* x, const double* y, const double* x0, const double* y0, int64_t n, double lim) {
  return HWY_DYNAMIC_DISPATCH(AnyMovedPast)(x, y, x0, y0, n, lim);
}

double max_moved_sq(const double* x, const double* y, const double* x0, const double* y0, int64_t n) {
  return HWY_DYNAMIC_DISPATCH(MaxMovedSq)(x, y, x0, y0, n);
}

namespace {

// Compiled and supported with no target forced. hwy::SupportedTargets
// runs CPUID (slow, and in a virtual machine a trap), so it is asked once.
int64_t available_targets() {
  static const int64_t all = hwy::SupportedTargets() & HWY_TARGETS;
  return all;
}

// The target the dispatch picks: the best one compiled and supported
// (Highway numbers its targets best first, from the lowest bit), or the
// forced one.
std::atomic<int64_t> forced_target{0};

int64_t chosen_target() {
  const int64_t forced = forced_target.load(std::memory_order_relaxed);
  const int64_t t = forced != 0 ? forced : available_targets();
  return t & -t;
}

}  // namespace

const char* pair_kernel_target() { return hwy::TargetName(chosen_target()); }

std::vector<std::string> pair_kernel_targets() {
  std::vector<std::string> out;
  for (int64_t t = available_targets(); t != 0; t &= t - 1) out.push_back(hwy::TargetName(t & -t));
  return out;
}

bool force_pair_kernel_target(const std::string& name) {
  const int64_t all = available_targets();
  int64_t pick = 0;
  for (int64_t t = all; t != 0 && !name.empty(); t &= t - 1)
    if (name == hwy::TargetName(t & -t)) pick = t & -t;
  if (!name.empty() && pick == 0) return false;
  hwy::SetSupportedTargetsForTest(pick);  // 0: back to what the CPU has
  forced_target.store(pick, std::memory_order_relaxed);
  return true;
}

bool pair_kernel_pays() {
  // AVX-512 and AVX2 beat the scalar pass; SSE4, SSSE3 and Highway's
  // scalar target do not (bench/results/pair_kernel.md).
  const int64_t t = chosen_target();
  return t == HWY_AVX3 || t == HWY_AVX2;
}

}  // namespace loader_dem
#endif
