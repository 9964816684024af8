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
  for_each_disc_field([this](const char*, auto field) { (this->*field).emplace_back(); });
  id.back() = next_id;
  x.back() = px;
  y.back() = py;
  vx.back() = pvx;
  vy.back() = pvy;
  omega.back() = pomega;
  radius.back() = r;
  inv_mass.back() = 1.0 / model.mass(r);
  inv_inertia.back() = 1.0 / model.inertia(r);
}

void State::remove_particle(int k) {
  for_each_disc_field([this, k](const char*, auto field) {
    auto& v = this->*field;
    v.erase(v.begin() + k);
  });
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
  for_each_disc_field([&](const char*, auto field) { f.vec(this->*field); });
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
