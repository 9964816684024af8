// Energies (energy.h) against their closed forms: kinetic of the awake
// discs only, potential in the model's gravity, spring energy of a touching
// pair and of a disc pressed into a wall, and the total as their sum.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fixtures.h"
#include "loader_dem/energy.h"
#include "loader_dem/step.h"

namespace loader_dem {
namespace {

using test_fixtures::empty_state;

constexpr double kR = 0.006;

TEST(Energy, KineticOfTheAwakeDiscs) {
  Model m;
  State s = empty_state();
  s.add_particle(m, 0.0, 0.1, kR, 0.3, -0.4, 20.0);
  s.add_particle(m, 0.1, 0.1, kR, 1.0, 0.0, 0.0);
  const double e0 = 0.5 * m.mass(kR) * 0.25 + 0.5 * m.inertia(kR) * 400.0;
  EXPECT_NEAR(kinetic_energy(s), e0 + 0.5 * m.mass(kR), 1e-12 * e0);
  s.asleep[1] = 1;  // a sleeper is not integrated and counts nothing
  EXPECT_NEAR(kinetic_energy(s), e0, 1e-12 * e0);
}

TEST(Energy, PotentialInTheModelsGravity) {
  Model m;
  m.gravity = Vec2(1.0, -9.81);
  State s = empty_state();
  s.add_particle(m, 0.2, 0.5, kR);
  const double e = m.mass(kR) * (9.81 * 0.5 - 1.0 * 0.2);
  EXPECT_NEAR(potential_energy(m, s), e, 1e-12 * std::abs(e));
}

// One pair overlapping by delta with a tangential spring s_t, and one disc
// pressed delta_w into the floor: 1/2 k_n delta^2 + 1/2 k_s s_t^2 each.
TEST(Energy, SpringsOfTouchingContacts) {
  Model m;
  m.has_bucket = false;
  m.gravity = Vec2(0.0, 0.0);
  m.walls = {Polyline{{Vec2(-0.5, 0.0), Vec2(0.5, 0.0)}}};
  State s = empty_state();
  const double delta = 2e-5, delta_w = 1e-5;
  s.add_particle(m, 0.0, 0.1, kR);
  s.add_particle(m, 2 * kR - delta, 0.1, kR);
  s.add_particle(m, 0.3, kR - delta_w, kR);
  m.dt = 1e-9;  // one step finds the contacts and moves nothing measurably
  Stepper stepper;
  stepper.step(m, s, s.bucket);
  ASSERT_EQ(s.pairs.size(), 1u);
  ASSERT_EQ(s.wall_pairs.size(), 1u);
  const double e = 0.5 * m.material.k_n * (delta * delta + delta_w * delta_w);
  EXPECT_NEAR(elastic_energy(m, s), e, 1e-6 * e);
  // A tangential spring adds 1/2 k_s s_t^2.
  s.pairs[0].spring_t = 1e-5;
  EXPECT_NEAR(elastic_energy(m, s), e + 0.5 * m.material.k_s * 1e-10, 1e-6 * e);
  EXPECT_NEAR(total_energy(m, s), kinetic_energy(s) + potential_energy(m, s) + elastic_energy(m, s),
              1e-15 * total_energy(m, s) + 1e-18);
}

// A row of discs, touching and apart by turns, so the pair list holds
// candidates that do not touch: those add nothing, whatever spring they
// hold, and the sum is the one over the touching ones in list order, to the
// bit.
TEST(Energy, PairSpringsSumTheTouchingCandidatesInListOrder) {
  Model m;
  m.has_bucket = false;
  m.gravity = Vec2(0.0, 0.0);
  m.walls.clear();
  State s = empty_state();
  double x = 0.0;
  for (int k = 0; k < 12; ++k) {
    s.add_particle(m, x, 0.1, kR);
    x += 2 * kR + (k % 2 ? 1e-5 : -(1 + k) * 1e-6);  // a gap, or an overlap [m]
  }
  m.dt = 1e-9;
  Stepper stepper;
  stepper.step(m, s, s.bucket);
  for (std::size_t k = 0; k < s.pairs.size(); ++k) s.pairs[k].spring_t = 1e-6 * double(k + 1);
  auto overlap = [&](const PairContact& c) {
    const double dx = s.x[c.i] - s.x[c.j], dy = s.y[c.i] - s.y[c.j];
    return s.radius[c.i] + s.radius[c.j] - std::sqrt(dx * dx + dy * dy);
  };
  double ref = 0;
  std::size_t touching = 0;
  for (const PairContact& c : s.pairs) {
    const double o = overlap(c);
    if (o > 0) {
      ref += 0.5 * m.material.k_n * o * o + 0.5 * m.material.k_s * c.spring_t * c.spring_t;
      ++touching;
    }
  }
  ASSERT_EQ(touching, 6u);
  ASSERT_GT(s.pairs.size(), touching);  // candidates that do not touch
  EXPECT_EQ(elastic_energy(m, s), ref);
  for (PairContact& c : s.pairs)
    if (!(overlap(c) > 0)) c.spring_t = INFINITY;
  EXPECT_EQ(elastic_energy(m, s), ref);
}

// An elastic (eta = 0), frictionless disc bouncing on the floor under
// gravity for 0.53 s (four bounces from 2 cm): the energy kinetic +
// potential + elastic (energy.h) is conserved to the scheme's order.
// Semi-implicit Euler is symplectic: E differs from a conserved shadow
// energy by a bounded O(dt) term (in flight E - E' = g dt v / 2, in contact
// up to about omega dt / 2 of the spring's energy, omega = sqrt(k_n / m)),
// so the largest error over the run stays below omega dt / 2 and halves
// when dt does (ratios 1.6 to 2.5 allowed: where in its step a contact
// starts varies with dt); and at the fourth bounce's apex (v = 0, where E
// is the shadow) the height is the drop height to a tenth of that error:
// no drift.
double bounce_energy_error(double dt, double* apex_error) {
  Model m = test_fixtures::floor_model();
  m.dt = dt;
  m.material.eta_n = m.material.eta_s = 0.0;
  m.material.friction_wall = 0.0;
  m.material.air_drag = 0.0;
  const double h = 0.02;
  State s = empty_state();
  s.add_particle(m, 0.0, kR + h, kR);
  Stepper stepper;
  const double e0 = kinetic_energy(s) + potential_energy(m, s);
  double worst = 0.0, top = 0.0;
  const int n = int(std::llround(0.53 / dt));
  for (int k = 0; k < n; ++k) {
    stepper.step(m, s, s.bucket);
    const double e = kinetic_energy(s) + potential_energy(m, s) + elastic_energy(m, s);
    worst = std::max(worst, std::abs(e - e0));
    if (s.time > 0.46) top = std::max(top, s.y[0] - kR);  // the fourth bounce's apex, at 0.511 s
  }
  *apex_error = std::abs(top - h) / h;
  return worst / e0;
}

TEST(Energy, ElasticBounceConservesEnergyToFirstOrder) {
  double apex[3];
  const double e1 = bounce_energy_error(4e-6, &apex[0]), e2 = bounce_energy_error(2e-6, &apex[1]),
               e3 = bounce_energy_error(1e-6, &apex[2]);
  std::printf("closed form: elastic bounce energy error at dt 4e-6, 2e-6, 1e-6: %.3g %.3g %.3g, apex %.3g %.3g %.3g\n",
              e1, e2, e3, apex[0], apex[1], apex[2]);
  const double w_dt = std::sqrt(5e5 / Model().mass(kR)) * 4e-6;
  EXPECT_LT(e1, 0.5 * w_dt);
  EXPECT_GT(e1 / e2, 1.6);
  EXPECT_LT(e1 / e2, 2.5);
  EXPECT_GT(e2 / e3, 1.6);
  EXPECT_LT(e2 / e3, 2.5);
  for (int k = 0; k < 3; ++k) EXPECT_LT(apex[k], 0.1 * (k == 0 ? e1 : k == 1 ? e2 : e3)) << k;
}

}  // namespace
}  // namespace loader_dem
