// Candidates files (include/loader_dem/candidates.h), plan_motion (scene.h)
// and dem_predict, against hostile input: every bad entry is refused naming
// its index, id and key, and dem_predict then writes nothing.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "loader_dem/candidates.h"
#include "loader_dem/checkpoint.h"
#include "loader_dem/metrics.h"
#include "loader_dem/scene_file.h"

namespace loader_dem {
namespace {

namespace fs = std::filesystem;

const std::string kPaper = std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml";

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string paper_text() { return read_scene_file(kPaper); }

// The error text of loading `yaml` as a candidates file ("" when it loads).
std::string refusal(const std::string& yaml) {
  try {
    load_candidates_text(yaml, paper_text());
  } catch (const CandidatesError& e) {
    return e.what();
  }
  return "";
}

TEST(Candidates, EntriesApplyTheirMotionBlockOnTheScene) {
  const auto c = load_candidates_text(
      "- id: a\n  motion: {depth: 0.05, lift_angle_deg: 70}\n"
      "- id: b\n  motion:\n    plan: waypoints\n    waypoints: [[0, 0, 0.01, 0], [1, 0.1, 0.01, 0]]\n",
      paper_text(), {"motion.lift_speed=0.07"});
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].id, "a");
  EXPECT_EQ(c[0].scene.depth, 0.05);
  EXPECT_EQ(c[0].scene.lift_angle_deg, 70.0);
  EXPECT_EQ(c[0].scene.lift_speed, 0.07);  // the scene's (with its override), not given by the entry
  EXPECT_EQ(c[1].scene.motion, MotionKind::kWaypoints);
  ASSERT_EQ(c[1].scene.waypoints.size(), 2u);
  EXPECT_EQ(c[1].scene.waypoints[1].pose.x, 0.1);
}

// The scene is parsed once for all the candidates, and a candidate's scene
// holds no copy of a listed pile (K copies, each parsed again, for a large
// list); the first candidate still checks the list, and each its own block.
TEST(Candidates, AListedSceneIsParsedOnceAndNotCopiedPerCandidate) {
  std::ostringstream scene;
  scene << "particles:\n  source: list\n  list: [";
  for (int i = 0; i < 2000; ++i)
    scene << (i ? ", " : "") << "[" << -0.45 + 0.013 * (i % 100) << ", " << 0.006 + 0.013 * (i / 100) << ", 0.006, 0, 0, 0]";
  scene << "]\n";
  std::string cands;
  for (int k = 0; k < 64; ++k) cands += "- {id: c" + std::to_string(k) + ", motion: {depth: 0.0" + std::to_string(k % 9 + 1) + "}}\n";
  const auto c = load_candidates_text(cands, scene.str());
  ASSERT_EQ(c.size(), 64u);
  for (const auto& m : c) EXPECT_TRUE(m.scene.particles.empty()) << m.id;
  EXPECT_EQ(c[10].scene.depth, 0.02);
  EXPECT_FALSE(c[10].scene.use_pile);
  EXPECT_EQ(load_scene_text(scene.str()).particles.size(), 2000u);  // the scene itself keeps its list
  // A bad block is named as before; a bad list (two discs on one centre) by the first candidate.
  try {
    load_candidates_text(cands + "- {id: bad, motion: {depth: .nan}}\n", scene.str());
    ADD_FAILURE() << "accepted";
  } catch (const CandidatesError& e) {
    EXPECT_NE(std::string(e.what()).find("candidates[64] (id 'bad')"), std::string::npos) << e.what();
  }
  const std::string twin = "particles:\n  source: list\n  list: [[0.1, 0.1, 0.01, 0, 0, 0], [0.1, 0.1, 0.01, 0, 0, 0]]\n";
  EXPECT_THROW(load_candidates_text("- {id: a, motion: {}}\n", twin), CandidatesError);
}

