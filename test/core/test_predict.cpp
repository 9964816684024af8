// Batch prediction (include/loader_dem/predict.h): a batch on two threads
// equals each candidate run alone from the same start, bit for bit, with
// and without shared prefixes, which step once what plans share; a bad
// candidate is refused by its index while the others run; a batch over the
// budget is refused before anything runs; the start is never touched.
// With a share tolerance, plans that agree within it share their steps,
// each candidate moving within the tolerance of its own plan.
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "loader_dem/predict.h"
#include "loader_dem/scene_file.h"

namespace loader_dem {
namespace {

Session small_session() {
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                                      {"pile.count=60", "pile.settle_time=0.1"});
  return Session(prepare_scene(scene), SessionConfig{2e-3, 10.0}, scene.guard);
}

// Candidate k pushes the tip 1 + k cm past the toe in 0.15 s, then lifts.
Candidate push(const Session& s, int k) {
  const BucketPose p = s.state().bucket;
  Candidate c;
  c.id = "c" + std::to_string(k);
  const double x = s.toe_x() + 0.01 * (1 + k);
  c.command.waypoints = {{0.0, p}, {0.15, {x, p.y, 0.0}}, {0.2, {x, p.y + 0.01 * k, 0.0}}};
  return c;
}

// What one candidate gives when it is run alone with the Session API.
struct Alone {
  std::vector<Sample> samples;
  uint64_t hash = 0;
  ScoopMetrics metrics;
};
Alone run_alone(const Session& start, const Candidate& c, const PredictOptions& o) {
  Session s = start;
  EXPECT_EQ(s.command(c.command, o.limits), "");
  s.reset_metrics();
  Alone a;
  s.advance(s.plan().end_time() + o.extra_time, 0.0, &a.samples);
  a.hash = s.state().hash();
  a.metrics = s.metrics();
  return a;
}

void expect_same(const CandidateResult& r, const Alone& a) {
  ASSERT_EQ(r.samples.size(), a.samples.size()) << r.id;
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    const Sample &x = r.samples[k], &y = a.samples[k];
    EXPECT_EQ(x.time, y.time);
    EXPECT_EQ(x.step, y.step);
    EXPECT_EQ(x.fx, y.fx);
    EXPECT_EQ(x.fy, y.fy);
    EXPECT_EQ(x.torque, y.torque);
    EXPECT_EQ(x.ffx, y.ffx);
    EXPECT_EQ(x.pose.x, y.pose.x);
    EXPECT_EQ(x.contacts, y.contacts);
  }
  EXPECT_EQ(r.final_hash, a.hash) << r.id;
  EXPECT_EQ(r.metrics.work, a.metrics.work);
  EXPECT_EQ(r.metrics.payload, a.metrics.payload);
  EXPECT_EQ(r.metrics.peak_resistive_force, a.metrics.peak_resistive_force);
  EXPECT_EQ(r.metrics.spilled_mass, a.metrics.spilled_mass);
}

TEST(Predict, BatchOnTwoThreadsEqualsEachCandidateAlone) {
  const Session start = small_session();
  const uint64_t h0 = start.state().hash();
  std::vector<Candidate> cands;
  for (int k = 0; k < 4; ++k) cands.push_back(push(start, k));
  PredictOptions o;
  o.threads = 2;
  o.extra_time = 0.01;
  const BatchResult b = predict_batch(start, cands, o);
  ASSERT_EQ(b.error, "");
  EXPECT_EQ(b.threads, 2);
  ASSERT_EQ(b.candidates.size(), 4u);
  EXPECT_EQ(start.state().hash(), h0) << "the batch touched its start";
  double total = 0, cpu = 0;
  for (int k = 0; k < 4; ++k) {
    const CandidateResult& r = b.candidates[k];
    EXPECT_EQ(r.id, cands[k].id);
    EXPECT_EQ(r.error, "");
    EXPECT_TRUE(r.guard_ok);
    EXPECT_NEAR(r.sim_seconds, 0.21, 1e-9);
    EXPECT_GT(r.samples.size(), 90u);
    expect_same(r, run_alone(start, cands[k], o));
    total += r.sim_seconds;
    EXPECT_GT(r.cpu_seconds, 0.0);
    cpu += r.cpu_seconds;
  }
  EXPECT_NEAR(b.cpu_seconds, cpu, 1e-12);
  // The candidates differ (each pushes deeper), so equality is not trivial.
  EXPECT_NE(b.candidates[0].final_hash, b.candidates[3].final_hash);
  EXPECT_GT(b.candidates[3].metrics.work, b.candidates[0].metrics.work);
  EXPECT_NEAR(b.sim_seconds_total, total, 1e-12);
  EXPECT_NEAR(b.candidate_seconds_per_wall_second, total / b.wall_seconds, 1e-9 * total / b.wall_seconds);
}

