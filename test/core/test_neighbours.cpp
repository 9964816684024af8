// Neighbour stage: the Verlet list (State::pairs, State::wall_pairs) and
// the pair slots (Scratch::slot_pairs, the inner list) must hold every
// touching pair whenever the contacts stage reads it, checked against
// brute force after random motion; stepping with the inner list gives the
// same bits as stepping with every active pair as a slot.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "geometry.h"
#include "pair_kernel.h"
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

// The pair slots under a random walk of up to 0.3 inner skin per round
// (an inner skin of 0.5 mm, so that the walk brings discs into contact):
// every touching pair is a slot, every active pair left out is clear of
// touching and holds a +0.0 history, and some pairs are left out.
TEST(Neighbours, SlotsHoldEveryTouchingPairAfterRandomMotion) {
  const Model model = box_model();
  State s = random_discs(model, 3, 0.0);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Scratch sc;
  sc.tuning.inner_skin_speed = 5e-4 / model.dt;
  const double inner = sc.tuning.inner_skin_speed * model.dt;
  ASSERT_GT(inner, 0.0);
  ASSERT_LT(inner, model.neighbour.skin);
  const double step_len = 0.3 * inner;
  int64_t last = 0, built_rounds = 0, kept_rounds = 0, left_out = 0, touching_seen = 0;
  for (int round = 0; round < 300; ++round) {
    for (int k = 0; k < s.size(); ++k) {
      s.x[k] = std::clamp(s.x[k] + step_len * u(rng), 0.0, kBox);
      s.y[k] = std::clamp(s.y[k] + step_len * u(rng), 0.0, kBox);
    }
    stage_neighbours(model, s, sc);
    (sc.slot_builds > last ? built_rounds : kept_rounds) += 1;
    last = sc.slot_builds;
    std::set<int> slots(sc.slot_pairs.begin(), sc.slot_pairs.end());
    ASSERT_EQ(slots.size(), sc.slot_pairs.size());
    std::set<std::pair<int, int>> slot_discs;
    for (int k : sc.slot_pairs) slot_discs.insert({s.pairs[k].i, s.pairs[k].j});
    for (const auto& p : touching_pairs(s))
      ASSERT_TRUE(slot_discs.count(p)) << "round " << round << ": pair " << p.first << "-" << p.second;
    for (int k : sc.active_pairs) {
      if (slots.count(k)) continue;
      ++left_out;
      const PairContact& c = s.pairs[k];
      ASSERT_GE(std::hypot(s.x[c.i] - s.x[c.j], s.y[c.i] - s.y[c.j]), s.radius[c.i] + s.radius[c.j]);
      uint64_t a, b;
      std::memcpy(&a, &c.spring_t, sizeof a);
      std::memcpy(&b, &c.rolling_m, sizeof b);
      ASSERT_EQ(a | b, 0u);
    }
    touching_seen += int64_t(touching_pairs(s).size());
  }
  EXPECT_GT(built_rounds, 20);
  EXPECT_GT(kept_rounds, 20);
  EXPECT_GT(left_out, 1000);
  EXPECT_GT(touching_seen, 300);
}

// The slots are built again only once a disc has moved past half the inner
// skin since their last build, and always with the active lists.
TEST(Neighbours, SlotsRebuildOnlyPastHalfInnerSkin) {
  const Model model = box_model();
  State s = random_discs(model, 5, 0.0);
  Scratch sc;
  const double inner = sc.tuning.inner_skin_speed * model.dt;
  stage_neighbours(model, s, sc);
  const int64_t b0 = sc.slot_builds, r0 = sc.rebuilds;
  s.x[7] += 0.45 * inner;
  stage_neighbours(model, s, sc);
  EXPECT_EQ(sc.slot_builds, b0);
  s.x[7] += 0.1 * inner;
  stage_neighbours(model, s, sc);
  EXPECT_EQ(sc.slot_builds, b0 + 1);
  EXPECT_EQ(sc.rebuilds, r0);  // the Verlet list still stands
  sc.lists_valid = false;      // the awake set changed
  stage_neighbours(model, s, sc);
  EXPECT_EQ(sc.slot_builds, b0 + 2);
}