TEST(Candidates, BadEntriesAreRefusedByIndexIdAndKey) {
  struct Case { const char* yaml; std::vector<std::string> want; };
  const Case cases[] = {
      {"{a: 1}", {"root must be a list"}},
      {"[]", {"empty"}},
      {"- 3", {"candidates[0]", "mapping"}},
      {"- {id: a, motion: {}}\n- {id: b, motion: {depth: 0.1, depth: 0.2}}", {"candidates[1]", "depth", "duplicate"}},
      {"- {id: a, motion: {}, colour: red}", {"candidates[0] (id 'a')", "unknown key 'colour'"}},
      {"- {id: a, motion: {depht: 0.1}}", {"candidates[0] (id 'a')", "unknown key 'motion.depht'"}},
      {"- {id: ../up, motion: {}}", {"candidates[0]", "key 'id'"}},
      {"- {id: a, motion: {}}\n- {id: a, motion: {}}", {"candidates[1] (id 'a')", "key 'id'", "another candidate"}},
      {"- {motion: {}}", {"candidates[0]", "key 'id'"}},
      {"- {id: a}", {"candidates[0] (id 'a')", "key 'motion'"}},
      {"- {id: a, motion: {depth: -1}}", {"candidates[0] (id 'a')", "motion.depth"}},
      {"- {id: a, motion: {lift_angle_deg: .nan}}", {"candidates[0] (id 'a')", "motion.lift_angle_deg"}},
      {"- {id: a, motion: {plan: dig}}", {"candidates[0] (id 'a')", "motion.plan"}},
      {"- {id: a, motion: [1, 2]}", {"candidates[0] (id 'a')", "key 'motion'"}},
      {"- {id: a, motion: {}}\n- [", {"candidates file"}},
      // A key the plan does not read: the scene's scoop ran instead of the waypoints, unsaid.
      {"- {id: a, motion: {waypoints: [[0, 0, 0, 0], [1, 0.1, 0, 0]]}}", {"candidates[0] (id 'a')", "motion.waypoints", "plan scoop"}},
      {"- {id: a, motion: {plan: waypoints, waypoints: [[0, 0, 0, 0], [1, 0.1, 0, 0]], depth: 0.1}}",
       {"candidates[0] (id 'a')", "motion.depth", "plan waypoints"}},
      {"- {id: a, motion: {plan: none, lift_speed: 0.1}}", {"candidates[0] (id 'a')", "motion.lift_speed", "plan none"}},
      // An id is a field of candidates.csv and a string of summary.json: a ',' or '"' shifted the
      // row's columns, and bytes that are not UTF-8 became U+FFFD there, so a rerun refused the folder.
      {"- {id: \"a,b\", motion: {}}", {"candidates[0]", "key 'id'", "','"}},
      {"- {id: 'q\"x', motion: {}}", {"candidates[0]", "key 'id'", "'\"'"}},
      {"- {id: \"a\xff\", motion: {}}", {"candidates[0]", "key 'id'", "UTF-8"}},
  };
  for (const Case& c : cases) {
    const std::string why = refusal(c.yaml);
    EXPECT_FALSE(why.empty()) << c.yaml;
    for (const std::string& w : c.want) EXPECT_NE(why.find(w), std::string::npos) << c.yaml << "\n -> " << why;
  }
  std::string many;
  for (std::size_t k = 0; k <= kMaxCandidates; ++k) many += "- {id: c" + std::to_string(k) + ", motion: {}}\n";
  EXPECT_NE(refusal(many).find("more than"), std::string::npos);
  // A NUL ended the file for yaml-cpp: the entry after it went unread.
  EXPECT_NE(refusal("- {id: a, motion: {}}\n" + std::string(1, '\0') + "- {id: a, motion: {}}\n").find("NUL"),
            std::string::npos);
  // A scene without a bucket moves nothing: every candidate would be the same run.
  try {
    load_candidates_text("- {id: a, motion: {depth: 0.1}}\n", paper_text(), {"bucket.enabled=false"});
    ADD_FAILURE() << "accepted without a bucket";
  } catch (const CandidatesError& e) {
    EXPECT_NE(std::string(e.what()).find("bucket.enabled"), std::string::npos) << e.what();
  }
  // Spaces and UTF-8 text are plain names.
  EXPECT_EQ(refusal("- {id: \"deep 60 \u00e9\", motion: {}}"), "");
}