// Depth i, lift j: the same push for every j of one depth (waypoints 0 and
// 1 equal bit for bit), then lifts that part at 0.15 s; depths share nothing.
Candidate grid(const Session& s, int i, int j) {
  const BucketPose p = s.state().bucket;
  Candidate c;
  c.id = "d" + std::to_string(i) + "l" + std::to_string(j);
  const double x = s.toe_x() + 0.01 * (1 + i);
  c.command.waypoints = {{0.0, p}, {0.15, {x, p.y, 0.0}}, {0.2 + 0.01 * j, {x + 0.004 * j, p.y + 0.01, 0.0}}};
  return c;
}

TEST(Predict, SharedPrefixesGiveEachCandidateItsRunAlone) {
  const Session start = small_session();
  const uint64_t h0 = start.state().hash();
  std::vector<Candidate> cands;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) cands.push_back(grid(start, i, j));
  cands.push_back(push(start, 3));  // shares nothing with the grid
  PredictOptions o;
  o.extra_time = 0.01;
  std::vector<Alone> alone;
  for (const Candidate& c : cands) alone.push_back(run_alone(start, c, o));
  for (bool share : {true, false})
    for (int threads : {1, 2}) {
      o.share_prefixes = share;
      o.threads = threads;
      const BatchResult b = predict_batch(start, cands, o);
      ASSERT_EQ(b.error, "");
      EXPECT_EQ(start.state().hash(), h0) << "the batch touched its start";
      int64_t steps = 0;
      double cpu = 0;
      for (std::size_t k = 0; k < cands.size(); ++k) {
        SCOPED_TRACE("share " + std::to_string(share) + " threads " + std::to_string(threads));
        const CandidateResult& r = b.candidates[k];
        EXPECT_EQ(r.error, "");
        EXPECT_TRUE(r.guard_ok);
        expect_same(r, alone[k]);
        EXPECT_NEAR(r.sim_seconds, cands[k].command.waypoints.back().t + 0.01, 1e-9);
        EXPECT_NEAR(double(r.steps), r.sim_seconds / start.model().dt, 0.5);
        steps += r.steps;
        cpu += r.cpu_seconds;
      }
      EXPECT_NEAR(b.cpu_seconds, cpu, 1e-9 * cpu);
      // Each depth's three lifts share its push up to a step before 0.15 s:
      // 0.15 / dt - 1 steps stepped once instead of three times.
      const int64_t prefix = int64_t(std::llround(0.15 / start.model().dt)) - 1;
      if (share) {
        EXPECT_EQ(b.steps_shared, 2 * prefix);
        EXPECT_EQ(b.steps_total, steps - 2 * 2 * prefix);
        for (std::size_t k = 0; k < 6; ++k) EXPECT_EQ(b.candidates[k].shared_steps, prefix);
        EXPECT_EQ(b.candidates[6].shared_steps, 0);
      } else {
        EXPECT_EQ(b.steps_shared, 0);
        EXPECT_EQ(b.steps_total, steps);
      }
    }
  // The grid's lifts do differ, so equality is not trivial.
  EXPECT_NE(alone[0].hash, alone[1].hash);
  EXPECT_NE(alone[0].hash, alone[3].hash);
}

