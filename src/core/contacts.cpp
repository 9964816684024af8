// Contacts stage: narrow phase over the pair slots and the walls.
// Separation clears a candidate's history. Candidates between two sleepers
// are not visited, so their contacts stay frozen. Pair contacts run the law
// where they are found: in the vectorized pass (pair_kernel.h) where the
// instruction set makes it pay, otherwise (or with rolling resistance) in
// the scalar pass; both give the same bits. Bucket contacts are found from the cell
// grid around the bucket (its outline and box come from the bucket stage)
// and keep their history by a sorted merge.
#include <algorithm>
#include <cmath>

#include "contact_law.h"
#include "geometry.h"
#include "pair_kernel.h"
#include "stages.h"

namespace loader_dem {

namespace {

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

// Narrow phase and contact law of pair slots [b, e),
// skipping the law for pairs that do not touch; with rolling resistance
// when mu_r > 0.
void pair_pass(const Model& model, State& s, Scratch& sc, Scratch::PairForce* __restrict out, int chunk, int64_t b,
               int64_t e) {
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict vx = s.vx.data();
  const double* __restrict vy = s.vy.data();
  const double* __restrict rad = s.radius.data();
  const double* __restrict im = s.inv_mass.data();
  const double* __restrict om = s.omega.data();
  const uint8_t* __restrict asleep = s.asleep.data();
  const int32_t* __restrict act = sc.slot_pairs.data();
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
    const double ri = rad[i], rj = rad[j];
    const PairFrameT<ScalarLanes> f = pair_frame<ScalarLanes>(x[i], y[i], vx[i], vy[i], om[i], ri, x[j], y[j],
                                                              vx[j], vy[j], om[j], rj);
    if (!f.touching) {
      c.spring_t = c.rolling_m = 0.0;
      out[q] = {0.0, 0.0, 0.0, 0.0};
      continue;
    }
    ++touching;
    // The rolling terms cost two divisions, so they are computed only when
    // rolling resistance is on.
    const ContactKinematics k{f.overlap, f.v_n, f.v_t, om[i] - om[j], roll ? ri * rj / (ri + rj) : 0.0,
                              roll ? 1.0 / (im[i] + im[j]) : 0.0};
    const ContactForce law = evaluate_contact(par, k, dt, c.spring_t, c.rolling_m);
    const PairSlotT<ScalarLanes> slot = pair_slot<ScalarLanes>(f, ri, rj, law.f_n, law.f_t, law.m_roll);
    out[q] = {slot.fx, slot.fy, slot.ti, slot.tj};
    if (asleep[i] != asleep[j]) {
      const int woken = woken_by_pair(model, s, i, j, law.f_n);
      if (woken >= 0) wake.push_back(woken);
    }
    // Divides only when the ratio may exceed the maximum: below the
    // threshold (a margin far beyond rounding) it cannot, so the maximum
    // has the bits every ratio would give.
    const double r_min = std::min(rad[i], rad[j]);
    if (!(f.overlap < worst * r_min * (1.0 - 1e-12))) worst = std::max(worst, f.overlap / r_min);
  }
  sc.chunk_overlap[chunk] = worst;
  sc.chunk_touching[chunk] = touching;
}

// pair_kernel over pair slots [b, e), then the wake checks.
void pair_pass_vector(const Model& model, State& s, Scratch& sc, int chunk, int64_t b, int64_t e) {
  PairContact* __restrict pairs = s.pairs.data();
  const int32_t* __restrict act = sc.slot_pairs.data();
  const double* __restrict fn = sc.pair_fn.data();
  PairKernelArgs a;
  a.om = s.omega.data();
  a.rad = s.radius.data();
  a.rows = sc.disc_rows.data();
  a.pi = sc.slot_i.data() + b;
  a.pj = sc.slot_j.data() + b;
  a.act = act + b;
  a.hist = pairs;
  a.par = contact_params(model.material, model.material.friction_particle);
  a.dt = model.dt;
  a.fn_floor = normal_force_floor(a.par);
  a.n = e - b;
  a.out = sc.pair_force.data() + b;
  a.fn = sc.pair_fn.data() + b;
  a.worst = 0.0;
  a.touching = 0;
  pair_kernel(a);
  sc.chunk_overlap[chunk] = a.worst;
  sc.chunk_touching[chunk] = int32_t(a.touching);
  std::vector<int32_t>& wake = sc.chunk_wake[chunk];
  wake.clear();
  const auto first = std::lower_bound(sc.mixed_slots.begin(), sc.mixed_slots.end(), int32_t(b));
  const auto last = std::lower_bound(first, sc.mixed_slots.end(), int32_t(e));
  for (auto it = first; it != last; ++it) {
    const int32_t q = *it;
    if (!(fn[q] > -INFINITY)) continue;  // not touching
    const int woken = woken_by_pair(model, s, sc.slot_i[q], sc.slot_j[q], fn[q]);
    if (woken >= 0) wake.push_back(woken);
  }
}

// Touches found as (dx, dy) from the contact point to the centre and the
// radius r become unit normal and overlap r - |d|. A loop of its own: the
// square roots and divisions of all touches overlap there instead of
// stalling the search (the same operations, so the same bits).
void to_contact_frames(std::vector<Touch>& touches) {
  for (Touch& t : touches) {
    const double d = std::sqrt(t.nx * t.nx + t.ny * t.ny);
    t.nx = t.nx / d;
    t.ny = t.ny / d;
    t.overlap = t.overlap - d;
  }
}

// Keeps the bucket candidates that may touch a segment (`bounds`, the
// outline now) before they are gathered again. Until then, under the
// Verlet rule, each disc stays within half the skin of its list anchor
// (a sleeper that wakes farther away rebuilds the lists, and so the
// candidates), so it moves at most the skin from here, and each point of
// the outline moves less than Tuning::bucket_reuse: a disc farther than
// r + slack from every segment (slack = skin + reuse [m]) cannot touch one
// before then. may_touch's padding keeps the test conservative.
void keep_reachable(const State& s, const std::vector<SegmentBound>& bounds, double slack,
                    std::vector<int32_t>& candidates) {
  size_t kept = 0;
  for (const int32_t i : candidates) {
    const double x = s.x[i], y = s.y[i], reach = s.radius[i] + slack;
    bool near = false;
    for (const SegmentBound& b : bounds) near |= may_touch(b, x, y, reach);
    if (near) candidates[kept++] = i;
  }
  candidates.resize(kept);
}

}  // namespace

