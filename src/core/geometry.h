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

// What a disc must reach to touch segment a-b: the segment's line (unit
// normal n, n . p = off on it) and its bounding box [x0, x1] x [y0, y1] [m].
// A disc farther from either than its radius cannot touch the segment, so
// the exact contact point need not be computed for it.
struct SegmentBound {
  double nx = 0, ny = 0, off = 0;  // unit normal [-] and offset [m]; all 0 for a zero-length segment
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  // [m]
};

inline SegmentBound segment_bound(const Vec2& a, const Vec2& b) {
  SegmentBound s;
  const Vec2 ab = b - a;
  const double len = ab.norm();
  if (len > 0.0) {
    s.nx = -ab.y() / len;
    s.ny = ab.x() / len;
    s.off = s.nx * a.x() + s.ny * a.y();
  }
  s.x0 = std::min(a.x(), b.x()); s.x1 = std::max(a.x(), b.x());
  s.y0 = std::min(a.y(), b.y()); s.y1 = std::max(a.y(), b.y());
  return s;
}

// False only when a disc of radius r [m] at (x, y) surely does not touch the
// segment: the reach is padded far beyond the rounding of the exact test
// (owned_contact_point, then d^2 < r^2), so it never drops a contact that
// test keeps.
inline bool may_touch(const SegmentBound& s, double x, double y, double r) {
  const double reach = r * (1.0 + 1e-9) + 1e-12;
  return std::abs(s.nx * x + s.ny * y - s.off) <= reach && x + reach >= s.x0 && x - reach <= s.x1 &&
         y + reach >= s.y0 && y - reach <= s.y1;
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