// The guard's state crosses the fork too: at a dt past the stability edge
// it rolls back and retries during the shared push, and each lift still
// gets its run alone (the retries, the checkpoint and the pending steps
// are cloned with the stepper).
TEST(Predict, SharedPrefixCarriesTheGuardsRecoveries) {
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                                      {"pile.count=60", "pile.settle_time=0.1", "time.dt=4e-5",
                                       "time.allow_unsafe_dt=true", "sleep.enabled=false"});
  const Session start(prepare_scene(scene), SessionConfig{2e-3, 10.0}, scene.guard);
  std::vector<Candidate> cands;
  for (int j = 0; j < 3; ++j) cands.push_back(grid(start, 1, j));
  PredictOptions o;
  o.threads = 2;
  const BatchResult b = predict_batch(start, cands, o);
  ASSERT_EQ(b.error, "");
  EXPECT_GT(b.steps_shared, 0);
  int64_t recoveries = 0;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const CandidateResult& r = b.candidates[k];
    ASSERT_EQ(r.error, "");
    expect_same(r, run_alone(start, cands[k], o));
    recoveries += r.guard.recoveries;
  }
  EXPECT_GT(recoveries, 0) << "no rollback: the test does not test the guard's state";
  // And some of them in the shared push (before 0.15 s).
  Session push = start;
  ASSERT_EQ(push.command(cands[0].command, o.limits), "");
  push.advance(start.time() + 0.14, 0.0, nullptr);
  EXPECT_GT(push.guard_status().recoveries, 0);
}

TEST(Predict, CandidatesThatPartLateShareAllButTheEnd) {
  const Session start = small_session();
  Candidate a = push(start, 1), b = a, same = a;
  b.id = "b";
  same.id = "same";
  b.command.waypoints.push_back({0.3, {b.command.waypoints.back().pose.x, 0.05, 0.0}});
  PredictOptions o;
  o.threads = 2;
  const BatchResult r = predict_batch(start, {a, b, same}, o);
  ASSERT_EQ(r.error, "");
  const double dt = start.model().dt;
  // a and same are one plan: stepped once to the end. b parts from them
  // at a's last waypoint (0.2 s) and goes on to 0.3 s.
  const int64_t a_steps = std::llround(0.2 / dt), b_steps = std::llround(0.3 / dt);
  EXPECT_EQ(r.candidates[0].steps, a_steps);
  EXPECT_EQ(r.candidates[1].steps, b_steps);
  EXPECT_EQ(r.candidates[1].shared_steps, a_steps - 1);
  EXPECT_EQ(r.candidates[0].shared_steps, a_steps);
  EXPECT_EQ(r.steps_total, b_steps + 1);
  EXPECT_EQ(r.candidates[0].final_hash, r.candidates[2].final_hash);
  expect_same(r.candidates[0], run_alone(start, a, o));
  expect_same(r.candidates[1], run_alone(start, b, o));
  expect_same(r.candidates[2], run_alone(start, same, o));
}

// Depth i, lift j of a scoop whose depths follow one line at one speed:
// the tip reaches the toe at 0.1 s, goes in at 0.2 m/s to 1 + i cm past it
// (at 0.15, 0.2, 0.25 s), then lifts 1 cm in 0.05 + 0.01 j s. Depth i's
// line is raised by i * dy [m] from the toe on, so the depths' poses differ
// by the interpolation's rounding and i * dy.
Candidate line(const Session& s, int i, int j, double dy) {
  const BucketPose p = s.state().bucket;
  const double y = p.y + dy * i, t = 0.15 + 0.05 * i, x = s.toe_x() + 0.01 * (1 + i);
  Candidate c;
  c.id = "d" + std::to_string(i) + "l" + std::to_string(j);
  c.command.waypoints = {{0.0, p},
                         {0.1, {s.toe_x(), y, p.angle}},
                         {t, {x, y, p.angle}},
                         {t + 0.05 + 0.01 * j, {x + 0.004 * j, y + 0.01, p.angle}}};
  return c;
}

std::vector<Candidate> line_grid(const Session& s, double dy) {
  std::vector<Candidate> out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 2; ++j) out.push_back(line(s, i, j, dy));
  return out;
}

// Tolerance 0 is the bitwise rule: the depths share the approach (their
// first two waypoints are equal), the lifts of one depth their penetration
// too (three), and every result is its run alone.
TEST(Predict, ShareToleranceZeroSharesOnlyEqualWaypoints) {
  const Session start = small_session();
  const std::vector<Candidate> cands = line_grid(start, 0.0);
  const auto n = [&](double t) { return std::llround(t / start.model().dt) - 1; };
  PredictOptions o;
  EXPECT_EQ(o.share_tolerance, 0.0);
  o.threads = 2;
  const BatchResult b = predict_batch(start, cands, o);
  ASSERT_EQ(b.error, "");
  int64_t alone = 0, shared = 0;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const CandidateResult& r = b.candidates[k];
    ASSERT_EQ(r.error, "");
    expect_same(r, run_alone(start, cands[k], o));
    // Depth i's penetration ends at 0.15 + 0.05 i s: shared to a step before.
    const int64_t own = n(0.15 + 0.05 * double(k / 2));
    EXPECT_EQ(r.shared_steps, own) << r.id;
    alone += r.steps;
    shared += own;
  }
  // The approach once for all six, each depth's penetration once for two.
  const int64_t once = n(0.1) + (n(0.15) - n(0.1)) + (n(0.2) - n(0.1)) + (n(0.25) - n(0.1));
  EXPECT_EQ(b.steps_shared, once);
  EXPECT_EQ(b.steps_total, alone - shared + once);
}

