// Scene files (scene_file.h): config/paper.yaml gives Table 1, documents
// every schema key, and bad input is rejected with the key that is wrong -
// by the loader and by the dem_run binary, which then writes nothing.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "loader_dem/scene_file.h"
#include "loader_dem/timestep.h"

namespace loader_dem {
namespace {

namespace fs = std::filesystem;

const std::string kPaper = std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml";

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Table 1 in SI (exact: the values are typed in the file).
TEST(Scene, PaperYamlGivesTable1) {
  const Scene s = load_scene_file(kPaper);
  const Material& m = s.model.material;
  EXPECT_EQ(s.model.dt, 1e-5);               // time interval 0.00001 s
  EXPECT_EQ(s.pile.count, 374);              // number of particles
  EXPECT_EQ(s.pile.diameter, 0.012);         // 12 mm
  EXPECT_EQ(s.pile.slope_deg, 34.0);         // 34 degrees
  EXPECT_EQ(m.density, 2500.0);              // 2.5 g/cm^3
  EXPECT_EQ(m.friction_bucket, 0.59);        // bucket-particle
  EXPECT_EQ(m.friction_particle, 0.93);      // particle-particle
  EXPECT_EQ(m.k_n, 5.0e5);                   // 5.0e8 g/s^2
  EXPECT_EQ(m.eta_n, 8.0);                   // 8000 g/s
  EXPECT_EQ(m.air_drag, 0.1);                // 100 g/s
  EXPECT_EQ(s.model.gravity.y(), -9.81);
  EXPECT_EQ(s.model.gravity.x(), 0.0);
  EXPECT_EQ(s.penetration_speed, 0.05);      // 5 cm/s
  EXPECT_EQ(s.lift_speed, 0.05);             // 5 cm/s
  EXPECT_TRUE(s.use_pile);
  EXPECT_TRUE(s.walls_auto);
  EXPECT_EQ(s.motion, MotionKind::kScoop);
  EXPECT_TRUE(s.dt_warning.empty());
}

// Every schema key appears in paper.yaml as `name:` text under its section
// (and as a YAML node there), and every key in paper.yaml is in the schema
// (the file loads, so check_known accepted all of it).
TEST(Scene, EverySchemaKeyDocumentedInPaperYaml) {
  const std::string text = read_text(kPaper);
  ASSERT_FALSE(text.empty());
  const YAML::Node root = YAML::LoadFile(kPaper);
  // Split into top-level blocks: "section:" at column 0 up to the next one.
  std::map<std::string, std::string> block;
  std::string current;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::smatch mt;
    if (std::regex_search(line, mt, std::regex("^([A-Za-z_]+):"))) current = mt[1];
    block[current] += line + "\n";
  }
  for (const SchemaKey& k : scene_schema()) {
    const std::string key = k.key;
    const auto dot = key.find('.');
    if (dot == std::string::npos) {
      EXPECT_TRUE(std::regex_search(text, std::regex("(^|\n)" + key + ":"))) << key;
      EXPECT_TRUE(root[key].IsDefined()) << key;
      continue;
    }
    const std::string section = key.substr(0, dot), name = key.substr(dot + 1);
    ASSERT_EQ(name.find('.'), std::string::npos) << key;  // schema is two levels deep
    ASSERT_TRUE(block.count(section)) << "section " << section << " missing for " << key;
    EXPECT_TRUE(std::regex_search(block[section], std::regex("\n[ ]+" + name + ":"))) << key;
    EXPECT_TRUE(root[section][name].IsDefined()) << key;
  }
  EXPECT_NO_THROW(load_scene_file(kPaper));
}

// paper.yaml states each default; the schema's fallback is the same value,
// so an empty scene equals paper.yaml wherever a number is given (1e-12).
TEST(Scene, PaperYamlValuesAreTheSchemaDefaults) {
  const YAML::Node root = YAML::LoadFile(kPaper);
  for (const SchemaKey& k : scene_schema()) {
    if (k.type != KeyType::kNumber && k.type != KeyType::kInteger && k.type != KeyType::kBool &&
        k.type != KeyType::kChoice && k.type != KeyType::kNumberOrAuto)
      continue;
    const std::string key = k.key;
    const auto dot = key.find('.');
    const YAML::Node n = dot == std::string::npos ? root[key] : root[key.substr(0, dot)][key.substr(dot + 1)];
    ASSERT_TRUE(n.IsDefined()) << key;
    const YAML::Node fb = YAML::Load(k.fallback);
    if (k.type == KeyType::kBool && fb.Scalar() == "program") {
      EXPECT_EQ(n.as<std::string>(), "program") << key;
    } else if (k.type == KeyType::kBool) {
      EXPECT_EQ(n.as<bool>(), fb.as<bool>()) << key;
    } else if (k.type == KeyType::kChoice || (k.type == KeyType::kNumberOrAuto && fb.Scalar() == "auto") ||
               fb.Scalar() == "profile") {
      EXPECT_EQ(n.as<std::string>(), fb.as<std::string>()) << key;
    } else {
      const double a = n.as<double>(), b = fb.as<double>();
      EXPECT_NEAR(a, b, 1e-12 * std::abs(b)) << key;
    }
  }
}

std::string paper_text() { return read_text(kPaper); }

// Expects load_scene_text(yaml, overrides) to throw SceneError with key()
// == key and what() naming it.
void expect_rejected(const std::string& yaml, const std::string& key,
                     const std::vector<std::string>& overrides = {}) {
  try {
    load_scene_text(yaml, overrides);
    ADD_FAILURE() << "accepted; expected SceneError for " << key << "\n" << yaml;
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception for " << key << ": " << e.what();
  }
}

// energy.track: true, false or program; anything else names the key.
TEST(Scene, EnergyTrackIsABoolOrProgram) {
  EXPECT_TRUE(load_scene_text("{}", {}).energy_track_by_program);
  EXPECT_FALSE(load_scene_text("{}", {}).model.energy.track);
  const Scene on = load_scene_text("energy: {track: true}\n", {});
  EXPECT_FALSE(on.energy_track_by_program);
  EXPECT_TRUE(on.model.energy.track);
  const Scene off = load_scene_text("{}", {"energy.track=false"});
  EXPECT_FALSE(off.energy_track_by_program);
  EXPECT_FALSE(off.model.energy.track);
  expect_rejected("energy: {track: maybe}\n", "energy.track");
}

TEST(Scene, BadValuesNameTheKey) {
  expect_rejected("particles:\n  source: list\n", "particles.list");  // required list missing
  expect_rejected("particles:\n  source: list\n  list: []\n", "particles.list");
  expect_rejected("material:\n  k_n: soft\n", "material.k_n");  // wrong type
  expect_rejected("material:\n  k_n: \"5e5\"x\n", "<file>");    // not YAML
  expect_rejected("material:\n  k_n: 0\n", "material.k_n");     // zero stiffness
  expect_rejected("material:\n  k_n: -5.0e5\n", "material.k_n");
  expect_rejected("material:\n  k_s: 0\n", "material.k_s");
  expect_rejected("material:\n  density: 0\n", "material.density");  // zero mass
  expect_rejected("material:\n  density: -2500\n", "material.density");
  expect_rejected("material:\n  eta_n: .nan\n", "material.eta_n");  // NaN
  expect_rejected("material:\n  friction_bucket: .inf\n", "material.friction_bucket");
  expect_rejected("material:\n  no_tension: maybe\n", "material.no_tension");
  expect_rejected("material:\n  mass_model: cube\n", "material.mass_model");
  expect_rejected("material:\n  k_n: [1, 2]\n", "material.k_n");
  expect_rejected("material: 5\n", "material");  // a section that is not a mapping
  expect_rejected("pile:\n  count: 1000000000\n", "pile.count");  // absurd size
  expect_rejected("pile:\n  count: 0\n", "pile.count");
  expect_rejected("pile:\n  count: 37.5\n", "pile.count");  // not an integer
  expect_rejected("pile:\n  diameter: 0\n", "pile.diameter");  // zero radius
  expect_rejected("pile:\n  packing: square\n", "pile.packing");
  expect_rejected("particles:\n  source: list\n  list: [[0, 0.01, 0.0, 0, 0, 0]]\n",
                  "particles.list");  // zero radius
  expect_rejected("particles:\n  source: list\n  list: [[0, 0.01, -0.006, 0, 0, 0]]\n",
                  "particles.list");  // negative radius
  expect_rejected("particles:\n  source: list\n  list: [[0, .nan, 0.006, 0, 0, 0]]\n",
                  "particles.list[0]");
  expect_rejected("particles:\n  source: list\n  list: [[0, 0.01, 0.006]]\n", "particles.list[0]");
  // Two discs on one centre (the guard stopped such a run at t = 0 on an energy jump).
  expect_rejected("particles:\n  source: list\n  list: [[0.3, 0.2, 0.01, 0, 0, 0], [0.1, 0.05, 0.01, 0, 0, 0], "
                  "[0.3, 0.2, 0.006, 1, 0, 0]]\n",
                  "particles.list[2]");
  expect_rejected("gravity: -9.81\n", "gravity");
  expect_rejected("time:\n  dt: 0\n", "time.dt");
  expect_rejected("time:\n  dt: 1.0e-3\n", "time.dt");  // in range but unstable for Table 1
  expect_rejected("walls: [[[0, 0]]]\n", "walls[0]");
  expect_rejected("walls: 3\n", "walls");
  expect_rejected("bucket:\n  shape: [[0.01, 0], [-0.1, 0], [-0.1, 0.08]]\n", "bucket.shape");
  expect_rejected("motion:\n  lift_angle_deg: 30\n", "motion.lift_angle_deg");  // below the slope
  expect_rejected("motion:\n  plan: waypoints\n  waypoints: [[0, 0, 0, 0], [0, 1, 0, 0]]\n",
                  "motion.waypoints");  // non-increasing time
  expect_rejected("domain:\n  x_min: 2\n  x_max: 1\n", "domain.x_max");
  // Sizes and speeds past physical ones (a bucket point at 1e300 m made forces.csv NaN, a disc at
  // 1e300 m/s energy.csv's): the bounds of a checkpoint's.
  expect_rejected("bucket:\n  shape: [[0, 0], [-1e300, 0], [-1e300, 1e300]]\n", "bucket.shape");
  expect_rejected("bucket:\n  shape: [[0, 0], [-0.1, 0], [-0.1, 1e150]]\n", "bucket.shape");
  expect_rejected("walls: [[[-0.5, 0], [1e300, 0]]]\n", "walls[0]");
  expect_rejected("particles:\n  source: list\n  list: [[0.3, 0.2, 0.01, 1e300, 0, 0]]\n", "particles.list[0]");
  expect_rejected("particles:\n  source: list\n  list: [[0.3, 0.2, 0.01, 0, 0, 1e300]]\n", "particles.list[0]");
  EXPECT_NO_THROW(load_scene_text("particles:\n  source: list\n  list: [[0.3, 0.2, 0.01, 5, 0, 100]]\n"));
  // More force samples than steps: the sampler refused it only after settling, naming no key.
  expect_rejected("output:\n  force_rate: 200000\n", "output.force_rate");
  expect_rejected("numerics:\n  profile: fast\noutput:\n  force_rate: 60000\n", "output.force_rate");
  EXPECT_NO_THROW(load_scene_text("output:\n  force_rate: 100000\n"));  // one sample per step of 1e-5 s
}

// config/realistic.yaml loads as the calibrated bidisperse pour
// (docs/calibration.md): random packing, the 1.5 mix in equal numbers,
// mu_r 0.2253, and a time step for its 9.6 mm discs.
TEST(Scene, RealisticPileLoads) {
  const Scene s = load_scene_file(std::string(LOADER_DEM_SOURCE_DIR) + "/config/realistic.yaml");
  EXPECT_EQ(s.pile.packing, Packing::kRandom);
  EXPECT_EQ(s.pile.size_distribution, SizeDistribution::kBidisperse);
  EXPECT_EQ(s.pile.size_ratio, 1.5);
  EXPECT_EQ(s.pile.large_fraction, 0.5);
  EXPECT_EQ(s.model.material.rolling_friction, 0.2253);
  EXPECT_NEAR(2 * pile_min_radius(s.pile), 0.0096, 1e-15);
  const TimestepLimits lim = timestep_limits(s.model, pile_min_radius(s.pile));
  EXPECT_NEAR(s.model.dt, std::min(lim.contact_time / kAutoDtDivisor, lim.safe), 1e-18);
}

// The size distribution's keys reach the PileSpec, and time.dt auto follows
// the small discs (d / 1.25 here); hostile values are named; Table 1's
// dt is unsafe for the small discs and says so.
TEST(Scene, BidisperseKeys) {
  const std::string mix = "pile:\n  packing: random\n  size_distribution: bidisperse\n  size_ratio: 2\n"
                          "  large_fraction: 0.25\n";
  const Scene a = load_scene_text(mix + "time:\n  dt: auto\n", {});
  EXPECT_EQ(a.pile.size_distribution, SizeDistribution::kBidisperse);
  EXPECT_EQ(a.pile.size_ratio, 2.0);
  EXPECT_EQ(a.pile.large_fraction, 0.25);
  const TimestepLimits lim = timestep_limits(a.model, 0.5 * 0.012 / 1.25);
  EXPECT_NEAR(a.model.dt, std::min(lim.contact_time / kAutoDtDivisor, lim.safe), 1e-18);
  expect_rejected(mix, "time.dt");
  EXPECT_EQ(load_scene_text("pile:\n  count: 10\n", {}).pile.size_distribution, SizeDistribution::kUniform);
  const std::string bi = "pile:\n  packing: random\n  size_distribution: bidisperse\n";
  expect_rejected("pile:\n  size_distribution: bidisperse\n", "pile.size_distribution");  // hex lattice
  expect_rejected("pile:\n  size_distribution: gaussian\n", "pile.size_distribution");
  expect_rejected(bi + "  size_ratio: 1\n", "pile.size_ratio");
  expect_rejected(bi + "  size_ratio: 0.5\n", "pile.size_ratio");
  expect_rejected(bi + "  size_ratio: .nan\n", "pile.size_ratio");
  expect_rejected(bi + "  large_fraction: 0\n", "pile.large_fraction");
  expect_rejected(bi + "  large_fraction: 1\n", "pile.large_fraction");
  expect_rejected(bi + "  large_fraction: -0.2\n", "pile.large_fraction");
}

TEST(Scene, UnknownKeysRejected) {
  expect_rejected("material:\n  stiffness: 1\n", "material.stiffness");
  expect_rejected("stiffness: 1\n", "stiffness");
  expect_rejected(paper_text() + "extra_section:\n  a: 1\n", "extra_section");
  // A dotted name is not a path: it would be accepted and never read.
  expect_rejected("pile.count: 60\n", "pile.count");
  expect_rejected("particles:\n  source: list\n\"particles.list\": [[0, 0.01, 0.006, 0, 0, 0]]\n", "particles.list");
  expect_rejected("material:\n  \"\": 1\n", "material.");
}

// A removed key names itself, says why it went and what to do, in a file
// and in an override; a removed key's section is no section of its own.
TEST(Scene, RemovedKeysSayWhy) {
  const std::string key = "numerics.contact_precision";
  const std::string why = "scene key 'numerics.contact_precision': was removed: the float path was slower and no "
                          "more accurate (bench/results/results.md); remove the key";
  const auto rejected_with = [&](const std::string& yaml, const std::vector<std::string>& overrides) {
    try {
      load_scene_text(yaml, overrides);
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const SceneError& e) {
      EXPECT_EQ(e.key(), key);
      EXPECT_EQ(std::string(e.what()), why);
    }
  };
  rejected_with("numerics:\n  contact_precision: double\n", {});
  // paper.yaml has a numerics section (profile): the old key inside it.
  std::string paper = paper_text();
  ASSERT_NE(paper.find("\nnumerics:\n"), std::string::npos);
  paper.replace(paper.find("\nnumerics:\n"), 11, "\nnumerics:\n  contact_precision: float\n");
  rejected_with(paper, {});
  rejected_with(paper_text(), {key + "=float"});
  // Other keys under the old section are unknown, as anywhere.
  expect_rejected("numerics:\n  other: 1\n", "numerics.other");
  expect_rejected(paper_text(), "numerics.other", {"numerics.other=1"});
}

TEST(Scene, OverridesApplyAndAreChecked) {
  const Scene s = load_scene_text(paper_text(), {"pile.count=100", "material.no_tension=false",
                                                 "sleep.enabled=true"});
  EXPECT_EQ(s.pile.count, 100);
  EXPECT_FALSE(s.model.material.no_tension);
  EXPECT_TRUE(s.model.sleep.enabled);
  // Into a section the file does not have.
  // k_n doubled: the guard then asks for a smaller dt (its limit scales as 1/sqrt(k)).
  EXPECT_EQ(load_scene_text("gravity: 9.81\n", {"material.k_n=1e6", "time.dt=5e-6"}).model.material.k_n, 1e6);
  expect_rejected(paper_text(), "time.dt", {"material.k_n=1e6"});
  expect_rejected(paper_text(), "material.k_n", {"material.k_n=soft"});
  expect_rejected(paper_text(), "material.k_n", {"material.k_n=[1"});  // value not YAML
  expect_rejected(paper_text(), "nosuch.key", {"nosuch.key=1"});
  expect_rejected(paper_text(), "material.k_n", {"material.k_n"});  // no '='
  expect_rejected(paper_text(), "pile.count", {"pile.count=1000000000"});
  // An override of one key leaves a key that aliases the same value alone.
  const Scene aliased = load_scene_text("material: {k_n: &k 5.0e5, k_s: *k}\n", {"material.k_n=1e6", "time.dt=5e-6"});
  EXPECT_EQ(aliased.model.material.k_n, 1e6);
  EXPECT_EQ(aliased.model.material.k_s, 5.0e5);
}

// A key given twice in one mapping is an error naming it, at every level,
// block or flow style, and inside an override's value.
TEST(Scene, DuplicateKeysRejected) {
  expect_rejected("pile: {count: 60, count: 70}\n", "pile.count");
  expect_rejected("pile:\n  count: 60\n  diameter: 0.012\n  count: 70\n", "pile.count");
  expect_rejected("gravity: 9.81\ngravity: 1.0\n", "gravity");
  expect_rejected("pile:\n  count: 60\npile:\n  count: 70\n", "pile");
  expect_rejected("material: {k_n: 5.0e5, \"k_n\": 5.0e5}\n", "material.k_n");  // quoting is the same key
  expect_rejected("walls: [[[0, 0], [1, 0]]]\nbucket: {width: 0.2, enabled: true, width: 0.3}\n", "bucket.width");
  expect_rejected(paper_text(), "material.k_n.a", {"material.k_n={a: 1, a: 2}"});
  // Every key once is fine, and the same name in two mappings is two keys.
  EXPECT_EQ(load_scene_text("pile: {count: 60}\nmaterial: {density: 2500}\n").pile.count, 60);
}

// The root is a mapping: an empty text, a null, a list or a scalar is not a
// scene (it used to run the paper's defaults).
TEST(Scene, RootMustBeAMapping) {
  for (const char* text : {"", "# only a comment\n", "~\n", "null\n", "- a\n- b\n", "42\n", "auto\n"})
    expect_rejected(text, "<root>");
  EXPECT_EQ(load_scene_text("{}\n").pile.count, 374);  // an empty mapping: every default
}

// The scene fuzzer's seeds: each bad_*.yaml (and the duplicate key) is
// refused with a SceneError, the good ones load.
TEST(Scene, FuzzCorpusSeedsLoadOrAreRefused) {
  const fs::path dir = fs::path(LOADER_DEM_SOURCE_DIR) / "fuzz" / "corpus" / "scene";
  int bad = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".yaml" || name == "list_rows.yaml") continue;  // a partial seed
    const bool refused = name.rfind("bad_", 0) == 0 || name == "duplicate_key.yaml";
    try {
      load_scene_file(e.path().string());
      EXPECT_FALSE(refused) << name << " loaded";
    } catch (const SceneError& err) {
      EXPECT_TRUE(refused) << name << ": " << err.what();
      bad += refused;
    }
  }
  EXPECT_GE(bad, 20);
}

