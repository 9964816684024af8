// Contacts stage: contact frames, overlap, wall contact points (one per
// corner), pair slots against the law and history lifecycle, a pair's
// friction and rolling spring against their closed forms. The geometry
// itself (geometry.h) is tested in test_geometry.cpp.
#include "fixtures.h"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "contact_law.h"
#include "loader_dem/scene_file.h"
#include "geometry.h"
#include "loader_dem/scene_file.h"
#include "pair_kernel.h"
#include "stages.h"

namespace loader_dem {
namespace {

constexpr double kR = 0.006;

using test_fixtures::empty_state;

Model quiet_model() {
  Model m;
  m.has_bucket = false;
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.gravity = Vec2(0, 0);
  m.material.air_drag = 0.0;
  return m;
}

// Runs the bucket (in place), neighbour and contact stages only.
void find_contacts(const Model& model, State& s, Scratch& sc) {
  stage_bucket(model, s, sc, s.bucket);
  stage_neighbours(model, s, sc);
  stage_contacts(model, s, sc);
}

// A disc outside a convex corner: one vertex contact, normal along
// (centre - vertex), overlap r - |centre - vertex| (1e-15).
TEST(Contacts, ConvexCornerGivesOneVertexContact) {
  Model model = quiet_model();
  model.walls = {Polyline{{Vec2(-0.1, 0.0), Vec2(0.0, 0.0), Vec2(0.0, 0.1)}}};
  State s = empty_state();
  const Vec2 c(0.004, -0.003);
  s.add_particle(model, c.x(), c.y(), kR);
  Scratch sc;
  find_contacts(model, s, sc);
  for (const auto& f : sc.pair_force) ASSERT_TRUE(f.fx == 0.0 && f.fy == 0.0);
  ASSERT_EQ(sc.touch_walls.size(), 1u);
  const Touch& a = sc.touch_walls[0];
  EXPECT_NEAR(a.px, 0.0, 1e-15);
  EXPECT_NEAR(a.py, 0.0, 1e-15);
  EXPECT_NEAR(a.nx, c.x() / c.norm(), 1e-15);
  EXPECT_NEAR(a.ny, c.y() / c.norm(), 1e-15);
  EXPECT_NEAR(a.overlap, kR - c.norm(), 1e-15);
}

// Through the step: a disc pressed onto the shared start/end corner of a
// closed square block from outside feels one vertex contact, of the
// single-contact force k_n delta along (centre - vertex) (1e-9 relative).
TEST(Contacts, ClosedBlockCornerPushesOnce) {
  Model model = quiet_model();
  model.walls = {Polyline{{Vec2(0, 0), Vec2(0.1, 0), Vec2(0.1, 0.1), Vec2(0, 0.1), Vec2(0, 0)}}};
  State s = empty_state();
  const double delta = 1e-5, g = (kR - delta) / std::sqrt(2.0);
  s.add_particle(model, -g, -g, kR);
  Scratch sc;
  const StepReport r = step(model, s, sc, s.bucket);
  EXPECT_EQ(r.contacts, 1);
  const double fn = model.material.k_n * delta, m = model.mass(kR);
  const double fx = s.vx[0] * m / model.dt, fy = s.vy[0] * m / model.dt;
  EXPECT_NEAR(fx, -fn / std::sqrt(2.0), 1e-9 * fn);
  EXPECT_NEAR(fy, -fn / std::sqrt(2.0), 1e-9 * fn);
}

// Pair frame: at rest the slot holds k_n (r_i + r_j - d) along n, n from j
// towards i (1e-9 relative: the overlap is a difference of nearly equal lengths).
TEST(Contacts, PairFrameAndOverlap) {
  const Model model = quiet_model();
  State s = empty_state();
  s.add_particle(model, 0.0, 0.0, kR);
  s.add_particle(model, 0.0081, 0.006, 0.004);  // clear of 0 by 8e-5 m
  s.add_particle(model, -0.007, 0.0071, kR);   // touches 0 only
  Scratch sc;
  find_contacts(model, s, sc);
  ASSERT_TRUE(sc.touch_walls.empty());
  // One slot per candidate pair; only (0, 2) touches. At rest the law gives
  // a purely normal force k_n * overlap along n, overlap = 2 r - d.
  int touching = 0;
  for (size_t q = 0; q < sc.pair_force.size(); ++q) {
    const Scratch::PairForce& a = sc.pair_force[q];
    if (a.fx == 0.0 && a.fy == 0.0) continue;
    ++touching;
    const PairContact& c = s.pairs[sc.slot_pairs[q]];
    EXPECT_EQ(c.i, 0);
    EXPECT_EQ(c.j, 2);
    const double d = std::hypot(0.007, 0.0071);
    const double fn = model.material.k_n * (2 * kR - d);
    EXPECT_NEAR(a.fx, fn * 0.007 / d, 1e-9 * fn);
    EXPECT_NEAR(a.fy, -fn * 0.0071 / d, 1e-9 * fn);
    EXPECT_EQ(a.ti, 0.0);  // no tangential force at rest
  }
  EXPECT_EQ(touching, 1);
}

// The pair slots and histories equal the contact law of contact_law.h
// applied pair by pair, bit for bit (every pair pass instantiates
// pair_law-inl.h): 400 jittered discs with random velocities, spins and
// tangential springs, so contacts stick, slide and separate; for both
// normal-force rules and the given pass.
void check_slots_against_law(bool no_tension, PairPass pass) {
  Model model = quiet_model();
  model.material.no_tension = no_tension;
  std::mt19937_64 rng(no_tension ? 7 : 8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s = empty_state();
  for (int k = 0; k < 400; ++k) {
    const double x = (k % 20) * 1.9 * kR + 0.2 * kR * u(rng), y = (k / 20) * 1.9 * kR + 0.2 * kR * u(rng);
    s.add_particle(model, x, y, kR * (1.0 + 0.05 * u(rng)), 0.3 * u(rng), 0.3 * u(rng), 50.0 * u(rng));
  }
  Scratch sc;
  sc.tuning.pair_pass = pass;
  stage_neighbours(model, s, sc);
  for (PairContact& c : s.pairs) c.spring_t = 1e-3 * u(rng);  // up to ~mu f_n / k_s: some slide
  // Histories set from outside: the slots are built again, and with a
  // history to clear every active pair is a slot.
  sc.lists_valid = false;
  stage_neighbours(model, s, sc);
  ASSERT_EQ(sc.slot_pairs, sc.active_pairs);
  const std::vector<PairContact> before = s.pairs;
  stage_contacts(model, s, sc);
  ASSERT_EQ(sc.pair_force.size(), sc.slot_pairs.size());
  const ContactParams par = contact_params(model.material, model.material.friction_particle);
  int touching = 0, sliding = 0, separated = 0;
  double worst = 0.0;  // largest overlap / smaller radius
  for (size_t q = 0; q < sc.slot_pairs.size(); ++q) {
    const int k = sc.slot_pairs[q];
    const PairContact& c = before[k];
    const int i = c.i, j = c.j;
    const double dx = s.x[i] - s.x[j], dy = s.y[i] - s.y[j], ri = s.radius[i], rj = s.radius[j];
    const double d2 = dx * dx + dy * dy;
    const Scratch::PairForce& f = sc.pair_force[q];
    if (!(d2 < (ri + rj) * (ri + rj))) {
      ++separated;
      EXPECT_EQ(f.fx, 0.0); EXPECT_EQ(f.fy, 0.0); EXPECT_EQ(f.ti, 0.0); EXPECT_EQ(f.tj, 0.0);
      EXPECT_EQ(s.pairs[k].spring_t, 0.0);
      continue;
    }
    ++touching;
    const double d = std::sqrt(d2), inv = 1.0 / d, nx = dx * inv, ny = dy * inv, tx = -ny, ty = nx;
    worst = std::max(worst, (ri + rj - d) / std::min(ri, rj));
    const double w = s.omega[i] * ri + s.omega[j] * rj;
    const double vrx = (s.vx[i] - s.vx[j]) - w * tx, vry = (s.vy[i] - s.vy[j]) - w * ty;
    const ContactKinematics kin{ri + rj - d, vrx * nx + vry * ny, vrx * tx + vry * ty, 0.0, 0.0, 0.0};
    double spring = c.spring_t, rolling = 0.0;
    const ContactForce law = evaluate_contact(par, kin, model.dt, spring, rolling);
    sliding += law.sliding;
    EXPECT_EQ(f.fx, law.f_n * nx - law.f_t * tx) << "pair " << i << "-" << j;
    EXPECT_EQ(f.fy, law.f_n * ny - law.f_t * ty);
    EXPECT_EQ(f.ti, ri * law.f_t);
    EXPECT_EQ(f.tj, rj * law.f_t);
    EXPECT_EQ(s.pairs[k].spring_t, spring);
  }
  EXPECT_GT(touching, 100);
  EXPECT_GT(sliding, 10);
  EXPECT_GT(separated, 100);
  // The pass's count and largest overlap ratio (the guard's input), exact:
  // the vector pass divides every lane, the scalar pass only where a ratio
  // may be a new maximum, with a margin that keeps the maximum's bits.
  EXPECT_EQ(sc.pair_touching, touching);
  ASSERT_EQ(sc.pair_chunks, 1);
  EXPECT_GT(worst, 0.0);
  EXPECT_EQ(sc.chunk_overlap[0], worst);
}

TEST(Contacts, PairSlotsEqualTheContactLaw) { check_slots_against_law(true, PairPass::kRule); }
TEST(Contacts, PairSlotsEqualTheContactLawLiteralRule) { check_slots_against_law(false, PairPass::kRule); }
TEST(Contacts, PairSlotsEqualTheContactLawScalarPass) {
  check_slots_against_law(true, PairPass::kScalar);
  check_slots_against_law(false, PairPass::kScalar);
}

// The vectorized pass on every instruction set it is compiled for and this
// CPU has (Highway's dispatch forced to each in turn), bit for bit.
TEST(Contacts, PairSlotsEqualTheContactLawVectorPassOnEveryTarget) {
  const std::vector<std::string> targets = pair_kernel_targets();
  ASSERT_FALSE(targets.empty());
  for (const std::string& t : targets) {
    SCOPED_TRACE(t);
    ASSERT_TRUE(force_pair_kernel_target(t));
    EXPECT_EQ(std::string(pair_kernel_target()), t);
    check_slots_against_law(true, PairPass::kVector);
    check_slots_against_law(false, PairPass::kVector);
  }
  ASSERT_TRUE(force_pair_kernel_target(""));
  EXPECT_EQ(std::string(pair_kernel_target()), targets.front());
  EXPECT_FALSE(force_pair_kernel_target("no such target"));
}

// pair_kernel over the first n slots, for every n up to three vectors and
// on every target, gives each slot the bits the pass over all slots gave
// it: a tail that fills no whole vector (padded with a disc paired with
// itself) runs the same law, and the padding writes nothing.
TEST(Contacts, PairKernelTailsEqualWholeVectors) {
  Model model = quiet_model();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s0 = empty_state();
  for (int k = 0; k < 64; ++k)
    s0.add_particle(model, (k % 8) * 1.9 * kR + 0.2 * kR * u(rng), (k / 8) * 1.9 * kR + 0.2 * kR * u(rng),
                    kR * (1.0 + 0.05 * u(rng)), 0.3 * u(rng), 0.3 * u(rng), 50.0 * u(rng));
  for (const std::string& t : pair_kernel_targets()) {
    SCOPED_TRACE(t);
    ASSERT_TRUE(force_pair_kernel_target(t));
    State s = s0;
    Scratch sc;
    stage_neighbours(model, s, sc);
    for (PairContact& c : s.pairs) c.spring_t = 1e-3 * u(rng), c.rolling_m = 1.0;
    pack_disc_rows(s, sc.disc_rows);
    const int64_t n_all = int64_t(sc.slot_pairs.size());
    ASSERT_GT(n_all, 24);
    const std::vector<PairContact> before = s.pairs;
    auto run = [&](int64_t n, std::vector<Scratch::PairForce>& out, std::vector<double>& fn) {
      s.pairs = before;
      out.assign(n_all, Scratch::PairForce{7.0, 7.0, 7.0, 7.0});  // 7: not written
      fn.assign(n_all, 7.0);
      PairKernelArgs a;
      a.om = s.omega.data();
      a.rad = s.radius.data();
      a.rows = sc.disc_rows.data();
      a.pi = sc.slot_i.data(); a.pj = sc.slot_j.data(); a.act = sc.slot_pairs.data();
      a.hist = s.pairs.data();
      a.par = contact_params(model.material, model.material.friction_particle);
      a.dt = model.dt;
      a.fn_floor = normal_force_floor(a.par);
      a.n = n;
      a.out = out.data();
      a.fn = fn.data();
      a.worst = 0.0;
      a.touching = 0;
      pair_kernel(a);
      return a;
    };
    std::vector<Scratch::PairForce> all_out, out;
    std::vector<double> all_fn, fn;
    const PairKernelArgs all = run(n_all, all_out, all_fn);
    const std::vector<PairContact> all_hist = s.pairs;
    EXPECT_GT(all.touching, 8);
    for (int64_t n = 0; n <= 24; ++n) {
      SCOPED_TRACE(n);
      const PairKernelArgs a = run(n, out, fn);
      int64_t touching = 0;
      double worst = 0.0;
      for (int64_t q = 0; q < n_all; ++q) {
        const int k = sc.slot_pairs[q];
        if (q < n) {
          EXPECT_EQ(out[q].fx, all_out[q].fx); EXPECT_EQ(out[q].fy, all_out[q].fy);
          EXPECT_EQ(out[q].ti, all_out[q].ti); EXPECT_EQ(out[q].tj, all_out[q].tj);
          EXPECT_EQ(fn[q], all_fn[q]);
          EXPECT_EQ(s.pairs[k].spring_t, all_hist[k].spring_t);
          EXPECT_EQ(s.pairs[k].rolling_m, all_hist[k].rolling_m);
          if (all_fn[q] > -INFINITY) {
            ++touching;
            const int i = s.pairs[k].i, j = s.pairs[k].j;
            const double dx = s.x[i] - s.x[j], dy = s.y[i] - s.y[j];
            const double overlap = (s.radius[i] + s.radius[j]) - std::sqrt(dx * dx + dy * dy);
            worst = std::max(worst, overlap / std::min(s.radius[i], s.radius[j]));
          }
        } else {
          EXPECT_EQ(out[q].fx, 7.0);
          EXPECT_EQ(fn[q], 7.0);
          EXPECT_EQ(s.pairs[k].spring_t, before[k].spring_t);
          EXPECT_EQ(s.pairs[k].rolling_m, before[k].rolling_m);
        }
      }
      EXPECT_EQ(a.touching, touching);
      EXPECT_EQ(a.worst, worst);
    }
  }
  ASSERT_TRUE(force_pair_kernel_target(""));
}

// The vector pass keeps a sleeper's packed row while the awake list stands
// and packs only the awake discs then: on a small pile whose discs fall
// asleep and wake (short rest time, weak wake force), after every step
// each disc's row is its position and velocity at the step's start, and
// the state has the bits of packing every row every step.
TEST(Contacts, KeptRowsEqualPackingEveryRow) {
  const PreparedScene p = prepare_scene(load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
      {"pile.count=60", "pile.settle_time=0.05", "sleep.time=0.001", "sleep.wake_force=0.05"}));
  constexpr int kSteps = 5000;
  auto run = [&](double pack_awake_below, int64_t* full_packs, int* changes) {
    State s = p.state;
    Scratch sc;
    sc.tuning.pair_pass = PairPass::kVector;
    sc.tuning.pack_awake_below = pack_awake_below;
    std::vector<int32_t> awake_before;
    int wrong = 0;
    for (int k = 0; k < kSteps; ++k) {
      const State start = s;
      step(p.model, s, sc, p.trajectory.pose_at(s.time + p.model.dt));
      *changes += k > 0 && sc.awake != awake_before;
      awake_before = sc.awake;
      EXPECT_EQ(sc.disc_rows.size(), size_t(s.size()));
      for (int i = 0; i < s.size() && i < int(sc.disc_rows.size()); ++i) {
        const DiscRow& r = sc.disc_rows[i];
        wrong += !(r.v[0] == start.x[i] && r.v[1] == start.y[i] && r.v[2] == start.vx[i] && r.v[3] == start.vy[i]);
      }
    }
    EXPECT_EQ(wrong, 0);
    *full_packs = sc.rows_full_packs;
    return s.hash();
  };
  int64_t full_kept = 0, full_every = 0;
  int changes = 0, changes_every = 0;
  const uint64_t h_kept = run(2.0, &full_kept, &changes);
  const uint64_t h_every = run(0.0, &full_every, &changes_every);
  EXPECT_EQ(h_kept, h_every);
  EXPECT_GT(changes, 20);                 // discs fell asleep and woke
  EXPECT_LE(full_kept, 1 + changes);      // a full packing only where the list changed
  EXPECT_LT(full_kept, kSteps / 10);      // the others kept the sleepers' rows
  EXPECT_EQ(full_every, kSteps);
}

// The rule runs the scalar pass below Tuning::scalar_pass_below slots and
// the vector pass from there (where it pays), switching as the slot count
// crosses the threshold, and the run has the bits of either pass alone: a
// small pile whose discs fall asleep and wake (so the slot count changes),
// the threshold at the median slot count of the run.
TEST(Contacts, RuleSwitchesPassesByTheSlotCountAndKeepsTheBits) {
  const PreparedScene p = prepare_scene(load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
      {"pile.count=60", "pile.settle_time=0.05", "sleep.time=0.001", "sleep.wake_force=0.05"}));
  constexpr int kSteps = 4000;
  auto run = [&](PairPass pass, int64_t below, std::vector<int64_t>* slots, int* vector_steps) {
    State s = p.state;
    Scratch sc;
    sc.tuning.pair_pass = pass;
    sc.tuning.scalar_pass_below = below;
    *vector_steps = 0;
    for (int k = 0; k < kSteps; ++k) {
      step(p.model, s, sc, p.trajectory.pose_at(s.time + p.model.dt));
      const bool by_vector = sc.rows_step == s.step - 1;  // the vector pass packs the rows
      *vector_steps += by_vector;
      if (pass == PairPass::kRule)
        EXPECT_EQ(by_vector, int64_t(sc.slot_pairs.size()) >= below && pair_kernel_pays()) << k;
      if (slots) slots->push_back(int64_t(sc.slot_pairs.size()));
    }
    return s.hash();
  };
  std::vector<int64_t> slots;
  int by_vector = 0, by_scalar = 0, by_rule = 0;
  const uint64_t h_vector = run(PairPass::kVector, 0, &slots, &by_vector);
  const uint64_t h_scalar = run(PairPass::kScalar, 0, nullptr, &by_scalar);
  std::vector<int64_t> sorted = slots;
  std::sort(sorted.begin(), sorted.end());
  const int64_t median = sorted[sorted.size() / 2];
  ASSERT_LT(sorted.front(), median);  // the slot count changed over the run
  const uint64_t h_rule = run(PairPass::kRule, median, nullptr, &by_rule);
  EXPECT_EQ(h_rule, h_vector);
  EXPECT_EQ(h_scalar, h_vector);
  EXPECT_EQ(by_vector, kSteps);
  EXPECT_EQ(by_scalar, 0);
  if (pair_kernel_pays()) {
    EXPECT_GT(by_rule, kSteps / 10);
    EXPECT_LT(by_rule, kSteps - kSteps / 10);
  }
}

// A state with no discs (a checkpoint may hold none) steps on every
// target: nothing is packed or read, and time advances by dt.
TEST(Contacts, NoDiscsStepOnEveryTarget) {
  const Model m = quiet_model();
  for (const std::string& t : pair_kernel_targets()) {
    SCOPED_TRACE(t);
    ASSERT_TRUE(force_pair_kernel_target(t));
    State s = empty_state();
    Scratch sc;
    sc.tuning.pair_pass = PairPass::kVector;
    for (int k = 0; k < 3; ++k) step(m, s, sc, s.bucket);
    EXPECT_EQ(s.size(), 0);
    EXPECT_EQ(s.step, 3);
    EXPECT_NEAR(s.time, 3 * m.dt, 1e-18);
    EXPECT_TRUE(sc.disc_rows.empty());
  }
  ASSERT_TRUE(force_pair_kernel_target(""));
}

// Wall contact point is the foot of the perpendicular on an inclined
// segment, normal from the wall towards the disc (1e-15).
TEST(Contacts, WallContactAtFootOfPerpendicular) {
  Model model = quiet_model();
  const double a = 0.3;
  const Vec2 dir(std::cos(a), std::sin(a)), nrm(-std::sin(a), std::cos(a));
  model.walls = {Polyline{{Vec2(0, 0), Vec2(dir * 0.2)}}};
  State s = empty_state();
  const Vec2 foot = dir * 0.07, c = foot + nrm * (kR - 1e-4);
  s.add_particle(model, c.x(), c.y(), kR);
  Scratch sc;
  find_contacts(model, s, sc);
  ASSERT_EQ(sc.touch_walls.size(), 1u);
  const Touch& ac = sc.touch_walls[0];
  EXPECT_NEAR(ac.px, foot.x(), 1e-15);
  EXPECT_NEAR(ac.py, foot.y(), 1e-15);
  EXPECT_NEAR(ac.nx, nrm.x(), 1e-12);
  EXPECT_NEAR(ac.ny, nrm.y(), 1e-12);
  EXPECT_NEAR(ac.overlap, 1e-4, 1e-15);
}

// History lifecycle: a sheared contact keeps its tangential spring from step
// to step (spring = sum v_t dt while sticking, 1e-9 relative), and loses it
// (exactly zero) once the discs separate.
TEST(Contacts, HistoryCarriedWhileTouchingClearedOnSeparation) {
  Model model = quiet_model();
  model.dt = 1e-6;
  State s = empty_state();
  // Disc 1 sits above disc 0, overlapping by 1e-5 m, sliding sideways
  // slowly relative to it (they stay stuck: f_t << mu f_n).
  s.add_particle(model, 0.0, 0.0, kR);
  s.add_particle(model, 0.0, 2 * kR - 1e-5, kR, 1e-4, 0.0);
  Scratch sc;
  const StepReport r = step(model, s, sc, s.bucket);
  EXPECT_EQ(r.contacts, 1);
  ASSERT_EQ(s.pairs.size(), 1u);
  EXPECT_EQ(s.pairs[0].i, 0);
  EXPECT_EQ(s.pairs[0].j, 1);
  // i = 0, j = 1: n = (0, -1), t = (1, 0); v_t = (v_0 - v_1).t = -1e-4 m/s.
  EXPECT_NEAR(s.pairs[0].spring_t, -1e-4 * model.dt, 1e-9 * 1e-10);
  for (int n = 0; n < 9; ++n) step(model, s, sc, s.bucket);
  ASSERT_EQ(s.pairs.size(), 1u);
  EXPECT_LT(s.pairs[0].spring_t, -5e-10);  // accumulated, not reset
  // Pull them apart.
  s.vy[1] = 1.0;
  s.vy[0] = -1.0;
  for (int n = 0; n < 100; ++n) step(model, s, sc, s.bucket);
  for (const PairContact& c : s.pairs) {
    EXPECT_EQ(c.spring_t, 0.0);
    EXPECT_EQ(c.rolling_m, 0.0);
  }
  EXPECT_EQ(step(model, s, sc, s.bucket).contacts, 0);
}

// Wall histories are keyed by (particle, segment), static segments first
// and then the bucket: a disc on a static floor under the bucket plate
// touching both gets one history of each, the bucket one numbered after
// every static segment.
TEST(Contacts, WallHistoryKeysStaticThenBucket) {
  Model model = quiet_model();
  model.has_bucket = true;
  model.walls = {Polyline{{Vec2(-1, 0), Vec2(1, 0)}}, Polyline{{Vec2(2, -1), Vec2(2, 1)}}};
  model.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  State s;
  // Bucket upside down (angle pi): its bottom plate runs from the tip
  // (-0.05, y_b) to the heel (0.05, y_b), y_b = 2 r - 2e-5, and the disc is
  // squeezed 1e-5 m into both floor and plate.
  s.bucket = s.bucket_prev = BucketPose{-0.05, 2 * kR - 2e-5, M_PI};
  s.add_particle(model, 0.0, kR - 1e-5, kR);
  Scratch sc;
  const StepReport r = step(model, s, sc, s.bucket);
  EXPECT_EQ(r.contacts, 2);
  EXPECT_EQ(r.bucket_contacts, 1);
  ASSERT_EQ(s.bucket_contacts.size(), 1u);
  EXPECT_EQ(s.bucket_contacts[0].segment, model.static_segments() + 0);
  ASSERT_EQ(sc.touch_walls.size(), 1u);
  EXPECT_EQ(s.wall_pairs[sc.touch_walls[0].k].segment, 0);
  // Squeezed symmetrically: the two normal forces cancel (1e-9 of k delta).
  EXPECT_NEAR(r.fy, model.material.k_n * 1e-5, 1e-9 * model.material.k_n * 1e-5);
}

// Static segments are numbered wall after wall (Model::static_segment); a
// disc pressed 1e-5 m into the second segment of the second wall touches
// that segment, with its contact point at the foot of the perpendicular
// (1e-15) and overlap 1e-5 m (1e-12).
TEST(Contacts, StaticSegmentsNumberedWallAfterWall) {
  Model model = quiet_model();
  model.walls = {Polyline{{Vec2(-1, 0), Vec2(1, 0)}},
                 Polyline{{Vec2(0.5, 0.5), Vec2(0.5, 0.6), Vec2(0.7, 0.6)}}};
  ASSERT_EQ(model.static_segments(), 3);
  EXPECT_EQ(model.static_segment(0), std::make_pair(0, 0));
  EXPECT_EQ(model.static_segment(1), std::make_pair(1, 0));
  EXPECT_EQ(model.static_segment(2), std::make_pair(1, 1));
  EXPECT_EQ(model.static_segment(3), std::make_pair(-1, -1));
  EXPECT_EQ(model.static_segment(-1), std::make_pair(-1, -1));
  State s = empty_state();
  s.add_particle(model, 0.62, 0.6 + kR - 1e-5, kR);
  Scratch sc;
  find_contacts(model, s, sc);
  ASSERT_EQ(sc.touch_walls.size(), 1u);
  const Touch& t = sc.touch_walls[0];
  EXPECT_EQ(s.wall_pairs[t.k].segment, 2);
  EXPECT_NEAR(t.px, 0.62, 1e-15);
  EXPECT_NEAR(t.py, 0.6, 1e-15);
  EXPECT_NEAR(t.overlap, 1e-5, 1e-12);
}

// The wall and bucket contacts that the stage finds from its candidates
// (the neighbour lists' wall pairs; the bucket's gathered, reused and
// pruned candidates) are every touching (disc, segment) of an exhaustive
// search over every awake disc and static segment and over every disc and
// bucket segment, in the same order, at every step of the paper's scoop
// (fast profile, t = 0 to 2.5 s: penetration and lift, discs falling
// asleep and waking), and with the Verlet rule replaced by a fixed
// rebuild interval (no pruning then).
TEST(Contacts, WallAndBucketContactsAreTheExhaustiveSearchs) {
  using Found = std::vector<std::pair<int, int>>;  // (disc, segment)
  const auto touching = [](const std::vector<Vec2>& pts, int k, const State& s, int i) {
    Vec2 p;
    const Vec2 c(s.x[i], s.y[i]);
    if (!owned_contact_point(pts, k, c, &p)) return false;
    const double d2 = (c - p).squaredNorm(), r = s.radius[i];
    return d2 < r * r && d2 > 0.0;
  };
  for (const char* every : {"neighbour.rebuild_every=0", "neighbour.rebuild_every=50"}) {
    SCOPED_TRACE(every);
    const PreparedScene p = prepare_scene(load_scene_file(
        std::string(LOADER_DEM_SOURCE_DIR) + "/config/fast.yaml", {"pile.seed=1", "output.particle_rate=0", every}));
    const Model& model = p.model;
    State s = p.state;
    Scratch sc;
    int64_t bucket_touches = 0, wall_touches = 0, woken = 0, slept = 0;
    while (s.time < 2.5) {
      StepReport rep;
      stage_bucket(model, s, sc, p.trajectory.pose_at(s.time + model.dt));
      stage_neighbours(model, s, sc);
      stage_contacts(model, s, sc);
      Found walls, want_walls, bucket, want_bucket;
      for (const Touch& t : sc.touch_walls) walls.emplace_back(s.wall_pairs[t.k].i, s.wall_pairs[t.k].segment);
      std::sort(walls.begin(), walls.end());
      for (const WallContact& c : s.bucket_contacts) bucket.emplace_back(c.i, c.segment);
      const int n_static = model.static_segments();
      for (int i = 0; i < s.size(); ++i) {
        for (int g = 0; g < n_static && !s.asleep[i]; ++g) {
          const std::pair<int, int> ws = model.static_segment(g);
          if (touching(model.walls[ws.first].points, ws.second, s, i)) want_walls.emplace_back(i, g);
        }
        for (int k = 0; k + 1 < int(sc.bucket.outline.size()); ++k)
          if (touching(sc.bucket.outline, k, s, i)) want_bucket.emplace_back(i, n_static + k);
      }
      ASSERT_EQ(walls, want_walls) << "t = " << s.time;
      ASSERT_EQ(bucket, want_bucket) << "t = " << s.time;
      bucket_touches += int64_t(bucket.size());
      wall_touches += int64_t(walls.size());
      stage_forces(model, s, sc, rep);
      stage_integrate(model, s, sc);
      const std::vector<uint8_t> asleep = s.asleep;
      stage_sleep(model, s, sc);
      for (int i = 0; i < s.size(); ++i) {
        woken += asleep[i] && !s.asleep[i];
        slept += !asleep[i] && s.asleep[i];
      }
      s.time += model.dt;
      ++s.step;
      sc.last_step = s.step;
    }
    EXPECT_GT(bucket_touches, 10000);  // the bucket did dig
    EXPECT_GT(wall_touches, 10000);
    EXPECT_GT(woken, 0);
    EXPECT_GT(slept, 0);
  }
}

// Pair friction at rest (mu_p = 0.93, Table 1): disc A stands on disc B,
// B on the floor, both unable to turn (inv_inertia = 0), gravity tilted by
// theta from -y so that the pair contact (normal straight up) is an incline
// of angle theta; the floor's friction is set far above any load (5).
// Below atan(mu_p) = 42.9 deg, where even the release's overshoot (1.69 x
// the static load, the underdamped tangential spring) stays under the cap,
// A sticks: from 0.05 s on nothing moves (1e-12 m) and the pair's
// tangential spring holds A's weight along the contact's tangent t,
// k_s |s| = m_A |g . t| (1e-9 of m g: the transient is gone, e^-300), which
// is m_A g sin(theta) but for the tilt of the contact by the springs' own
// deflection (offset / d, ~1e-6 rad: 1e-5 relative); the floor's spring
// holds both weights, (m_A + m_B) g sin(theta) (1e-6). Above atan(mu_p) A
// slides off B: 1 mm in 0.1 s (g (sin - mu_p cos) alone gives 3 mm).
struct Stacked {
  double moved;        // A and B from 0.05 s to the end [m]
  double offset;       // A's centre past B's, across the contact [m]
  double pair_spring;  // the pair's tangential spring [m]
  double floor_spring; // B's floor contact's [m]
  Vec2 tangent;        // the pair contact's t = perp(n), n from B to A [-]
};

Stacked stacked_pair(double theta, double t_end) {
  Model model = quiet_model();
  model.gravity = 9.81 * Vec2(std::sin(theta), -std::cos(theta));
  model.material.friction_wall = 5.0;
  model.walls = {Polyline{{Vec2(-1.0, 0.0), Vec2(1.0, 0.0)}}};
  const double m = model.mass(kR), g = 9.81, k = model.material.k_n;
  State s = empty_state();
  const double yb = kR - 2 * m * g * std::cos(theta) / k;
  s.add_particle(model, 0.0, yb, kR);
  s.add_particle(model, 0.0, yb + 2 * kR - m * g * std::cos(theta) / k, kR);
  s.inv_inertia[0] = s.inv_inertia[1] = 0.0;
  Scratch sc;
  std::vector<double> at;
  const int n = int(std::llround(t_end / model.dt));
  for (int k2 = 1; k2 <= n; ++k2) {
    step(model, s, sc, s.bucket);
    if (k2 == 5000) at = {s.x[0], s.y[0], s.x[1], s.y[1]};
  }
  Stacked out{};
  out.moved = std::max(std::hypot(s.x[0] - at[0], s.y[0] - at[1]), std::hypot(s.x[1] - at[2], s.y[1] - at[3]));
  out.offset = s.x[1] - s.x[0];
  const Vec2 nrm = Vec2(s.x[1] - s.x[0], s.y[1] - s.y[0]).normalized();
  out.tangent = Vec2(-nrm.y(), nrm.x());
  for (const PairContact& c : s.pairs)
    if (c.i == 0 && c.j == 1) out.pair_spring = c.spring_t;
  for (const WallContact& c : s.wall_pairs)
    if (c.i == 0) out.floor_spring = c.spring_t;
  return out;
}

TEST(Contacts, PairFrictionHoldsADiscBelowAtanMuAndNotAbove) {
  const Model model = quiet_model();
  const double mu = model.material.friction_particle, m = model.mass(kR), g = 9.81, k_s = model.material.k_s;
  const double deg = M_PI / 180.0, theta = 25 * deg;
  const double zeta = model.material.eta_s / (2 * std::sqrt(k_s * m));
  ASSERT_LT((1 + std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta))) * std::tan(theta), mu);
  const Stacked st = stacked_pair(theta, 0.2);
  EXPECT_LT(st.moved, 1e-12);
  const Vec2 gravity = g * Vec2(std::sin(theta), -std::cos(theta));
  EXPECT_NEAR(k_s * std::abs(st.pair_spring), m * std::abs(gravity.dot(st.tangent)), 1e-9 * m * g);
  EXPECT_NEAR(k_s * std::abs(st.pair_spring), m * g * std::sin(theta), 1e-5 * m * g * std::sin(theta));
  EXPECT_NEAR(k_s * std::abs(st.floor_spring), 2 * m * g * std::sin(theta), 1e-6 * m * g);
  std::printf("closed form: pair friction at 25 deg against m g sin(theta): measured %.6g, formula %.6g, relative error %.2g\n",
              k_s * std::abs(st.pair_spring), m * g * std::sin(theta),
              k_s * std::abs(st.pair_spring) / (m * g * std::sin(theta)) - 1.0);
  const double above = std::atan(mu) + 5 * deg;
  const Stacked sl = stacked_pair(above, 0.1);
  EXPECT_GT(sl.offset, 1e-3);
}

