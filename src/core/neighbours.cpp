// Neighbour stage: a cell grid over the list anchors gives a Verlet list of
// candidate pairs within contact distance plus a skin. The list is rebuilt
// only when an awake disc has moved more than half the skin from its anchor,
// which guarantees that no contact is missed in between; histories move to
// the new list by a sorted merge. Then the active lists are rebuilt when
// the awake set has changed, and from them the pair slots (what the pair
// pass visits): the active pairs within a smaller inner skin, rebuilt by
// the same rule when a disc has moved half of it. That travel, measured
// each step, also bounds every disc's distance from its list anchor, and
// while the bound is under half the skin the list's own test is spared.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "pair_kernel.h"
#include "stages.h"

namespace loader_dem {

namespace {

// Cell of a coordinate `v` [m] past the grid origin, clamped into [0, n):
// NaN and far-away values land in an edge cell instead of overflowing int.
int cell_of(double v, double cell, int n) {
  const double c = v / cell;
  if (!(c >= 0.0)) return 0;
  if (c >= double(n - 1)) return n - 1;
  return int(c);
}

bool moved_past_skin(const Model& model, const State& s, Scratch& sc) {
  ++sc.skin_tests;
  const int n = s.size();
  if (int(s.anchor_x.size()) != n) return true;
  const double lim = 0.25 * model.neighbour.skin * model.neighbour.skin;
  const auto any_disc = [&] {
    return any_moved_past(s.x.data(), s.y.data(), s.anchor_x.data(), s.anchor_y.data(), n, lim);
  };
  if (!sc.lists_valid) return any_disc();
  // With at least half the discs awake, every disc first, in vectors:
  // mostly none has moved that far, and then no awake one has either.
  // Otherwise (and with few awake, where the list is shorter) the awake
  // ones decide: a sleeper's last step before it fell asleep may have
  // taken it past the limit (bench/results/profile.md).
  if (2 * sc.awake.size() >= size_t(n) && !any_disc()) return false;
  for (int k : sc.awake) {
    const double dx = s.x[k] - s.anchor_x[k], dy = s.y[k] - s.anchor_y[k];
    if (dx * dx + dy * dy > lim) return true;
  }
  return false;
}

void build_grid(const Model& model, const State& s, Scratch& sc) {
  const int n = s.size();
  sc.grid_valid = true;
  ++sc.grid_builds;
  sc.r_max = 0;
  if (n == 0) {
    sc.grid_nx = sc.grid_ny = 0;
    return;
  }
  double xmin = s.anchor_x[0], xmax = xmin, ymin = s.anchor_y[0], ymax = ymin;
  for (int k = 0; k < n; ++k) {
    sc.r_max = std::max(sc.r_max, s.radius[k]);
    xmin = std::min(xmin, s.anchor_x[k]); xmax = std::max(xmax, s.anchor_x[k]);
    ymin = std::min(ymin, s.anchor_y[k]); ymax = std::max(ymax, s.anchor_y[k]);
  }
  // Cells of 2 r_max + skin, but never many more cells than discs: discs
  // spread thinly over a huge box (one flung far by raw stepping, a strange
  // checkpoint) get coarser cells - the 3 x 3 block still holds every
  // candidate, and the lists come out the same - instead of a grid as large
  // as the box, or an int overflow.
  const double span_x = xmax - xmin, span_y = ymax - ymin, max_cells = 4.0 * n + 64.0;
  double cell = 2.0 * sc.r_max + model.neighbour.skin;
  double nx = std::floor(span_x / cell) + 1.0, ny = std::floor(span_y / cell) + 1.0;
  if (!(nx * ny <= max_cells)) {
    const double side = std::sqrt(max_cells) - 1.0;  // cells per side at most
    cell = std::max({cell, span_x / side, span_y / side});
    nx = std::floor(span_x / cell) + 1.0;
    ny = std::floor(span_y / cell) + 1.0;
    if (!(nx * ny <= max_cells)) {  // spans beyond the double range: one cell
      cell = INFINITY;
      nx = ny = 1.0;
    }
  }
  sc.cell = cell;
  sc.grid_x0 = xmin;
  sc.grid_y0 = ymin;
  sc.grid_nx = std::max(1, int(nx));
  sc.grid_ny = std::max(1, int(ny));
  sc.cell_head.assign(size_t(sc.grid_nx) * sc.grid_ny, -1);
  sc.cell_next.assign(n, -1);
  for (int k = n - 1; k >= 0; --k) {
    const int cx = cell_of(s.anchor_x[k] - xmin, sc.cell, sc.grid_nx);
    const int cy = cell_of(s.anchor_y[k] - ymin, sc.cell, sc.grid_ny);
    const size_t c = size_t(cy) * sc.grid_nx + cx;
    sc.cell_next[k] = sc.cell_head[c];
    sc.cell_head[c] = k;
  }
}

template <class C, class Key>
void carry_history(const std::vector<C>& old, std::vector<C>& fresh, Key key) {
  size_t o = 0;
  for (C& c : fresh) {
    while (o < old.size() && key(old[o]) < key(c)) ++o;
    if (o < old.size() && key(old[o]) == key(c)) {
      c.spring_t = old[o].spring_t;
      c.rolling_m = old[o].rolling_m;
    }
  }
}

void rebuild_lists(const Model& model, State& s, Scratch& sc) {
  const int n = s.size();
  const double skin = model.neighbour.skin;
  s.anchor_x = s.x;
  s.anchor_y = s.y;
  build_grid(model, s, sc);
  ++sc.rebuilds;

  // The new lists are built in Scratch's buffers, which then hold the old
  // ones: no allocation per rebuild once the capacity is there.
  std::vector<PairContact>& pairs = sc.new_pairs;
  pairs.clear();
  for (int i = 0; i < n; ++i) {
    const int cx = cell_of(s.x[i] - sc.grid_x0, sc.cell, sc.grid_nx);
    const int cy = cell_of(s.y[i] - sc.grid_y0, sc.cell, sc.grid_ny);
    for (int yy = std::max(0, cy - 1); yy <= std::min(sc.grid_ny - 1, cy + 1); ++yy)
      for (int xx = std::max(0, cx - 1); xx <= std::min(sc.grid_nx - 1, cx + 1); ++xx)
        for (int j = sc.cell_head[size_t(yy) * sc.grid_nx + xx]; j >= 0; j = sc.cell_next[j]) {
          if (j <= i) continue;
          const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i];
          const double reach = s.radius[i] + s.radius[j] + skin;
          if (dx * dx + dy * dy < reach * reach) pairs.push_back({i, j, 0.0, 0.0});
        }
  }
  std::sort(pairs.begin(), pairs.end(), [](const PairContact& a, const PairContact& b) {
    return a.i < b.i || (a.i == b.i && a.j < b.j);
  });
  carry_history(s.pairs, pairs, [](const PairContact& c) { return std::make_pair(c.i, c.j); });
  s.pairs.swap(pairs);

