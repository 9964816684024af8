// The Fundamental Earthmoving Equation (include/loader_dem/earthmoving.h)
// against closed forms: Rankine's passive pressure (vertical blade, no wall
// friction, level surface), McKyes' factors at a given failure angle,
// Coulomb's passive wedge on a vertical wall with wall friction and a
// rising backfill, and the minimising angle against a brute-force scan.
#include <cmath>

#include <gtest/gtest.h>

#include "loader_dem/earthmoving.h"

namespace loader_dem {
namespace {

constexpr double kDeg = M_PI / 180.0;

EarthmovingInput blade(double phi_deg, double delta_deg, double alpha_deg, double psi_deg) {
  EarthmovingInput in;
  in.gamma = 15000;
  in.depth = 0.1;
  in.width = 0.2;
  in.phi = phi_deg * kDeg;
  in.delta = delta_deg * kDeg;
  in.alpha = alpha_deg * kDeg;
  in.psi = psi_deg * kDeg;
  return in;
}

TEST(Earthmoving, RankinePassiveForAVerticalSmoothBladeAndLevelSurface) {
  for (double phi : {20.0, 30.0, 40.0}) {
    const EarthmovingForce f = earthmoving_force(blade(phi, 0, 90, 0));
    ASSERT_TRUE(f.valid);
    const double kp = rankine_passive(phi * kDeg);
    EXPECT_NEAR(f.n_gamma, kp / 2, 1e-9 * kp) << phi;
    EXPECT_NEAR(f.beta, (45.0 - phi / 2) * kDeg, 1e-5) << phi;
    // F = w gamma d^2 Kp / 2, horizontal for a vertical smooth blade.
    EXPECT_NEAR(f.horizontal, 0.2 * 15000 * 0.01 * kp / 2, 1e-9 * f.horizontal);
    EXPECT_NEAR(f.vertical, 0.0, 1e-9 * f.horizontal);
  }
}

TEST(Earthmoving, McKyesFactorsAtAGivenAngleOnALevelSurface) {
  const double a = 60 * kDeg, d = 20 * kDeg, phi = 35 * kDeg, b = 25 * kDeg;
  EarthmovingInput in = blade(35, 20, 60, 0);
  in.q = 500;
  const EarthmovingForce f = earthmoving_force_at(in, b);
  ASSERT_TRUE(f.valid);
  const double den = std::cos(a + d) + std::sin(a + d) / std::tan(b + phi);
  const double ng = (1 / std::tan(a) + 1 / std::tan(b)) / (2 * den);
  EXPECT_NEAR(f.n_gamma, ng, 1e-12 * ng);
  EXPECT_NEAR(f.n_q, 2 * ng, 1e-12 * ng);
  EXPECT_NEAR(f.force, 0.2 * (15000 * 0.01 * ng + 500 * 0.1 * 2 * ng), 1e-9 * f.force);
  EXPECT_NEAR(f.horizontal, f.force * std::sin(a + d), 1e-12 * f.force);
}

TEST(Earthmoving, CoulombPassiveWedgeWithWallFrictionAndRisingSurface) {
  // Coulomb's passive coefficient for a vertical wall with wall friction
  // delta and backfill rising at i: the same planar wedge, minimised.
  for (double i : {0.0, 10.0, 20.0}) {
    const double phi = 30 * kDeg, delta = 15 * kDeg, ir = i * kDeg;
    const double root = std::sqrt(std::sin(phi + delta) * std::sin(phi + ir) / (std::cos(delta) * std::cos(ir)));
    const double kp = std::cos(phi) * std::cos(phi) / (std::cos(delta) * (1 - root) * (1 - root));
    const EarthmovingForce f = earthmoving_force(blade(30, 15, 90, i));
    ASSERT_TRUE(f.valid) << i;
    EXPECT_NEAR(f.n_gamma, kp / 2, 1e-7 * kp) << i;
    EXPECT_NEAR(f.horizontal, f.force * std::cos(delta), 1e-12 * f.force);
  }
}

TEST(Earthmoving, RisingSurfaceWedgeAreaByHand) {
  // Vertical blade, surface rising at psi from its top (0, d): the plane at
  // beta from the tip meets it at x_B = d / (tan beta - tan psi); the wedge
  // (0,0)-(0,d)-(x_B, x_B tan beta) has area d x_B / 2.
  const double psi = 20 * kDeg, beta = 40 * kDeg, phi = 30 * kDeg;
  const EarthmovingForce f = earthmoving_force_at(blade(30, 0, 90, 20), beta);
  ASSERT_TRUE(f.valid);
  const double xb_over_d = 1 / (std::tan(beta) - std::tan(psi));
  const double den = 1 / std::tan(beta + phi);  // cos 90 + sin 90 cot(beta + phi)
  EXPECT_NEAR(f.n_gamma, xb_over_d / (2 * den), 1e-12 * f.n_gamma);
  EXPECT_NEAR(f.n_q, xb_over_d / den, 1e-12 * f.n_q);
  EXPECT_FALSE(earthmoving_force_at(blade(30, 0, 90, 20), 15 * kDeg).valid);  // beta < psi: no wedge
}

TEST(Earthmoving, MinimisingAngleMatchesABruteForceScan) {
  for (const auto& c : {std::array<double, 4>{20, 30, 90, 30}, std::array<double, 4>{25, 10, 60, 15},
                        std::array<double, 4>{40, 25, 45, 0}}) {
    EarthmovingInput in = blade(c[0], c[1], c[2], c[3]);
    in.q = 300;
    const EarthmovingForce f = earthmoving_force(in);
    ASSERT_TRUE(f.valid);
    double best = INFINITY, best_beta = 0;
    for (int k = 1; k < 200000; ++k) {
      const double beta = in.psi + (M_PI / 2 - in.psi) * k / 200000.0;
      const EarthmovingForce g = earthmoving_force_at(in, beta);
      if (g.valid && g.force < best) { best = g.force; best_beta = beta; }
    }
    EXPECT_LE(f.force, best * (1 + 1e-9));
    EXPECT_NEAR(f.beta, best_beta, 2e-4) << c[0];
  }
}

TEST(Earthmoving, AWedgeClosesOnlyBelowTheFrictionBound) {
  // den > 0 needs beta + phi < 180 deg - alpha - delta, and the wedge needs
  // beta > psi: a wedge exists only for phi < 180 deg - alpha - delta - psi
  // (59.5 - 34 = 25.5 deg for a vertical blade, delta = atan 0.59, psi = 34 deg).
  const double delta = std::atan(0.59) / kDeg, bound = 180 - 90 - delta - 34;
  EXPECT_TRUE(earthmoving_force(blade(bound - 0.5, delta, 90, 34)).valid);
  EXPECT_FALSE(earthmoving_force(blade(bound + 0.5, delta, 90, 34)).valid);
  EXPECT_TRUE(earthmoving_force(blade(30, 0, 90, 34)).valid);  // a smooth blade holds one
}

TEST(Earthmoving, HostileInputsGiveNoWedgeNotNaN) {
  EarthmovingInput in = blade(30, 0, 90, 0);
  in.phi = NAN;
  EXPECT_FALSE(earthmoving_force(in).valid);
  in = blade(30, 0, 90, 89.9);
  const EarthmovingForce f = earthmoving_force(in);
  EXPECT_TRUE(!f.valid || std::isfinite(f.force));
  in = blade(30, 0, 0, 0);  // a blade lying flat holds no wedge
  EXPECT_FALSE(earthmoving_force(in).valid);
}

}  // namespace
}  // namespace loader_dem
