// The guarded stepper (guard.h): blow-ups are rolled back or stop the run
// without a bad value reaching the caller, escaped discs are removed, the
// bucket never teleports, and only the accepted history is released. The
// time-step limit is tested in test_timestep.cpp, relaxation in
// test_relax.cpp. dem_stress (bench/stress) measures the same things at full size.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "loader_dem/guard.h"
#include "loader_dem/timestep.h"
#include "loader_dem/relax.h"
#include "loader_dem/energy.h"
#include "loader_dem/run_output.h"
#include "loader_dem/scene_file.h"
#include "fixtures.h"
#include "stages.h"

namespace loader_dem {
namespace {

using test_fixtures::floor_model;
using test_fixtures::kR;
using test_fixtures::lattice;
using test_fixtures::max_speed;
using test_fixtures::stays_sane;
using test_fixtures::finite;

// ------------------------------------------------------------ blow-ups

// A rollback starts a fresh scratch; the stepper's rebuild count goes on
// across it (every scratch rebuilds at its first step, so each rollback adds
// at least one rebuild to the count the last scratch holds).
TEST(Guard, RebuildsCountedAcrossRollbacks) {
  Model m = floor_model();
  m.dt = 3.0 * timestep_limits(m, kR).critical;
  State s = lattice(m, 10, 6);
  GuardedStepper g(m);
  g.advance(s, 0.03, [&](double) { return s.bucket; }, [](const StepRecord&) {});
  ASSERT_GT(g.status().recoveries, 0);
  EXPECT_GE(g.rebuilds(), g.stepper().rebuilds() + g.status().recoveries);
  // Without rollbacks the two counts agree.
  Model calm = floor_model();
  State c = lattice(calm, 10, 6);
  GuardedStepper h(calm);
  h.advance(c, 0.01, [&](double) { return c.bucket; }, [](const StepRecord&) {});
  ASSERT_EQ(h.status().recoveries, 0);
  EXPECT_EQ(h.rebuilds(), h.stepper().rebuilds());
  EXPECT_GT(h.rebuilds(), 0);
}

// A stack stepped at 3x its critical dt (allow_unsafe_dt): the guard rolls
// back, halves dt, and the caller only ever sees sane states.
TEST(Guard, RecoversFromAnUnstableStep) {
  Model m = floor_model();
  m.dt = 3.0 * timestep_limits(m, kR).critical;
  State s = lattice(m, 10, 6);
  ASSERT_FALSE(stays_sane(m, s, 0.03));  // without the guard it blows up
  GuardedStepper g(m);
  int64_t seen = 0;
  double t_prev = -1;
  bool ok = g.advance(s, 0.03, [&](double) { return s.bucket; }, [&](const StepRecord& st) {
    const StepReport& r = st.report;
    ++seen;
    EXPECT_GT(st.time, t_prev);  // time only moves forward
    t_prev = st.time;
    EXPECT_TRUE(std::isfinite(r.fx) && std::isfinite(r.max_overlap_ratio));
    EXPECT_LE(r.max_overlap_ratio, GuardParams{}.max_overlap_ratio);
  });
  std::printf("recover: %lld recoveries, %lld steps seen, failed %d, dt now %g: %s\n",
              (long long)g.status().recoveries, (long long)seen, int(g.status().failed), g.status().dt,
              g.status().message.c_str());
  EXPECT_GT(g.status().recoveries, 0);
  EXPECT_GT(seen, 0);
  EXPECT_TRUE(finite(s));
  // Half the step is within this stack's edge: the run gets to the end.
  EXPECT_TRUE(ok);
  EXPECT_FALSE(g.status().failed);
  EXPECT_NEAR(s.time, 0.03, m.dt);
  EXPECT_NE(g.status().message.find("recovered at"), std::string::npos) << g.status().message;
}

TEST(Guard, StopPolicyEndsWithTheLastGoodState) {
  Model m = floor_model();
  m.dt = 4.0 * timestep_limits(m, kR).critical;
  State s = lattice(m, 10, 6);
  GuardParams gp;
  gp.policy = GuardPolicy::kStop;
  GuardedStepper g(m, gp);
  const bool ok = g.advance(s, 0.05, [&](double) { return s.bucket; }, [](const StepRecord&) {});
  EXPECT_FALSE(ok);
  EXPECT_TRUE(g.status().failed);
  EXPECT_NE(g.status().message.find("stopped at"), std::string::npos) << g.status().message;
  EXPECT_TRUE(finite(s));
  // Once stopped it stays stopped.
  EXPECT_FALSE(g.advance(s, 0.06, [&](double) { return s.bucket; }, [](const StepRecord&) {}));
}

// A dashpot that pushes (negative eta) makes every collision super-elastic:
// energy creeps up a little per collision, and the budget (kinetic +
// potential + spring energy never grows by more than the bucket's work plus
// a slack, against a baseline kept for budget_window) catches the creep -
// sooner than a baseline renewed at every check would. The same box with
// eta = 0 conserves energy and is never flagged.
struct BoxRun {
  bool failed;
  double t_end, energy;
  std::string message;
};
BoxRun budget_box(double eta, double window) {
  Model m;
  m.has_bucket = false;
  m.sleep.enabled = false;
  m.domain = Domain{-1.0, 2.0, -0.5, 2.0};
  m.gravity = Vec2::Zero();
  Material& a = m.material;
  a.eta_n = a.eta_s = eta;
  a.friction_particle = a.friction_wall = a.air_drag = 0.0;
  m.walls = {Polyline{{Vec2(0, 0), Vec2(0.1, 0), Vec2(0.1, 0.1), Vec2(0, 0.1), Vec2(0, 0)}}};
  State s;
  s.bucket = s.bucket_prev = BucketPose{-10.0, -10.0, 0.0};
  s.add_particle(m, 0.02, 0.02, kR, 0.4, 0.3);
  s.add_particle(m, 0.08, 0.03, kR, -0.3, 0.2);
  s.add_particle(m, 0.05, 0.07, kR, 0.1, -0.4);
  s.add_particle(m, 0.03, 0.08, kR, -0.2, -0.3);
  GuardParams gp;
  gp.policy = GuardPolicy::kStop;
  gp.budget_window = window;
  GuardedStepper g(m, gp);
  g.advance(s, 3.0, [&](double) { return s.bucket; }, [](const StepRecord&) {});
  return {g.status().failed, s.time, total_energy(m, s), g.status().message};
}

TEST(Guard, EnergyBudgetCatchesEnergyFromNowhere) {
  const BoxRun pumped = budget_box(-1.0, GuardParams{}.budget_window);
  ASSERT_TRUE(pumped.failed) << "energy " << pumped.energy << " J not caught";
  EXPECT_NE(pumped.message.find("energy"), std::string::npos) << pumped.message;
  // A baseline renewed every check (the old budget) lets it run longer.
  const BoxRun per_check = budget_box(-1.0, GuardParams{}.check_interval);
  ASSERT_TRUE(per_check.failed);
  EXPECT_LT(pumped.t_end, per_check.t_end);
  const BoxRun conservative = budget_box(0.0, GuardParams{}.budget_window);
  EXPECT_FALSE(conservative.failed) << conservative.message;
}

TEST(Guard, NonFiniteStartIsRefused) {
  Model m = floor_model();
  State s = lattice(m, 3, 1);
  s.vx[1] = NAN;
  GuardedStepper g(m);
  int64_t seen = 0;
  EXPECT_FALSE(g.advance(s, 0.01, [&](double) { return s.bucket; },
                         [&](const StepRecord&) { ++seen; }));
  EXPECT_EQ(seen, 0);
  EXPECT_TRUE(g.status().failed);
  EXPECT_NE(g.status().message.find("non-finite"), std::string::npos) << g.status().message;
}

TEST(Guard, EscapedDiscsAreRemovedAndCounted) {
  Model m = floor_model();
  m.gravity = Vec2::Zero();
  State s = lattice(m, 3, 1);
  s.add_particle(m, 0.0, 0.5, kR, 50.0, 0.0);  // leaves the domain (x_max 1 m) within 20 ms
  const int32_t gone = s.id.back();
  GuardedStepper g(m);
  EXPECT_TRUE(g.advance(s, 0.05, [&](double) { return s.bucket; }, [](const StepRecord&) {}));
  EXPECT_EQ(g.status().removed, 1);
  EXPECT_EQ(s.removed, 1);
  EXPECT_EQ(s.size(), 3);
  for (int32_t id : s.id) EXPECT_NE(id, gone);
  EXPECT_TRUE(finite(s));
}

// A command that jumps the bucket 0.14 m and 0.5 rad in one step is followed
// at the guard's speed and turn limits, and the limited steps are counted.
TEST(Guard, BucketNeverTeleports) {
  Model m = floor_model();
  m.has_bucket = true;
  m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08)};
  State s = lattice(m, 3, 1);  // discs at x 0-0.024 m, out of the bucket's way
  s.bucket = s.bucket_prev = BucketPose{-0.3, 0.05, 0.0};
  const GuardParams gp;
  GuardedStepper g(m, gp);
  const BucketPose inside{-0.2, 0.15, 0.5};
  BucketPose prev = s.bucket;
  double worst_move = 0, worst_turn = 0;
  g.advance(s, 0.15, [&](double t) { return t < 0.01 ? BucketPose{-0.3, 0.05, 0.0} : inside; },
            [&](const StepRecord& st) {
              const StepReport& r = st.report;
              worst_move = std::max(worst_move, std::hypot(st.bucket.x - prev.x, st.bucket.y - prev.y));
              worst_turn = std::max(worst_turn, std::abs(st.bucket.angle - prev.angle));
              prev = st.bucket;
              EXPECT_TRUE(std::isfinite(r.fx) && std::isfinite(r.fy));
            });
  EXPECT_GT(g.status().bucket_limited, 0);
  EXPECT_EQ(g.status().recoveries, 0);
  EXPECT_NEAR(s.bucket.x, inside.x, 1e-9);  // arrived, at the limited speed
  EXPECT_NEAR(s.bucket.angle, inside.angle, 1e-9);
  EXPECT_LE(worst_move, gp.max_bucket_speed * m.dt * (1 + 1e-9));
  EXPECT_LE(worst_turn, gp.max_bucket_rate * m.dt * (1 + 1e-9));
  EXPECT_TRUE(finite(s));
}