  std::vector<WallContact>& walls = sc.new_walls;
  walls.clear();
  for (int i = 0; i < n; ++i) {
    const Vec2 c(s.x[i], s.y[i]);
    int seg = 0;
    for (const auto& w : model.walls) {
      for (int k = 0; k < w.segments(); ++k, ++seg) {
        const Vec2 a = w.points[k], ab = w.points[k + 1] - a;
        double t = ab.squaredNorm() > 0 ? (c - a).dot(ab) / ab.squaredNorm() : 0.0;
        t = std::clamp(t, 0.0, 1.0);
        const double reach = s.radius[i] + skin;
        if ((a + t * ab - c).squaredNorm() < reach * reach) walls.push_back({i, seg, 0.0, 0.0});
      }
    }
  }
  carry_history(s.wall_pairs, walls, [](const WallContact& c) { return std::make_pair(c.i, c.segment); });
  s.wall_pairs.swap(walls);
  sc.lists_valid = false;
}

void rebuild_active(const State& s, Scratch& sc) {
  const int n = s.size();
  ++sc.active_builds;
  sc.awake.clear();
  for (int k = 0; k < n; ++k)
    if (!s.asleep[k]) sc.awake.push_back(k);
  sc.active_pairs.clear();
  for (int k = 0; k < int(s.pairs.size()); ++k)
    if (!s.asleep[s.pairs[k].i] || !s.asleep[s.pairs[k].j]) sc.active_pairs.push_back(k);
  sc.active_walls.clear();
  for (int k = 0; k < int(s.wall_pairs.size()); ++k)
    if (!s.asleep[s.wall_pairs[k].i]) sc.active_walls.push_back(k);

  sc.awake_flag.assign(n, 0.0);
  for (int k : sc.awake) sc.awake_flag[k] = 1.0;
  sc.awake_mass.resize(sc.awake.size());
  for (size_t a = 0; a < sc.awake.size(); ++a) sc.awake_mass[a] = 1.0 / s.inv_mass[sc.awake[a]];

  std::vector<int32_t>& pos = sc.awake_index;
  pos.assign(n, -1);
  for (int a = 0; a < int(sc.awake.size()); ++a) pos[sc.awake[a]] = a;
  sc.lists_valid = true;
}

// The slots' inner skin [m]: Tuning::inner_skin_speed times the step.
double inner_skin(const Model& model, const Scratch& sc) { return sc.tuning.inner_skin_speed * model.dt; }

// Whether the slots use the inner skin (otherwise every active pair is one).
bool inner_list(const Model& model, const Scratch& sc) {
  const double inner = inner_skin(model, sc);
  return inner > 0.0 && inner < model.neighbour.skin;
}

// The Verlet rule for the slots: some disc has moved more than half the
// inner skin since the last slot build. Sleepers do not move while the
// slots stand (a disc falling asleep or waking rebuilds the active lists),
// so scanning every disc, in vectors, finds the same answer as scanning
// the awake ones. `travel2` is max_moved_sq from the slot build's
// positions, or NaN where it has not been taken (or some travel is NaN,
// which the rule skips).
bool moved_past_inner(const Model& model, const State& s, const Scratch& sc, double travel2) {
  const int n = s.size();
  if (int(sc.slot_x.size()) != n) return true;
  const double inner = inner_skin(model, sc), lim = 0.25 * inner * inner;
  if (!std::isnan(travel2)) return travel2 > lim;
  return any_moved_past(s.x.data(), s.y.data(), sc.slot_x.data(), sc.slot_y.data(), n, lim);
}

// Whether no disc can have moved half the Verlet skin from its list anchor:
// each is within sqrt(travel2) of where it was at the last slot build,
// which was within slot_anchor_gap of its anchor. The margin covers the
// rounding of both distances, so whenever this holds, moved_past_skin
// (any set of discs) finds none, and it need not run.
bool within_skin_by_slots(const Model& model, const State& s, const Scratch& sc, double travel2) {
  if (int(s.anchor_x.size()) != s.size()) return false;
  return std::sqrt(travel2) + sc.slot_anchor_gap < 0.5 * model.neighbour.skin * (1.0 - 1e-9);
}

// A history other than +0.0 in both fields: the pass has yet to clear it
// (a -0.0 too, so that leaving the pair out keeps the same bits).
bool has_history(const PairContact& c) {
  uint64_t a, b;
  std::memcpy(&a, &c.spring_t, sizeof a);
  std::memcpy(&b, &c.rolling_m, sizeof b);
  return (a | b) != 0;
}

// The pair slots from the active pairs, and each awake disc's slots. One
// pass over the active pairs keeps the slots, their discs, the mixed ones
// and each awake disc's count; a second one over the slots places the
// entries (a counting sort, so each disc's entries stay in slot order).
// Sleepers count into start[0], which is cleared before the prefix sum.
void build_slots(const Model& model, const State& s, Scratch& sc) {
  ++sc.slot_builds;
  const size_t n_active = sc.active_pairs.size(), n_awake = sc.awake.size();
  const bool inner = inner_list(model, sc);
  sc.slot_pairs.resize(n_active);
  sc.slot_i.resize(n_active);
  sc.slot_j.resize(n_active);
  sc.awake_pair_start.assign(n_awake + 1, 0);
  sc.mixed_slots.clear();
  const int32_t* __restrict act = sc.active_pairs.data();
  const PairContact* __restrict pairs = s.pairs.data();
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict r = s.radius.data();
  const int32_t* __restrict pos = sc.awake_index.data();
  int32_t* __restrict slot = sc.slot_pairs.data();
  int32_t* __restrict si = sc.slot_i.data();
  int32_t* __restrict sj = sc.slot_j.data();
  int32_t* __restrict start = sc.awake_pair_start.data();
  const double gap = inner_skin(model, sc);
  int32_t q = 0;
  for (size_t a = 0; a < n_active; ++a) {
    const int32_t k = act[a];
    const PairContact& c = pairs[k];
    const int32_t i = c.i, j = c.j;
    if (inner) {
      const double dx = x[j] - x[i], dy = y[j] - y[i];
      const double reach = r[i] + r[j] + gap;
      if (!(dx * dx + dy * dy < reach * reach) && !has_history(c)) continue;
    }
    slot[q] = k;
    si[q] = i;
    sj[q] = j;
    const int32_t pi = pos[i], pj = pos[j];
    ++start[pi + 1];
    ++start[pj + 1];
    if ((pi ^ pj) < 0) sc.mixed_slots.push_back(q);  // exactly one is asleep (-1)
    ++q;
  }
  sc.slot_pairs.resize(q);
  sc.slot_i.resize(q);
  sc.slot_j.resize(q);
  if (inner) {
    sc.slot_x = s.x;
    sc.slot_y = s.y;
    const int n = s.size();
    sc.slot_anchor_gap = INFINITY;
    if (sc.tuning.verlet_bound && int(s.anchor_x.size()) == n)
      sc.slot_anchor_gap = std::sqrt(max_moved_sq(s.x.data(), s.y.data(), s.anchor_x.data(), s.anchor_y.data(), n));
  }
  start[0] = 0;
  for (size_t a = 0; a < n_awake; ++a) start[a + 1] += start[a];

  sc.awake_pair_entry.resize(start[n_awake]);
  sc.slot_fill.assign(start, start + n_awake);
  int32_t* __restrict fill = sc.slot_fill.data();
  int32_t* __restrict entry = sc.awake_pair_entry.data();
  for (int32_t b = 0; b < q; ++b) {
    const int32_t pi = pos[si[b]], pj = pos[sj[b]];
    if (pi >= 0) entry[fill[pi]++] = 2 * b;
    if (pj >= 0) entry[fill[pj]++] = 2 * b + 1;
  }
}

}  // namespace

