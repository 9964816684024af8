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
  V worst = zero;
  int64_t touching = 0;
  int64_t q = 0;
  for (; q + int64_t(lanes) <= a.n; q += int64_t(lanes)) {
    const int32_t* i = a.pi + q;
    const int32_t* j = a.pj + q;
    const V ri = load_at(d, a.rad, i), rj = load_at(d, a.rad, j);
    const PairFrameT<L> f = HWY_NAMESPACE::pair_frame<L>(
        load_at(d, a.x, i), load_at(d, a.y, i), load_at(d, a.vx, i), load_at(d, a.vy, i), load_at(d, a.om, i), ri,
        load_at(d, a.x, j), load_at(d, a.y, j), load_at(d, a.vx, j), load_at(d, a.vy, j), load_at(d, a.om, j), rj);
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

}  // namespace HWY_NAMESPACE
}  // namespace loader_dem
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <atomic>

namespace loader_dem {

HWY_EXPORT(PairKernel);

void pair_kernel(PairKernelArgs& a) { HWY_DYNAMIC_DISPATCH(PairKernel)(a); }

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
