// Contacts stage: narrow phase over the active candidates and the walls.
// Separation clears a candidate's history. Candidates between two sleepers
// are not visited, so their contacts stay frozen. Pair contacts run the law
// where they are found: in a vectorized pass (pair_kernel) when enough
// candidates touch, otherwise (or with rolling resistance) in a scalar
// pass; both give the same bits. Bucket contacts are found from the cell
// grid around the bucket (its outline and box come from the bucket stage)
// and keep their history by a sorted merge.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "contact_law.h"
#include "geometry.h"
#include "stages.h"

namespace loader_dem {

namespace {

// The vectorized pair pass evaluates the law for every candidate and masks
// the non-touching ones; below this touching fraction the scalar pass,
// which skips them, is faster (bench/results/pair_kernel.md). Both give the
// same bits.
constexpr double kVectorMinTouching = 0.2;

// Bucket travel before its contact candidates are gathered again [m].
constexpr double kBucketReuse = 1e-3;

// The sleeper that touching pair (i, j), normal force fn [N], wakes, or -1:
// a moving (or, with wake_force, pushing) disc pressing on a sleeper.
int woken_by_pair(const Model& model, const State& s, int i, int j, double fn) {
  if (s.asleep[i] == s.asleep[j]) return -1;
  const int a = s.asleep[i] ? j : i;
  const double v2 = s.vx[a] * s.vx[a] + s.vy[a] * s.vy[a];
  const double wake_f = model.sleep.wake_force;
  const bool wakes = v2 > model.sleep.speed * model.sleep.speed || (wake_f > 0 && fn > wake_f);
  return wakes ? (s.asleep[i] ? i : j) : -1;
}

// The vectorized pair pass is faster than the scalar one only as AVX-512
// code (bench/results/pair_kernel.md); compiled for AVX2 or baseline x86-64
// it is slower. By default (LOADER_DEM_PAIR_KERNEL=auto) the kernel is
// built for x86-64-v4 and runs only where the CPU has it; elsewhere the
// scalar pass runs. The other settings exist to measure that choice:
// scalar never runs the kernel, and baseline, x86-64-v3 or x86-64-v4 build
// it for that instruction set and run it wherever enough pairs touch. All
// give the same bits.
#if defined(LOADER_DEM_PAIR_KERNEL_SCALAR) || (!defined(__x86_64__) && !defined(LOADER_DEM_PAIR_KERNEL_BASELINE))
#define PAIR_KERNEL_TARGET
bool vector_pass_available() { return false; }
#elif defined(LOADER_DEM_PAIR_KERNEL_BASELINE)
#define PAIR_KERNEL_TARGET
bool vector_pass_available() { return true; }
#elif defined(LOADER_DEM_PAIR_KERNEL_V3)
#define PAIR_KERNEL_TARGET __attribute__((target("arch=x86-64-v3")))
bool vector_pass_available() { return true; }
#elif defined(LOADER_DEM_PAIR_KERNEL_V4)
#define PAIR_KERNEL_TARGET __attribute__((target("arch=x86-64-v4")))
bool vector_pass_available() { return true; }
#else
#define PAIR_KERNEL_TARGET __attribute__((target("arch=x86-64-v4")))
bool vector_pass_available() {
  // x86-64-v4 is AVX-512 F, BW, CD, DQ and VL (feature names both GCC and clang know).
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                          __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("avx512vl");
  return has;
}
#endif

// One candidate pair (i, j) in its contact frame: n from j towards i,
// t = perp(n). Written once, branch-free, for both pair passes (the scalar
// one and the vectorized pair_kernel), so they compute the same operations
// in the same order. Not touching (or coincident): touching = false and
// the other fields are finite but meaningless.
struct PairFrame {
  bool touching;
  double nx, ny, tx, ty;  // [-]
  double overlap;         // [m]
  double v_n, v_t;        // relative velocity of i against j, normal (> 0 separating) and tangential [m/s]
  double ri, rj;          // [m]
};

__attribute__((always_inline)) inline PairFrame pair_frame(const double* __restrict x, const double* __restrict y,
                                                           const double* __restrict vx, const double* __restrict vy,
                                                           const double* __restrict om,
                                                           const double* __restrict rad, int i, int j) {
  const double dx = x[i] - x[j], dy = y[i] - y[j], rsum = rad[i] + rad[j];
  const double d2 = dx * dx + dy * dy;
  PairFrame f;
  f.touching = (d2 < rsum * rsum) & (d2 > 0.0);
  f.ri = rad[i];
  f.rj = rad[j];
  const double d = std::sqrt(f.touching ? d2 : 1.0), inv = 1.0 / d;
  f.nx = dx * inv;
  f.ny = dy * inv;
  f.tx = -f.ny;
  f.ty = f.nx;
  f.overlap = (f.ri + f.rj) - d;
  const double w = om[i] * f.ri + om[j] * f.rj;
  const double vrx = (vx[i] - vx[j]) - w * f.tx, vry = (vy[i] - vy[j]) - w * f.ty;
  f.v_n = vrx * f.nx + vry * f.ny;
  f.v_t = vrx * f.tx + vry * f.ty;
  return f;
}

// The slot of a touching pair: force on i, torques on i and j.
__attribute__((always_inline)) inline Scratch::PairForce pair_slot(const PairFrame& f, double fn, double ft,
                                                                   double m_roll) {
  return {fn * f.nx - ft * f.tx, fn * f.ny - ft * f.ty, f.ri * ft - m_roll, f.rj * ft + m_roll};
}

// Narrow phase and contact law of active pairs [b, e) into their slots,
// skipping the law for pairs that do not touch; with rolling resistance
// when mu_r > 0.
void pair_pass(const Model& model, State& s, Scratch& sc, Scratch::PairForce* __restrict out, int chunk, int64_t b,
               int64_t e) {
  const double* __restrict rad = s.radius.data();
  const double* __restrict im = s.inv_mass.data();
  const double* __restrict om = s.omega.data();
  const uint8_t* __restrict asleep = s.asleep.data();
  const int32_t* __restrict act = sc.active_pairs.data();
  PairContact* __restrict pairs = s.pairs.data();
  const ContactParams par = contact_params(model.material, model.material.friction_particle);
  const double dt = model.dt;
  const bool roll = par.mu_r > 0.0;
  double worst = 0.0;
  int32_t touching = 0;
  std::vector<int32_t>& wake = sc.chunk_wake[chunk];
  wake.clear();
  for (int64_t q = b; q < e; ++q) {
    PairContact& c = pairs[act[q]];
    const int i = c.i, j = c.j;
    const PairFrame f = pair_frame(s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), om, rad, i, j);
    if (!f.touching) {
      c.spring_t = c.rolling_m = 0.0;
      out[q] = {0.0, 0.0, 0.0, 0.0};
      continue;
    }
    ++touching;
    // The rolling terms cost two divisions, so they are computed only when
    // rolling resistance is on.
    const ContactKinematics k{f.overlap, f.v_n, f.v_t, om[i] - om[j], roll ? f.ri * f.rj / (f.ri + f.rj) : 0.0,
                              roll ? 1.0 / (im[i] + im[j]) : 0.0};
    const ContactForce law = evaluate_contact(par, k, dt, c.spring_t, c.rolling_m);
    out[q] = pair_slot(f, law.f_n, law.f_t, law.m_roll);
    if (asleep[i] != asleep[j]) {
      const int woken = woken_by_pair(model, s, i, j, law.f_n);
      if (woken >= 0) wake.push_back(woken);
    }
    const double r_min = std::min(rad[i], rad[j]);
    if (f.overlap > worst * r_min) worst = f.overlap / r_min;  // divides only on a new maximum
  }
  sc.chunk_overlap[chunk] = worst;
  sc.chunk_touching[chunk] = touching;
}

// The same pair_frame and normal_tangential for double without rolling
// resistance, in a loop the compiler vectorizes: every candidate is
// computed, the non-touching ones are masked to zero, and nothing in the
// loop branches or calls. The history goes back to State::pairs in a
// second, scalar loop (a scatter), and the wake checks run over the pairs
// with one sleeper only. *worst_bits is the largest overlap / smaller
// radius as the bits of a double: for non-negative doubles the integer
// order is the numeric order, and an integer max vectorizes where a
// floating-point one (NaN rules) does not.
PAIR_KERNEL_TARGET
void pair_kernel(const double* __restrict x, const double* __restrict y, const double* __restrict vx,
                 const double* __restrict vy, const double* __restrict om, const double* __restrict rad,
                 const int32_t* __restrict pi, const int32_t* __restrict pj, const int32_t* __restrict act,
                 const PairContact* __restrict hist, const ContactParams par, double dt, double fn_floor,
                 int64_t n, Scratch::PairForce* __restrict out, double* __restrict spring,
                 double* __restrict fn_out, int64_t* worst_bits) {
  int64_t worst = 0;
  for (int64_t q = 0; q < n; ++q) {
    const PairFrame f = pair_frame(x, y, vx, vy, om, rad, pi[q], pj[q]);
    const bool t = f.touching;
    const NormalTangentialT<double> law =
        normal_tangential(par, fn_floor, f.overlap, f.v_n, f.v_t, dt, hist[act[q]].spring_t);
    const Scratch::PairForce slot = pair_slot(f, law.f_n, law.f_t, 0.0);
    out[q].fx = t ? slot.fx : 0.0;
    out[q].fy = t ? slot.fy : 0.0;
    out[q].ti = t ? slot.ti : 0.0;
    out[q].tj = t ? slot.tj : 0.0;
    spring[q] = t ? law.spring : 0.0;  // separation clears the history
    fn_out[q] = t ? law.f_n : -INFINITY;  // -inf: not touching (fn < 0 is a contact under the literal rule)
    const double ratio = t ? f.overlap / (f.ri < f.rj ? f.ri : f.rj) : 0.0;
    int64_t bits;
    std::memcpy(&bits, &ratio, sizeof bits);
    worst = bits > worst ? bits : worst;
  }
  *worst_bits = worst;
}

// pair_kernel over active pairs [b, e), then the history and the wake checks.
void pair_pass_vector(const Model& model, State& s, Scratch& sc, int chunk, int64_t b, int64_t e) {
  PairContact* __restrict pairs = s.pairs.data();
  const int32_t* __restrict act = sc.active_pairs.data();
  const double* __restrict spring = sc.pair_spring.data();
  const double* __restrict fn = sc.pair_fn.data();
  const ContactParams par = contact_params(model.material, model.material.friction_particle);
  int64_t worst_bits = 0;
  pair_kernel(s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), s.omega.data(), s.radius.data(),
              sc.active_i.data() + b, sc.active_j.data() + b, act + b, pairs, par, model.dt,
              normal_force_floor(par), e - b, sc.pair_force.data() + b,
              sc.pair_spring.data() + b, sc.pair_fn.data() + b, &worst_bits);
  std::memcpy(&sc.chunk_overlap[chunk], &worst_bits, sizeof worst_bits);
  int32_t touching = 0;
  for (int64_t q = b; q < e; ++q) {
    PairContact& c = pairs[act[q]];
    const bool t = fn[q] > -INFINITY;
    c.spring_t = spring[q];
    c.rolling_m = t ? c.rolling_m : 0.0;
    touching += t;
  }
  sc.chunk_touching[chunk] = touching;
  std::vector<int32_t>& wake = sc.chunk_wake[chunk];
  wake.clear();
  const auto first = std::lower_bound(sc.mixed_pairs.begin(), sc.mixed_pairs.end(), int32_t(b));
  const auto last = std::lower_bound(first, sc.mixed_pairs.end(), int32_t(e));
  for (auto it = first; it != last; ++it) {
    const int32_t q = *it;
    if (!(fn[q] > -INFINITY)) continue;  // not touching
    const int woken = woken_by_pair(model, s, sc.active_i[q], sc.active_j[q], fn[q]);
    if (woken >= 0) wake.push_back(woken);
  }
}

}  // namespace