TEST(Candidates, PlanMotionOfTheScenesOwnMotionIsItsTrajectory) {
  const Scene scene = load_scene_file(kPaper, {"pile.count=40", "pile.settle_time=0.05"});
  const PreparedScene p = prepare_scene(scene);
  const Trajectory t = plan_motion(scene, p, scene);
  ASSERT_EQ(t.points().size(), p.trajectory.points().size());
  for (std::size_t k = 0; k < t.points().size(); ++k) {
    EXPECT_NEAR(t.points()[k].t, p.trajectory.points()[k].t, 1e-12);
    EXPECT_NEAR(t.points()[k].pose.x, p.trajectory.points()[k].pose.x, 1e-12);
    EXPECT_NEAR(t.points()[k].pose.y, p.trajectory.points()[k].pose.y, 1e-12);
  }
  // A deeper candidate on the same pile: the same start and toe, D further.
  Scene deeper = scene;
  deeper.depth = 0.09;
  const Trajectory d = plan_motion(scene, p, deeper);
  EXPECT_NEAR(d.points()[0].pose.x, p.trajectory.points()[0].pose.x, 1e-12);
  EXPECT_NEAR(d.points()[2].pose.x, p.plan.toe_x + 0.09, 1e-12);
  Scene steep = scene;
  steep.lift_angle_deg = p.plan.alpha * 180 / M_PI - 1;
  EXPECT_THROW(plan_motion(scene, p, steep), std::invalid_argument);
}

// ------------------------------------------------------------ dem_predict

struct Result {
  int status = -1;
  std::string err;
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

class DemPredict : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/loader_dem_predict_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  // A small pile and fast scoops: a run of seconds.
  Result run(const fs::path& cands, const std::string& extra = "") {
    const fs::path err = dir_ / "stderr.txt";
    const std::string cmd = "timeout 120 " + quote(LOADER_DEM_DEM_PREDICT) + " " + quote(kPaper) +
                            " --candidates " + quote(cands.string()) + " --out " + quote(out().string()) +
                            " --set pile.count=60 --set pile.settle_time=0.1 --set motion.penetration_speed=0.5"
                            " --set motion.lift_speed=0.5 " + extra + " > /dev/null 2> " + quote(err.string());
    const int raw = std::system(cmd.c_str());
    return Result{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, read_text(err)};
  }
  fs::path out() const { return dir_ / "out"; }
  // --out or anything beside it (a temporary sibling) other than the
  // test's own inputs.
  bool wrote_anything() const {
    for (const auto& e : fs::directory_iterator(dir_)) {
      const std::string ext = e.path().extension().string();
      if (e.path().filename() != "stderr.txt" && ext != ".yaml" && ext != ".ckpt") return true;
    }
    return false;
  }
  // The names under out(), relative, sorted.
  std::vector<std::string> listing() const {
    std::vector<std::string> v;
    for (const auto& e : fs::recursive_directory_iterator(out())) v.push_back(fs::relative(e.path(), out()).string());
    std::sort(v.begin(), v.end());
    return v;
  }
  fs::path dir_;
};