void particles_near(const Model& model, const State& s, const Scratch& sc, double x0, double x1,
                    double y0, double y1, double margin, std::vector<int32_t>& out) {
  out.clear();
  if (!sc.grid_valid || sc.grid_nx == 0) return;
  const double pad = margin + sc.r_max + 0.5 * model.neighbour.skin;
  // Cell range [a, b] covering [lo, hi], clipped to the grid (empty when
  // outside it; the whole grid when NaN) without converting huge values to int.
  auto range = [&](double lo, double hi, double origin, int n, int& a, int& b) {
    const double ca = std::floor((lo - origin) / sc.cell), cb = std::floor((hi - origin) / sc.cell);
    a = ca > 0.0 ? (ca < double(n) ? int(ca) : n) : 0;
    b = cb < double(n - 1) ? (cb >= 0.0 ? int(cb) : -1) : n - 1;
  };
  int cx0, cx1, cy0, cy1;
  range(x0 - pad, x1 + pad, sc.grid_x0, sc.grid_nx, cx0, cx1);
  range(y0 - pad, y1 + pad, sc.grid_y0, sc.grid_ny, cy0, cy1);
  for (int yy = cy0; yy <= cy1; ++yy)
    for (int xx = cx0; xx <= cx1; ++xx)
      for (int k = sc.cell_head[size_t(yy) * sc.grid_nx + xx]; k >= 0; k = sc.cell_next[k]) out.push_back(k);
  std::sort(out.begin(), out.end());
}