// A NUL byte is no YAML text: yaml-cpp took it for the end of the stream, so
// what followed it (here a bad value) went unread and the scene ran.
TEST(Scene, NulByteIsNotYaml) {
  const std::string nul(1, '\0');
  expect_rejected("pile:\n  count: 60\n" + nul + "material: {k_n: junk}\n", "<file>");
  expect_rejected("pile:\n  count: 6" + nul + "\n", "<file>");
  expect_rejected("{}\n", "pile.count", {"pile.count=60" + nul + "0"});  // an override's value (Python's)
}

// particles.list read straight to numbers, from the file or an override: the
// numbers yaml-cpp reads, and each bad row named by its index.
TEST(Scene, ListRowsAsTheTreeReadsThem) {
  const std::string head = "particles:\n  source: list\n  list: ";
  const std::string rows = "[[0.0, 0.006, 0.006, 0, 0, 0], [\"0.02\", +0.006, 6e-3, 0.5, -0.5, 1]]";
  const Scene a = load_scene_text(head + rows + "\n");
  const Scene b = load_scene_text(head + "[]\n", {"particles.list=" + rows});
  ASSERT_EQ(a.particles.size(), 2u);
  EXPECT_EQ(a.particles, b.particles);
  EXPECT_EQ(a.particles[1][0], 0.02);
  EXPECT_EQ(a.particles[1][5], 1.0);
  // Block style is read the same.
  const Scene c = load_scene_text("particles:\n  source: list\n  list:\n    - [0.0, 0.006, 0.006, 0, 0, 0]\n"
                                  "    -\n      - 0.02\n      - 0.006\n      - 0.006\n      - 0.5\n      - -0.5\n"
                                  "      - 1\n");
  EXPECT_EQ(c.particles, a.particles);
  for (const char* bad : {"[[0, 0.01, 0.006, 0, 0, 0], [0, 0.01, 0.006]]", "[[0, 0.01, 0.006, 0, 0, 0], 5]",
                          "[[0, 0.01, 0.006, 0, 0, 0], [0, .inf, 0.006, 0, 0, 0]]",
                          "[[0, 0.01, 0.006, 0, 0, 0], [0, 0x10, 0.006, 0, 0, 0]]",
                          "[[0, 0.01, 0.006, 0, 0, 0], [0, ~, 0.006, 0, 0, 0]]",
                          "[[0, 0.01, 0.006, 0, 0, 0], [0, [1], 0.006, 0, 0, 0]]",
                          "[[0, 0.01, 0.006, 0, 0, 0], {x: 0}]",
                          "[[0, 0.01, 0.006, 0, 0, 0], [0, 1e400, 0.006, 0, 0, 0]]",
                          "[[0, 0.01, 0.006, 0, 0, 0], [0, 0.01, 0.006, 0, 0, 0, 7]]"}) {
    expect_rejected(head + bad + "\n", "particles.list[1]");
    expect_rejected(head + "[]\n", "particles.list[1]", {std::string("particles.list=") + bad});
  }
  // Overriding the list replaces the file's, errors included.
  EXPECT_EQ(load_scene_text(head + "[[0, 0.01, 0.006, 0, 0, 0], 5]\n", {"particles.list=" + rows}).particles,
            a.particles);
  expect_rejected(head + "[]\n", "particles.list", {"particles.list=5"});
  // Outside the list the tree is bounded: a huge waypoint list is refused
  // instead of taking gigabytes.
  std::string many = "motion:\n  plan: waypoints\n  waypoints: [";
  for (int i = 0; i < 120000; ++i) many += std::string(i ? ", " : "") + "[" + std::to_string(i) + ", 0, 0, 0]";
  many += "]\n";
  try {
    load_scene_text(many);
    ADD_FAILURE() << "a 6e5-value waypoint list was accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("motion.waypoints"), std::string::npos) << e.what();
  }
}

