// The pile's regions and the failure plane (include/loader_dem/regions.h) on
// constructed motions whose answer is known: discs translated with a moving
// bucket (region 1), discs moved along a plane in the phase's direction
// (region 2), discs left alone (region 3), and a displacement field whose
// moving/still boundary is a known plane through the tip.
#include <cmath>

#include <gtest/gtest.h>

#include "loader_dem/regions.h"

namespace loader_dem {
namespace {

constexpr double kD = 0.012;  // disc diameter [m]
constexpr double kDeg = M_PI / 180.0;

// A triangular lattice of discs of diameter kD filling [x0, x1] x [y0, y1].
DiscSnapshot lattice(double x0, double x1, double y0, double y1) {
  DiscSnapshot s;
  int id = 0, row = 0;
  for (double y = y0; y <= y1; y += kD * std::sqrt(3.0) / 2, ++row)
    for (double x = x0 + (row % 2) * kD / 2; x <= x1; x += kD) {
      s.id.push_back(id++);
      s.x.push_back(x);
      s.y.push_back(y);
      s.radius.push_back(kD / 2);
    }
  return s;
}

TEST(Regions, OneDiscByTheRules) {
  const RegionParams p;
  // Penetration, tip moved 0.1 m in +x.
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.1 * kD, 0.2 * kD, 0.1, 0, kD, p), 3);
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.1, 0.0, 0.1, 0, kD, p), 1);         // carried
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.03, 0.005, 0.1, 0, kD, p), 1);      // pushed along (9.5 deg)
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.03, 0.03, 0.1, 0, kD, p), 2);       // up at 45 deg
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.01, -0.02, 0.1, 0, kD, p), 0);     // down the slope
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, -0.02, 0.0, 0.1, 0, kD, p), 0);      // backwards
  // Lift, tip moved 0.05 m up.
  EXPECT_EQ(classify_disc(ScoopPhase::kLift, 0.001, 0.05, 0, 0.05, kD, p), 1);
  EXPECT_EQ(classify_disc(ScoopPhase::kLift, -0.02, -0.01, 0, 0.05, kD, p), 2);
  EXPECT_EQ(classify_disc(ScoopPhase::kLift, 0.02, 0.01, 0, 0.05, kD, p), 0);
  EXPECT_EQ(classify_disc(ScoopPhase::kLift, NAN, NAN, 0, 0.05, kD, p), 3);  // never a moving region
  // The still threshold is in diameters: the same move is still for a disc twice as big.
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.0, 0.008, 0.1, 0, kD, p), 2);
  EXPECT_EQ(classify_disc(ScoopPhase::kPenetration, 0.0, 0.008, 0.1, 0, 2 * kD, p), 3);
}

// Region i of disc k, for constructed motions.
struct Moved {
  DiscSnapshot from, to;
};

Moved penetration_motion() {
  Moved m;
  m.from = lattice(0.0, 0.3, 0.0, 0.12);
  m.from.bucket = {0.0, 0.0, 0.0};
  m.to = m.from;
  m.to.bucket = {0.1, 0.0, 0.0};
  for (std::size_t k = 0; k < m.to.id.size(); ++k) {
    const double x = m.from.x[k], y = m.from.y[k];
    if (x < 0.06 && y < 0.05) {
      m.to.x[k] += 0.1;  // translated with the bucket
    } else if (x < 0.15) {
      m.to.x[k] += 3 * kD * std::cos(35 * kDeg);  // slid up a 35 deg plane
      m.to.y[k] += 3 * kD * std::sin(35 * kDeg);
    }  // else left alone
  }
  return m;
}

TEST(Regions, PenetrationMotionsGiveTheirRegions) {
  const Moved m = penetration_motion();
  const auto r = classify_regions(ScoopPhase::kPenetration, m.from, m.to, RegionParams{});
  ASSERT_EQ(r.size(), m.to.id.size());
  RegionCounts want;
  for (std::size_t k = 0; k < r.size(); ++k) {
    const double x = m.from.x[k], y = m.from.y[k];
    const int expect = x < 0.06 && y < 0.05 ? 1 : x < 0.15 ? 2 : 3;
    EXPECT_EQ(r[k].region, expect) << "disc " << k << " at (" << x << ", " << y << ")";
    ++want.count[expect];
  }
  const RegionCounts c = count_regions(r);
  EXPECT_EQ(c.count, want.count);
  EXPECT_EQ(c.count[0], 0);
  EXPECT_NEAR(c.area[1], want.count[1] * M_PI * kD * kD / 4, 1e-15);
}

TEST(Regions, LiftMotionsGiveTheirRegions) {
  Moved m;
  m.from = lattice(0.0, 0.3, 0.0, 0.12);
  m.from.bucket = {0.1, 0.0, 0.0};
  m.to = m.from;
  m.to.bucket = {0.1, 0.08, 0.0};
  std::vector<int> expect;
  for (std::size_t k = 0; k < m.to.id.size(); ++k) {
    const double x = m.from.x[k], y = m.from.y[k];
    if (x < 0.1 && y < 0.04) {
      m.to.y[k] += 0.08;  // lifted in the bucket
      expect.push_back(1);
    } else if (x < 0.2) {
      m.to.x[k] -= 2 * kD * std::cos(34 * kDeg);  // slid down a 34 deg slope towards the bucket
      m.to.y[k] -= 2 * kD * std::sin(34 * kDeg);
      expect.push_back(2);
    } else {
      expect.push_back(3);
    }
  }
  const auto r = classify_regions(ScoopPhase::kLift, m.from, m.to, RegionParams{});
  ASSERT_EQ(r.size(), expect.size());
  for (std::size_t k = 0; k < r.size(); ++k) EXPECT_EQ(r[k].region, expect[k]) << k;
}