void stage_contacts(const Model& model, State& s, Scratch& sc) {
  sc.touch_walls.clear();
  sc.touch_bucket.clear();

  // Pairs: narrow phase and contact law in one pass over the pair slots
  // (parallel chunks; each slot depends only on its own pair).
  const int64_t n_pairs = int64_t(sc.slot_pairs.size());
  const Tuning& tune = sc.tuning;
  const bool vector = model.material.rolling_friction <= 0.0 &&
                      (tune.pair_pass == PairPass::kVector ||
                       (tune.pair_pass == PairPass::kRule && n_pairs >= tune.scalar_pass_below && pair_kernel_pays()));
  if (!vector) {
    // Rolling resistance, no vector unit that pays, or too few slots: the
    // scalar pass, which skips the law for non-touching pairs.
    sc.pair_force.resize(n_pairs);
    sc.pair_chunks = for_chunks(model, sc, n_pairs, [&](int c, int64_t b, int64_t e) {
      pair_pass(model, s, sc, sc.pair_force.data(), c, b, e);
    });
  } else {
    sc.pair_force.resize(n_pairs);
    sc.pair_fn.resize(n_pairs);
    // The sleepers' rows stand while the awake list is the one they were
    // packed with and no other state came between (a gap in the steps);
    // with many awake, packing every row in vectors costs less.
    const bool few = double(sc.awake.size()) < tune.pack_awake_below * double(s.x.size());
    if (few && sc.rows_step + 1 == s.step && sc.disc_rows.size() == s.x.size() && sc.rows_awake == sc.awake) {
      pack_listed_rows(s, sc.awake, sc.disc_rows);
    } else {
      pack_disc_rows(s, sc.disc_rows);
      sc.rows_awake = sc.awake;
      ++sc.rows_full_packs;
    }
    sc.rows_step = s.step;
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
    sc.touch_walls.emplace_back(k, dx, dy, r, p.x(), p.y());
  }
  to_contact_frames(sc.touch_walls);

  // Bucket: candidates from the grid, contacts in (particle, segment) order.
  sc.next_bucket.clear();
  if (sc.bucket.present) {
    const auto& bw = sc.bucket.outline;
    const int n_seg = int(bw.size()) - 1;
    const Box& box = sc.bucket.box;
    const double bx0 = box.x0, bx1 = box.x1, by0 = box.y0, by1 = box.y1;
    const bool gather = sc.candidates_grid != sc.grid_builds ||
                        !(max_vertex_shift(sc.bucket_at_candidates, bw) < tune.bucket_reuse);
    if (gather) {
      particles_near(model, s, sc, bx0, bx1, by0, by1, tune.bucket_reuse, sc.bucket_candidates);
      sc.bucket_at_candidates = bw;
      sc.candidates_grid = sc.grid_builds;
    }
    // The segments' reach (a root and a division each) only for candidates:
    // with the bucket away from every disc, none.
    std::vector<SegmentBound>& bounds = sc.bucket_bounds;
    if (!sc.bucket_candidates.empty()) {
      bounds.resize(n_seg);
      for (int k = 0; k < n_seg; ++k) bounds[k] = segment_bound(bw[k], bw[k + 1]);
      if (gather && model.neighbour.rebuild_every <= 0)  // the Verlet rule (stage_neighbours)
        keep_reachable(s, bounds, model.neighbour.skin + tune.bucket_reuse, sc.bucket_candidates);
    }
    const SegmentBound* __restrict bnd = bounds.data();
    const int n_static = model.static_segments();
    size_t o = 0;
    const auto& old = s.bucket_contacts;
    for (int i : sc.bucket_candidates) {
      const Vec2 ctr(s.x[i], s.y[i]);
      const double r = s.radius[i];
      if (ctr.x() + r < bx0 || ctr.x() - r > bx1 || ctr.y() + r < by0 || ctr.y() - r > by1) continue;
      for (int k = 0; k < n_seg; ++k) {
        Vec2 p;
        if (!may_touch(bnd[k], ctr.x(), ctr.y(), r) || !owned_contact_point(bw, k, ctr, &p)) continue;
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
        sc.touch_bucket.emplace_back(int32_t(sc.next_bucket.size()), dx, dy, r, p.x(), p.y());
        sc.next_bucket.push_back(c);
        if (s.asleep[i]) sc.wake.push_back(i);
      }
    }
  }
  to_contact_frames(sc.touch_bucket);
  s.bucket_contacts.swap(sc.next_bucket);
}

}  // namespace loader_dem
