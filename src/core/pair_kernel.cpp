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
#include <cstring>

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
                              const int32_t* HWY_RESTRICT act, size_t count) {
  const hn::RebindToUnsigned<D> du;
  HWY_ALIGN double s[hn::MaxLanes(d)];
  HWY_ALIGN uint64_t keep[hn::MaxLanes(d)];
  hn::Store(hn::IfThenElseZero(touching, spring), d, s);
  hn::Store(hn::BitCast(du, hn::VecFromMask(d, touching)), du, keep);
  for (size_t l = 0; l < count; ++l) {
    PairContact& c = hist[act[l]];
    c.spring_t = s[l];
    // The rolling moment's bits and all ones or zero: kept or +0.0 without
    // a branch on the lane's touching (which the CPU cannot predict).
    uint64_t r;
    std::memcpy(&r, &c.rolling_m, sizeof r);
    r &= keep[l];
    std::memcpy(&c.rolling_m, &r, sizeof r);
  }
}

// The constants of the law in vectors.
template <class D>
struct KernelConstants {
  using V = hn::Vec<D>;
  ContactParamsT<V> par;
  V fn_floor, dt, zero, not_touching;
};

// One vector of slots: lane l is the pair (i[l], j[l]), history act[l];
// the first `count` lanes' results go to out, fn and the history. The
// lanes past count hold a disc paired with itself (never touching), so
// they add nothing to worst or the touching count.
template <class D>
HWY_INLINE void slot_vector(D d, const PairKernelArgs& a, const KernelConstants<D>& k, const int32_t* HWY_RESTRICT i,
                            const int32_t* HWY_RESTRICT j, const int32_t* HWY_RESTRICT act, size_t count,
                            Scratch::PairForce* HWY_RESTRICT out, double* HWY_RESTRICT fn, hn::Vec<D>& worst,
                            int64_t& touching) {
  using L = HwyLanes<D>;
  using V = hn::Vec<D>;
  // The spring of pair k is the double at index 3 k + 1 from the array's
  // start (PairContact is two int32 and two doubles).
  const double* hist = reinterpret_cast<const double*>(a.hist) + 1;
  const V ri = load_at(d, a.rad, i), rj = load_at(d, a.rad, j);
  V xi, yi, vxi, vyi, xj, yj, vxj, vyj;
  load_rows(d, a.rows->v, i, xi, yi, vxi, vyi);
  load_rows(d, a.rows->v, j, xj, yj, vxj, vyj);
  const PairFrameT<L> f = HWY_NAMESPACE::pair_frame<L>(xi, yi, vxi, vyi, load_at(d, a.om, i), ri, xj, yj, vxj, vyj,
                                                       load_at(d, a.om, j), rj);
  const V spring = load_at(d, hist, act, 3);
  const NormalTangentialT<L> law =
      HWY_NAMESPACE::normal_tangential<L>(k.par, k.fn_floor, f.overlap, f.v_n, f.v_t, k.dt, spring);
  const PairSlotT<L> s = HWY_NAMESPACE::pair_slot<L>(f, ri, rj, law.f_n, law.f_t, k.zero);
  const auto t = f.touching;
  hn::StoreInterleaved4(hn::IfThenElseZero(t, s.fx), hn::IfThenElseZero(t, s.fy), hn::IfThenElseZero(t, s.ti),
                        hn::IfThenElseZero(t, s.tj), d, reinterpret_cast<double*>(out));
  store_history(d, law.spring, t, a.hist, act, count);
  hn::StoreU(hn::IfThenElse(t, law.f_n, k.not_touching), d, fn);
  // Every lane's ratio: dividing only the vectors where one may be a new
  // maximum was slower (bench/results/profile.md).
  worst = hn::Max(worst, hn::IfThenElseZero(t, hn::Div(f.overlap, hn::Min(ri, rj))));
  touching += int64_t(hn::CountTrue(d, t));
}