// ------------------------------------------------------------ released steps

// What advance() hands out. `released`: the records on_step saw. `history`:
// every step on_stage saw, less those a later on_discard voided, i.e. the
// accepted history as stepped. A per-step probe of the full state (the
// fastest disc) goes through StagedValues as a caller's snapshot would.
struct Recorder {
  std::vector<StepRecord> released, history;
  std::vector<double> released_speed;  // fastest disc of each released step [m/s]
  StagedValues<double> speeds;
  int64_t discarded = 0;               // staged steps voided by a rollback
  double discarded_speed = 0;          // fastest disc of any of them [m/s]
  std::vector<double> staged_speed;    // parallel to history

  auto on_step() {
    return [this](const StepRecord& r) {
      released.push_back(r);
      speeds.release(r.time, [&](double, double v) { released_speed.push_back(v); });
    };
  }
  auto on_stage() {
    return [this](const State& s, const StepRecord& r) {
      EXPECT_EQ(s.time, r.time);
      EXPECT_EQ(s.step, r.step);
      history.push_back(r);
      staged_speed.push_back(max_speed(s));
      speeds.stage(s.time, staged_speed.back());
    };
  }
  auto on_discard() {
    return [this](double t) {
      while (!history.empty() && history.back().time > t) {
        ++discarded;
        discarded_speed = std::max(discarded_speed, staged_speed.back());
        history.pop_back();
        staged_speed.pop_back();
      }
      speeds.discard_after(t);
    };
  }
};