// The lists a scene's source or plan does not use are checked all the same:
// a --set of the source or plan would run them, and a malformed row is a
// mistake in the file either way. A well-formed unused list is accepted.
TEST(Scene, UnusedListsAreCheckedForShape) {
  expect_rejected("particles:\n  list: [[1, 2]]\n", "particles.list[0]");
  expect_rejected("particles:\n  list: 5\n", "particles.list");
  expect_rejected("particles:\n  list: [[0.3, 0.2, 0.006, 0, 0, .nan]]\n", "particles.list[0]");
  expect_rejected("particles:\n  list: [[0.3, 0.2, -0.006, 0, 0, 0]]\n", "particles.list");
  expect_rejected("motion:\n  plan: scoop\n  waypoints: [[0, 1]]\n", "motion.waypoints[0]");
  expect_rejected("motion:\n  plan: none\n  waypoints: {t: 1}\n", "motion.waypoints");
  expect_rejected("motion:\n  plan: scoop\n  waypoints: [[0, 0, 0, inf]]\n", "motion.waypoints[0]");
  const Scene a = load_scene_text("particles:\n  list: [[0.3, 0.2, 0.006, 0, 0, 0]]\n"
                                  "motion:\n  waypoints: [[0, 0.1, 0.05, 0], [1, 0.2, 0.05, 0]]\n");
  EXPECT_TRUE(a.use_pile);
  EXPECT_TRUE(a.particles.empty());
  EXPECT_EQ(a.motion, MotionKind::kScoop);
  EXPECT_TRUE(a.waypoints.empty());
  // The same rows run once the source and plan select them.
  const Scene b = load_scene_text("particles:\n  source: list\n  list: [[0.3, 0.2, 0.006, 0, 0, 0]]\n"
                                  "motion:\n  plan: waypoints\n  waypoints: [[0, 0.1, 0.05, 0], [1, 0.2, 0.05, 0]]\n");
  EXPECT_EQ(b.particles.size(), 1u);
  EXPECT_EQ(b.waypoints.size(), 2u);
}

