// The scoop metrics (include/loader_dem/metrics.h) on scenes whose answer
// is known by hand: discs placed inside and outside a still bucket (payload,
// fill ratio), discs that leave it (spilled mass), a force trace with a
// known peak and mean, a bucket pushing a disc against a known constant
// force (work = F d) and lifting one (work = (m g + c v) d).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "loader_dem/energy_budget.h"
#include "loader_dem/metrics.h"
#include "loader_dem/scene.h"
#include "loader_dem/session.h"
#include "loader_dem/step.h"

namespace loader_dem {
namespace {

// The default bucket (tip (0,0), heel (-0.1,0.005), back top (-0.1,0.08),
// rim (-0.075,0.095)) with its tip at (0.5, 0.1).
Model still_bucket_model() {
  Model m;
  m.gravity = Vec2(0, 0);
  m.sleep.enabled = false;
  return m;
}
const BucketPose kPose{0.5, 0.1, 0.0};

State with_discs(const Model& m, const std::vector<std::array<double, 3>>& discs) {
  State s;
  s.bucket = s.bucket_prev = kPose;
  for (const auto& d : discs) s.add_particle(m, d[0], d[1], d[2]);
  return s;
}

TEST(Metrics, InsidePolygonOfTheClosedOutline) {
  const std::vector<Vec2> sq{Vec2(0, 0), Vec2(1, 0), Vec2(1, 1), Vec2(0, 1)};
  EXPECT_TRUE(inside_polygon(sq, 0.5, 0.5));
  EXPECT_FALSE(inside_polygon(sq, 1.5, 0.5));
  EXPECT_FALSE(inside_polygon(sq, 0.5, -0.1));
  // Open polyline closed by its last-to-first segment: the triangle's
  // hypotenuse (1,1)-(0,0) bounds it.
  const std::vector<Vec2> tri{Vec2(0, 0), Vec2(1, 0), Vec2(1, 1)};
  EXPECT_TRUE(inside_polygon(tri, 0.8, 0.2));
  EXPECT_FALSE(inside_polygon(tri, 0.2, 0.8));
  EXPECT_FALSE(inside_polygon({Vec2(0, 0), Vec2(1, 0)}, 0.5, 0.0));
}

TEST(Metrics, PayloadAndFillRatioOfPlacedDiscs) {
  const Model m = still_bucket_model();
  // Inside: above the bottom plate and in front of the back wall; outside:
  // ahead of the tip, under the bottom plate, above the rim-tip chord.
  const double r1 = 0.004, r2 = 0.006;
  const State s = with_discs(m, {{0.45, 0.14, r1}, {0.43, 0.12, r2}, {0.55, 0.14, 0.005},
                                 {0.45, 0.095, 0.003}, {0.45, 0.19, 0.004}});
  const BucketContents c = bucket_contents(m, s);
  ASSERT_EQ(c.ids, (std::vector<int32_t>{0, 1}));
  const double area = M_PI * (r1 * r1 + r2 * r2);
  EXPECT_NEAR(c.area, area, 1e-18);
  // rho pi r^2 t (the slice's prism) times W / t.
  EXPECT_NEAR(c.mass, m.material.density * area * m.bucket.width, 1e-15);
  EXPECT_NEAR(payload_mass(m, r1), 2500.0 * M_PI * r1 * r1 * 0.2, 1e-15);

  MetricsTracker t;
  t.reset(m, s);
  const ScoopMetrics sm = t.metrics(m, s);
  EXPECT_NEAR(sm.payload, c.mass, 1e-15);
  EXPECT_NEAR(sm.fill_ratio, area / m.bucket.area(), 1e-12);
  EXPECT_EQ(sm.spilled_mass, 0.0);

  // The bucket turned a quarter turn about its tip: the same discs, moved
  // with it, are still the ones inside.
  State turned = s;
  turned.bucket = {0.5, 0.1, M_PI / 2};
  for (int i = 0; i < turned.size(); ++i) {
    const double qx = s.x[i] - 0.5, qy = s.y[i] - 0.1;
    turned.x[i] = 0.5 - qy;
    turned.y[i] = 0.1 + qx;
  }
  EXPECT_EQ(bucket_contents(m, turned).ids, c.ids);
  Model no_bucket = m;
  no_bucket.has_bucket = false;
  EXPECT_TRUE(bucket_contents(no_bucket, s).ids.empty());
}

TEST(Metrics, SpilledMassIsWhatWasInsideAndLeft) {
  const Model m = still_bucket_model();
  const double ra = 0.004, rb = 0.005, rc = 0.003, rd = 0.0035;
  // a, b inside at the start; c outside at the start, inside at a sample
  // time, outside at the end; d staged inside by a pass the guard rolled back.
  State s = with_discs(m, {{0.45, 0.14, ra}, {0.43, 0.12, rb}, {0.55, 0.14, rc}, {0.56, 0.14, rd}});
  MetricsTracker t;
  t.reset(m, s);
  const double period = 0.01;
  State at_sample = s;
  at_sample.time = 0.01;
  at_sample.x[2] = 0.44;  // c inside
  t.stage(m, at_sample, period);
  t.release(0.01);
  State rolled_back = at_sample;
  rolled_back.time = 0.02;
  rolled_back.x[3] = 0.44;  // d inside, in a pass that is then discarded
  t.stage(m, rolled_back, period);
  t.discard_after(0.01);
  t.release(0.03);
  // At the end: a moved out ahead of the tip, b removed from the run, c
  // outside again, d never counted.
  State end = s;
  end.time = 0.03;
  end.x[0] = 0.6;
  end.remove_particle(1);
  const ScoopMetrics sm = t.metrics(m, end);
  EXPECT_NEAR(sm.spilled_mass, payload_mass(m, ra) + payload_mass(m, rb) + payload_mass(m, rc), 1e-15);
  EXPECT_EQ(sm.payload, 0.0);
  // A sample time not yet reached stages nothing.
  MetricsTracker u;
  u.reset(m, s);
  State early = at_sample;
  early.time = 0.004;
  u.stage(m, early, period);
  u.release(0.004);
  end.time = 0.004;
  EXPECT_NEAR(u.metrics(m, end).spilled_mass, payload_mass(m, ra) + payload_mass(m, rb), 1e-15);
}

TEST(Metrics, ForceTracePeakMeanAndTorque) {
  const Model m = still_bucket_model();
  const double scale = width_scale(m);
  State s = with_discs(m, {});
  s.bucket = {0, 0, 0};
  MetricsTracker t;
  t.reset(m, s);
  // The tip moves +x, then straight up, then stands: the resistive force is
  // -fx, then -fy, then (no motion) not counted; |torque| peaks at 7.
  struct In { double x, y, fx, fy, tq; };
  const In trace[] = {{0.01, 0, -3, 1, 2}, {0.02, 0, -5, 9, -7}, {0.02, 0.01, 4, -2, 1}, {0.02, 0.01, -50, -50, 0}};
  for (const In& in : trace) {
    Sample x;
    x.pose = {in.x, in.y, 0};
    x.fx = in.fx; x.fy = in.fy; x.torque = in.tq;
    t.add_sample(x, scale);
  }
  const ScoopMetrics sm = t.metrics(m, s);
  EXPECT_EQ(sm.samples, 4);
  EXPECT_NEAR(sm.peak_resistive_force, 5 * scale, 1e-12);
  EXPECT_NEAR(sm.mean_resistive_force, (3 + 5 + 2) / 3.0 * scale, 1e-12);
  EXPECT_NEAR(sm.max_torque, 7 * scale, 1e-12);
  bool moved = true;
  EXPECT_NEAR(resistive_force(3, 4, {0, 0, 0}, {-0.6, -0.8, 0}, &moved), 5.0, 1e-12);
  EXPECT_TRUE(moved);
  EXPECT_EQ(resistive_force(3, 4, {0, 0, 0}, {0, 0, 0}, &moved), 0.0);
  EXPECT_FALSE(moved);
}

TEST(Metrics, StepWorkAddsForceAndTorqueWork) {
  const Model m = still_bucket_model();
  State s = with_discs(m, {});
  s.bucket = {0, 0, 0};
  MetricsTracker t;
  t.reset(m, s);
  // 1000 steps of 1e-4 m in +x and 1e-3 rad, against fx = -10 N, tau = -2 N m.
  for (int k = 1; k <= 1000; ++k) {
    StepRecord r;
    r.bucket = {1e-4 * k, 0, 1e-3 * k};
    r.report.fx = -10;
    r.report.fy = 3;  // normal to the motion: no work
    r.report.torque = -2;
    t.add_step(r);
  }
  EXPECT_NEAR(t.metrics(m, s).work, (10 * 0.1 + 2 * 1.0) * width_scale(m), 1e-9);
}

// A bucket moving at constant speed v pushes one disc, which air drag c
// holds back with the constant force c v (no gravity, no walls, the disc
// starting at v against the back wall): the work is c v d over the distance
// d, width-scaled. Tolerance 0.1 %: the contact's spring and dashpot settle
// in a few contact times, which shifts the work by much less.
TEST(Metrics, WorkOfAPushAgainstConstantDragIsForceTimesDistance) {
  Model m = still_bucket_model();
  m.material.air_drag = 0.1;
  m.walls.clear();
  const double v = 0.05, d = 0.05, r = 0.005;
  PreparedScene p;
  p.model = m;
  const BucketPose start{0.2, 0.1, 0.0};
  // The back wall is at bucket x = -0.1: the disc just touches it.
  p.state.bucket = p.state.bucket_prev = start;
  p.state.add_particle(m, start.x - 0.1 + r, start.y + 0.04, r, v, 0.0);
  p.plan.toe_x = 0.0;
  p.trajectory = Trajectory({{0.0, start}});
  Session s(p, SamplerConfig{0.01, 0.0});
  BucketCommand cmd;
  cmd.waypoints = {{0.0, start}, {d / v, {start.x + d, start.y, 0.0}}};
  ASSERT_EQ(s.command(cmd, CommandLimits{}), "");
  s.advance(d / v, 0.0, nullptr);
  ASSERT_FALSE(s.diverged());
  const double want = m.material.air_drag * v * d * width_scale(m);
  const ScoopMetrics sm = s.metrics();
  EXPECT_NEAR(sm.work, want, 1e-3 * want);
  // Its force against the motion is the drag: c v, width-scaled.
  EXPECT_NEAR(sm.mean_resistive_force, m.material.air_drag * v * width_scale(m), 1e-3 * want / d);
  EXPECT_NEAR(sm.payload, payload_mass(m, r), 1e-15);
  EXPECT_EQ(sm.spilled_mass, 0.0);
  // reset_metrics starts them again from the current state.
  s.reset_metrics();
  EXPECT_EQ(s.metrics().work, 0.0);
  EXPECT_EQ(s.metrics().samples, 0);
}

// A bucket lifting one disc resting on its (flat) bottom plate straight up
// at constant speed v by a height d, gravity on: the disc starts moving
// with the plate at its steady overlap (m g + c v) / k_n, so the bucket's
// force is its weight and drag throughout and the work is
// (m g + c v) d, width-scaled (1e-4: the interval sums' rounding and the
// contact's residual oscillation, far smaller); the disc is the payload.
TEST(Metrics, WorkOfLiftingADiscIsWeightAndDragTimesHeight) {
  Model m = still_bucket_model();
  m.gravity = Vec2(0, -9.81);
  m.walls.clear();
  m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)};
  const double v = 0.05, d = 0.04, r = 0.006, c = m.material.air_drag;
  const double load = m.mass(r) * 9.81 + c * v;
  PreparedScene p;
  p.model = m;
  const BucketPose start{0.2, 0.1, 0.0};
  p.state.bucket = p.state.bucket_prev = start;
  p.state.add_particle(m, start.x - 0.05, start.y + r - load / m.material.k_n, r, 0.0, v);
  p.plan.toe_x = 0.0;
  p.trajectory = Trajectory({{0.0, start}});
  Session s(p, SamplerConfig{0.01, 0.0});
  BucketCommand cmd;
  cmd.waypoints = {{0.0, start}, {d / v, {start.x, start.y + d, 0.0}}};
  ASSERT_EQ(s.command(cmd, CommandLimits{}), "");
  s.advance(d / v, 0.0, nullptr);
  ASSERT_FALSE(s.diverged());
  const double want = load * d * width_scale(m);
  const ScoopMetrics sm = s.metrics();
  std::printf("closed form: work of a lift: measured %.6g, formula %.6g, relative error %.2g\n", sm.work, want,
              sm.work / want - 1.0);
  EXPECT_NEAR(sm.work, want, 1e-4 * want);
  EXPECT_NEAR(sm.payload, payload_mass(m, r), 1e-15);
  EXPECT_EQ(sm.spilled_mass, 0.0);
}

