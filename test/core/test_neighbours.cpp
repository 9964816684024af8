// Neighbour stage: the Verlet list (State::pairs, State::wall_pairs) must
// hold every touching pair whenever the contacts stage reads it, checked
// against brute force after random motion.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "geometry.h"
#include "stages.h"

namespace loader_dem {
namespace {

constexpr double kBox = 0.12;

Model box_model() {
  Model m;
  m.has_bucket = false;
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.gravity = Vec2(0, 0);
  m.material.air_drag = 0.0;
  m.walls = {Polyline{{Vec2(0, kBox), Vec2(0, 0), Vec2(kBox, 0), Vec2(kBox, kBox)}}};
  return m;
}

// 120 discs of radius 3-6 mm at random non-overlapping places in the box.
State random_discs(const Model& model, uint64_t seed, double speed) {
  State s;
  s.bucket = s.bucket_prev = BucketPose{-10, -10, 0};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int tries = 0; s.size() < 120 && tries < 100000; ++tries) {
    const double r = 0.003 + 0.003 * u(rng);
    const double x = r + (kBox - 2 * r) * u(rng), y = r + (kBox - 2 * r) * u(rng);
    bool ok = true;
    for (int k = 0; k < s.size() && ok; ++k)
      ok = std::hypot(s.x[k] - x, s.y[k] - y) > s.radius[k] + r;
    if (ok) s.add_particle(model, x, y, r, speed * (2 * u(rng) - 1), speed * (2 * u(rng) - 1));
  }
  return s;
}

std::set<std::pair<int, int>> touching_pairs(const State& s) {
  std::set<std::pair<int, int>> out;
  for (int i = 0; i < s.size(); ++i)
    for (int j = i + 1; j < s.size(); ++j)
      if (std::hypot(s.x[i] - s.x[j], s.y[i] - s.y[j]) < s.radius[i] + s.radius[j]) out.insert({i, j});
  return out;
}

std::set<std::pair<int, int>> touching_walls(const Model& model, const State& s) {
  std::set<std::pair<int, int>> out;
  for (int i = 0; i < s.size(); ++i) {
    int seg = 0;
    for (const Polyline& w : model.walls)
      for (int k = 0; k < w.segments(); ++k, ++seg) {
        const Vec2 c(s.x[i], s.y[i]);
        if ((closest_on_segment(w.points[k], w.points[k + 1], c, nullptr) - c).norm() < s.radius[i])
          out.insert({i, seg});
      }
  }
  return out;
}

// The lists are sorted, i < j, without duplicates, and contain every
// touching pair and disc-segment (exact set inclusion).
void check_lists(const Model& model, const State& s, int round) {
  for (size_t k = 0; k < s.pairs.size(); ++k) {
    ASSERT_LT(s.pairs[k].i, s.pairs[k].j);
    if (k > 0) {
      ASSERT_TRUE(std::make_pair(s.pairs[k - 1].i, s.pairs[k - 1].j) <
                  std::make_pair(s.pairs[k].i, s.pairs[k].j));
    }
  }
  std::set<std::pair<int, int>> listed;
  for (const PairContact& c : s.pairs) listed.insert({c.i, c.j});
  for (const auto& p : touching_pairs(s))
    ASSERT_TRUE(listed.count(p)) << "round " << round << ": pair " << p.first << "-" << p.second << " missing";
  std::set<std::pair<int, int>> walls;
  for (const WallContact& c : s.wall_pairs) walls.insert({c.i, c.segment});
  EXPECT_EQ(walls.size(), s.wall_pairs.size());
  for (const auto& p : touching_walls(model, s))
    ASSERT_TRUE(walls.count(p)) << "round " << round << ": disc " << p.first << " segment " << p.second;
}

// Random walk of every disc by up to 0.3 skin per round (so some rounds
// cross the skin / 2 rebuild threshold and some do not), neighbour stage
// after each: the list always covers brute force.
TEST(Neighbours, VerletListCoversBruteForceAfterRandomMotion) {
  const Model model = box_model();
  State s = random_discs(model, 3, 0.0);
  ASSERT_EQ(s.size(), 120);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Scratch sc;
  const double step_len = 0.3 * model.neighbour.skin;
  int64_t last = 0, rebuilt_rounds = 0, kept_rounds = 0;
  int touching_seen = 0;
  for (int round = 0; round < 300; ++round) {
    for (int k = 0; k < s.size(); ++k) {
      s.x[k] = std::clamp(s.x[k] + step_len * u(rng), 0.0, kBox);
      s.y[k] = std::clamp(s.y[k] + step_len * u(rng), 0.0, kBox);
    }
    stage_neighbours(model, s, sc);
    (sc.rebuilds > last ? rebuilt_rounds : kept_rounds) += 1;
    last = sc.rebuilds;
    check_lists(model, s, round);
    if (HasFatalFailure()) return;
    touching_seen += int(touching_pairs(s).size());
  }
  // Both paths were exercised, and there was something to find.
  EXPECT_GT(rebuilt_rounds, 20);
  EXPECT_GT(kept_rounds, 20);
  EXPECT_GT(touching_seen, 300);
}

// No rebuild while every disc stays within skin / 2 of its anchor; one
// disc moving past it triggers exactly one rebuild.
TEST(Neighbours, RebuildOnlyPastHalfSkin) {
  const Model model = box_model();
  State s = random_discs(model, 5, 0.0);
  Scratch sc;
  stage_neighbours(model, s, sc);
  const int64_t r0 = sc.rebuilds;
  s.x[7] += 0.45 * model.neighbour.skin;
  stage_neighbours(model, s, sc);
  EXPECT_EQ(sc.rebuilds, r0);
  s.x[7] += 0.1 * model.neighbour.skin;
  stage_neighbours(model, s, sc);
  EXPECT_EQ(sc.rebuilds, r0 + 1);
}

// neighbour.rebuild_every = N: the lists rebuild on every N-th step and
// at no other, however far a disc has moved (no displacement check).
TEST(Neighbours, RebuildEveryNStepsUnchecked) {
  Model model = box_model();
  model.neighbour.rebuild_every = 10;
  State s = random_discs(model, 5, 0.0);
  Scratch sc;
  stage_neighbours(model, s, sc);  // step 0: the first build
  const int64_t r0 = sc.rebuilds;
  for (int k = 1; k < 25; ++k) {
    s.step = k;
    s.x[7] += 0.6 * model.neighbour.skin;  // past skin/2 every time
    stage_neighbours(model, s, sc);
    EXPECT_EQ(sc.rebuilds, r0 + k / 10) << "step " << k;
  }
}

// End to end: a hot gas of discs in the box, stepped with the full
// pipeline. Before every step, brute force counts touching pairs and
// disc-wall contacts (all on segment interiors or owned vertices); the
// step must report exactly that many contacts.
TEST(Neighbours, StepFindsEveryContactInMovingGas) {
  Model model = box_model();
  model.material.eta_n = model.material.eta_s = 0.0;
  State s = random_discs(model, 9, 1.0);
  Scratch sc;
  int total = 0;
  for (int n = 0; n < 4000; ++n) {
    int expect = int(touching_pairs(s).size());
    for (int i = 0; i < s.size(); ++i) {
      int seg = 0;
      for (const Polyline& w : model.walls)
        for (int k = 0; k < w.segments(); ++k, ++seg) {
          Vec2 p;
          const Vec2 c(s.x[i], s.y[i]);
          if (owned_contact_point(w.points, k, c, &p) && (p - c).norm() < s.radius[i]) ++expect;
        }
    }
    const StepReport r = step(model, s, sc, s.bucket);
    ASSERT_EQ(r.contacts, expect) << "step " << n;
    total += expect;
  }
  EXPECT_GT(total, 1000);
  EXPECT_GT(sc.rebuilds, 10);
}

}  // namespace
}  // namespace loader_dem