bool same_record(const StepRecord& a, const StepRecord& b) {
  return a.time == b.time && a.dt == b.dt && a.step == b.step && a.bucket.x == b.bucket.x &&
         a.bucket.y == b.bucket.y && a.bucket.angle == b.bucket.angle && a.particles == b.particles &&
         a.report.fx == b.report.fx && a.report.fy == b.report.fy && a.report.torque == b.report.torque &&
         a.report.contacts == b.report.contacts && a.report.bucket_contacts == b.report.bucket_contacts &&
         a.report.awake == b.report.awake && a.report.max_overlap_ratio == b.report.max_overlap_ratio;
}

// Released = the accepted history, each step once, times strictly increasing.
void expect_released_is_history(const Recorder& r) {
  ASSERT_EQ(r.released.size(), r.history.size());
  for (std::size_t k = 0; k < r.released.size(); ++k) {
    EXPECT_TRUE(same_record(r.released[k], r.history[k])) << "step " << k << " at t = " << r.released[k].time;
    if (k) EXPECT_GT(r.released[k].time, r.released[k - 1].time);
  }
  EXPECT_EQ(r.released_speed.size(), r.released.size());
  EXPECT_TRUE(r.speeds.empty());
}

// A lattice on the floor, stepped at the default dt with one disc of the top
// row kicked upwards at t_kick, between two checks (every 1 ms, here at
// 0.01512 and 0.01612 s). Free flight breaks no per-step check, so the pass
// runs on until the next energy check finds the kick's kinetic energy and
// rolls the interval back;
// the re-run has no kick. retry_factor 1 re-runs at the same dt, so the
// accepted history is exactly the undisturbed run's.
constexpr double kKickTime = 0.0155, kKickSpeed = 3.0, kKickEnd = 0.03;