// The work from the reported force and torque, -(F . d + tau dangle),
// against the energy budget's tally of the bucket's work contact by contact
// (its force times the material point's velocity, and its rolling couple
// times the turn rate; energy_budget.h): a bucket rocking by 0.1 rad about
// its tip while it lifts discs resting on its plate, with rolling
// resistance (mu_r = 0.2), so the couples do work. The two agree to 1e-4
// of the work (the tip's displacement plus the turn against each point's
// rigid displacement differ at O(dangle) = 1e-6 per step), which holds only
// if the reported torque carries the couples' reaction.
TEST(Metrics, WorkFromTheReportedTorqueIsTheEnergyBudgetsBucketWork) {
  Model m = still_bucket_model();
  m.gravity = Vec2(0, -9.81);
  m.walls.clear();
  m.material.rolling_friction = 0.2;
  m.energy.track = true;
  m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)};
  const double r = 0.006;
  PreparedScene p;
  p.model = m;
  const BucketPose start{0.2, 0.1, 0.0};
  p.state.bucket = p.state.bucket_prev = start;
  for (int k = 0; k < 4; ++k)
    p.state.add_particle(m, start.x - 0.09 + 0.02 * k, start.y + r - m.mass(r) * 9.81 / m.material.k_n, r);
  p.plan.toe_x = 0.0;
  p.trajectory = Trajectory({{0.0, start}});
  const State first = p.state;
  Session s(p, SamplerConfig{0.01, 0.0});
  BucketCommand cmd;
  cmd.waypoints = {{0.0, start}, {0.1, {start.x, start.y + 0.005, 0.1}}, {0.2, {start.x, start.y + 0.01, -0.1}},
                   {0.3, {start.x, start.y + 0.015, 0.0}}};
  ASSERT_EQ(s.command(cmd, CommandLimits{}), "");
  s.advance(0.3, 0.0, nullptr);
  ASSERT_FALSE(s.diverged());
  const EnergyBudget b = energy_budget(m, first, s.state());
  ASSERT_TRUE(b.tracked);
  const double work = s.metrics().work / width_scale(m);
  std::printf("closed form: work from the reported torque: measured %.6g, budget %.6g, relative error %.2g\n", work,
              b.terms.bucket_work, work / b.terms.bucket_work - 1.0);
  EXPECT_GT(b.terms.wall.rolling + b.terms.bucket.rolling, 0.0);
  EXPECT_NEAR(work, b.terms.bucket_work, 1e-4 * std::abs(b.terms.bucket_work));
}

