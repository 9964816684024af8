#include "loader_dem/model.h"

#include <cmath>

namespace loader_dem {

double BucketShape::bottom_length() const {
  if (outline.points.size() < 2) return 0.0;
  return (outline.points[1] - outline.points[0]).norm();
}

double BucketShape::area() const {
  // Shoelace over the outline closed back to the tip.
  const auto& p = outline.points;
  double a = 0.0;
  for (size_t k = 0; k < p.size(); ++k) {
    const Vec2& u = p[k];
    const Vec2& v = p[(k + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * std::abs(a);
}

int Model::static_segments() const {
  int n = 0;
  for (const auto& w : walls) n += w.segments();
  return n;
}

std::pair<int, int> Model::static_segment(int k) const {
  if (k < 0) return {-1, -1};
  for (int w = 0; w < int(walls.size()); ++w) {
    const int n = walls[w].segments();
    if (k < n) return {w, k};
    k -= n;
  }
  return {-1, -1};
}

double Model::mass(double r) const {
  if (material.mass_model == MassModel::kSphere)
    return material.density * 4.0 / 3.0 * M_PI * r * r * r;
  return material.density * M_PI * r * r * material.thickness;
}

double Model::inertia_factor() const {
  return material.mass_model == MassModel::kSphere ? 0.4 : 0.5;
}

double Model::inertia(double r) const { return inertia_factor() * mass(r) * r * r; }

std::string model_problem(const Model& m) {
  const Material& a = m.material;
  const auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  const auto non_negative = [](double v) { return std::isfinite(v) && v >= 0; };
  const std::pair<const char*, bool> checks[] = {
      {"material.density must be finite and > 0", positive(a.density)},
      {"material.k_n must be finite and > 0", positive(a.k_n)},
      {"material.k_s must be finite and > 0", positive(a.k_s)},
      {"material.eta_n must be finite and >= 0", non_negative(a.eta_n)},
      {"material.eta_s must be finite and >= 0", non_negative(a.eta_s)},
      {"material.air_drag must be finite and >= 0", non_negative(a.air_drag)},
      {"material.friction_particle must be finite and >= 0", non_negative(a.friction_particle)},
      {"material.friction_bucket must be finite and >= 0", non_negative(a.friction_bucket)},
      {"material.friction_wall must be finite and >= 0", non_negative(a.friction_wall)},
      {"material.rolling_friction must be finite and >= 0", non_negative(a.rolling_friction)},
      {"material.rolling_damping_ratio must be finite and >= 0", non_negative(a.rolling_damping_ratio)},
      {"material.thickness must be finite and > 0", positive(a.thickness)},
      {"dt must be finite and > 0", positive(m.dt)},
      {"gravity must be finite", std::isfinite(m.gravity.x()) && std::isfinite(m.gravity.y())},
      {"slice_thickness must be finite and > 0", positive(m.slice_thickness)},
      {"bucket.width must be finite and > 0", !m.has_bucket || positive(m.bucket.width)},
  };
  for (const auto& c : checks)
    if (!c.second) return std::string("model: ") + c.first;
  for (const Polyline& w : m.walls)
    for (const Vec2& p : w.points)
      if (!p.allFinite()) return "model: a wall point is not finite";
  for (const Vec2& p : m.bucket.outline.points)
    if (!p.allFinite()) return "model: a bucket outline point is not finite";
  return {};
}

}  // namespace loader_dem
