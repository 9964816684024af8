// Disc-wall geometry (geometry.h): the foot of the perpendicular, vertex
// ownership at open and closed corners, the segment reach prefilter and the
// vertex shift of an outline.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "geometry.h"

namespace loader_dem {
namespace {

// Returned points of every segment of `pts` for a disc centred at c.
std::vector<std::pair<int, Vec2>> owned_points(const std::vector<Vec2>& pts, const Vec2& c) {
  std::vector<std::pair<int, Vec2>> out;
  for (int k = 0; k + 1 < int(pts.size()); ++k) {
    Vec2 p;
    if (owned_contact_point(pts, k, c, &p)) out.emplace_back(k, p);
  }
  return out;
}

// Property over 20000 random centres around a zig-zag polyline with convex
// and concave corners: (a) no vertex is returned by two segments, (b) the
// closest point of the whole polyline is always among the returned points
// (1e-15), so ownership never loses the real contact.
void check_ownership(const std::vector<Vec2>& pts, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.03, 0.03);
  for (int n = 0; n < 20000; ++n) {
    const Vec2& v = pts[n % pts.size()];
    const Vec2 c = v + Vec2(u(rng), u(rng));
    const auto got = owned_points(pts, c);
    for (const Vec2& q : pts) {
      int hits = 0;
      for (const auto& g : got) hits += (g.second - q).norm() < 1e-15;
      ASSERT_LE(hits, 1) << "vertex (" << q.x() << ", " << q.y() << ") owned twice, centre ("
                         << c.x() << ", " << c.y() << ")";
    }
    double best = 1e9;
    for (int k = 0; k + 1 < int(pts.size()); ++k)
      best = std::min(best, (closest_on_segment(pts[k], pts[k + 1], c, nullptr) - c).norm());
    double got_best = 1e9;
    for (const auto& g : got) got_best = std::min(got_best, (g.second - c).norm());
    ASSERT_NEAR(got_best, best, 1e-15) << "centre (" << c.x() << ", " << c.y() << ")";
  }
}

TEST(Geometry, OpenPolylineVertexOwnedByOneSegment) {
  check_ownership({Vec2(-0.1, 0.0), Vec2(0.0, 0.0), Vec2(0.0, 0.1), Vec2(0.05, 0.12),
                   Vec2(0.1, 0.05)}, 1);
}

// A closed polyline (last point = first point, e.g. a block in the scene):
// the shared start/end vertex must not be owned by both segment 0 and the
// last segment, or a disc outside that corner feels a doubled force.
TEST(Geometry, ClosedPolylineVertexOwnedByOneSegment) {
  check_ownership({Vec2(0.0, 0.0), Vec2(0.1, 0.0), Vec2(0.1, 0.1), Vec2(0.0, 0.1), Vec2(0.0, 0.0)}, 2);
}

// The foot of the perpendicular inside the segment, the end points past
// them, with the parameter t; a zero-length segment gives its point (1e-15).
TEST(Geometry, ClosestPointIsTheFootOfThePerpendicular) {
  const Vec2 a(0.0, 0.0), b(0.2, 0.1);
  double t = -1;
  const Vec2 foot = closest_on_segment(a, b, Vec2(0.1, 0.2), &t);
  EXPECT_NEAR((foot - a).dot(Vec2(-0.1, 0.2)), 0.0, 1e-15);  // (c - foot) is perpendicular to b - a
  EXPECT_NEAR((Vec2(0.1, 0.2) - foot).dot(b - a), 0.0, 1e-15);
  EXPECT_NEAR(t, ((Vec2(0.1, 0.2) - a).dot(b - a)) / (b - a).squaredNorm(), 1e-15);
  EXPECT_NEAR((foot - (a + t * (b - a))).norm(), 0.0, 1e-15);
  EXPECT_EQ(closest_on_segment(a, b, Vec2(-0.3, 0.0), &t), a);
  EXPECT_EQ(t, 0.0);
  EXPECT_EQ(closest_on_segment(a, b, Vec2(0.5, 0.5), &t), b);
  EXPECT_EQ(t, 1.0);
  EXPECT_EQ(closest_on_segment(a, a, Vec2(0.5, 0.5), &t), a);
  EXPECT_EQ(t, 0.0);
}

// A disc below the middle of a segment gets its foot from that segment only;
// at the start of an open polyline segment 0 owns the start vertex.
TEST(Geometry, InteriorFootAndOpenStartVertex) {
  const std::vector<Vec2> pts{Vec2(0.0, 0.0), Vec2(0.1, 0.0), Vec2(0.1, 0.1)};
  const auto mid = owned_points(pts, Vec2(0.05, -0.004));
  ASSERT_EQ(mid.size(), 1u);
  EXPECT_EQ(mid[0].first, 0);
  EXPECT_NEAR((mid[0].second - Vec2(0.05, 0.0)).norm(), 0.0, 1e-15);
  const auto start = owned_points(pts, Vec2(-0.003, -0.002));
  ASSERT_EQ(start.size(), 1u);
  EXPECT_EQ(start[0].first, 0);
  EXPECT_EQ(start[0].second, pts[0]);
  // Inside the concave corner each segment owns its own foot: two contacts.
  const auto concave = owned_points(pts, Vec2(0.097, 0.003));
  ASSERT_EQ(concave.size(), 2u);
  EXPECT_NEAR((concave[0].second - Vec2(0.097, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((concave[1].second - Vec2(0.1, 0.003)).norm(), 0.0, 1e-15);
}

// may_touch never drops a contact the exact test keeps (owned point closer
// than r), down to discs grazing the segment, and it rejects a disc a
// radius plus 1e-6 m beyond the line or past an end.
TEST(Geometry, SegmentReachKeepsEveryContact) {
  const std::vector<Vec2> pts{Vec2(0, 0), Vec2(-0.1, 0.005), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095),
                              Vec2(-0.075, 0.095)};  // the last segment has zero length
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.12, 0.03), ur(0.001, 0.01), ue(-1e-12, 1e-12);
  int touching = 0, rejected = 0;
  for (int n = 0; n < 200000; ++n) {
    const Vec2 c(u(rng), u(rng) + 0.05);
    for (int k = 0; k + 1 < int(pts.size()); ++k) {
      const SegmentBound b = segment_bound(pts[k], pts[k + 1]);
      Vec2 p;
      const bool owned = owned_contact_point(pts, k, c, &p);
      // Radii at random and radii equal to the distance within rounding (grazing).
      for (double r : {ur(rng), (p - c).norm() * (1.0 + ue(rng))}) {
        const bool touches = owned && (p - c).squaredNorm() < r * r && (p - c).squaredNorm() > 0.0;
        touching += touches;
        const bool may = may_touch(b, c.x(), c.y(), r);
        rejected += !may;
        ASSERT_TRUE(may || !touches) << "segment " << k << " centre (" << c.x() << ", " << c.y() << ") r " << r;
      }
    }
  }
  EXPECT_GT(touching, 1000);
  EXPECT_GT(rejected, 100000);  // it does skip most far discs
  const SegmentBound plate = segment_bound(Vec2(0, 0), Vec2(1, 0));
  EXPECT_FALSE(may_touch(plate, 0.5, 0.005 + 1e-6, 0.005));
  EXPECT_FALSE(may_touch(plate, 0.5, -0.005 - 1e-6, 0.005));
  EXPECT_FALSE(may_touch(plate, 1.005 + 1e-6, 0.0, 0.005));
  EXPECT_FALSE(may_touch(plate, -0.005 - 1e-6, 0.0, 0.005));
  EXPECT_TRUE(may_touch(plate, 0.5, 0.005 - 1e-6, 0.005));
}

TEST(Geometry, MaxVertexShift) {
  const std::vector<Vec2> a{Vec2(0, 0), Vec2(1, 0)}, b{Vec2(0.003, 0.004), Vec2(1, 0.001)};
  EXPECT_NEAR(max_vertex_shift(a, b), 0.005, 1e-15);
  EXPECT_EQ(max_vertex_shift(a, a), 0.0);
  EXPECT_EQ(max_vertex_shift(a, {Vec2(0, 0)}), std::numeric_limits<double>::infinity());
  EXPECT_EQ(max_vertex_shift({}, {}), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace loader_dem
