// Time-step limits (timestep.h): the critical time step holds where it is
// computed, and a scene refuses an unsafe dt unless told.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "fixtures.h"
#include "loader_dem/guard.h"
#include "loader_dem/run_output.h"
#include "loader_dem/scene_file.h"
#include "loader_dem/step.h"
#include "loader_dem/timestep.h"

namespace loader_dem {
namespace {

using test_fixtures::floor_model;
using test_fixtures::kR;
using test_fixtures::lattice;
using test_fixtures::max_speed;
using test_fixtures::stays_sane;

// ------------------------------------------------------------ time step

TEST(Timestep, FormulaMatchesTheDocumentedBound) {
  Model m;
  const double r = 0.00588, mass = m.mass(r), k = m.material.k_n, eta = m.material.eta_n;
  const TimestepLimits t = timestep_limits(m, r);
  const double w = std::sqrt(2.0 * kCoordinationBound * k / mass), z = eta * w / (2.0 * k);
  EXPECT_NEAR(t.critical, 2.0 / w * (std::sqrt(1.0 + z * z) - z), 1e-12);
  // All discs turning against sticking tangential springs: 2 Z k_s r^2 / I.
  const double wr = std::sqrt(2.0 * kCoordinationBound * m.material.k_s * r * r / m.inertia(r));
  const double zr = m.material.eta_s * wr / (2.0 * m.material.k_s);
  EXPECT_NEAR(t.rotational, 2.0 / wr * (std::sqrt(1.0 + zr * zr) - zr), 1e-12);
  EXPECT_DOUBLE_EQ(t.safe, std::min(kSafeFraction * t.critical, t.rotational));
  EXPECT_NEAR(t.rotational, 1.27e-5, 0.01e-5);
  Model frictionless = m;
  frictionless.material.friction_particle = frictionless.material.friction_wall = 0.0;
  frictionless.material.friction_bucket = 0.0;
  EXPECT_TRUE(std::isinf(timestep_limits(frictionless, r).rotational));
  Model soft_t = m;
  soft_t.material.k_s = m.material.k_n / 16;  // stiff normal, soft tangential: only half the normal bound
  EXPECT_DOUBLE_EQ(timestep_limits(soft_t, r).safe, kSafeFraction * timestep_limits(soft_t, r).critical);
  // Heavily damped, rotational / critical tends to I / m r^2 = 0.4 < 0.5: the
  // rotational bound is the tighter one.
  Model damped = m;
  damped.material.eta_n = damped.material.eta_s = 800.0;
  EXPECT_DOUBLE_EQ(timestep_limits(damped, r).safe, timestep_limits(damped, r).rotational);
  EXPECT_DOUBLE_EQ(t.min_mass, mass);
  const double ms = 0.5 * mass, g = eta / (2.0 * ms);
  EXPECT_NEAR(t.contact_time, M_PI / std::sqrt(k / ms - g * g), 1e-12);
  // Paper material, d = 12 mm (1 - 2 %): 2.49e-5 s; the default 1e-5 s is safe.
  EXPECT_NEAR(t.critical, 2.49e-5, 0.01e-5);
  EXPECT_EQ(check_timestep(m, r), "");
  // More damping, a smaller step; no damping, the undamped 2 / omega.
  Model heavy = m, none = m;
  heavy.material.eta_n = heavy.material.eta_s = 200.0;
  none.material.eta_n = none.material.eta_s = 0.0;
  EXPECT_LT(timestep_limits(heavy, r).critical, t.critical);
  EXPECT_NEAR(timestep_limits(none, r).critical, 2.0 / w, 1e-12);
  // The stiffer law sets it.
  Model stiff_t = m;
  stiff_t.material.k_s = 4.0 * k;
  EXPECT_LT(timestep_limits(stiff_t, r).critical, t.critical);
}

// The bound holds where it is computed: a damped, frictional hexagonal stack
// (coordination 6, the bound's case) stays sane at dt = critical, for light
// and heavy damping. The old formula took the damping ratio of one disc on
// one spring and, at eta = 200, allowed a guard limit above the true edge.
TEST(Timestep, StackIsStableAtTheCriticalStep) {
  for (double eta : {0.0, 8.0, 200.0}) {
    Model m = floor_model();
    m.material.eta_n = m.material.eta_s = eta;
    m.dt = timestep_limits(m, kR).critical;
    EXPECT_TRUE(stays_sane(m, lattice(m, 10, 6), 0.03)) << "eta " << eta << ", dt " << m.dt;
  }
  // And the bound is not absurdly low: well above it the stack does blow up.
  Model m = floor_model();
  m.dt = 4.0 * timestep_limits(m, kR).critical;
  EXPECT_FALSE(stays_sane(m, lattice(m, 10, 6), 0.03));
}

// With rolling resistance the rolling dashpot bounds the step too. On a
// single disc on the floor, the wall contact's rolling spring and dashpot
// alone (k_r = 2.25 k_n mu_r^2 r^2, c_r = zeta 2 sqrt((1 + f) m r^2 k_r))
// turn the disc's own I = f m r^2 (within a step its centre does not
// follow), so semi-implicit Euler is stable for dt < (2 / omega)(sqrt(1 +
// z^2) - z), omega^2 = k_r / I, z = c_r / (2 sqrt(k_r I)): at mu_r = 1,
// zeta = 1 a spin nudge dies out at 0.9 of that step, and at 1.1 of it
// grows into a jitter the slider caps, which never stops (the couple's
// work on the disc stays positive). timestep_limits takes a disc on a wall
// with Z - 1 counter-turning equal neighbours (its formula, 1e-12), which
// puts mu_r = 1, zeta = 1 below the paper's dt (so the scene is refused)
// and leaves the realistic pile's mu_r = 0.2253, zeta = 0.3 as it was
// (the rolling bound far above the springs'); without rolling resistance
// nothing changes.
TEST(Timestep, RollingDashpotBoundsTheCriticalStep) {
  const double r = 0.00588;
  Model m;
  const TimestepLimits plain = timestep_limits(m, r);
  m.material.rolling_friction = 1.0;
  m.material.rolling_damping_ratio = 1.0;
  const double mass = m.mass(r), inertia = m.inertia(r), f1 = 1 + m.inertia_factor();
  auto lim = [](double k, double c, double i) {
    const double w = std::sqrt(k / i), z = c / (2 * std::sqrt(k * i));
    return 2.0 / w * (std::sqrt(1 + z * z) - z);
  };
  auto k_r = [&](double rr) { return 2.25 * m.material.k_n * rr * rr; };
  auto c_r = [&](double rr, double ms) { return 2.0 * std::sqrt(f1 * ms * rr * rr * k_r(rr)); };
  const double pairs = 2.0 * (kCoordinationBound - 1);
  const double want = lim(k_r(r) + pairs * k_r(r / 2), c_r(r, mass) + pairs * c_r(r / 2, mass / 2), inertia);
  const TimestepLimits t = timestep_limits(m, r);
  EXPECT_NEAR(t.critical, want, 1e-12 * want);
  EXPECT_LT(t.critical, 0.25 * plain.critical);
  EXPECT_NE(check_timestep(m, r).find("rolling resistance 1 with damping ratio 1"), std::string::npos)
      << check_timestep(m, r);  // the paper's 1e-5 s is refused, naming the cause
  Model realistic;
  realistic.material.rolling_friction = 0.2253;
  EXPECT_EQ(timestep_limits(realistic, r).critical, plain.critical);
  EXPECT_EQ(timestep_limits(realistic, r).safe, plain.safe);

  // One disc on the floor, nudged: the wall's rolling dashpot alone.
  const double edge = lim(k_r(r), c_r(r, mass), inertia);
  for (const double frac : {0.9, 1.1}) {
    SCOPED_TRACE(frac);
    Model one = floor_model();
    one.material.rolling_friction = 1.0;
    one.material.rolling_damping_ratio = 1.0;
    one.material.air_drag = 0.0;
    one.dt = frac * edge;
    State s = test_fixtures::empty_state();
    s.add_particle(one, 0.0, r - mass * 9.81 / one.material.k_n, r, 0.0, 0.0, 1e-3);
    Stepper stepper;
    const int n = int(std::llround(0.05 / one.dt));
    double late = 0;  // the largest spin over the last fifth [rad/s]
    for (int k = 0; k < n; ++k) {
      stepper.step(one, s, s.bucket);
      if (k > 4 * n / 5) late = std::max(late, std::abs(s.omega[0]));
    }
    ASSERT_TRUE(test_fixtures::finite(s));
    std::printf("rolling dashpot's edge %.4g s: at %.1f of it the spin over the last 10 ms peaks at %.3g rad/s\n", edge,
                frac, late);
    if (frac < 1)
      EXPECT_LT(late, 1e-9);
    else
      EXPECT_GT(late, 1e-2);
  }
}

TEST(Timestep, SceneRefusesUnsafeDtUnlessOverridden) {
  try {
    load_scene_text("time:\n  dt: 2.0e-5\n");
    FAIL() << "dt 2e-5 s was accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key(), "time.dt");
    EXPECT_NE(std::string(e.what()).find("time.allow_unsafe_dt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("critical"), std::string::npos) << e.what();
  }
  const Scene s = load_scene_text("time:\n  dt: 2.0e-5\n  allow_unsafe_dt: true\n");
  EXPECT_EQ(s.model.dt, 2e-5);
  EXPECT_NE(s.dt_warning.find("allow_unsafe_dt"), std::string::npos);
  EXPECT_EQ(load_scene_text("time:\n  dt: 1.0e-5\n").dt_warning, "");
  // auto: t_c / 10, within the guard's limit.
  const Scene a = load_scene_text("time:\n  dt: auto\n");
  const TimestepLimits t = timestep_limits(a.model, 0.5 * a.pile.diameter * (1.0 - a.pile.size_spread));
  EXPECT_LE(a.model.dt, t.safe * (1 + 1e-12));
  EXPECT_LE(a.model.dt, t.contact_time / kAutoDtDivisor * (1 + 1e-12));
}

// ------------------------------------------------------------ profiles

// The fast profile's values are their formulas (docs/stability.md, "The
// fast profile"), on the paper's pile: dt = 0.8 x critical, the guard
// checks every 100 steps as at the paper's dt, and discs sleep below the
// jitter of the friction-capped rotational mode at the pile's full depth.
TEST(Timestep, FastProfileValuesAreTheirFormulas) {
  const Scene paper = load_scene_text("{}");
  const Scene fast = load_scene_text("numerics:\n  profile: fast\n");
  const double r_min = 0.5 * fast.pile.diameter * (1.0 - fast.pile.size_spread);
  EXPECT_EQ(paper.model.profile, Profile::kPaper);
  EXPECT_EQ(fast.model.profile, Profile::kFast);
  const TimestepLimits t = timestep_limits(paper.model, r_min);
  EXPECT_DOUBLE_EQ(fast.model.dt, kFastFraction * t.critical);
  EXPECT_NEAR(fast.model.dt, 1.99e-5, 0.01e-5);
  EXPECT_DOUBLE_EQ(timestep_limits(fast.model, r_min).safe, kFastFraction * t.critical);
  EXPECT_GT(fast.model.dt, t.rotational);  // past the rotational bound: the jitter branch
  EXPECT_NEAR(fast.guard.check_interval, 100 * fast.model.dt, 1e-15);
  const double d = fast.pile.diameter, layers = pile_height(fast.pile) / (d * std::sqrt(3.0) / 2.0);
  const double jitter = 0.93 * 9.81 * layers * fast.model.dt / 0.4;  // mu_p g n dt / (I / m r^2)
  EXPECT_NEAR(fast.model.sleep.speed, jitter, 1e-12);
  EXPECT_NEAR(fast.model.sleep.speed, 11.0e-3, 0.1e-3);
  // What the profile leaves alone.
  EXPECT_EQ(fast.guard.max_overlap_ratio, paper.guard.max_overlap_ratio);
  EXPECT_EQ(fast.guard.retry_factor, paper.guard.retry_factor);
  EXPECT_EQ(fast.model.sleep.time, paper.model.sleep.time);
  EXPECT_EQ(fast.model.sleep.bucket_margin, paper.model.sleep.bucket_margin);
  EXPECT_EQ(fast.model.sleep.wake_force, paper.model.sleep.wake_force);
  EXPECT_EQ(fast.dt_warning, "");
  // The paper profile is the schema's defaults.
  EXPECT_EQ(paper.model.dt, Model{}.dt);
  EXPECT_EQ(paper.guard.check_interval, GuardParams{}.check_interval);
  EXPECT_EQ(paper.model.sleep.speed, SleepParams{}.speed);
  // Without friction nothing jitters: the default threshold.
  const Scene smooth = load_scene_text(
      "numerics:\n  profile: fast\nmaterial:\n  friction_particle: 0\n  friction_wall: 0\n  friction_bucket: 0\n");
  EXPECT_TRUE(std::isinf(timestep_limits(smooth.model, r_min).rotational));
  EXPECT_EQ(smooth.model.sleep.speed, SleepParams{}.speed);
  // A listed pile: its height and mean diameter.
  const Scene list = load_scene_text(
      "numerics:\n  profile: fast\nparticles:\n  source: list\n"
      "  list: [[0, 0.006, 0.006, 0, 0, 0], [0, 0.3, 0.006, 0, 0, 0]]\nmotion:\n  plan: none\n");
  const double list_jitter = 0.93 * 9.81 * (0.306 / (0.012 * std::sqrt(3.0) / 2.0)) * list.model.dt / 0.4;
  EXPECT_NEAR(list.model.sleep.speed, list_jitter, 1e-12);
}

// Keys the scene sets itself win over the profile, from the file and from
// an override; the profile's limit still guards an explicit dt.
TEST(Timestep, ExplicitKeysOverrideTheProfile) {
  const Scene s = load_scene_text("numerics:\n  profile: fast\ntime:\n  dt: 1.5e-5\nsleep:\n  speed: 3.0e-3\n");
  EXPECT_EQ(s.model.dt, 1.5e-5);
  EXPECT_EQ(s.model.sleep.speed, 3e-3);
  EXPECT_NEAR(s.guard.check_interval, 100 * 1.5e-5, 1e-15);
  EXPECT_EQ(s.dt_warning, "");  // above the paper's limit, within the fast one
  const Scene o = load_scene_text("numerics:\n  profile: fast\n", {"time.dt=1.2e-5", "sleep.speed=4e-3"});
  EXPECT_EQ(o.model.dt, 1.2e-5);
  EXPECT_EQ(o.model.sleep.speed, 4e-3);
  const Scene p = load_scene_text("{}", {"numerics.profile=fast"});
  EXPECT_EQ(p.model.profile, Profile::kFast);
  EXPECT_NEAR(p.model.dt, 1.99e-5, 0.01e-5);
  // The fast limit is 0.8 x critical: 2.2e-5 s is refused, naming the profile.
  try {
    load_scene_text("numerics:\n  profile: fast\ntime:\n  dt: 2.2e-5\n");
    FAIL() << "dt 2.2e-5 s was accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key(), "time.dt");
    EXPECT_NE(std::string(e.what()).find("numerics.profile fast"), std::string::npos) << e.what();
  }
  EXPECT_NE(load_scene_text("numerics:\n  profile: fast\ntime:\n  dt: 2.2e-5\n  allow_unsafe_dt: true\n")
                .dt_warning.find("allow_unsafe_dt"),
            std::string::npos);
  // auto: t_c / 10, within the fast limit.
  const Scene a = load_scene_text("numerics:\n  profile: fast\ntime:\n  dt: auto\n");
  const TimestepLimits t = timestep_limits(a.model, 0.5 * a.pile.diameter * (1.0 - a.pile.size_spread));
  EXPECT_NEAR(a.model.dt, t.contact_time / kAutoDtDivisor, 1e-15);
  try {
    load_scene_text("numerics:\n  profile: faster\n");
    FAIL() << "an unknown profile was accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key(), "numerics.profile");
  }
}

// The profile is a choice on any scene that leaves its keys to it:
// paper.yaml says `profile` for time.dt and sleep.speed, so switching the
// profile with an override resolves to config/fast.yaml's model, field by
// field, and steps to the same state; on the paper profile paper.yaml is
// the empty scene (Table 1's dt and the default sleep speed).
TEST(Timestep, ProfileOverrideOnPaperYamlIsFastYaml) {
  const std::string dir = std::string(LOADER_DEM_SOURCE_DIR) + "/config/";
  const Scene a = load_scene_file(dir + "paper.yaml", {"numerics.profile=fast"}), b = load_scene_file(dir + "fast.yaml");
  EXPECT_EQ(a.model.profile, Profile::kFast);
  EXPECT_EQ(a.model.dt, b.model.dt);
  EXPECT_NEAR(a.model.dt, 1.99e-5, 0.01e-5);  // not the paper's 1e-5
  EXPECT_EQ(a.model.sleep.enabled, b.model.sleep.enabled);
  EXPECT_EQ(a.model.sleep.speed, b.model.sleep.speed);
  EXPECT_GT(a.model.sleep.speed, SleepParams{}.speed);
  EXPECT_EQ(a.model.sleep.time, b.model.sleep.time);
  EXPECT_EQ(a.model.sleep.bucket_margin, b.model.sleep.bucket_margin);
  EXPECT_EQ(a.model.sleep.wake_force, b.model.sleep.wake_force);
  EXPECT_EQ(a.guard.check_interval, b.guard.check_interval);
  EXPECT_EQ(a.guard.max_overlap_ratio, b.guard.max_overlap_ratio);
  EXPECT_EQ(a.guard.max_bucket_speed, b.guard.max_bucket_speed);
  EXPECT_EQ(a.guard.policy, b.guard.policy);
  EXPECT_EQ(a.dt_warning, b.dt_warning);
  // Everything else the physics reads: the same pile, stepped the same (a
  // small one, settled briefly, to keep the test short).
  const std::vector<std::string> small = {"pile.count=40", "pile.settle_time=0.02"};
  std::vector<std::string> sets = small;
  sets.push_back("numerics.profile=fast");
  PreparedScene pa = prepare_scene(load_scene_file(dir + "paper.yaml", sets));
  PreparedScene pb = prepare_scene(load_scene_file(dir + "fast.yaml", small));
  EXPECT_EQ(pa.model.dt, pb.model.dt);
  ASSERT_EQ(pa.state.hash(), pb.state.hash());
  GuardedStepper ga(pa.model, a.guard), gb(pb.model, b.guard);
  ASSERT_TRUE(ga.advance(pa.state, 0.01, pa.trajectory));
  ASSERT_TRUE(gb.advance(pb.state, 0.01, pb.trajectory));
  EXPECT_EQ(pa.state.hash(), pb.state.hash());
  // The paper profile: paper.yaml and an empty scene resolve alike.
  const Scene p = load_scene_file(dir + "paper.yaml"), e = load_scene_text("{}");
  EXPECT_EQ(p.model.dt, 1e-5);
  EXPECT_EQ(p.model.dt, e.model.dt);
  EXPECT_EQ(p.model.sleep.speed, 2e-3);
  EXPECT_EQ(p.model.sleep.speed, e.model.sleep.speed);
  EXPECT_EQ(p.guard.check_interval, e.guard.check_interval);
  // `profile` written out is the same as leaving the key out; a number wins.
  EXPECT_EQ(load_scene_text("numerics:\n  profile: fast\ntime:\n  dt: profile\n").model.dt, b.model.dt);
  EXPECT_EQ(load_scene_file(dir + "paper.yaml", {"numerics.profile=fast", "time.dt=1.5e-5"}).model.dt, 1.5e-5);
  try {
    load_scene_text("time:\n  dt: fast\n");
    FAIL() << "dt: fast was accepted";
  } catch (const SceneError& err) {
    EXPECT_EQ(err.key(), "time.dt");
    EXPECT_NE(std::string(err.what()).find("profile or a number"), std::string::npos) << err.what();
  }
}

// config/fast.yaml (the paper's scene with the fast profile) through the
// guard, as dem_run steps it: the first second of the scoop, into the pile,
// with no recovery and the overlaps of the paper's dt (bench/results runs
// the whole scoop).
TEST(Timestep, FastProfileRunsThePaperScoopWithoutRecovery) {
  const Scene scene = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/fast.yaml",
                                      {"output.particle_rate=0"});
  PreparedScene p = prepare_scene(scene);
  ASSERT_EQ(p.state.size(), 374);
  GuardedStepper g(p.model, scene.guard);
  double max_overlap = 0, peak_fx = 0;
  int64_t steps = 0;
  const bool ok = g.advance(p.state, 1.0, [&](double t) { return p.trajectory.pose_at(t); },
                            [&](const StepRecord& r) {
                              ++steps;
                              max_overlap = std::max(max_overlap, r.report.max_overlap_ratio);
                              ASSERT_TRUE(std::isfinite(r.report.fx) && std::isfinite(r.report.fy));
                              peak_fx = std::max(peak_fx, std::abs(r.report.fx));
                            });
  ASSERT_TRUE(ok) << g.status().message;
  EXPECT_EQ(g.status().recoveries, 0) << g.status().message;
  EXPECT_EQ(g.status().removed, 0);
  EXPECT_EQ(g.status().dt, p.model.dt);
  EXPECT_NEAR(double(steps), 1.0 / p.model.dt, 1.0);
  // The paper's dt reaches about 0.003 r here (bench/results); the guard's
  // limit is 0.2 r.
  EXPECT_LT(max_overlap, 0.02);
  EXPECT_GT(peak_fx, 0.1);  // the bucket is in the pile [N]
}

TEST(Timestep, SummaryReportsCriticalAndSafeDt) {
  const std::string dir = ::testing::TempDir() + "/guard_summary";
  Scene scene = load_scene_text("particles:\n  source: list\n  list: [[0.0, 0.006, 0.006, 0, 0, 0]]\n"
                                "motion:\n  plan: none\ntime:\n  duration: 0.001\noutput:\n  particle_rate: 0\n");
  PreparedScene p = prepare_scene(scene);
  run_scene(scene, p, dir, "inline");
  std::ifstream in(dir + "/summary.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string j = ss.str();
  const TimestepLimits t = timestep_limits(p.model, 0.006);
  for (const char* key : {"\"critical_dt_s\": ", "\"safe_dt_s\": ", "\"rotational_dt_s\": ", "\"contact_time_s\": "})
    ASSERT_NE(j.find(key), std::string::npos) << key << " missing from " << j;
  const size_t at = j.find("\"critical_dt_s\": ") + std::string("\"critical_dt_s\": ").size();
  EXPECT_NEAR(std::stod(j.substr(at)), t.critical, 1e-6 * t.critical);
}

}  // namespace
}  // namespace loader_dem