void PairKernel(PairKernelArgs& a) {
  using D = hn::ScalableTag<double>;
  const D d;
  using V = hn::Vec<D>;
  constexpr size_t kMaxLanes = hn::MaxLanes(d);
  const size_t lanes = hn::Lanes(d);
  const KernelConstants<D> k{
      {hn::Set(d, a.par.k_n), hn::Set(d, a.par.k_s), hn::Set(d, a.par.eta_n), hn::Set(d, a.par.eta_s),
       hn::Set(d, a.par.mu), a.par.no_tension, hn::Set(d, a.par.mu_r), hn::Set(d, a.par.rolling_damping_ratio), hn::Set(d, a.par.rolling_inertia)},
      hn::Set(d, a.fn_floor), hn::Set(d, a.dt), hn::Zero(d), hn::Set(d, -HUGE_VAL)};
  static_assert(sizeof(PairContact) == 3 * sizeof(double) && offsetof(PairContact, spring_t) == sizeof(double),
                "PairContact layout");
  // No pairs: no history array (and no pointer arithmetic on a null one).
  if (a.n <= 0) {
    a.worst = 0.0;
    a.touching = 0;
    return;
  }
  V worst = k.zero;
  int64_t touching = 0;
  int64_t q = 0;
  for (; q + int64_t(lanes) <= a.n; q += int64_t(lanes))
    slot_vector(d, a, k, a.pi + q, a.pj + q, a.act + q, lanes, a.out + q, a.fn + q, worst, touching);
  // The last slots that fill no whole vector: the same law on one more
  // vector, padded with slot q's first disc paired with itself.
  const size_t rest = size_t(a.n - q);
  if (rest > 0) {
    int32_t i[kMaxLanes], j[kMaxLanes], act[kMaxLanes];
    HWY_ALIGN Scratch::PairForce out[kMaxLanes];
    HWY_ALIGN double fn[kMaxLanes];
    for (size_t l = 0; l < lanes; ++l) {
      const bool real = l < rest;
      i[l] = a.pi[real ? q + int64_t(l) : q];
      j[l] = real ? a.pj[q + int64_t(l)] : i[l];
      act[l] = a.act[real ? q + int64_t(l) : q];
    }
    slot_vector(d, a, k, i, j, act, rest, out, fn, worst, touching);
    for (size_t l = 0; l < rest; ++l) {
      a.out[q + int64_t(l)] = out[l];
      a.fn[q + int64_t(l)] = fn[l];
    }
  }
  a.worst = hn::GetLane(hn::MaxOfLanes(d, worst));
  a.touching = touching;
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

size_t PackLanes() { return hn::Lanes(hn::ScalableTag<double>()); }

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

// MaxMovedSq over the vectors of discs [0, n) (a multiple of the lane
// count) that hold an awake disc (flag 1): the largest squared distance, or
// NaN if one is NaN.
double MaxMovedSqAwake(const double* HWY_RESTRICT x, const double* HWY_RESTRICT y, const double* HWY_RESTRICT x0,
                       const double* HWY_RESTRICT y0, const double* HWY_RESTRICT flag, int64_t n) {
  const hn::ScalableTag<double> d;
  const int64_t lanes = int64_t(hn::Lanes(d));
  const auto zero = hn::Zero(d);
  auto most = zero, sum = zero;  // the sum is NaN exactly when a distance is (see MaxMovedSq)
  for (int64_t k = 0; k < n; k += lanes) {
    if (hn::AllFalse(d, hn::Ne(hn::LoadU(d, flag + k), zero))) continue;
    const auto dx = hn::Sub(hn::LoadU(d, x + k), hn::LoadU(d, x0 + k));
    const auto dy = hn::Sub(hn::LoadU(d, y + k), hn::LoadU(d, y0 + k));
    const auto a = hn::Add(hn::Mul(dx, dx), hn::Mul(dy, dy));
    most = hn::Max(most, a);
    sum = hn::Add(sum, a);
  }
  HWY_ALIGN double lane[hn::MaxLanes(d)];
  HWY_ALIGN double total[hn::MaxLanes(d)];
  hn::Store(most, d, lane);
  hn::Store(sum, d, total);
  double out = 0.0;
  bool any_nan = false;
  for (int64_t l = 0; l < lanes; ++l) {
    out = lane[l] > out ? lane[l] : out;
    any_nan |= std::isnan(total[l]);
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
HWY_EXPORT(PackLanes);
HWY_EXPORT(AnyMovedPast);
HWY_EXPORT(MaxMovedSq);
HWY_EXPORT(MaxMovedSqAwake);

void pair_kernel(PairKernelArgs& a) { HWY_DYNAMIC_DISPATCH(PairKernel)(a); }

void pack_disc_rows(const State& s, std::vector<DiscRow>& rows) {
  rows.resize(s.x.size());
  HWY_DYNAMIC_DISPATCH(PackDiscRows)(s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), int64_t(s.x.size()),
                                     rows.data());
}

void pack_listed_rows(const State& s, const std::vector<int32_t>& list, std::vector<DiscRow>& rows) {
  const double* x = s.x.data();
  const double* y = s.y.data();
  const double* vx = s.vx.data();
  const double* vy = s.vy.data();
  DiscRow* out = rows.data();
  for (const int32_t i : list) out[i] = DiscRow{{x[i], y[i], vx[i], vy[i]}};
}

bool any_moved_past(const double* x, const double* y, const double* x0, const double* y0, int64_t n, double lim) {
  return HWY_DYNAMIC_DISPATCH(AnyMovedPast)(x, y, x0, y0, n, lim);
}

double max_moved_sq(const double* x, const double* y, const double* x0, const double* y0, int64_t n) {
  return HWY_DYNAMIC_DISPATCH(MaxMovedSq)(x, y, x0, y0, n);
}

double max_moved_sq_awake(const double* x, const double* y, const double* x0, const double* y0, const double* flag,
                          int64_t n) {
  const int64_t lanes = int64_t(HWY_DYNAMIC_DISPATCH(PackLanes)());
  const int64_t v_end = n / lanes * lanes;
  double out = HWY_DYNAMIC_DISPATCH(MaxMovedSqAwake)(x, y, x0, y0, flag, v_end);
  for (int64_t k = v_end; k < n; ++k) {
    if (flag[k] == 0.0) continue;
    const double dx = x[k] - x0[k], dy = y[k] - y0[k], d2 = dx * dx + dy * dy;
    if (std::isnan(d2)) return NAN;
    out = d2 > out ? d2 : out;
  }
  return out;
}

double max_moved_sq_listed(const double* x, const double* y, const double* x0, const double* y0,
                           const std::vector<int32_t>& list) {
  double out = 0.0;
  bool any_nan = false;
  for (const int32_t k : list) {
    const double dx = x[k] - x0[k], dy = y[k] - y0[k], d2 = dx * dx + dy * dy;
    out = d2 > out ? d2 : out;
    any_nan |= std::isnan(d2);
  }
  return any_nan ? NAN : out;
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
