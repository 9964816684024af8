// Jammed-start relaxation (relax.h): a jammed start relaxes instead of
// exploding, a loose one is left alone, prepare_scene relaxes a listed one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "fixtures.h"
#include "loader_dem/guard.h"
#include "loader_dem/relax.h"
#include "loader_dem/scene_file.h"

namespace loader_dem {
namespace {

using test_fixtures::floor_model;
using test_fixtures::kR;
using test_fixtures::lattice;
using test_fixtures::max_speed;
using test_fixtures::stays_sane;

// ------------------------------------------------------------ jammed start

// Discs listed with 20 % overlap (of the diameter) would leave at tens of
// m/s; relaxed first, the same start stays calm.
TEST(Relax, JammedLatticeRelaxesWithoutExploding) {
  Model m = floor_model();
  const State jammed = lattice(m, 8, 5, 0.2);
  ASSERT_NEAR(max_overlap_ratio(m, jammed), 0.4, 1e-9);  // 0.4 r = 20 % of d
  {
    // Released as is: an explosion.
    State s = jammed;
    Stepper stepper;
    double vmax = 0;
    for (int k = 0; k < 500; ++k) {
      stepper.step(m, s, s.bucket);
      vmax = std::max(vmax, max_speed(s));
    }
    EXPECT_GT(vmax, 10.0);
  }
  State s = jammed;
  const RelaxReport r = relax_overlaps(m, s);
  EXPECT_TRUE(r.relaxed);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.initial_overlap, 0.4, 1e-9);
  EXPECT_LE(r.final_overlap, RelaxParams{}.target_overlap_ratio);
  EXPECT_LE(max_overlap_ratio(m, s), RelaxParams{}.target_overlap_ratio * (1 + 1e-9));
  EXPECT_GT(r.max_displacement, 0.0);
  EXPECT_LE(r.max_displacement, 0.05);
  // Only positions changed.
  EXPECT_EQ(s.time, jammed.time);
  EXPECT_EQ(s.step, jammed.step);
  EXPECT_EQ(s.vx, jammed.vx);
  EXPECT_EQ(s.size(), jammed.size());
  // Then a guarded run under gravity: calm, nothing to recover from.
  GuardedStepper g(m);
  double vmax = 0;
  StagedValues<double> speeds;
  EXPECT_TRUE(g.advance(
      s, 0.05, [&](double) { return s.bucket; },
      [&](const StepRecord& rec) {
        speeds.release(rec.time, [&](double, double v) { vmax = std::max(vmax, v); });
      },
      [&](const State& st, const StepRecord&) { speeds.stage(st.time, max_speed(st)); },
      [&](double t) { speeds.discard_after(t); }));
  EXPECT_TRUE(speeds.empty());
  EXPECT_LT(vmax, 0.5);
  EXPECT_EQ(g.status().recoveries, 0);
}

TEST(Relax, LooseStartIsLeftAlone) {
  Model m = floor_model();
  State s = lattice(m, 5, 2, -0.01);  // 1 % gaps
  const uint64_t before = s.hash();
  const RelaxReport r = relax_overlaps(m, s);
  EXPECT_FALSE(r.relaxed);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(s.hash(), before);
}

// prepare_scene relaxes an explicit list; listed velocities are kept.
TEST(Relax, PrepareSceneRelaxesAJammedList) {
  std::ostringstream y;
  y << "particles:\n  source: list\n  list: [[0, 0.006, 0.006, 0.1, 0, 0], [0.0096, 0.006, 0.006, 0, 0, 0], "
       "[0.0048, 0.0143, 0.006, 0, 0, 2.0]]\n"
    << "motion:\n  plan: none\nwalls: [[[-0.3, 0.0], [0.3, 0.0]]]\n";
  const PreparedScene p = prepare_scene(load_scene_text(y.str()));
  EXPECT_TRUE(p.relax.relaxed);
  EXPECT_GT(p.relax.initial_overlap, 0.3);
  EXPECT_LE(max_overlap_ratio(p.model, p.state), RelaxParams{}.target_overlap_ratio * (1 + 1e-9));
  EXPECT_EQ(p.state.vx[0], 0.1);
  EXPECT_EQ(p.state.omega[2], 2.0);
  EXPECT_EQ(p.state.time, 0.0);
}

}  // namespace
}  // namespace loader_dem