// With a tolerance the depths share too: all six step the shallowest
// penetration, the four deeper ones the next, the two deepest the last,
// each span to a step before the time its members part.
TEST(Predict, ShareToleranceSharesTheDepthsOfOneLine) {
  const Session start = small_session();
  // Depth 2 is 0.8 tol above depth 0; a child's bucket goes from its
  // leader's pose to its own in one step (under max_bucket_speed * dt).
  const double tol = 1e-5, dy = 0.4 * tol;
  const std::vector<Candidate> cands = line_grid(start, dy);
  PredictOptions o;
  o.threads = 2;
  o.share_tolerance = tol;
  const double dt = start.model().dt;
  o.sample_period = dt;  // a sample per step: every pose the batch gave
  const BatchResult b = predict_batch(start, cands, o);
  ASSERT_EQ(b.error, "");
  int64_t alone = 0, shared = 0;
  double largest = 0;  // largest |pose - own plan's pose| over every step [m]
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const CandidateResult& r = b.candidates[k];
    ASSERT_EQ(r.error, "");
    EXPECT_TRUE(r.guard_ok);
    const int64_t own = std::llround((0.15 + 0.05 * double(k / 2)) / dt) - 1;
    EXPECT_EQ(r.shared_steps, own) << r.id;
    EXPECT_EQ(r.steps, std::llround(cands[k].command.waypoints.back().t / dt)) << r.id;
    alone += r.steps;
    shared += own;
    // Its motion is within the tolerance of its own plan at every step
    // (and, past its last shared step, on it up to the time's rounding).
    Session s = start;
    ASSERT_EQ(s.command(cands[k].command, o.limits), "");
    ASSERT_EQ(r.samples.size(), std::size_t(r.steps)) << r.id;
    for (const Sample& x : r.samples) {
      const BucketPose q = s.plan().pose_at(x.time);
      const double d =
          std::max({std::abs(x.pose.x - q.x), std::abs(x.pose.y - q.y), std::abs(x.pose.angle - q.angle)});
      EXPECT_LE(d, tol + 1e-12) << r.id << " at " << x.time;
      largest = std::max(largest, d);
      if (x.step - r.samples.front().step + 1 > own) EXPECT_LE(d, 1e-12) << r.id << " at " << x.time;
    }
  }
  // The deeper depths did move on the shallower ones' line for a while.
  EXPECT_GT(largest, 0.5 * dy);
  // The penetration stepped once to the deepest's end, less a step.
  EXPECT_EQ(b.steps_shared, std::llround(0.25 / dt) - 1);
  EXPECT_EQ(b.steps_total, alone - shared + b.steps_shared);
  EXPECT_LT(b.steps_total, predict_batch(start, cands, PredictOptions{}).steps_total);
  // The tree and each result do not depend on the threads.
  o.threads = 1;
  const BatchResult one = predict_batch(start, cands, o);
  ASSERT_EQ(one.error, "");
  EXPECT_EQ(one.steps_total, b.steps_total);
  for (std::size_t k = 0; k < cands.size(); ++k) EXPECT_EQ(one.candidates[k].final_hash, b.candidates[k].final_hash);
}

