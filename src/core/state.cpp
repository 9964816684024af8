#include "loader_dem/state.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "loader_dem/hash.h"

namespace loader_dem {

void State::add_particle(const Model& model, double px, double py, double r,
                         double pvx, double pvy, double pomega) {
  // Ids increase along the arrays (appends take the next id, removals keep
  // the order, checkpoints are checked for it), so the last is the largest.
  const int32_t next_id = id.empty() ? 0 : id.back() + 1;
  id.push_back(next_id);
  x.push_back(px);
  y.push_back(py);
  vx.push_back(pvx);
  vy.push_back(pvy);
  angle.push_back(0.0);
  omega.push_back(pomega);
  radius.push_back(r);
  inv_mass.push_back(1.0 / model.mass(r));
  inv_inertia.push_back(1.0 / model.inertia(r));
  asleep.push_back(0);
  rest_time.push_back(0.0f);
}

template <class V>
static void erase_at(V& v, int k) { v.erase(v.begin() + k); }

void State::remove_particle(int k) {
  erase_at(id, k); erase_at(x, k); erase_at(y, k); erase_at(vx, k); erase_at(vy, k);
  erase_at(angle, k); erase_at(omega, k); erase_at(radius, k); erase_at(inv_mass, k);
  erase_at(inv_inertia, k); erase_at(asleep, k); erase_at(rest_time, k);
  // Drop its contacts and shift higher indices down; order is preserved.
  auto drop_pairs = [k](std::vector<PairContact>& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [k](const PairContact& c) { return c.i == k || c.j == k; }),
            v.end());
    for (auto& c : v) {
      if (c.i > k) --c.i;
      if (c.j > k) --c.j;
    }
  };
  auto drop_walls = [k](std::vector<WallContact>& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [k](const WallContact& c) { return c.i == k; }), v.end());
    for (auto& c : v)
      if (c.i > k) --c.i;
  };
  drop_pairs(pairs);
  drop_walls(wall_pairs);
  drop_walls(bucket_contacts);
  // The list anchors no longer match: the next step rebuilds the lists.
  anchor_x.clear();
  anchor_y.clear();
  ++removed;
}

uint64_t State::hash() const {
  Fnv1a f(kStateHashBasis);
  f.pod(time); f.pod(step);
  f.vec(id); f.vec(x); f.vec(y); f.vec(vx); f.vec(vy); f.vec(angle); f.vec(omega);
  f.vec(radius); f.vec(inv_mass); f.vec(inv_inertia); f.vec(asleep); f.vec(rest_time);
  for (const auto& c : pairs) { f.pod(c.i); f.pod(c.j); f.pod(c.spring_t); f.pod(c.rolling_m); }
  for (const auto* v : {&wall_pairs, &bucket_contacts})
    for (const auto& c : *v) { f.pod(c.i); f.pod(c.segment); f.pod(c.spring_t); f.pod(c.rolling_m); }
  f.vec(anchor_x); f.vec(anchor_y);
  f.pod(bucket.x); f.pod(bucket.y); f.pod(bucket.angle);
  f.pod(bucket_prev.x); f.pod(bucket_prev.y); f.pod(bucket_prev.angle);
  f.pod(removed);
  return f.h;
}

double smallest_radius(const State& s) {
  double r = INFINITY;
  for (double v : s.radius) r = std::min(r, v);
  return r;
}

}  // namespace loader_dem