TEST_F(DemPredict, WritesEveryOutputWithTheIssuesColumns) {
  const fs::path c = write("c.yaml", "- {id: shallow, motion: {depth: 0.03}}\n- {id: deep, motion: {depth: 0.06, lift_angle_deg: 70}}\n");
  const Result r = run(c, "--threads 2");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = read_text(out() / "candidates.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "id,sim_seconds,wall_seconds,peak_resistive_force_N,mean_resistive_force_N,work_J,"
            "payload_kg,fill_ratio,spilled_kg,max_torque_Nm,guard_ok");
  EXPECT_NE(csv.find("\nshallow,"), std::string::npos);
  EXPECT_NE(csv.find("\ndeep,"), std::string::npos);
  for (const char* id : {"shallow", "deep"}) {
    const std::string f = read_text(out() / id / "forces.csv");
    EXPECT_EQ(f.substr(0, f.find('\n')), "t,x_over_L,bucket_x,bucket_y,bucket_angle,fx,fy,torque,fx_width,fy_width");
    EXPECT_GT(std::count(f.begin(), f.end(), '\n'), 10);
  }
  const nlohmann::json j = nlohmann::json::parse(read_text(out() / "summary.json"));
  ASSERT_EQ(j.at("candidates").size(), 2u);
  EXPECT_EQ(j.at("candidates")[1].at("id"), "deep");
  EXPECT_EQ(j.at("threads").get<int>(), 2);
  const double total = j.at("sim_seconds_total").get<double>(), wall = j.at("wall_seconds").get<double>();
  EXPECT_NEAR(total, j.at("candidates")[0].at("sim_seconds").get<double>() + j.at("candidates")[1].at("sim_seconds").get<double>(), 1e-9);
  EXPECT_NEAR(j.at("candidate_seconds_per_wall_second").get<double>(), total / wall, 1e-6 * total / wall);
  // The deeper scoop carries more and costs more work.
  EXPECT_GT(j.at("candidates")[1].at("work_J").get<double>(), j.at("candidates")[0].at("work_J").get<double>());
  // `metrics` describes every metric, in the library's order, and every
  // candidate row carries each of them (what plot_candidates.py draws).
  const nlohmann::json& metrics = j.at("metrics");
  ASSERT_EQ(metrics.size(), kMetricCount);
  for (std::size_t k = 0; k < kMetricCount; ++k) {
    EXPECT_EQ(metrics[k].at("key"), kMetricFields[k].key);
    EXPECT_EQ(metrics[k].at("name"), kMetricFields[k].name);
    EXPECT_EQ(metrics[k].at("unit"), kMetricFields[k].unit);
    for (const auto& row : j.at("candidates")) EXPECT_TRUE(row.contains(kMetricFields[k].key)) << kMetricFields[k].key;
  }
  EXPECT_TRUE(fs::exists(out() / "candidates.png"));
}

// --share-tolerance: the deeper scoop shares the shallower one's
// penetration (its line, at its speed), the shallower one leads and keeps
// its run alone's forces, and summary.json says what was shared.
TEST_F(DemPredict, ShareToleranceSharesTheShallowerPenetration) {
  const fs::path c = write("c.yaml", "- {id: shallow, motion: {depth: 0.03}}\n- {id: deep, motion: {depth: 0.06}}\n");
  ASSERT_EQ(run(c, "--no-plot").status, 0);
  const std::string alone = read_text(out() / "shallow" / "forces.csv");
  const nlohmann::json j0 = nlohmann::json::parse(read_text(out() / "summary.json"));
  EXPECT_EQ(j0.at("share_tolerance").get<double>(), 0.0);
  EXPECT_EQ(j0.at("steps_shared").get<int64_t>(), 0);
  std::error_code ec;
  fs::remove_all(out(), ec);
  const Result r = run(c, "--no-plot --share-tolerance 1e-9");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(out() / "summary.json"));
  EXPECT_EQ(j.at("share_tolerance").get<double>(), 1e-9);
  EXPECT_GT(j.at("steps_shared").get<int64_t>(), 0);
  EXPECT_EQ(j.at("steps_total").get<int64_t>(), j0.at("steps_total").get<int64_t>() - j.at("steps_shared").get<int64_t>());
  EXPECT_EQ(read_text(out() / "shallow" / "forces.csv"), alone);
}

// --from a checkpoint of the settled pile: the same candidates from the
// same state give the same rows (all but the wall time).
TEST_F(DemPredict, FromACheckpointOfTheSettledPileGivesTheSameResults) {
  const Scene scene = load_scene_file(kPaper, {"pile.count=60", "pile.settle_time=0.1", "motion.penetration_speed=0.5",
                                               "motion.lift_speed=0.5"});
  const PreparedScene p = prepare_scene(scene);
  save_checkpoint((dir_ / "settled.ckpt").string(), p.model, p.state);
  const fs::path c = write("c.yaml", "- {id: a, motion: {depth: 0.04}}\n");
  ASSERT_EQ(run(c).status, 0);
  const std::string plain = read_text(out() / "a" / "forces.csv");
  const nlohmann::json j0 = nlohmann::json::parse(read_text(out() / "summary.json"));
  const Result r = run(c, "--from " + quote((dir_ / "settled.ckpt").string()));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_text(out() / "a" / "forces.csv"), plain);
  const nlohmann::json j1 = nlohmann::json::parse(read_text(out() / "summary.json"));
  EXPECT_EQ(j1.at("start_hash"), j0.at("start_hash"));
  EXPECT_EQ(j1.at("candidates")[0].at("work_J"), j0.at("candidates")[0].at("work_J"));
  // A file that is no checkpoint is bad input, and nothing is written.
  std::error_code ec;
  fs::remove_all(out(), ec);
  const fs::path junk = write("junk.ckpt", "not a checkpoint");
  EXPECT_EQ(run(c, "--from " + quote(junk.string())).status, 2);
  EXPECT_FALSE(fs::exists(out() / "candidates.csv"));
}

