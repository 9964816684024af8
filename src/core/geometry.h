// Disc-wall geometry: the paper's zero-radius element sits at the foot of the
// perpendicular from the disc centre to the wall; past a segment's end it
// sits on the end point, so corners and the bucket tip are handled.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "loader_dem/model.h"

namespace loader_dem {

// Closest point on segment a-b to c, and its parameter t in [0, 1].
inline Vec2 closest_on_segment(const Vec2& a, const Vec2& b, const Vec2& c, double* t_out) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (c - a).dot(ab) / len2 : 0.0;
  t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
  if (t_out) *t_out = t;
  return a + t * ab;
}

// Contact point of a disc centred at c with segment `seg` of polyline `pts`.
// A shared vertex belongs to exactly one segment, so a disc at a convex
// corner gets one vertex contact, not two: segment k owns its end vertex
// (only when the next segment's foot is before its start) and, for k = 0,
// its start vertex. A closed polyline (last point == first point) wraps
// around: its last segment owns the shared vertex, with segment 0 as its
// next. Returns false when the segment does not own the point.
inline bool owned_contact_point(const std::vector<Vec2>& pts, int seg, const Vec2& c, Vec2* p) {
  const int nseg = int(pts.size()) - 1;
  const bool closed = nseg >= 3 && pts.front() == pts.back();
  double t;
  *p = closest_on_segment(pts[seg], pts[seg + 1], c, &t);
  if (t > 0.0 && t < 1.0) return true;
  if (t <= 0.0) {
    if (seg != 0 || closed) return false;  // previous segment owns this vertex
    return true;
  }
  // t >= 1: the end vertex, unless the next segment's interior is closer.
  const int next = seg + 1 < nseg ? seg + 1 : (closed ? 0 : -1);
  if (next >= 0) {
    double tn;
    closest_on_segment(pts[next], pts[next + 1], c, &tn);
    if (tn > 0.0) return false;
  }
  return true;
}

// Largest distance any vertex moved from `before` to `after` [m]; infinite
// when the outlines differ in size (nothing to compare).
inline double max_vertex_shift(const std::vector<Vec2>& before, const std::vector<Vec2>& after) {
  if (before.size() != after.size() || before.empty()) return std::numeric_limits<double>::infinity();
  double m2 = 0.0;
  for (size_t k = 0; k < before.size(); ++k) m2 = std::max(m2, (after[k] - before[k]).squaredNorm());
  return std::sqrt(m2);
}

}  // namespace loader_dem