// The inner skin is Tuning::inner_skin_speed times dt: two discs 1.5 of
// its dt-skins apart are no slot at dt and a slot at twice dt.
TEST(Neighbours, InnerSkinScalesWithTheStep) {
  Model model = box_model();
  State s;
  s.bucket = s.bucket_prev = BucketPose{-10, -10, 0};
  const double r = 0.005;
  Scratch probe;
  const double gap = 1.5 * probe.tuning.inner_skin_speed * model.dt;
  s.add_particle(model, 0.05, 0.05, r, 0.0, 0.0);
  s.add_particle(model, 0.05 + 2 * r + gap, 0.05, r, 0.0, 0.0);
  for (const double scale : {1.0, 2.0}) {
    Model m = model;
    m.dt = scale * model.dt;
    State t = s;
    Scratch sc;
    stage_neighbours(m, t, sc);
    ASSERT_EQ(sc.active_pairs.size(), 1u);
    EXPECT_EQ(sc.slot_pairs.size(), scale == 1.0 ? 0u : 1u) << "dt x " << scale;
  }
}

// A pile falling and settling in the box (friction, damping, and with
// sleeping on, sleepers and wakes): stepping with the inner list (and, for
// the first 4000 steps, on two threads in chunks) gives the same state, bit
// for bit, as stepping with every active pair as a slot, at every 500th step.
void check_inner_list_equals_full_list(bool sleep) {
  Model model = box_model();
  model.gravity = Vec2(0, -9.81);
  model.sleep.enabled = sleep;
  model.sleep.speed = 0.05;  // sleepers within the run's 0.2 s
  model.sleep.time = 0.01;
  const State start = random_discs(model, 11, 0.3);
  Model two = model;
  two.parallel.threads = 2;
  two.parallel.min_contacts = 1;
  State full = start, inner = start, inner2 = start;
  Scratch sc_full, sc_inner, sc_inner2;
  sc_full.tuning.inner_skin_speed = 0.0;
  int64_t slots = 0, active = 0, contacts = 0, asleep_steps = 0;
  for (int n = 1; n <= 20000; ++n) {
    step(model, full, sc_full, full.bucket);
    const StepReport r = step(model, inner, sc_inner, inner.bucket);
    if (n <= 4000) step(two, inner2, sc_inner2, inner2.bucket);  // the pool spins: kept short
    slots += int64_t(sc_inner.slot_pairs.size());
    active += int64_t(sc_inner.active_pairs.size());
    contacts += r.contacts;
    asleep_steps += r.awake < inner.size();
    if (n % 500 == 0) {
      ASSERT_EQ(inner.hash(), full.hash()) << "step " << n;
      if (n <= 4000) ASSERT_EQ(inner2.hash(), full.hash()) << "step " << n;
    }
  }
  EXPECT_EQ(sc_full.slot_pairs.size(), sc_full.active_pairs.size());
  EXPECT_LT(slots, active);                            // pairs were left out
  EXPECT_GT(sc_inner.slot_builds, sc_inner.rebuilds);  // and the slots followed the motion
  if (sleep)
    EXPECT_GT(asleep_steps, 5000);
  else
    EXPECT_GT(contacts, 20000 * 50);  // a pile, not a gas
}

// A random walk of the awake discs by up to 0.3 inner skin per round (an
// inner skin of 0.5 mm), with random discs falling asleep and waking (as
// the sleep stage does, which invalidates the active lists), stepped
// through the neighbour stage by `visit(round)` after each round.
template <class Visit>
void walk_with_sleep(const Model& model, State& s, Scratch& sc, int rounds, Visit visit) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> disc(0, s.size() - 1);
  const double step_len = 0.3 * sc.tuning.inner_skin_speed * model.dt;
  for (int round = 0; round < rounds; ++round) {
    for (int k = 0; k < s.size(); ++k) {
      const double ux = u(rng), uy = u(rng);
      if (s.asleep[k]) continue;
      s.x[k] = std::clamp(s.x[k] + step_len * ux, 0.0, kBox);
      s.y[k] = std::clamp(s.y[k] + step_len * uy, 0.0, kBox);
    }
    if (round % 7 == 3) {
      for (int f = 0; f < 6; ++f) s.asleep[disc(rng)] ^= 1;
      sc.lists_valid = false;
    }
    stage_neighbours(model, s, sc);
    visit(round);
  }
}