TEST_F(DemPredict, BadInputExitsTwoNamingTheCandidateAndWritesNothing) {
  struct Case { const char* yaml; const char* extra; std::vector<std::string> want; };
  const Case cases[] = {
      {"- {id: a, motion: {}}\n- {id: b, motion: {depth: 0.1, depth: 0.2}}\n", "", {"candidates[1]", "depth"}},
      {"- {id: a, motion: {speed: 1}}\n", "", {"candidates[0] (id 'a')", "motion.speed"}},
      // A start away from where the settled pile left the bucket: what to change, with the values.
      {"- {id: a, motion: {}}\n- {id: far, motion: {start_gap: 0.2}}\n", "",
       {"candidates[1] (id 'far')", "key 'motion.start_gap'", "the bucket is at x = ", "leave motion.start_gap at "
        "the scene's 0.02 m (this candidate has 0.2 m)"}},
      {"- {id: w, motion: {plan: waypoints, waypoints: [[0, 0.3, 0.05, 0], [1, 0.4, 0.05, 0]]}}\n", "",
       {"candidates[0] (id 'w')", "key 'motion.waypoints'", "make motion.waypoints[0] [0, "}},
      {"- {id: a, motion: {}}\n", "--max-total-seconds 0.01", {"max_total_seconds"}},
      {"- {id: summary.json, motion: {}}\n", "", {"summary.json"}},
      // Settling over kMaxSettleSteps (5e8 steps here), refused before the pile is built.
      {"- {id: a, motion: {}}\n", "--set time.dt=1e-9 --set pile.settle_time=0.5",
       {"settling the pile takes up to 5e+08 steps", "pile.settle_time", "time.dt"}},
      // A pile whose settling is within the steps but not the disc-steps (2e5 x 3e5).
      {"- {id: a, motion: {}}\n", "--set pile.count=200000 --set pile.settle_time=3 --set domain.x_max=20 --set domain.y_max=20",
       {"settling the pile takes up to 6e+10 disc-steps", "pile.count", "pile.settle_time", "time.dt"}},
      // Hostile files, each refused before anything runs.
      {"{id: a, motion: {}}\n", "", {"list"}},
      {"[]\n", "", {"empty"}},
      {"\n", "", {"candidates"}},
      {"- {motion: {depth: 0.04}}\n", "", {"candidates[0]", "key 'id'"}},
      {"- {id: a, motion: {}}\n- {id: a, motion: {depth: 0.05}}\n", "", {"candidates[1] (id 'a')", "key 'id'"}},
      {"- {id: a/b, motion: {}}\n", "", {"candidates[0]", "key 'id'"}},
      {"- {id: '..', motion: {}}\n", "", {"candidates[0]", "key 'id'"}},
      {"- {id: a, motion: {}, colour: red}\n", "", {"candidates[0] (id 'a')", "colour"}},
      {"- {id: a, motion: {depth: .nan}}\n", "", {"candidates[0] (id 'a')", "motion.depth"}},
      {"- {id: a, motion: {lift_speed: .inf}}\n", "", {"candidates[0] (id 'a')", "motion.lift_speed"}},
      {"- {id: a, motion: {depth: 1e300}}\n", "", {"candidates[0] (id 'a')", "motion.depth"}},
      {"- {id: a, motion: {plan: waypoints, waypoints: [[0, 0, 0, 0], [1, 0.1, 0, 0], [0.5, 0.2, 0, 0]]}}\n", "",
       {"candidates[0] (id 'a')", "motion.waypoints"}},
      {"- {id: a, motion: {plan: waypoints, waypoints: [[0, 0, 0, 0], [1, 1e300, 0, 0]]}}\n", "",
       {"candidates[0] (id 'a')", "motion"}},
      // A plan longer than the intake's horizon, one longer than the budget.
      {"- {id: long, motion: {plan: waypoints, waypoints: [[1, 0, 0, 0], [5000, 0.1, 0, 0]]}}\n", "",
       {"candidates[0] (id 'long')", "motion", "max_horizon"}},
      {"- {id: a, motion: {}}\n- {id: long, motion: {plan: waypoints, waypoints: [[1, 0, 0, 0], [3000, 0.1, 0, 0]]}}\n",
       "", {"max_total_seconds", "candidates[1] (id 'long')", "key 'motion'"}},
      {"- {id: a, motion: {}}\n- {id: b, motion: {}}\n", "--max-total-seconds 0.3", {"max_total_seconds"}},
      {"- {id: a, motion: {}}\n", "--share-tolerance -1e-9", {"--share-tolerance", "expected a number >= 0"}},
      {"- {id: a, motion: {}}\n", "--share-tolerance nan", {"--share-tolerance", "expected a number >= 0"}},
      {"- {id: a, motion: {}}\n", "--share-tolerance 0.01", {"--share-tolerance", "at most 0.001"}},
  };
  for (const Case& c : cases) {
    const fs::path f = write("c.yaml", c.yaml);
    const Result r = run(f, c.extra);
    EXPECT_EQ(r.status, 2) << c.yaml << r.err;
    for (const std::string& w : c.want) EXPECT_NE(r.err.find(w), std::string::npos) << c.yaml << "\n -> " << r.err;
    EXPECT_FALSE(wrote_anything()) << c.yaml;
    std::error_code ec;
    fs::remove_all(out(), ec);
  }
  EXPECT_EQ(run(dir_ / "missing.yaml").status, 2);
  EXPECT_FALSE(wrote_anything());
}