// Parsing is linear in the rows of particles.list: time and memory per row
// are bounded (a loader that copies the tree per key, or holds the list as
// a yaml-cpp tree, exceeds both; bench/results/parse.md).
TEST(Scene, ListParseIsLinear) {
  auto text = [](int n) {
    std::ostringstream os;
    os << "particles:\n  source: list\n  list: [";
    for (int i = 0; i < n; ++i)
      os << (i ? ", " : "") << "[" << 0.013 * (i % 100) << ", " << 0.006 + 0.013 * (i / 100) << ", 0.006, 0, 0, 0]";
    os << "]\ndomain:\n  y_max: 1000\n";
    return os.str();
  };
  // Memory per row, in a fresh process (bench/parse_bench.cpp) so the peak
  // is the parse's own.
  const std::string cmd = std::string("'") + LOADER_DEM_PARSE_BENCH + "' --rows 100000";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char line[256] = {0};
  const bool got = std::fgets(line, sizeof line, pipe) != nullptr;
  ASSERT_EQ(pclose(pipe), 0);
  ASSERT_TRUE(got);
  // rows,bytes,parse_s,peak_rss_mb,rss_before_parse_mb,us_per_row,parse_bytes_per_row
  long rows = 0;
  double bytes = 0, parse_s = 0, peak = 0, before = 0, us = 0, per_row = 0;
  ASSERT_EQ(std::sscanf(line, "%ld,%lf,%lf,%lf,%lf,%lf,%lf", &rows, &bytes, &parse_s, &peak, &before, &us, &per_row), 7)
      << line;
  EXPECT_EQ(rows, 100000);
  std::printf("parse: %.0f bytes of peak memory per row at 1e5 rows (%s)", per_row, line);
  EXPECT_GT(per_row, 48.0);    // the discs themselves are kept: 6 doubles each
  EXPECT_LT(per_row, 1000.0);
  // Time per row, best of two, at two sizes.
  auto us_per_row = [&](int n) {
    const std::string t = text(n);
    double best = 1e9;
    for (int k = 0; k < 2; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const Scene s = load_scene_text(t);
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      EXPECT_EQ(s.particles.size(), std::size_t(n));
    }
    return 1e6 * best / n;
  };
  const double small = us_per_row(5000), big = us_per_row(40000);
  std::printf("parse: %.1f us per row at 5e3 rows, %.1f at 4e4\n", small, big);
  EXPECT_LT(small, 100.0);
  EXPECT_LT(big, 100.0);
}