struct KickRun {
  Recorder rec;
  State state;
  GuardStatus status;
  bool ok = false, kicked = false;
  std::vector<int64_t> pending_at_chunk_ends;
};

// chunked: as the node steps (Session::advance), 64-step chunks that leave
// the last partial interval pending, and one validating call at the end.
KickRun kick_run(GuardParams gp, bool kick, bool chunked) {
  const Model m = floor_model();
  KickRun out;
  out.state = lattice(m, 10, 6);
  State& s = out.state;
  const int top = s.size() - 5;  // in the top row
  gp.retry_factor = 1.0;
  GuardedStepper g(m, gp);
  auto pose = [&](double) {
    if (kick && !out.kicked && s.time >= kKickTime) {
      s.vy[top] += kKickSpeed;
      out.kicked = true;
    }
    return s.bucket;
  };
  Recorder& r = out.rec;
  if (!chunked) {
    out.ok = g.advance(s, kKickEnd, pose, r.on_step(), r.on_stage(), r.on_discard());
  } else {
    out.ok = true;
    while (out.ok && s.time + 0.5 * m.dt < kKickEnd) {
      const double end = std::min(kKickEnd, s.time + 64.5 * m.dt);
      out.ok = g.advance(s, end, pose, r.on_step(), r.on_stage(), r.on_discard(), Release::kAtChecks);
      out.pending_at_chunk_ends.push_back(int64_t(g.pending()));
    }
    if (out.ok) out.ok = g.advance(s, s.time, pose, r.on_step(), r.on_stage(), r.on_discard());
  }
  EXPECT_EQ(g.pending(), 0u);
  out.status = g.status();
  return out;
}

TEST(Release, EnergyFailureMidIntervalReleasesNothingOfTheRejectedPass) {
  const Model m = floor_model();
  // The kick is well above the budget's slack.
  ASSERT_GT(0.5 * m.mass(kR) * kKickSpeed * kKickSpeed, 5.0 * GuardParams{}.energy_slack);
  const KickRun ref = kick_run({}, false, false);
  ASSERT_TRUE(ref.ok);
  ASSERT_EQ(ref.status.recoveries, 0) << ref.status.message;
  ASSERT_EQ(ref.rec.discarded, 0);
  for (bool chunked : {false, true}) {
    SCOPED_TRACE(chunked ? "64-step chunks" : "one call");
    const KickRun run = kick_run({}, true, chunked);
    std::printf("kick (%s): %lld steps discarded, fastest %g m/s; %zu released; %s\n",
                chunked ? "chunks" : "one call", (long long)run.rec.discarded, run.rec.discarded_speed,
                run.rec.released.size(), run.status.message.c_str());
    ASSERT_TRUE(run.kicked);
    EXPECT_TRUE(run.ok);
    EXPECT_EQ(run.status.recoveries, 1);
    EXPECT_NE(run.status.message.find("recovered at"), std::string::npos) << run.status.message;
    EXPECT_NE(run.status.message.find("energy"), std::string::npos) << run.status.message;
    // The rejected pass, the 100 steps of the interval with the kick, was
    // stepped (~60 of them with the disc flying at ~3 m/s), and none of it
    // was released.
    EXPECT_GT(run.rec.discarded, 10);
    EXPECT_GT(run.rec.discarded_speed, 0.9 * kKickSpeed);
    for (double v : run.rec.released_speed) ASSERT_LT(v, 0.5 * kKickSpeed);
    expect_released_is_history(run.rec);
    // What was released is the undisturbed run, step for step, bit for bit,
    // up to the end: the last step released is the state returned.
    ASSERT_EQ(run.rec.released.size(), ref.rec.released.size());
    for (std::size_t k = 0; k < ref.rec.released.size(); ++k)
      ASSERT_TRUE(same_record(run.rec.released[k], ref.rec.released[k])) << "t = " << ref.rec.released[k].time;
    EXPECT_EQ(run.rec.released.back().time, run.state.time);
    EXPECT_EQ(run.state.hash(), ref.state.hash());
    if (chunked) {
      // The chunks did leave steps pending: the final call released them.
      EXPECT_GT(*std::max_element(run.pending_at_chunk_ends.begin(), run.pending_at_chunk_ends.end()), 0);
    }
  }
}