// With the Verlet test spared by the slots' travel (Tuning::verlet_bound)
// the lists are rebuilt at the same rounds and come out the same as with
// the test every round, under random motion and random sleep; and the
// bound spared most of the tests.
TEST(Neighbours, VerletBoundRebuildsAtTheSameRounds) {
  const Model model = box_model();
  State a = random_discs(model, 3, 0.0), b = a;
  Scratch sa, sb;
  sa.tuning.inner_skin_speed = sb.tuning.inner_skin_speed = 5e-4 / model.dt;
  sb.tuning.verlet_bound = false;
  std::vector<int64_t> rebuilt_a, rebuilt_b;
  walk_with_sleep(model, a, sa, 600, [&](int) { rebuilt_a.push_back(sa.rebuilds); });
  walk_with_sleep(model, b, sb, 600, [&](int) { rebuilt_b.push_back(sb.rebuilds); });
  EXPECT_EQ(rebuilt_a, rebuilt_b);
  ASSERT_EQ(a.pairs.size(), b.pairs.size());
  for (size_t k = 0; k < a.pairs.size(); ++k) {
    EXPECT_EQ(a.pairs[k].i, b.pairs[k].i);
    EXPECT_EQ(a.pairs[k].j, b.pairs[k].j);
  }
  EXPECT_EQ(a.hash(), b.hash());
  EXPECT_EQ(sa.slot_pairs, sb.slot_pairs);
  EXPECT_GT(sa.rebuilds, 15);                  // the walk crossed half the skin often
  EXPECT_EQ(sb.skin_tests, 600);               // the test ran every round without the bound
  EXPECT_LT(sa.skin_tests, sb.skin_tests / 2);  // and mostly not with it
}

// A disc at a non-finite place (hostile input; the guard stops such a
// run) makes the bound stand aside rather than decide wrongly: with one
// disc at NaN and another at infinity part of the way, the lists are
// rebuilt at the same rounds with and without the bound.
TEST(Neighbours, VerletBoundWithNonFiniteDiscsDecidesAsTheTest) {
  const Model model = box_model();
  for (const double bad : {double(NAN), double(INFINITY)}) {
    State a = random_discs(model, 3, 0.0), b = a;
    Scratch sa, sb;
    sa.tuning.inner_skin_speed = sb.tuning.inner_skin_speed = 5e-4 / model.dt;
    sb.tuning.verlet_bound = false;
    std::vector<int64_t> rebuilt_a, rebuilt_b;
    const auto poison = [&](State& s, int round) {
      if (round == 100) s.x[5] = bad;
      if (round == 200) s.y[9] = bad;
    };
    walk_with_sleep(model, a, sa, 300, [&](int round) { rebuilt_a.push_back(sa.rebuilds); poison(a, round); });
    walk_with_sleep(model, b, sb, 300, [&](int round) { rebuilt_b.push_back(sb.rebuilds); poison(b, round); });
    EXPECT_EQ(rebuilt_a, rebuilt_b) << bad;
    EXPECT_EQ(sa.slot_pairs, sb.slot_pairs) << bad;
    EXPECT_GT(sa.rebuilds, 3) << bad;
  }
}

// The bound never spares a test a disc's travel would have failed: a disc
// put 0.49 skin from its anchor in steps of 0.2 inner skin (each below the
// slots' half inner skin, most building no slots), then past 0.5 skin,
// rebuilds the list exactly when it crosses.
TEST(Neighbours, VerletBoundRebuildsWhenADiscCrossesHalfTheSkin) {
  const Model model = box_model();
  State s = random_discs(model, 5, 0.0);
  Scratch sc;
  stage_neighbours(model, s, sc);
  const int64_t r0 = sc.rebuilds;
  const double skin = model.neighbour.skin, inner = sc.tuning.inner_skin_speed * model.dt, x0 = s.anchor_x[7];
  while (s.x[7] + 0.2 * inner < x0 + 0.49 * skin) {
    s.x[7] += 0.2 * inner;
    stage_neighbours(model, s, sc);
    ASSERT_EQ(sc.rebuilds, r0);
  }
  s.x[7] = x0 + 0.5 * skin * (1.0 + 1e-12);
  stage_neighbours(model, s, sc);
  EXPECT_EQ(sc.rebuilds, r0 + 1);
}