// A plan more than the tolerance away from the start on shares nothing,
// and is its run alone; one within it everywhere is stepped as the
// leader's plan: it gets exactly the leader's run alone.
TEST(Predict, ShareToleranceSeparatesPlansFartherApart) {
  const Session start = small_session();
  const double tol = 1e-6;
  const Candidate a = line(start, 1, 0, 0.0);
  Candidate far = a, near = a;
  far.id = "far";
  near.id = "near";
  far.command.waypoints[1].pose.y += 3 * tol;  // parts from a at once
  for (std::size_t w = 1; w < near.command.waypoints.size(); ++w) near.command.waypoints[w].pose.x += 0.5 * tol;
  PredictOptions o;
  o.threads = 2;
  o.share_tolerance = tol;
  const BatchResult b = predict_batch(start, {a, far, near}, o);
  ASSERT_EQ(b.error, "");
  const Alone alone_a = run_alone(start, a, o);
  expect_same(b.candidates[0], alone_a);
  expect_same(b.candidates[2], alone_a);
  expect_same(b.candidates[1], run_alone(start, far, o));
  EXPECT_EQ(b.candidates[1].shared_steps, 0);
  EXPECT_EQ(b.candidates[0].shared_steps, b.candidates[0].steps);
  EXPECT_EQ(b.steps_shared, b.candidates[0].steps);
  EXPECT_EQ(b.steps_total, b.candidates[0].steps + b.candidates[1].steps);
  EXPECT_NE(run_alone(start, near, o).hash, alone_a.hash) << "near is not a's plan, so this is no trivial case";
}

// A plan that passes through the leader's waypoints up to where it parts
// (a planner's tree) is stepped on its own poses, so with a tolerance it
// too is its run alone, and it shares the shallower depth's penetration.
TEST(Predict, ShareToleranceOnATreeOfPlansIsEachRunAlone) {
  const Session start = small_session();
  std::vector<Candidate> cands = {line(start, 0, 0, 0.0), line(start, 0, 1, 0.0), line(start, 1, 0, 0.0)};
  auto& w = cands[2].command.waypoints;
  w.insert(w.begin() + 2, cands[0].command.waypoints[2]);  // depth 0's penetration end, on depth 1's line
  PredictOptions o;
  o.threads = 2;
  o.share_tolerance = 1e-9;
  const BatchResult b = predict_batch(start, cands, o);
  ASSERT_EQ(b.error, "");
  const double dt = start.model().dt;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    expect_same(b.candidates[k], run_alone(start, cands[k], o));
    EXPECT_EQ(b.candidates[k].shared_steps, std::llround(0.15 / dt) - 1) << k;
  }
}

TEST(Predict, BadShareToleranceIsRefused) {
  const Session start = small_session();
  const std::vector<Candidate> cands{push(start, 0)};
  for (double t : {-1e-9, double(NAN), double(INFINITY), 2 * kMaxShareTolerance}) {
    PredictOptions o;
    o.share_tolerance = t;
    const BatchResult b = predict_batch(start, cands, o);
    EXPECT_NE(b.error.find("share_tolerance must be finite, >= 0 and at most"), std::string::npos)
        << t << ": " << b.error;
    EXPECT_TRUE(b.candidates.empty() || b.candidates[0].samples.empty());
  }
  PredictOptions o;
  o.share_tolerance = kMaxShareTolerance;
  EXPECT_EQ(predict_batch(start, cands, o).error, "");
}

TEST(Predict, BadCandidateIsRefusedByIndexAndTheOthersRun) {
  const Session start = small_session();
  std::vector<Candidate> cands{push(start, 0), push(start, 1), push(start, 2)};
  cands[1].command.waypoints[1].pose.x = 99.0;  // outside the workspace
  PredictOptions o;
  o.threads = 2;
  const BatchResult b = predict_batch(start, cands, o);
  ASSERT_EQ(b.error, "");
  EXPECT_NE(b.candidates[1].error.find("candidate 1 (c1)"), std::string::npos) << b.candidates[1].error;
  EXPECT_NE(b.candidates[1].error.find("workspace"), std::string::npos) << b.candidates[1].error;
  EXPECT_TRUE(b.candidates[1].samples.empty());
  EXPECT_FALSE(b.candidates[1].guard_ok);
  for (int k : {0, 2}) {
    EXPECT_EQ(b.candidates[k].error, "");
    expect_same(b.candidates[k], run_alone(start, cands[k], o));
  }
}