TEST(Release, StopPolicyReleasesNothingAfterTheLastGoodCheck) {
  GuardParams gp;
  gp.policy = GuardPolicy::kStop;
  const KickRun ref = kick_run(gp, false, false);
  ASSERT_TRUE(ref.ok);
  for (bool chunked : {false, true}) {
    SCOPED_TRACE(chunked ? "64-step chunks" : "one call");
    const KickRun run = kick_run(gp, true, chunked);
    ASSERT_TRUE(run.kicked);
    EXPECT_FALSE(run.ok);
    EXPECT_TRUE(run.status.failed);
    EXPECT_NE(run.status.message.find("stopped at"), std::string::npos) << run.status.message;
    EXPECT_NE(run.status.message.find("energy"), std::string::npos) << run.status.message;
    // The state is the last good check's, before the kick; the last step
    // released is that one, and the steps stepped after it were discarded.
    ASSERT_FALSE(run.rec.released.empty());
    const double t_good = run.rec.released.back().time;
    EXPECT_EQ(run.state.time, t_good);
    EXPECT_LT(t_good, kKickTime);
    EXPECT_GT(t_good, kKickTime - 2 * GuardParams{}.check_interval);
    EXPECT_GT(run.rec.discarded, 10);
    EXPECT_GT(run.rec.discarded_speed, 0.9 * kKickSpeed);
    expect_released_is_history(run.rec);
    // It is the undisturbed run up to t_good, and nothing after it.
    std::size_t n = 0;
    while (n < ref.rec.released.size() && ref.rec.released[n].time <= t_good) ++n;
    ASSERT_EQ(run.rec.released.size(), n);
    for (std::size_t k = 0; k < n; ++k) ASSERT_TRUE(same_record(run.rec.released[k], ref.rec.released[k]));
  }
}

// The unstable stack of Guard.RecoversFromAnUnstableStep (3x the critical
// dt, rolled back when overlaps pass the limit, dt halved on every retry):
// what is released is exactly the accepted history.
TEST(Release, UnstableStackReleasesOnlyTheAcceptedHistory) {
  Model m = floor_model();
  m.dt = 3.0 * timestep_limits(m, kR).critical;
  State s = lattice(m, 10, 6);
  GuardedStepper g(m);
  Recorder r;
  EXPECT_TRUE(g.advance(s, 0.03, [&](double) { return s.bucket; }, r.on_step(), r.on_stage(), r.on_discard()));
  std::printf("unstable stack: %lld recoveries, %lld steps discarded, %zu released; %s\n",
              (long long)g.status().recoveries, (long long)r.discarded, r.released.size(),
              g.status().message.c_str());
  EXPECT_GT(g.status().recoveries, 0);
  EXPECT_GT(r.discarded, 0);
  expect_released_is_history(r);
  ASSERT_FALSE(r.released.empty());
  EXPECT_EQ(r.released.back().time, s.time);
  EXPECT_EQ(r.released.back().step, s.step);
}