// The payload against the weight the bucket carries: three discs of the
// slice's diameter resting on the flat bottom plate of a parked bucket
// press on it with their weight, and the force is reported width-scaled,
// so -fy W / t = g sum(m_i) W / t with m_i from the mass model (1e-6 once
// settled). The payload counts each disc as the slice's prism,
// rho pi r^2 W (docs/planning.md). With the disc mass model (m = rho pi r^2
// t) the two agree: payload g = -fy W / t (1e-6). With the sphere model
// (m = rho 4/3 pi r^3 in a slice t = 2 r) the payload is 3/2 of the mass
// whose weight the bucket carries (1e-6): the two definitions differ there.
TEST(Metrics, PayloadAgainstTheWeightTheBucketCarries) {
  for (MassModel mm : {MassModel::kDisc, MassModel::kSphere}) {
    SCOPED_TRACE(mm == MassModel::kDisc ? "disc" : "sphere");
    Model m = still_bucket_model();
    m.gravity = Vec2(0, -9.81);
    m.walls.clear();
    m.material.mass_model = mm;
    m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)};
    const double r = 0.006, g = 9.81;
    m.material.thickness = m.slice_thickness = 2 * r;
    State s;
    s.bucket = s.bucket_prev = kPose;
    for (int k = 0; k < 3; ++k)
      s.add_particle(m, kPose.x - 0.08 + 0.025 * k, kPose.y + r - m.mass(r) * g / m.material.k_n, r);
    Stepper stepper;
    StepReport rep;
    for (int k = 0; k < 20000; ++k) rep = stepper.step(m, s, kPose);
    ASSERT_EQ(rep.bucket_contacts, 3);
    const double carried = -rep.fy * width_scale(m);  // [N]
    EXPECT_NEAR(carried, 3 * m.mass(r) * g * width_scale(m), 1e-6 * carried);
    const double payload = bucket_contents(m, s).mass;
    EXPECT_NEAR(payload, 3 * payload_mass(m, r), 1e-15);
    const double ratio = mm == MassModel::kDisc ? 1.0 : 1.5;
    EXPECT_NEAR(payload * g, ratio * carried, 1e-6 * ratio * carried);
  }
}