TEST(Scene, MissingFileIsNotASceneError) {
  EXPECT_THROW(load_scene_file("/nonexistent/scene.yaml"), std::runtime_error);
}

// ---------------------------------------------------------------- dem_run

struct RunResult {
  int status;       // exit status
  std::string err;  // stderr
};

RunResult run_dem(const fs::path& scene, const fs::path& out, const std::string& extra = "") {
  const fs::path err = out.parent_path() / (out.filename().string() + ".stderr");
  const std::string cmd = std::string("'") + LOADER_DEM_DEM_RUN + "' '" + scene.string() + "' --out '" +
                          out.string() + "' " + extra + " > /dev/null 2> '" + err.string() + "'";
  const int raw = std::system(cmd.c_str());
  RunResult r{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, read_text(err.string())};
  return r;
}

class DemRun : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/loader_dem_test_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  static bool has_outputs(const fs::path& out) {
    return fs::exists(out / "forces.csv") || fs::exists(out / "summary.json") ||
           fs::exists(out / "particles.csv");
  }
  fs::path dir_;
};

// A bad scene: exit status 2, the key on stderr, no output files.
TEST_F(DemRun, BadSceneExitsTwoNamesKeyWritesNothing) {
  const struct { std::string text, key; } cases[] = {
      {"material:\n  k_n: soft\n", "material.k_n"},
      {"material:\n  density: -1\n", "material.density"},
      {"pile:\n  count: 1000000000\n", "pile.count"},
      {"material:\n  eta_n: .nan\n", "material.eta_n"},
      {"material:\n  springiness: 2\n", "material.springiness"},
      {"particles:\n  source: list\n", "particles.list"},
  };
  int n = 0;
  for (const auto& c : cases) {
    const fs::path scene = write("bad" + std::to_string(n) + ".yaml", c.text);
    const fs::path out = dir_ / ("out" + std::to_string(n++));
    const RunResult r = run_dem(scene, out);
    EXPECT_EQ(r.status, 2) << c.key << ": " << r.err;
    EXPECT_NE(r.err.find(c.key), std::string::npos) << r.err;
    EXPECT_FALSE(has_outputs(out)) << c.key;
  }
  // A bad override on the good paper scene.
  const fs::path out = dir_ / "out_override";
  const RunResult r = run_dem(kPaper, out, "--set material.k_n=-1");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("material.k_n"), std::string::npos) << r.err;
  EXPECT_FALSE(has_outputs(out));
  // A scene file that does not exist.
  const RunResult missing = run_dem(dir_ / "nope.yaml", dir_ / "out_missing");
  EXPECT_EQ(missing.status, 2);
  EXPECT_FALSE(has_outputs(dir_ / "out_missing"));
}