void stage_contacts(const Model& model, State& s, Scratch& sc) {
  sc.touch_walls.clear();
  sc.touch_bucket.clear();

  // Pairs: narrow phase and contact law in one pass, one slot per active
  // pair (parallel chunks; each slot depends only on its own pair).
  const int64_t n_pairs = int64_t(sc.active_pairs.size());
  if (!vector_pass_available() || model.material.rolling_friction > 0.0 ||
             (sc.pair_touching >= 0 && double(sc.pair_touching) < kVectorMinTouching * double(n_pairs))) {
    // No fast vector unit, rolling resistance, or few candidates touching
    // (a loose or falling bed): the scalar pass, which skips the law for
    // non-touching pairs.
    sc.pair_force.resize(n_pairs);
    sc.pair_chunks = for_chunks(model, sc, n_pairs, [&](int c, int64_t b, int64_t e) {
      pair_pass(model, s, sc, sc.pair_force.data(), c, b, e);
    });
  } else {
    sc.pair_force.resize(n_pairs);
    sc.pair_spring.resize(n_pairs);
    sc.pair_fn.resize(n_pairs);
    sc.pair_chunks = for_chunks(model, sc, n_pairs, [&](int c, int64_t b, int64_t e) {
      pair_pass_vector(model, s, sc, c, b, e);
    });
  }

  sc.pair_touching = 0;
  for (int c = 0; c < sc.pair_chunks; ++c) sc.pair_touching += sc.chunk_touching[c];

  for (int k : sc.active_walls) {
    WallContact& c = s.wall_pairs[k];
    const std::pair<int, int> ws = model.static_segment(c.segment);
    const auto& wl = model.walls[ws.first];
    const Vec2 ctr(s.x[c.i], s.y[c.i]);
    Vec2 p;
    bool touching = false;
    double dx = 0, dy = 0, d2 = 0;
    const double r = s.radius[c.i];
    if (owned_contact_point(wl.points, ws.second, ctr, &p)) {
      dx = ctr.x() - p.x();
      dy = ctr.y() - p.y();
      d2 = dx * dx + dy * dy;
      touching = d2 < r * r && d2 > 0.0;
    }
    if (!touching) {
      c.spring_t = c.rolling_m = 0.0;
      continue;
    }
    const double d = std::sqrt(d2);
    sc.touch_walls.push_back({k, dx / d, dy / d, r - d, p.x(), p.y()});
  }

  // Bucket: candidates from the grid, contacts in (particle, segment) order.
  sc.next_bucket.clear();
  if (sc.bucket.present) {
    const auto& bw = sc.bucket.outline;
    const Box& box = sc.bucket.box;
    const double bx0 = box.x0, bx1 = box.x1, by0 = box.y0, by1 = box.y1;
    if (sc.candidates_grid != sc.grid_builds || max_vertex_shift(sc.bucket_at_candidates, bw) >= kBucketReuse) {
      particles_near(model, s, sc, bx0, bx1, by0, by1, kBucketReuse, sc.bucket_candidates);
      sc.bucket_at_candidates = bw;
      sc.candidates_grid = sc.grid_builds;
    }
    const int n_static = model.static_segments();
    size_t o = 0;
    const auto& old = s.bucket_contacts;
    for (int i : sc.bucket_candidates) {
      const Vec2 ctr(s.x[i], s.y[i]);
      const double r = s.radius[i];
      if (ctr.x() + r < bx0 || ctr.x() - r > bx1 || ctr.y() + r < by0 || ctr.y() - r > by1) continue;
      for (int k = 0; k + 1 < int(bw.size()); ++k) {
        Vec2 p;
        if (!owned_contact_point(bw, k, ctr, &p)) continue;
        const double dx = ctr.x() - p.x(), dy = ctr.y() - p.y();
        const double d2 = dx * dx + dy * dy;
        if (d2 >= r * r || d2 == 0.0) continue;
        const int seg = n_static + k;
        WallContact c{i, seg, 0.0, 0.0};
        while (o < old.size() && (old[o].i < i || (old[o].i == i && old[o].segment < seg))) ++o;
        if (o < old.size() && old[o].i == i && old[o].segment == seg) {
          c.spring_t = old[o].spring_t;
          c.rolling_m = old[o].rolling_m;
        }
        const double d = std::sqrt(d2);
        sc.touch_bucket.push_back({int32_t(sc.next_bucket.size()), dx / d, dy / d, r - d, p.x(), p.y()});
        sc.next_bucket.push_back(c);
        if (s.asleep[i]) sc.wake.push_back(i);
      }
    }
  }
  s.bucket_contacts.swap(sc.next_bucket);
}

}  // namespace loader_dem
