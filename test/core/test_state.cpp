// State: particle removal keeps the lists consistent, a copied state
// continues bit for bit (the checkpoint property), the hash sees every
// field, and the thread count does not change a single bit.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <type_traits>

#include "stages.h"

namespace loader_dem {
namespace {

// A heap of 60 discs dropped into a V-shaped bin under gravity with the
// paper's friction, the bucket sweeping through: contacts of every kind.
Model bin_model() {
  Model m;
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.walls = {Polyline{{Vec2(-0.1, 0.2), Vec2(-0.1, 0.0), Vec2(0.0, -0.03), Vec2(0.1, 0.0),
                       Vec2(0.1, 0.2)}}};
  m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)};
  return m;
}

BucketPose sweep(double t) { return {-0.05 + 0.2 * t, 0.01, 0.0}; }

State bin_state(const Model& model) {
  State s;
  s.bucket = s.bucket_prev = sweep(0.0);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 60; ++k) {
    const int row = k / 12, col = k % 12;
    s.add_particle(model, -0.085 + col * 0.0155 + 0.002 * u(rng), 0.02 + row * 0.0155, 0.0055 + 0.001 * u(rng),
                   0.2 * (u(rng) - 0.5), 0.0);
  }
  return s;
}

void run(const Model& model, State& s, Scratch& sc, int steps) {
  for (int n = 0; n < steps; ++n) step(model, s, sc, sweep(s.time + model.dt));
}

// Checkpoint property: copy the state mid-run, step the copy with a fresh
// Scratch; it ends bit-identical (equal hash, equal positions) to the
// uninterrupted run. Also after a second copy stepped with a reused scratch
// that last served another state.
TEST(State, CopyThenStepReproducesRun) {
  const Model model = bin_model();
  State a = bin_state(model);
  Scratch sa;
  run(model, a, sa, 3000);
  ASSERT_GT(a.pairs.size(), 0u);
  const State checkpoint = a;
  run(model, a, sa, 3000);

  State b = checkpoint;
  Scratch sb;
  run(model, b, sb, 3000);
  EXPECT_EQ(b.hash(), a.hash());
  EXPECT_EQ(b.x, a.x);
  EXPECT_EQ(b.omega, a.omega);

  State c = checkpoint;  // sa last stepped `a` at step 6000; c is at 3000
  run(model, c, sa, 3000);
  EXPECT_EQ(c.hash(), a.hash());
}

// The hash changes when any one field changes (spot checks of each group).
TEST(State, HashSeesEveryGroup) {
  const Model model = bin_model();
  State a = bin_state(model);
  Scratch sc;
  run(model, a, sc, 500);
  const uint64_t h = a.hash();
  auto differs = [&](auto edit) {
    State b = a;
    edit(b);
    return b.hash() != h;
  };
  EXPECT_TRUE(differs([](State& b) { b.x[3] = std::nextafter(b.x[3], 1.0); }));
  EXPECT_TRUE(differs([](State& b) { b.omega[5] += 1e-12; }));
  EXPECT_TRUE(differs([](State& b) { b.asleep[2] = 1; }));
  EXPECT_TRUE(differs([](State& b) { b.bucket_prev.angle += 1e-9; }));
  EXPECT_TRUE(differs([](State& b) { b.time += 1e-9; }));
  ASSERT_FALSE(a.pairs.empty());
  EXPECT_TRUE(differs([](State& b) { b.pairs[0].spring_t += 1e-12; }));
  EXPECT_EQ(State(a).hash(), h);
}

// Every per-disc array goes through State::for_each_disc_field: appending
// gives each the same length, the hash sees each, and removing a disc drops
// exactly its element from each (the rest keep their order).
TEST(State, DiscFieldVisitorCoversEveryArray) {
  const Model model = bin_model();
  State a = bin_state(model);
  Scratch sc;
  run(model, a, sc, 500);
  const size_t n = size_t(a.size());
  const uint64_t h = a.hash();
  int fields = 0;
  State::for_each_disc_field([&](const char* name, auto field) {
    ++fields;
    EXPECT_EQ((a.*field).size(), n) << name;
    State b = a;
    auto& v = b.*field;
    using T = typename std::decay_t<decltype(v)>::value_type;
    v[3] = T(v[3] + T(1));
    EXPECT_NE(b.hash(), h) << name;
    State c = a;
    c.remove_particle(3);
    const auto& w = c.*field;
    ASSERT_EQ(w.size(), n - 1) << name;
    EXPECT_EQ(w[3], (a.*field)[4]) << name;
    EXPECT_EQ(w[2], (a.*field)[2]) << name;
  });
  EXPECT_EQ(fields, 12);
}