// Positive control for the test above: a tiny valid scene (two listed discs,
// no bucket, 10 ms) exits 0 and writes all three files.
TEST_F(DemRun, GoodSceneWritesOutputs) {
  const fs::path scene = write("good.yaml",
                               "particles:\n  source: list\n"
                               "  list: [[0.0, 0.006, 0.006, 0, 0, 0], [0.02, 0.03, 0.006, 0, 0, 0]]\n"
                               "bucket:\n  enabled: false\n"
                               "motion:\n  plan: none\n"
                               "time:\n  duration: 0.01\n");
  const fs::path out = dir_ / "out";
  const RunResult r = run_dem(scene, out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "forces.csv"));
  EXPECT_TRUE(fs::exists(out / "summary.json"));
  EXPECT_TRUE(fs::exists(out / "particles.csv"));
  // 10 ms at 1000 Hz: a header and 10 rows.
  std::ifstream f(out / "forces.csv");
  int rows = 0;
  for (std::string line; std::getline(f, line);) ++rows;
  EXPECT_EQ(rows, 11);
}

// A default written in one place: the structs' defaults are the schema's.
// Every field a scene file sets is compared exactly; the walls stay empty
// here (auto walls are resolved by prepare_scene).
void expect_same_model(const Model& a, const Model& b) {
  const Material &p = a.material, &q = b.material;
  EXPECT_EQ(p.density, q.density);
  EXPECT_EQ(p.friction_particle, q.friction_particle);
  EXPECT_EQ(p.friction_bucket, q.friction_bucket);
  EXPECT_EQ(p.friction_wall, q.friction_wall);
  EXPECT_EQ(p.k_n, q.k_n);
  EXPECT_EQ(p.k_s, q.k_s);
  EXPECT_EQ(p.eta_n, q.eta_n);
  EXPECT_EQ(p.eta_s, q.eta_s);
  EXPECT_EQ(p.air_drag, q.air_drag);
  EXPECT_EQ(p.no_tension, q.no_tension);
  EXPECT_EQ(p.rolling_friction, q.rolling_friction);
  EXPECT_EQ(p.rolling_damping_ratio, q.rolling_damping_ratio);
  EXPECT_EQ(p.mass_model, q.mass_model);
  EXPECT_EQ(p.thickness, q.thickness);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.dt, b.dt);
  EXPECT_EQ(a.profile, b.profile);
  ASSERT_EQ(a.walls.size(), b.walls.size());
  for (size_t w = 0; w < a.walls.size(); ++w) EXPECT_EQ(a.walls[w].points, b.walls[w].points) << "wall " << w;
  EXPECT_EQ(a.bucket.outline.points, b.bucket.outline.points);
  EXPECT_EQ(a.bucket.width, b.bucket.width);
  EXPECT_EQ(a.has_bucket, b.has_bucket);
  EXPECT_EQ(a.domain.x_min, b.domain.x_min);
  EXPECT_EQ(a.domain.x_max, b.domain.x_max);
  EXPECT_EQ(a.domain.y_min, b.domain.y_min);
  EXPECT_EQ(a.domain.y_max, b.domain.y_max);
  EXPECT_EQ(a.neighbour.skin, b.neighbour.skin);
  EXPECT_EQ(a.neighbour.rebuild_every, b.neighbour.rebuild_every);
  EXPECT_EQ(a.sleep.enabled, b.sleep.enabled);
  EXPECT_EQ(a.sleep.speed, b.sleep.speed);
  EXPECT_EQ(a.sleep.time, b.sleep.time);
  EXPECT_EQ(a.sleep.bucket_margin, b.sleep.bucket_margin);
  EXPECT_EQ(a.sleep.wake_force, b.sleep.wake_force);
  EXPECT_EQ(a.energy.track, b.energy.track);
  EXPECT_EQ(a.parallel.threads, b.parallel.threads);
  EXPECT_EQ(a.parallel.min_contacts, b.parallel.min_contacts);
  EXPECT_EQ(a.slice_thickness, b.slice_thickness);
}