TEST(Predict, BatchOverTheBudgetIsRefusedUpFront) {
  const Session start = small_session();
  std::vector<Candidate> cands{push(start, 0), push(start, 1)};
  PredictOptions o;
  o.max_total_seconds = 0.3;  // two candidates of 0.2 s
  const BatchResult b = predict_batch(start, cands, o);
  EXPECT_NE(b.error.find("max_total_seconds"), std::string::npos) << b.error;
  for (const auto& r : b.candidates) {
    EXPECT_TRUE(r.samples.empty());
    EXPECT_EQ(r.sim_seconds, 0.0);
  }
  EXPECT_EQ(b.sim_seconds_total, 0.0);
  o.max_total_seconds = 0.5;
  EXPECT_EQ(predict_batch(start, cands, o).error, "");
  // The same budget in steps: 0.4 s at the session's dt.
  o.max_total_steps = 0.3 / start.model().dt;
  const BatchResult s = predict_batch(start, cands, o);
  EXPECT_NE(s.error.find("max_total_steps"), std::string::npos) << s.error;
  for (const auto& r : s.candidates) EXPECT_TRUE(r.samples.empty());
  o.max_total_steps = 0.5 / start.model().dt;
  EXPECT_EQ(predict_batch(start, cands, o).error, "");
  o.max_total_steps = NAN;
  EXPECT_NE(predict_batch(start, cands, o).error.find("max_total_steps"), std::string::npos);
}

TEST(Predict, MoreCandidatesThanTheCapAreRefusedBeforeAnyCopy) {
  const Session start = small_session();
  std::vector<Candidate> cands(kMaxPredictCandidates + 1, push(start, 0));
  const BatchResult b = predict_batch(start, cands, PredictOptions{});
  EXPECT_NE(b.error.find("more than " + std::to_string(kMaxPredictCandidates)), std::string::npos) << b.error;
  EXPECT_TRUE(b.candidates.empty());
  EXPECT_EQ(b.sim_seconds_total, 0.0);
}

// Every candidate holds a copy of the start: candidates x discs is bounded
// (kMaxPredictDiscCopies) before any copy, as the candidate count is.
TEST(Predict, CopiesOfALargeStartAreBoundedBeforeAnyCopy) {
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                                      {"pile.count=60", "pile.settle_time=0.1"});
  PreparedScene big = prepare_scene(scene);
  // Discs at rest in a row above the pile, far apart: only their number matters here.
  const std::size_t discs = std::size_t(kMaxPredictDiscCopies / 1000) + 1;
  for (std::size_t k = big.state.size(); k < discs; ++k)
    big.state.add_particle(big.model, -0.4 + 1e-5 * double(k), 1.2, 1e-6);
  ASSERT_EQ(big.state.size(), discs);
  const Session start(big, SessionConfig{2e-3, 10.0}, scene.guard);
  std::vector<Candidate> cands(1000, push(start, 0));
  const BatchResult b = predict_batch(start, cands, PredictOptions{});
  EXPECT_NE(b.error.find("discs held at once, more than 5e+07"), std::string::npos) << b.error;
  EXPECT_TRUE(b.candidates.empty());
  EXPECT_EQ(b.sim_seconds_total, 0.0);
  // One candidate is within the bound: not refused for its copy.
  cands.resize(1);
  PredictOptions o;
  o.max_total_seconds = 0;  // refused by its budget instead, before stepping
  const BatchResult c = predict_batch(start, cands, o);
  EXPECT_EQ(c.error.find("discs held at once"), std::string::npos) << c.error;
  EXPECT_NE(c.error.find("max_total_seconds"), std::string::npos) << c.error;
}

TEST(Predict, BadOptionsAreRefused) {
  const Session start = small_session();
  const std::vector<Candidate> cands{push(start, 0)};
  PredictOptions o;
  o.threads = 0;
  EXPECT_NE(predict_batch(start, cands, o).error.find("threads"), std::string::npos);
  o.threads = kMaxPredictThreads + 1;
  EXPECT_NE(predict_batch(start, cands, o).error.find("threads"), std::string::npos);
  o = PredictOptions{};
  o.extra_time = NAN;
  EXPECT_NE(predict_batch(start, cands, o).error.find("extra_time"), std::string::npos);
  o = PredictOptions{};
  o.sample_period = 1e-9;  // below dt: the candidate is refused, not the batch
  const BatchResult b = predict_batch(start, cands, o);
  EXPECT_EQ(b.error, "");
  EXPECT_NE(b.candidates[0].error.find("sample_period"), std::string::npos) << b.candidates[0].error;
  // More threads than candidates: one each.
  o = PredictOptions{};
  o.threads = 8;
  EXPECT_EQ(predict_batch(start, cands, o).threads, 1);
  EXPECT_TRUE(predict_batch(start, {}, PredictOptions{}).candidates.empty());
}

}  // namespace
}  // namespace loader_dem
