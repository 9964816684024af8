// Energies of a state (energy.h).
#include "loader_dem/energy.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "geometry.h"
#include "loader_dem/step.h"

namespace loader_dem {

double kinetic_energy(const State& s) {
  double e = 0.0;
  for (int i = 0; i < s.size(); ++i) {
    if (s.asleep[i]) continue;
    e += 0.5 * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]) / s.inv_mass[i] +
         0.5 * s.omega[i] * s.omega[i] / s.inv_inertia[i];
  }
  return e;
}

double potential_energy(const Model& model, const State& s) {
  double e = 0;
  for (int i = 0; i < s.size(); ++i)
    e -= (model.gravity.x() * s.x[i] + model.gravity.y() * s.y[i]) / s.inv_mass[i];
  return e;
}

namespace {

// The pairs' springs. Every candidate adds its term or +0.0, which leaves
// e's bits as they are (e starts at +0 and never becomes -0): a mask, not a
// branch on whether a candidate touches, which the pair list leaves
// unpredictable; in a function of its own, so e stays in a register.
[[gnu::noinline]] double pair_spring_energy(const Material& m, const State& s) {
  const double half_kn = 0.5 * m.k_n, half_ks = 0.5 * m.k_s;  // [N/m]
  const double *x = s.x.data(), *y = s.y.data(), *r = s.radius.data();
  double e = 0;
  for (const PairContact& c : s.pairs) {
    const double dx = x[c.i] - x[c.j], dy = y[c.i] - y[c.j];
    const double overlap = r[c.i] + r[c.j] - std::sqrt(dx * dx + dy * dy);
    const double term = half_kn * overlap * overlap + half_ks * c.spring_t * c.spring_t;
    uint64_t bits;
    std::memcpy(&bits, &term, sizeof bits);
    bits &= -uint64_t(overlap > 0);
    double kept;
    std::memcpy(&kept, &bits, sizeof kept);
    e += kept;
  }
  return e;
}

}  // namespace

double elastic_energy(const Model& model, const State& s) {
  // Normal and tangential springs of the touching pairs and wall contacts.
  const Material& m = model.material;
  double e = pair_spring_energy(m, s);
  // Wall contacts: overlap with the owned contact point of their segment.
  const int n_static = model.static_segments();
  const std::vector<Vec2> bw = bucket_world(model.bucket, s.bucket);
  for (const auto* v : {&s.wall_pairs, &s.bucket_contacts})
    for (const WallContact& c : *v) {
      const bool static_wall = c.segment < n_static;
      const std::pair<int, int> ws = static_wall ? model.static_segment(c.segment) : std::pair<int, int>(-1, -1);
      const std::vector<Vec2>& pts = static_wall && ws.first >= 0 ? model.walls[ws.first].points : bw;
      const int k = static_wall ? ws.second : c.segment - n_static;
      if (k < 0 || k + 1 >= int(pts.size())) continue;
      Vec2 p;
      const Vec2 ctr(s.x[c.i], s.y[c.i]);
      if (!owned_contact_point(pts, k, ctr, &p)) continue;
      const double overlap = s.radius[c.i] - (ctr - p).norm();
      if (overlap > 0) e += 0.5 * m.k_n * overlap * overlap + 0.5 * m.k_s * c.spring_t * c.spring_t;
    }
  return e;
}

double disc_energy(const Model& model, const State& s, int i) {
  const double kin = s.asleep[i] ? 0.0
                                 : 0.5 * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]) / s.inv_mass[i] +
                                       0.5 * s.omega[i] * s.omega[i] / s.inv_inertia[i];
  return kin - (model.gravity.x() * s.x[i] + model.gravity.y() * s.y[i]) / s.inv_mass[i];
}

double total_energy(const Model& model, const State& s) {
  return kinetic_energy(s) + potential_energy(model, s) + elastic_energy(model, s);
}

}  // namespace loader_dem
