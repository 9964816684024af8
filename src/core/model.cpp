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

}  // namespace loader_dem
