// The pair law over Lanes (contact_law.h), written once. Included inside a
// namespace: by contact_law.h into loader_dem (ScalarLanes), and by
// pair_kernel.cpp into each of Highway's per-target namespaces (HwyLanes),
// so that every copy is compiled for its instruction set. No include guard
// and no includes of its own, for that reason; ContactParamsT must be in
// scope.

// The normal and tangential law, written once and branch-free (selects
// only) over Lanes: the scalar loops and the vectorized pair pass
// instantiate it, so they compute the same operations in the same order.
// fn_floor is 0 under no_tension (the dashpot never pulls) and -inf for the
// paper's literal rule; `spring` is the tangential spring before the step [m].
template <class L>
struct NormalTangentialT {
  typename L::V f_n;     // [N]
  typename L::V f_t;     // [N]
  typename L::V spring;  // tangential spring after the step [m]
  typename L::M sliding;
};

template <class L, class V = typename L::V>
__attribute__((always_inline)) inline NormalTangentialT<L> normal_tangential(
    const ContactParamsT<V>& p, V fn_floor, V overlap, V v_n, V v_t, V dt, V spring) {
  const V zero = L::constant(0.0);
  const V fn_raw = p.k_n * overlap - p.eta_n * v_n;
  const V fn = L::select(L::lt(fn_raw, fn_floor), fn_floor, fn_raw);
  const V stick = spring + v_t * dt;
  const V ft_stick = p.k_s * stick + p.eta_s * v_t;
  const V cap = p.mu * L::select(L::gt(fn, zero), fn, zero);
  const V ft_slide = L::copysign(cap, ft_stick);
  const typename L::M sliding = L::gt(L::abs(ft_stick), cap);
  const V ft = L::select(sliding, ft_slide, ft_stick);
  // While sliding the spring is reset so that spring + dashpot equals the cap.
  const V spring_new = L::select(sliding, (ft_slide - p.eta_s * v_t) / p.k_s, stick);
  return {fn, ft, spring_new, sliding};
}

// One candidate pair (i, j) in its contact frame, over Lanes: n from j
// towards i, t = perp(n). Branch-free, for both pair passes. Not touching
// (or coincident): touching is false and the other fields are finite but
// meaningless.
template <class L>
struct PairFrameT {
  typename L::M touching;
  typename L::V nx, ny, tx, ty;  // [-]
  typename L::V overlap;         // [m]
  typename L::V v_n, v_t;        // relative velocity of i against j, normal (> 0 separating) and tangential [m/s]
};

// From the two discs' positions [m], velocities [m/s], spins [rad/s] and radii [m].
template <class L, class V = typename L::V>
__attribute__((always_inline)) inline PairFrameT<L> pair_frame(V xi, V yi, V vxi, V vyi, V omi, V ri, V xj, V yj,
                                                               V vxj, V vyj, V omj, V rj) {
  const V one = L::constant(1.0);
  const V dx = xi - xj, dy = yi - yj, rsum = ri + rj;
  const V d2 = dx * dx + dy * dy;
  PairFrameT<L> f;
  f.touching = L::both(L::lt(d2, rsum * rsum), L::gt(d2, L::constant(0.0)));
  const V d = L::sqrt(L::select(f.touching, d2, one)), inv = one / d;
  f.nx = dx * inv;
  f.ny = dy * inv;
  f.tx = L::neg(f.ny);
  f.ty = f.nx;
  f.overlap = (ri + rj) - d;
  const V w = omi * ri + omj * rj;
  const V vrx = (vxi - vxj) - w * f.tx, vry = (vyi - vyj) - w * f.ty;
  f.v_n = vrx * f.nx + vry * f.ny;
  f.v_t = vrx * f.tx + vry * f.ty;
  return f;
}

// The slot of a touching pair: force on i [N], torques on i and j [N*m].
template <class L, class V = typename L::V>
struct PairSlotT {
  V fx, fy, ti, tj;
};

template <class L, class V = typename L::V>
__attribute__((always_inline)) inline PairSlotT<L> pair_slot(const PairFrameT<L>& f, V ri, V rj, V fn, V ft,
                                                             V m_roll) {
  return {fn * f.nx - ft * f.tx, fn * f.ny - ft * f.ty, ri * ft - m_roll, rj * ft + m_roll};
}
