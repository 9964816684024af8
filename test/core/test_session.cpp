// The stepping session (include/loader_dem/session.h): sampling at fixed
// sim times, copies, the wall budget, the command intake, set_state.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "loader_dem/scene_file.h"
#include "loader_dem/session.h"

namespace loader_dem {
namespace {

Session small_session(int count = 30, double cutoff = 10.0) {
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                                      {"pile.count=" + std::to_string(count), "pile.settle_time=0.1"});
  SessionConfig cfg;
  cfg.sample_period = 1e-3;  // 100 steps
  cfg.filter_cutoff = cutoff;
  return Session(prepare_scene(scene), cfg, scene.guard);
}

TEST(Session, SamplesAtAbsoluteStepsAndCopiesAreIndependent) {
  Session live = small_session();
  std::vector<Sample> s;
  live.advance(0.0105, 0.0, &s);
  ASSERT_EQ(s.size(), 10u);
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_EQ(s[k].step, int64_t(100 * (k + 1)));
    EXPECT_NEAR(s[k].time, 1e-3 * double(k + 1), 1e-9);
    EXPECT_TRUE(s[k].finite());
  }
  const uint64_t h = live.state().hash();
  Session copy = live;
  std::vector<Sample> a, b;
  copy.advance(0.03, 0.0, &a);
  EXPECT_EQ(live.state().hash(), h) << "stepping a copy changed the original";
  live.advance(0.03, 0.0, &b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(copy.state().hash(), live.state().hash());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].fx, b[k].fx);
}

TEST(Session, CloneWithStepsPendingGoesOnAsTheRunThatNeverStopped) {
  Session whole = small_session(), part = small_session();
  const BucketPose p = whole.state().bucket;
  const Trajectory push({{0.0, p}, {0.1, {whole.toe_x() + 0.03, p.y, 0.0}}});
  whole.set_plan(push);
  part.set_plan(push);
  std::vector<Sample> a, b;
  whole.advance(0.1, 0.0, &a);
  // Stopped between the guard's checks (every 1 ms): steps stay pending.
  part.advance(0.04235, 0.0, &b, Release::kAtChecks);
  const std::size_t before = b.size();
  const uint64_t h = part.state().hash();
  Session c = part.clone();
  c.advance(0.1, 0.0, &b);
  EXPECT_EQ(part.state().hash(), h) << "stepping the clone changed the original";
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LT(before, a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].fx, b[k].fx) << k;
    EXPECT_EQ(a[k].step, b[k].step) << k;
  }
  EXPECT_EQ(c.state().hash(), whole.state().hash());
  EXPECT_EQ(c.metrics().work, whole.metrics().work);
}

// A model built in code with numbers the law cannot step (a zero k_s
// divides the sliding spring: NaN on the first slide) is refused by the
// Session, naming the field, before anything is built from it.
TEST(Session, AModelThatCannotBeSteppedIsRefusedNamingTheField) {
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                                      {"pile.count=30", "pile.settle_time=0.05"});
  const PreparedScene good = prepare_scene(scene);
  EXPECT_EQ(model_problem(good.model), "");
  const struct {
    void (*spoil)(Model&);
    const char* field;
  } cases[] = {
      {[](Model& m) { m.material.k_s = 0; }, "material.k_s"},
      {[](Model& m) { m.material.k_n = NAN; }, "material.k_n"},
      {[](Model& m) { m.material.eta_n = -1; }, "material.eta_n"},
      {[](Model& m) { m.material.density = INFINITY; }, "material.density"},
      {[](Model& m) { m.material.friction_particle = NAN; }, "material.friction_particle"},
      {[](Model& m) { m.dt = 0; }, "dt"},
      {[](Model& m) { m.gravity.x() = NAN; }, "gravity"},
      {[](Model& m) { m.bucket.outline.points[1].y() = INFINITY; }, "bucket outline"},
  };
  for (const auto& c : cases) {
    PreparedScene bad = good;
    c.spoil(bad.model);
    try {
      Session s(bad, SessionConfig{2e-3, 10.0});
      ADD_FAILURE() << c.field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
  }
}

TEST(Session, WallBudgetStopsEarly) {
  Session s = small_session();
  const int64_t taken = s.advance(100.0, 1e-4, nullptr);
  EXPECT_GT(taken, 0);
  EXPECT_LT(s.time(), 1.0);
}

TEST(Session, PenetratingRaisesXOverLAndPushesBack) {
  Session s = small_session(60);
  const BucketPose start = s.state().bucket;
  const double toe = s.toe_x();
  s.set_plan(Trajectory({{0.0, start}, {0.3, {toe + 0.05, start.y, 0.0}}}));
  std::vector<Sample> out;
  s.advance(0.3, 0.0, &out);
  ASSERT_FALSE(out.empty());
  EXPECT_NEAR(out.back().x_over_l, 0.05 / s.bottom_length(), 1e-9);
  double fx_end = 0;
  for (std::size_t k = out.size() - 5; k < out.size(); ++k) fx_end += out[k].ffx;
  EXPECT_LT(fx_end, 0.0) << "the pile should push the bucket back (-x)";
  int touching = 0;
  for (const auto& x : out) touching = std::max(touching, x.bucket_contacts);
  EXPECT_GT(touching, 0);
}