// The slots and the per-disc entries against their definitions, after
// every round of a random walk with random sleep: slot q is the q-th
// active pair within the inner skin at the last slot build or with a
// history, slot_i / slot_j are its discs, mixed_slots the slots with one
// sleeper in ascending order, and each awake disc's entries are 2 q (its
// slots as i) and 2 q + 1 (as j) in ascending q.
TEST(Neighbours, SlotsAndEntriesFollowTheirDefinition) {
  const Model model = box_model();
  State s = random_discs(model, 3, 0.0);
  Scratch sc;
  sc.tuning.inner_skin_speed = 5e-4 / model.dt;
  std::vector<int32_t> expect_slots;
  int64_t last_build = -1, mixed_seen = 0, entries_seen = 0;
  walk_with_sleep(model, s, sc, 300, [&](int round) {
    if (sc.slot_builds != last_build) {  // built this round: from the positions now
      last_build = sc.slot_builds;
      expect_slots.clear();
      for (int k : sc.active_pairs) {
        const PairContact& c = s.pairs[k];
        const double dx = s.x[c.j] - s.x[c.i], dy = s.y[c.j] - s.y[c.i];
        const double reach = s.radius[c.i] + s.radius[c.j] + sc.tuning.inner_skin_speed * model.dt;
        uint64_t h0, h1;
        std::memcpy(&h0, &c.spring_t, sizeof h0);
        std::memcpy(&h1, &c.rolling_m, sizeof h1);
        if (dx * dx + dy * dy < reach * reach || (h0 | h1) != 0) expect_slots.push_back(k);
      }
    }
    ASSERT_EQ(sc.slot_pairs, expect_slots) << "round " << round;
    std::vector<int32_t> mixed;
    for (size_t q = 0; q < sc.slot_pairs.size(); ++q) {
      const PairContact& c = s.pairs[sc.slot_pairs[q]];
      ASSERT_EQ(sc.slot_i[q], c.i);
      ASSERT_EQ(sc.slot_j[q], c.j);
      if (s.asleep[c.i] != s.asleep[c.j]) mixed.push_back(int32_t(q));
    }
    ASSERT_EQ(sc.mixed_slots, mixed) << "round " << round;
    mixed_seen += int64_t(mixed.size());
    ASSERT_EQ(sc.awake_pair_start.size(), sc.awake.size() + 1);
    ASSERT_EQ(sc.awake_pair_start[0], 0);
    for (size_t a = 0; a < sc.awake.size(); ++a) {
      const int disc = sc.awake[a];
      std::vector<int32_t> want;
      for (size_t q = 0; q < sc.slot_pairs.size(); ++q) {
        if (sc.slot_i[q] == disc) want.push_back(int32_t(2 * q));
        if (sc.slot_j[q] == disc) want.push_back(int32_t(2 * q + 1));
      }
      const std::vector<int32_t> got(sc.awake_pair_entry.begin() + sc.awake_pair_start[a],
                                     sc.awake_pair_entry.begin() + sc.awake_pair_start[a + 1]);
      ASSERT_EQ(got, want) << "round " << round << " disc " << disc;
      entries_seen += int64_t(want.size());
    }
    ASSERT_EQ(size_t(sc.awake_pair_start.back()), sc.awake_pair_entry.size());
  });
  EXPECT_GT(sc.slot_builds, 50);
  EXPECT_GT(mixed_seen, 100);
  EXPECT_GT(entries_seen, 10000);
}