// A rerun replaces a previous result as a whole: no folder of a candidate
// the new run does not have is left looking like a result, and nothing is
// left beside --out.
TEST_F(DemPredict, ARerunReplacesThePreviousResultAsAWhole) {
  ASSERT_EQ(run(write("c2.yaml", "- {id: a, motion: {depth: 0.03}}\n- {id: b, motion: {depth: 0.04}}\n"),
                "--no-plot").status, 0);
  EXPECT_EQ(listing(), (std::vector<std::string>{"a", "a/forces.csv", "b", "b/forces.csv", "candidates.csv",
                                                 "summary.json"}));
  const Result r = run(write("c1.yaml", "- {id: a, motion: {depth: 0.05}}\n"), "--no-plot");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(listing(), (std::vector<std::string>{"a", "a/forces.csv", "candidates.csv", "summary.json"}));
  const nlohmann::json j = nlohmann::json::parse(read_text(out() / "summary.json"));
  ASSERT_EQ(j.at("candidates").size(), 1u);
  std::vector<std::string> beside;
  for (const auto& e : fs::directory_iterator(dir_)) beside.push_back(e.path().filename().string());
  std::sort(beside.begin(), beside.end());
  EXPECT_EQ(beside, (std::vector<std::string>{"c1.yaml", "c2.yaml", "out", "stderr.txt"}));
  // An empty folder is taken as it is.
  fs::remove_all(out());
  fs::create_directory(out());
  EXPECT_EQ(run(dir_ / "c1.yaml", "--no-plot").status, 0);
  EXPECT_TRUE(fs::exists(out() / "a" / "forces.csv"));
}