// The one description of the metrics (kMetricFields): each entry reads its
// own field, carries the unit docs/planning.md gives, and names the files'
// key candidates.csv's documented header uses; docs/planning.md's table
// lists every name and key.
TEST(Metrics, EveryMetricIsDescribedOnceWithItsFieldUnitAndKey) {
  ScoopMetrics m;
  m.peak_resistive_force = 1;
  m.mean_resistive_force = 2;
  m.max_torque = 3;
  m.work = 4;
  m.payload = 5;
  m.fill_ratio = 6;
  m.spilled_mass = 7;
  m.samples = 8;
  struct Want {
    double value;
    std::string unit, key;
  };
  const std::map<std::string, Want> want = {
      {"peak_resistive_force", {1, "N", "peak_resistive_force_N"}},
      {"mean_resistive_force", {2, "N", "mean_resistive_force_N"}},
      {"max_torque", {3, "N*m", "max_torque_Nm"}},
      {"work", {4, "J", "work_J"}},
      {"payload", {5, "kg", "payload_kg"}},
      {"fill_ratio", {6, "-", "fill_ratio"}},
      {"spilled_mass", {7, "kg", "spilled_kg"}}};
  ASSERT_EQ(kMetricCount, want.size());
  std::set<std::string> names, keys;
  std::size_t k = 0;
  std::ifstream doc(std::string(LOADER_DEM_SOURCE_DIR) + "/docs/planning.md");
  std::stringstream ss;
  ss << doc.rdbuf();
  for_each_metric([&](const MetricField& f) {
    ASSERT_EQ(want.count(f.name), 1u) << f.name;
    EXPECT_EQ(m.*f.value, want.at(f.name).value) << f.name;
    EXPECT_EQ(f.unit, want.at(f.name).unit) << f.name;
    EXPECT_EQ(f.key, want.at(f.name).key) << f.name;
    EXPECT_EQ(metric_index(f.name), k++) << f.name;
    names.insert(f.name);
    keys.insert(f.key);
    EXPECT_NE(ss.str().find("(`" + std::string(f.name) + "`) | `" + f.key + "` |"), std::string::npos) << f.name;
  });
  EXPECT_EQ(names.size(), kMetricCount);
  EXPECT_EQ(keys.size(), kMetricCount);
  EXPECT_EQ(metric_index("samples"), kMetricCount);  // a count, not a metric
}

}  // namespace
}  // namespace loader_dem