// The slots' travel over the vectors that hold an awake disc: where the
// sleepers sit where they were (as between slot builds), the same bits as
// the scan over every disc; NaN when an awake disc's travel is NaN, the
// vector tail included; a moved sleeper counts at most as the full scan
// would have it. Every target, 61 discs (a tail on every lane count), a
// run of 24 sleepers and scattered ones.
TEST(Neighbours, SlotTravelOverAwakeVectorsIsTheFullScans) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1e-5, 1e-5);
  const int n = 61;
  std::vector<double> x0(n), y0(n), x(n), y(n), flag(n, 1.0);
  for (int k = 0; k < n; ++k) {
    x0[k] = 0.1 * k;
    y0[k] = 0.05 * (k % 7);
    if ((k >= 16 && k < 40) || k % 5 == 2) flag[k] = 0.0;
    x[k] = x0[k] + (flag[k] != 0.0 ? u(rng) : 0.0);
    y[k] = y0[k] + (flag[k] != 0.0 ? u(rng) : 0.0);
  }
  double awake_max = 0.0;
  for (int k = 0; k < n; ++k)
    if (flag[k] != 0.0) awake_max = std::max(awake_max, (x[k] - x0[k]) * (x[k] - x0[k]) + (y[k] - y0[k]) * (y[k] - y0[k]));
  for (const std::string& t : pair_kernel_targets()) {
    SCOPED_TRACE(t);
    ASSERT_TRUE(force_pair_kernel_target(t));
    const double full = max_moved_sq(x.data(), y.data(), x0.data(), y0.data(), n);
    const double awake = max_moved_sq_awake(x.data(), y.data(), x0.data(), y0.data(), flag.data(), n);
    EXPECT_EQ(awake, full);
    EXPECT_EQ(awake, awake_max);
    EXPECT_GT(awake, 0.0);
    for (const int k : {3, 45, n - 1}) {  // awake: in a vector, after the run, in every tail
      std::vector<double> xn = x;
      xn[k] = NAN;
      EXPECT_TRUE(std::isnan(max_moved_sq_awake(xn.data(), y.data(), x0.data(), y0.data(), flag.data(), n))) << k;
    }
    std::vector<double> xm = x;
    xm[20] += 1.0;  // a sleeper moved (outside the contract): counted or not, never more than the full scan
    const double moved = max_moved_sq_awake(xm.data(), y.data(), x0.data(), y0.data(), flag.data(), n);
    EXPECT_GE(moved, awake_max);
    EXPECT_LE(moved, max_moved_sq(xm.data(), y.data(), x0.data(), y0.data(), n));
    EXPECT_EQ(max_moved_sq_awake(x.data(), y.data(), x0.data(), y0.data(), flag.data(), 0), 0.0);
  }
  ASSERT_TRUE(force_pair_kernel_target(""));
  // Through the awake list (few awake): the same bits, NaN from any listed
  // disc, 0 for an empty list.
  std::vector<int32_t> list;
  for (int k = 0; k < n; ++k)
    if (flag[k] != 0.0) list.push_back(k);
  EXPECT_EQ(max_moved_sq_listed(x.data(), y.data(), x0.data(), y0.data(), list), awake_max);
  for (const int k : {3, 45, n - 1}) {
    std::vector<double> yn = y;
    yn[k] = NAN;
    EXPECT_TRUE(std::isnan(max_moved_sq_listed(x.data(), yn.data(), x0.data(), y0.data(), list))) << k;
  }
  EXPECT_EQ(max_moved_sq_listed(x.data(), y.data(), x0.data(), y0.data(), {}), 0.0);
}

// The slots' travel through the awake list (Tuning::travel_list_below)
// rebuilds the Verlet list and the slots at the same rounds, with the same
// slots and state, as the scan over the awake vectors, under random
// motion and random sleep.
TEST(Neighbours, SlotTravelThroughTheAwakeListRebuildsAtTheSameRounds) {
  const Model model = box_model();
  State a = random_discs(model, 3, 0.0), b = a;
  Scratch sa, sb;
  sa.tuning.inner_skin_speed = sb.tuning.inner_skin_speed = 5e-4 / model.dt;
  sa.tuning.travel_list_below = 2.0;  // always the list
  sb.tuning.travel_list_below = 0.0;  // always the vectors
  std::vector<int64_t> rounds_a, rounds_b;
  walk_with_sleep(model, a, sa, 600, [&](int) {
    rounds_a.push_back(sa.rebuilds);
    rounds_a.push_back(sa.slot_builds);
  });
  walk_with_sleep(model, b, sb, 600, [&](int) {
    rounds_b.push_back(sb.rebuilds);
    rounds_b.push_back(sb.slot_builds);
  });
  EXPECT_EQ(rounds_a, rounds_b);
  EXPECT_EQ(a.hash(), b.hash());
  EXPECT_EQ(sa.slot_pairs, sb.slot_pairs);
  EXPECT_EQ(sa.skin_tests, sb.skin_tests);
  EXPECT_GT(sa.rebuilds, 15);
  EXPECT_GT(sa.slot_builds, 100);
}

TEST(Neighbours, InnerListRunEqualsFullListRun) { check_inner_list_equals_full_list(false); }
TEST(Neighbours, InnerListRunEqualsFullListRunWithSleep) { check_inner_list_equals_full_list(true); }

}  // namespace
}  // namespace loader_dem