// A run stopped after it wrote its outputs (here by a signal while it draws
// the plot) leaves the previous result exactly as it was: the new one is
// only ever beside it until it is whole.
TEST_F(DemPredict, AnInterruptedRunLeavesThePreviousResult) {
  const fs::path c = write("c.yaml", "- {id: a, motion: {depth: 0.03}}\n- {id: b, motion: {depth: 0.04}}\n");
  ASSERT_EQ(run(c, "--no-plot").status, 0);
  const auto listed = listing();
  const std::string csv = read_text(out() / "candidates.csv"), a = read_text(out() / "a" / "forces.csv");
  // The "plot script" ends the whole run (timeout's process group) with SIGTERM.
  const fs::path killer = write("killer.py", "import os, signal\nos.killpg(0, signal.SIGTERM)\n");
  setenv("LOADER_DEM_PLOT_CANDIDATES", killer.c_str(), 1);
  const Result r = run(write("c1.yaml", "- {id: z, motion: {depth: 0.05}}\n"));
  unsetenv("LOADER_DEM_PLOT_CANDIDATES");
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(listing(), listed);
  EXPECT_EQ(read_text(out() / "candidates.csv"), csv);
  EXPECT_EQ(read_text(out() / "a" / "forces.csv"), a);
  EXPECT_FALSE(fs::exists(out() / "z"));
  // It was stopped with the new result whole in its hidden sibling.
  int siblings = 0;
  for (const auto& e : fs::directory_iterator(dir_))
    if (e.path().filename().string().rfind(".out.dem_predict-", 0) == 0) {
      ++siblings;
      EXPECT_TRUE(fs::exists(e.path() / "z" / "forces.csv")) << e.path();
      EXPECT_TRUE(fs::exists(e.path() / "summary.json")) << e.path();
    }
  EXPECT_EQ(siblings, 1);
}

// A folder holding anything dem_predict does not write is refused (exit 2)
// and left exactly as it was.
// An --out the outputs cannot be written under (a name too long for the
// file system beside its temporary, a path past PATH_MAX with a candidate's
// forces.csv): exit 2 before anything runs, and the folders made on the
// way are gone. Both exited 1 once the whole batch had run.
TEST_F(DemPredict, AnOutThatCannotHoldTheOutputsIsRefusedBeforeRunning) {
  const fs::path c = write("c.yaml", "- {id: " + std::string(250, 'i') + ", motion: {depth: 0.04}}\n");
  std::string deep;
  for (int k = 0; k < 1900; ++k) deep += "d/";
  for (const fs::path& o : {dir_ / std::string(250, 'a'), dir_ / (deep + "x")}) {
    const Result r = run(c, "--no-plot --out " + quote(o.string()));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("running"), std::string::npos) << "ran first: " << r.err;
    EXPECT_FALSE(wrote_anything());
  }
}

TEST_F(DemPredict, AFolderWithOtherFilesIsRefusedAndKept) {
  const fs::path c = write("c.yaml", "- {id: a, motion: {depth: 0.04}}\n");
  ASSERT_EQ(run(c, "--no-plot").status, 0);
  const std::string before = read_text(out() / "a" / "forces.csv");
  struct Case { const char* what; fs::path path; };
  for (const Case& k : {Case{"a user's file", out() / "notes.txt"}, Case{"a file in a candidate's folder", out() / "a" / "plot.svg"},
                        Case{"a folder no candidate had", out() / "old" / "forces.csv"}}) {
    fs::create_directories(k.path.parent_path());
    std::ofstream(k.path) << "mine";
    const auto listed = listing();
    const Result r = run(c, "--no-plot");
    EXPECT_EQ(r.status, 2) << k.what;
    EXPECT_NE(r.err.find("dem_predict does not write"), std::string::npos) << k.what << ": " << r.err;
    EXPECT_EQ(listing(), listed) << k.what;
    EXPECT_EQ(read_text(k.path), "mine") << k.what;
    EXPECT_EQ(read_text(out() / "a" / "forces.csv"), before) << k.what;
    fs::remove(k.path);
    if (k.path.parent_path() != out() && k.path.parent_path() != out() / "a") fs::remove(k.path.parent_path());
  }
  // A folder of other things altogether, a file, a link: refused, untouched.
  const fs::path other = dir_ / "other";
  fs::create_directory(other);
  std::ofstream(other / "thesis.tex") << "mine";
  const std::string cmd_out = "--no-plot";
  fs::rename(out(), dir_ / "kept");
  fs::create_directory_symlink(dir_ / "kept", out());
  Result r = run(c, cmd_out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("symbolic link"), std::string::npos) << r.err;
  fs::remove(out());
  fs::rename(other, out());
  r = run(c, cmd_out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("thesis.tex"), std::string::npos) << r.err;
  EXPECT_EQ(read_text(out() / "thesis.tex"), "mine");
}

}  // namespace
}  // namespace loader_dem