// dem_run's particles.csv under rollbacks: every snapshot is the state of
// the accepted history at its time (not one from a pass rolled back, nor a
// later state), each time once and in order; forces.csv rows likewise.
TEST(Release, RunSceneWritesOnlyTheAcceptedHistory) {
  Scene scene = load_scene_text("particles:\n  source: list\n  list: [[0.0, 0.006, 0.006, 0, 0, 0]]\n"
                                "motion:\n  plan: none\ntime:\n  duration: 0.03\n"
                                "output:\n  particle_rate: 2000\n  force_rate: 1000\n");
  PreparedScene p = prepare_scene(scene);
  p.model.walls = floor_model().walls;
  p.model.domain = floor_model().domain;
  p.model.has_bucket = false;
  p.model.dt = 3.0 * timestep_limits(p.model, kR).critical;
  p.state = lattice(p.model, 10, 6);
  p.duration = 0.03;
  const State start = p.state;
  // The same run, with every step's positions staged and kept once released.
  std::map<double, std::vector<double>> accepted;  // time -> x, y of each disc
  int64_t discarded = 0;
  {
    State s = start;
    StagedValues<std::vector<double>> staged;
    GuardedStepper g(p.model, scene.guard);
    const int64_t steps = int64_t(std::llround(p.duration / p.model.dt));
    g.advance(
        s, steps * p.model.dt, [&](double t) { return p.trajectory.pose_at(t); },
        [&](const StepRecord& rec) {
          staged.release(rec.time, [&](double t, const std::vector<double>& xy) { accepted[t] = xy; });
        },
        [&](const State& st, const StepRecord&) {
          std::vector<double> xy;
          for (int i = 0; i < st.size(); ++i) { xy.push_back(st.x[i]); xy.push_back(st.y[i]); }
          staged.stage(st.time, xy);
        },
        [&](double t) {
          discarded += int64_t(staged.size());
          staged.discard_after(t);
          discarded -= int64_t(staged.size());
        });
    ASSERT_GT(g.status().recoveries, 0);
    ASSERT_GT(discarded, 0);
  }
  const std::string dir = ::testing::TempDir() + "/guard_release_run";
  const RunSummary sum = run_scene(scene, p, dir, "inline");
  ASSERT_GT(sum.guard.recoveries, 0);
  EXPECT_FALSE(sum.guard.failed);
  EXPECT_EQ(sum.steps, int64_t(accepted.size()));
  std::ifstream in(dir + "/particles.csv");
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(line, "t,id,x,y,vx,vy,omega,radius");
  std::vector<double> times;
  int rows = 0;
  while (std::getline(in, line)) {
    double t, x, y, vx, vy, w, r;
    int id;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%d,%lf,%lf,%lf,%lf,%lf,%lf", &t, &id, &x, &y, &vx, &vy, &w, &r), 8)
        << line;
    ASSERT_LT(id, start.size());
    EXPECT_NEAR(r, start.radius[id], 1e-8 * start.radius[id]);  // ids of this scene are its indices
    if (times.empty() || t != times.back()) {
      if (!times.empty()) EXPECT_GT(t, times.back());
      times.push_back(t);
    }
    ++rows;
    if (t == 0.0) continue;  // the start, written before stepping
    // The released step at that time (written with 9 digits).
    auto it = accepted.lower_bound(t * (1 - 1e-8));
    ASSERT_TRUE(it != accepted.end() && std::abs(it->first - t) <= 1e-8 * t) << "no released step at t = " << t;
    ASSERT_LT(id, start.size());
    EXPECT_NEAR(x, it->second[2 * id], 1e-8 * std::abs(it->second[2 * id]) + 1e-15) << "t = " << t << " id " << id;
    EXPECT_NEAR(y, it->second[2 * id + 1], 1e-8 * std::abs(it->second[2 * id + 1]) + 1e-15);
  }
  EXPECT_EQ(rows, int(times.size()) * start.size());
  EXPECT_GE(times.size(), 55u);  // 0 and every 0.5 ms
  std::ifstream f(dir + "/forces.csv");
  std::getline(f, line);
  double t_prev = -1;
  int force_rows = 0;
  while (std::getline(f, line)) {
    const double t = std::stod(line);
    EXPECT_GT(t, t_prev);
    t_prev = t;
    ++force_rows;
  }
  EXPECT_GE(force_rows, 29);
}

}  // namespace
}  // namespace loader_dem