// Removing a disc: no list entry refers to it, every other entry keeps its
// history (matched by stable id) and sorted order, indices stay in range,
// and the next step finds exactly the brute-force contacts.
TEST(State, RemoveParticleKeepsContactsConsistent) {
  const Model model = bin_model();
  State s = bin_state(model);
  Scratch sc;
  run(model, s, sc, 15000);  // landed in the bin
  // Pick the disc with the most touching pair histories.
  std::map<int, int> degree;
  for (const PairContact& c : s.pairs)
    if (c.spring_t != 0.0) { ++degree[c.i]; ++degree[c.j]; }
  ASSERT_FALSE(degree.empty());
  int k = degree.begin()->first;
  for (const auto& d : degree) if (d.second > degree[k]) k = d.first;
  const int gone = s.id[k];
  std::map<std::pair<int, int>, double> before;
  for (const PairContact& c : s.pairs) before[{s.id[c.i], s.id[c.j]}] = c.spring_t;
  std::map<std::pair<int, int>, double> walls_before;
  for (const WallContact& c : s.wall_pairs) walls_before[{s.id[c.i], c.segment}] = c.spring_t;
  const int n = s.size();

  s.remove_particle(k);
  ASSERT_EQ(s.size(), n - 1);
  EXPECT_EQ(s.removed, 1);
  for (int v : s.id) EXPECT_NE(v, gone);
  size_t kept = 0;
  for (size_t q = 0; q < s.pairs.size(); ++q) {
    const PairContact& c = s.pairs[q];
    ASSERT_GE(c.i, 0);
    ASSERT_LT(c.j, s.size());
    ASSERT_LT(c.i, c.j);
    if (q > 0) {
      ASSERT_TRUE(std::make_pair(s.pairs[q - 1].i, s.pairs[q - 1].j) < std::make_pair(c.i, c.j));
    }
    const auto it = before.find({s.id[c.i], s.id[c.j]});
    ASSERT_NE(it, before.end());
    EXPECT_EQ(it->second, c.spring_t);
    ++kept;
  }
  size_t expected_kept = 0;
  for (const auto& b : before) expected_kept += (b.first.first != gone && b.first.second != gone);
  EXPECT_EQ(kept, expected_kept);
  for (const WallContact& c : s.wall_pairs) {
    ASSERT_LT(c.i, s.size());
    const auto it = walls_before.find({s.id[c.i], c.segment});
    ASSERT_NE(it, walls_before.end());
    EXPECT_EQ(it->second, c.spring_t);
  }
  for (const WallContact& c : s.bucket_contacts) ASSERT_LT(c.i, s.size());

  // The next step (same scratch) finds exactly the touching pairs.
  int touching = 0;
  for (int i = 0; i < s.size(); ++i)
    for (int j = i + 1; j < s.size(); ++j)
      touching += std::hypot(s.x[i] - s.x[j], s.y[i] - s.y[j]) < s.radius[i] + s.radius[j];
  const StepReport r_next = step(model, s, sc, sweep(s.time + model.dt));
  EXPECT_EQ(r_next.contacts - int(sc.touch_walls.size() + sc.touch_bucket.size()), touching);
  run(model, s, sc, 200);  // and keeps running
  for (int i = 0; i < s.size(); ++i) ASSERT_TRUE(std::isfinite(s.x[i]));
}

// Model::parallel: "results are the same bytes for any thread count". The
// bin run with 2 and 3 worker threads (every loop parallel: min_contacts 0)
// ends with the same hash as the serial run.
TEST(State, ThreadCountDoesNotChangeResult) {
  const Model serial = bin_model();
  State a = bin_state(serial);
  Scratch sa;
  run(serial, a, sa, 3000);
  for (int threads : {2, 3}) {
    Model par = serial;
    par.parallel.threads = threads;
    par.parallel.min_contacts = 0;
    State b = bin_state(par);
    Scratch sb;
    run(par, b, sb, 3000);
    EXPECT_EQ(b.hash(), a.hash()) << threads << " threads";
  }
}

}  // namespace
}  // namespace loader_dem