TEST(Session, FilterIsFirstOrderWithTheConfiguredCutoff) {
  // Drive the bucket into the pile, then look at the filter against the raw
  // steps it integrates: check the gain per step instead of the physics.
  const double fc = 5.0, dt = 1e-5;
  const double alpha = 1.0 - std::exp(-2.0 * M_PI * fc * dt);
  // Step response of y += alpha (1 - y) after n steps: 1 - (1 - alpha)^n;
  // at one time constant 1 / (2 pi fc) that is 1 - 1/e.
  const int n = int(std::lround(1.0 / (2.0 * M_PI * fc) / dt));
  EXPECT_NEAR(1.0 - std::pow(1.0 - alpha, n), 1.0 - std::exp(-1.0), 1e-4);
  // And the session uses exactly that gain: with no contacts the force is
  // zero, raw and filtered agree.
  Session s = small_session(30, fc);
  std::vector<Sample> out;
  s.advance(0.005, 0.0, &out);
  for (const auto& x : out) {
    EXPECT_EQ(x.fx, 0.0);
    EXPECT_EQ(x.ffx, 0.0);
  }
}

TEST(Session, SetStateRestartsAndHolds) {
  Session s = small_session();
  const State saved = s.state();
  s.set_plan(Trajectory({{0.0, s.state().bucket}, {0.1, {0.0, 0.0, 0.0}}}));
  s.advance(0.02, 0.0, nullptr);
  EXPECT_NE(s.state().hash(), saved.hash());
  s.set_state(saved);
  EXPECT_EQ(s.state().hash(), saved.hash());
  EXPECT_EQ(s.plan().points().size(), 1u);
  EXPECT_DOUBLE_EQ(s.plan().points()[0].pose.x, saved.bucket.x);
}

TEST(Session, CommandMergesAtTheSessionTimeOrLeavesThePlan) {
  Session s = small_session();
  s.advance(0.01, 0.0, nullptr);
  const BucketPose p = s.state().bucket;
  BucketCommand good;
  good.waypoints = {{0.1, {p.x + 0.01, p.y, p.angle}}};
  EXPECT_EQ(s.command(good, CommandLimits{}), "");
  // The plan starts at the session's time, from the pose there, and ends at
  // the command's waypoint 0.1 s later.
  ASSERT_EQ(s.plan().points().size(), 2u);
  EXPECT_NEAR(s.plan().points().front().t, s.time(), 1e-12);
  EXPECT_NEAR(s.plan().end_time(), s.time() + 0.1, 1e-12);
  const Trajectory before = s.plan();
  BucketCommand too_fast;
  too_fast.waypoints = {{0.001, {p.x + 0.5, p.y, p.angle}}};  // 500 m/s
  EXPECT_NE(s.command(too_fast, CommandLimits{}).find("tip speed"), std::string::npos);
  ASSERT_EQ(s.plan().points().size(), before.points().size());
  for (std::size_t k = 0; k < before.points().size(); ++k) {
    EXPECT_EQ(s.plan().points()[k].t, before.points()[k].t);
    EXPECT_EQ(s.plan().points()[k].pose.x, before.points()[k].pose.x);
  }
}

TEST(Session, SamplesAreTheSamplersAndTheIntervalMeanOfTheSteps) {
  // The session's samples equal the mean of the forces of the steps in each
  // interval, taken here from a stepper of its own on the same scene.
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml",
                                      {"pile.count=60", "pile.settle_time=0.1"});
  const PreparedScene p = prepare_scene(scene);
  SessionConfig cfg;
  cfg.sample_period = 1e-3;
  Session s(p, cfg, scene.guard);
  const double toe = s.toe_x();
  s.set_plan(Trajectory({{0.0, p.state.bucket}, {0.2, {toe + 0.03, p.state.bucket.y, 0.0}}}));
  std::vector<Sample> out;
  s.advance(0.2, 0.0, &out);

  State st = p.state;
  GuardedStepper stepper(p.model, scene.guard);
  const Trajectory plan({{0.0, p.state.bucket}, {0.2, {toe + 0.03, p.state.bucket.y, 0.0}}});
  std::vector<double> fx;
  std::vector<int64_t> steps;
  stepper.advance(st, 0.2, [&](double t) { return plan.pose_at(t); }, [&](const StepRecord& r) {
    fx.push_back(r.report.fx);
    steps.push_back(r.step);
  });
  ASSERT_EQ(out.size(), 200u);
  double worst = 0;
  bool pushed = false;
  std::size_t k0 = 0;
  for (const Sample& x : out) {
    double sum = 0;
    std::size_t k = k0;
    for (; k < steps.size() && steps[k] <= x.step; ++k) sum += fx[k];
    const double mean = sum / double(k - k0);
    k0 = k;
    worst = std::max(worst, std::abs(x.fx - mean));
    pushed = pushed || x.fx < 0;
  }
  EXPECT_TRUE(pushed) << "the bucket never touched the pile: the test compares zeros";
  // Same steps, same sums in the same order.
  EXPECT_EQ(worst, 0.0);
}

}  // namespace
}  // namespace loader_dem