TEST(Scene, EmptySceneIsTheDefaultConstructedOne) {
  const Scene s = load_scene_text("{}");
  const Scene d;
  expect_same_model(s.model, d.model);
  expect_same_model(s.model, Model{});
  EXPECT_EQ(s.walls_auto, d.walls_auto);
  EXPECT_EQ(s.use_pile, d.use_pile);
  const PileSpec &p = s.pile, &q = d.pile;
  EXPECT_EQ(p.count, q.count);
  EXPECT_EQ(p.diameter, q.diameter);
  EXPECT_EQ(p.size_spread, q.size_spread);
  EXPECT_EQ(p.slope_deg, q.slope_deg);
  EXPECT_EQ(p.packing, q.packing);
  EXPECT_EQ(p.size_distribution, q.size_distribution);
  EXPECT_EQ(p.size_ratio, q.size_ratio);
  EXPECT_EQ(p.large_fraction, q.large_fraction);
  EXPECT_EQ(p.seed, q.seed);
  EXPECT_EQ(p.toe_x, q.toe_x);
  EXPECT_EQ(p.floor_y, q.floor_y);
  EXPECT_EQ(p.settle_time, q.settle_time);
  EXPECT_EQ(p.settle_speed, q.settle_speed);
  EXPECT_EQ(s.particles, d.particles);
  EXPECT_EQ(s.motion, d.motion);
  EXPECT_EQ(s.penetration_speed, d.penetration_speed);
  EXPECT_EQ(s.lift_speed, d.lift_speed);
  EXPECT_EQ(s.lift_angle_deg, d.lift_angle_deg);
  EXPECT_EQ(s.depth, d.depth);
  EXPECT_EQ(s.start_gap, d.start_gap);
  EXPECT_TRUE(s.waypoints.empty());
  EXPECT_TRUE(d.waypoints.empty());
  EXPECT_EQ(s.duration, d.duration);
  EXPECT_EQ(s.allow_unsafe_dt, d.allow_unsafe_dt);
  EXPECT_EQ(s.dt_warning, d.dt_warning);
  const GuardParams &g = s.guard, &h = d.guard;
  EXPECT_EQ(g.policy, h.policy);
  EXPECT_EQ(g.max_overlap_ratio, h.max_overlap_ratio);
  EXPECT_EQ(g.energy_slack, h.energy_slack);
  EXPECT_EQ(g.check_interval, h.check_interval);
  EXPECT_EQ(g.budget_window, h.budget_window);
  EXPECT_EQ(g.retry_factor, h.retry_factor);
  EXPECT_EQ(g.retry_time, h.retry_time);
  EXPECT_EQ(g.max_retries, h.max_retries);
  EXPECT_EQ(g.max_bucket_speed, h.max_bucket_speed);
  EXPECT_EQ(g.max_bucket_rate, h.max_bucket_rate);
  EXPECT_EQ(s.max_removed_fraction, d.max_removed_fraction);
  EXPECT_EQ(s.regions.still_d, d.regions.still_d);
  EXPECT_EQ(s.regions.follow_d, d.regions.follow_d);
  EXPECT_EQ(s.regions.follow_angle_deg, d.regions.follow_angle_deg);
  EXPECT_EQ(s.regions.plane_residual_d, d.regions.plane_residual_d);
  EXPECT_EQ(s.earthmoving.phi_deg, d.earthmoving.phi_deg);
  EXPECT_EQ(s.earthmoving.blade_angle_deg, d.earthmoving.blade_angle_deg);
  EXPECT_EQ(s.earthmoving.bin_width, d.earthmoving.bin_width);
  EXPECT_EQ(s.force_rate, d.force_rate);
  EXPECT_EQ(s.particle_rate, d.particle_rate);
}