TEST(Regions, DiscsMissingFromEitherSnapshotAreLeftOut) {
  Moved m = penetration_motion();
  // Remove disc 3 from `from` and disc 10 from `to` (left the domain).
  auto drop = [](DiscSnapshot& s, int id) {
    for (std::size_t k = 0; k < s.id.size(); ++k)
      if (s.id[k] == id) {
        s.id.erase(s.id.begin() + k); s.x.erase(s.x.begin() + k);
        s.y.erase(s.y.begin() + k); s.radius.erase(s.radius.begin() + k);
        return;
      }
  };
  drop(m.from, 3);
  drop(m.to, 10);
  const auto r = classify_regions(ScoopPhase::kPenetration, m.from, m.to, RegionParams{});
  EXPECT_EQ(r.size(), m.to.id.size() - 1);
  for (const DiscRegion& d : r) {
    EXPECT_NE(d.id, 3);
    EXPECT_NE(d.id, 10);
  }
}

// Discs above the plane through the tip at beta moved (pushed and lifted
// along the plane), those below it still.
Moved planar_field(double beta_deg, double tip_x) {
  Moved m;
  m.from = lattice(-0.05, 0.35, 0.0, 0.15);
  m.from.bucket = {tip_x - 0.1, 0.0, 0.0};
  m.to = m.from;
  m.to.bucket = {tip_x, 0.0, 0.0};
  const double t = std::tan(beta_deg * kDeg);
  for (std::size_t k = 0; k < m.to.id.size(); ++k) {
    if (m.from.y[k] > (m.from.x[k] - tip_x) * t) {
      m.to.x[k] += 2 * kD * std::cos(beta_deg * kDeg);
      m.to.y[k] += 2 * kD * std::sin(beta_deg * kDeg);
    }
  }
  return m;
}

TEST(Regions, FailurePlaneOfAPlanarBoundaryGivesItsAngle) {
  // The boundary points lie within a disc of the plane: the angle within
  // 3 deg, the residual below a diameter.
  for (double beta : {25.0, 35.0, 45.0}) {
    const Moved m = planar_field(beta, 0.02);
    const auto r = classify_regions(ScoopPhase::kPenetration, m.from, m.to, RegionParams{});
    const FailurePlane f = fit_failure_plane(r, m.to.bucket, RegionParams{});
    ASSERT_TRUE(f.found) << f.note;
    EXPECT_TRUE(f.line) << f.note;
    EXPECT_NEAR(f.angle_deg, beta, 3.0) << beta;
    EXPECT_LT(f.residual, kD);
    EXPECT_GE(f.points.size(), 5u);
  }
}

TEST(Regions, CurvedBoundaryIsNotALine) {
  // Moving discs fill a band bounded by a quarter circle of radius R around
  // the tip, plus a strip along the floor: the boundary turns from
  // horizontal to vertical, far from any one line through the tip.
  Moved m;
  m.from = lattice(0.0, 0.3, 0.0, 0.15);
  m.from.bucket = {-0.08, 0.0, 0.0};
  m.to = m.from;
  m.to.bucket = {0.02, 0.0, 0.0};
  for (std::size_t k = 0; k < m.to.id.size(); ++k) {
    const double x = m.from.x[k] - 0.02, y = m.from.y[k];
    const bool moving = (y < 0.01 && x < 0.2) || std::hypot(x - 0.2, y) > 0.2 || x < 0;
    if (moving) m.to.y[k] += 2 * kD;
  }
  const auto r = classify_regions(ScoopPhase::kPenetration, m.from, m.to, RegionParams{});
  const FailurePlane f = fit_failure_plane(r, m.to.bucket, RegionParams{});
  ASSERT_TRUE(f.found) << f.note;
  EXPECT_FALSE(f.line);
  EXPECT_GT(f.residual, kD);
  EXPECT_NE(f.note.find("not a line"), std::string::npos);
}

TEST(Regions, NoBoundaryAheadOfTheTipIsNotFound) {
  Moved m;
  m.from = lattice(0.0, 0.3, 0.0, 0.1);
  m.to = m.from;
  m.to.bucket = {0.1, 0, 0};
  const auto r = classify_regions(ScoopPhase::kPenetration, m.from, m.to, RegionParams{});
  const FailurePlane f = fit_failure_plane(r, m.to.bucket, RegionParams{});
  EXPECT_FALSE(f.found);  // nothing moved
  EXPECT_FALSE(f.note.empty());
  EXPECT_FALSE(fit_failure_plane({}, m.to.bucket, RegionParams{}).found);
}

}  // namespace
}  // namespace loader_dem