void stage_neighbours(const Model& model, State& s, Scratch& sc) {
  const int every = model.neighbour.rebuild_every;
  const bool inner = inner_list(model, sc);
  // The slots' travel first where it may spare the Verlet list's test
  // (Tuning::verlet_bound): it is needed for the slots' rule anyway.
  double travel2 = NAN;
  // Sleepers have not moved since the slot build (falling asleep or waking
  // rebuilds the lists, and so the slots), so only vectors with an awake
  // disc are measured, or with few awake only the awake discs.
  if (every <= 0 && inner && sc.lists_valid && sc.tuning.verlet_bound && int(sc.slot_x.size()) == s.size() &&
      int(sc.awake_flag.size()) == s.size()) {
    if (double(sc.awake.size()) < sc.tuning.travel_list_below * double(s.size()))
      travel2 = max_moved_sq_listed(s.x.data(), s.y.data(), sc.slot_x.data(), sc.slot_y.data(), sc.awake);
    else
      travel2 = max_moved_sq_awake(s.x.data(), s.y.data(), sc.slot_x.data(), sc.slot_y.data(), sc.awake_flag.data(),
                                   s.size());
  }
  bool rebuild;
  if (every > 0)
    rebuild = int(s.anchor_x.size()) != s.size() || s.step % every == 0;
  else
    rebuild = !within_skin_by_slots(model, s, sc, travel2) && moved_past_skin(model, s, sc);
  if (rebuild) {
    rebuild_lists(model, s, sc);
  } else if (!sc.grid_valid) {
    build_grid(model, s, sc);
  }
  if (!sc.lists_valid) {
    rebuild_active(s, sc);
    build_slots(model, s, sc);
  } else if (inner && moved_past_inner(model, s, sc, travel2)) {
    build_slots(model, s, sc);
  }
}

}  // namespace loader_dem