// Settling's budget in steps and in disc-steps (the paper's pile takes
// 374 x 3e5 = 1.1e8 disc-steps; 2e5 discs, in a domain that holds them,
// take 6e10).
TEST(Scene, SettleBudgetCountsStepsAndDiscSteps) {
  Scene s = load_scene_text("{}");
  EXPECT_EQ(check_settle_steps(s), "");
  EXPECT_LE(double(s.pile.count) * std::round(s.pile.settle_time / s.model.dt), kMaxSettleDiscSteps);
  s.model.dt = 1e-9;  // 3e9 steps
  EXPECT_NE(check_settle_steps(s).find("3e+09 steps"), std::string::npos) << check_settle_steps(s);
  s = load_scene_text("{}", {"pile.count=200000", "domain.x_max=20", "domain.y_max=20"});
  const std::string why = check_settle_steps(s);
  EXPECT_NE(why.find("6e+10 disc-steps"), std::string::npos) << why;
  EXPECT_NE(why.find("pile.count 200000"), std::string::npos) << why;
  s.pile.count = int(kMaxSettleDiscSteps / 3e5);  // just inside
  EXPECT_EQ(check_settle_steps(s), "");
  s.use_pile = false;  // a listed pile is not settled
  s.pile.count = 200000;
  EXPECT_EQ(check_settle_steps(s), "");
}

}  // namespace
}  // namespace loader_dem