// The pair's rolling spring and dashpot (Ai et al. 2011, model C) use the
// pair's R = r_A r_B / (r_A + r_B) and m* = m_A m_B / (m_A + m_B): k_r =
// 2.25 k_n mu_r^2 R^2, c_r = zeta 2 sqrt(I_r k_r), I_r = (1 + f) m* R^2.
// Disc B (r_B = 6 mm) on top of disc A (r_A = 9 mm), A on the floor and
// unable to turn, its floor contact sticking; B spun to half the slider's
// limit mu_r R m_B g rolls on A without slip. With psi the tilt of the
// line of centres, B's spin is -(r_A + r_B) psi' / r_B, so the pair's
// rolled angle is theta = -(r_A + r_B) psi / r_B, and B's kinetic energy
// (1 + f) m_B r_B^2 theta'^2 / 2, its height's m_B g (r_A + r_B) cos(psi)
// and the spring's k_r theta^2 / 2 give
//   (1 + f) m_B r_B^2 theta'' + c_r theta' + (k_r - m_B g r_B^2 / (r_A + r_B)) theta = 0
// (the inverted pendulum takes 0.9 % off k_r for spheres, 1.4 % for
// discs): omega^2 = k_eff /
// I_eff, zeta_eff = c_r / (2 sqrt(I_eff k_eff)), I_eff = (1 + f) m_B r_B^2
// is not I_r, so rolling_damping_ratio is not the fraction of critical
// damping of this motion (zeta_eff = 0.53 zeta for spheres). The log
// decrement 2 pi zeta_eff / sqrt(1 - zeta_eff^2) and the period 2 pi /
// (omega sqrt(1 - zeta_eff^2)), both mass models, zeta = 0.3, mu_r = 0.02,
// dt = 1e-6 s. Tolerance 1e-3: the pair's and A's floor tangential springs
// in series with the rolling spring (eps = k_r / ((1 + f) k_s r_B^2) =
// 2.3e-4 each, as the disc on the floor in test_contact_law) and the
// scheme's O(zeta omega dt); R = r_B would change k_r 2.8 times, m* = m_B
// the decrement by 14 % (spheres) or 20 % (discs).
TEST(Contacts, PairRollingSpringUsesThePairsRadiusAndReducedMass) {
  constexpr double r_a = 0.009, r_b = 0.006, g = 9.81, mu_r = 0.02, zeta = 0.3;
  for (const MassModel mm : {MassModel::kSphere, MassModel::kDisc}) {
    SCOPED_TRACE(mm == MassModel::kSphere ? "sphere" : "disc");
    Model model = test_fixtures::floor_model();
    model.dt = 1e-6;
    model.material.mass_model = mm;
    model.material.air_drag = 0.0;
    model.material.rolling_friction = mu_r;
    model.material.rolling_damping_ratio = zeta;
    const Material& mat = model.material;
    const double m_a = model.mass(r_a), m_b = model.mass(r_b), f = model.inertia_factor();
    const double big_r = r_a * r_b / (r_a + r_b), m_star = m_a * m_b / (m_a + m_b);
    const double k_r = 2.25 * mat.k_n * mu_r * mu_r * big_r * big_r, i_r = (1 + f) * m_star * big_r * big_r;
    const double c_r = zeta * 2 * std::sqrt(i_r * k_r);
    const double i_eff = (1 + f) * m_b * r_b * r_b, k_eff = k_r - m_b * g * r_b * r_b / (r_a + r_b);
    const double omega = std::sqrt(k_eff / i_eff), zeta_eff = c_r / (2 * std::sqrt(i_eff * k_eff));
    const double decrement = 2 * M_PI * zeta_eff / std::sqrt(1 - zeta_eff * zeta_eff);
    const double period = 2 * M_PI / (omega * std::sqrt(1 - zeta_eff * zeta_eff));
    const double m_lim = mu_r * big_r * m_b * g, omega0 = 0.5 * m_lim * omega / k_r;
    State s = empty_state();
    const double y_a = r_a - (m_a + m_b) * g / mat.k_n;
    s.add_particle(model, 0.0, y_a, r_a);
    s.inv_inertia[0] = 0.0;
    s.add_particle(model, 0.0, y_a + r_a + r_b - m_b * g / mat.k_n, r_b, -omega0 * r_b, 0.0, omega0);
    Scratch sc;
    std::vector<double> t, couple;
    const int n = int(std::llround(2.6 * period / model.dt));
    for (int k = 0; k < n; ++k) {
      step(model, s, sc, s.bucket);
      const auto p =
          std::find_if(s.pairs.begin(), s.pairs.end(), [](const PairContact& c) { return c.i == 0 && c.j == 1; });
      ASSERT_NE(p, s.pairs.end());
      t.push_back(s.time);
      couple.push_back(p->rolling_m);
    }
    const test_fixtures::Oscillation o = test_fixtures::oscillation(t, couple);
    ASSERT_GE(o.peak.size(), 3u);
    ASSERT_GE(o.up_cross.size(), 2u);
    EXPECT_LT(std::abs(o.peak[0]), 0.6 * m_lim);  // elastic: below the slider's limit
    const double d = std::log(o.peak[0] / o.peak[2]), p = o.up_cross[1] - o.up_cross[0];
    std::printf("closed form: pair rolling log decrement, f = %g: measured %.6g, formula %.6g, relative error %.2g\n",
                f, d, decrement, d / decrement - 1);
    std::printf("closed form: pair rolling period, f = %g: measured %.6g, formula %.6g, relative error %.2g\n", f, p,
                period, p / period - 1);
    EXPECT_NEAR(d, decrement, 1e-3 * decrement);
    EXPECT_NEAR(p, period, 1e-3 * period);
  }
}

}  // namespace
}  // namespace loader_dem
