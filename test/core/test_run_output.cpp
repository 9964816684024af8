// dem_run and its outputs (run_output.h) against hostile input: what it
// reads (scene paths that are not scene files), where it writes (--out that
// cannot be used, planted links), how it ends (signals, failed runs, runs
// that cannot mean anything, runs too long to start) and what it writes
// (summary.json is JSON, says where it came from).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <iterator>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include "loader_dem/run_output.h"
#include "loader_dem/scene_file.h"
#include "csv_number.h"

namespace loader_dem {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kPaper = std::string(LOADER_DEM_SOURCE_DIR) + "/config/paper.yaml";

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct Result {
  int status = -1;    // exit status, or -signal
  std::string err;    // stderr
  double seconds = 0; // wall time
};

// Two listed discs resting on the auto floor, no bucket: a run of `duration` s.
std::string tiny_scene(double duration = 0.01) {
  std::ostringstream os;
  os << "particles:\n  source: list\n"
        "  list: [[0.0, 0.006, 0.006, 0, 0, 0], [0.02, 0.006, 0.006, 0, 0, 0]]\n"
        "bucket:\n  enabled: false\nmotion:\n  plan: none\n"
        "time:\n  duration: "
     << duration << "\n";
  return os.str();
}

class DemRunOut : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/loader_dem_run_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir_, ec);
  }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  // Runs dem_run with `args` (already quoted), stdout discarded; a hang is
  // cut at 60 s (timeout's status 124).
  Result run(const std::string& args) {
    const fs::path err = dir_ / "stderr.txt";
    const std::string cmd = "timeout 60 " + quote(LOADER_DEM_DEM_RUN) + " " + args + " > /dev/null 2> " +
                            quote(err.string()) + " < /dev/null";
    const auto t0 = Clock::now();
    const int raw = std::system(cmd.c_str());
    Result r;
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.err = read_text(err);
    return r;
  }
  Result run(const fs::path& scene, const fs::path& out, const std::string& extra = "") {
    return run(quote(scene.string()) + " --out " + quote(out.string()) + " " + extra);
  }
  static bool has_outputs(const fs::path& out) {
    for (const char* n : kRunOutputs)
      if (fs::exists(fs::symlink_status(out / n))) return true;
    return false;
  }
  static std::vector<std::string> temporaries(const fs::path& out) {
    std::vector<std::string> t;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(out, ec)) {
      const std::string f = e.path().filename().string();
      if (f.size() > 8 && f.compare(f.size() - 8, 8, ".partial") == 0) t.push_back(f);
    }
    return t;
  }
  fs::path dir_;
};

// ------------------------------------------------------- scene paths

// Anything but a regular file holding a mapping: exit 2 with a message, no
// outputs, never a default scene run in its place, never a hang.
TEST_F(DemRunOut, SceneMustBeARegularFileWithAMapping) {
  fs::create_directory(dir_ / "a_dir");
  const fs::path fifo = dir_ / "fifo.yaml";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // A link the user names is followed, to a regular file only.
  fs::create_symlink(dir_ / "empty.yaml", dir_ / "link.yaml");
  fs::create_symlink(fifo, dir_ / "link_to_fifo.yaml");
  const fs::path huge = write("huge.yaml", "pile: {count: 60}\n");
  fs::resize_file(huge, kMaxSceneBytes + 1);  // sparse: refused by its size, never read
  const struct {
    fs::path path;
    std::string says;
  } cases[] = {
      {dir_ / "a_dir", "not a regular file"},
      {write("empty.yaml", ""), "mapping"},
      {write("comment.yaml", "# nothing here\n"), "mapping"},
      {write("null.yaml", "~\n"), "mapping"},
      {write("list.yaml", "- material\n- pile\n"), "mapping"},
      {write("scalar.yaml", "42\n"), "mapping"},
      {fifo, "not a regular file"},
      {"/dev/zero", "not a regular file"},
      {dir_ / "link.yaml", "mapping"},
      {dir_ / "link_to_fifo.yaml", "not a regular file"},
      {dir_ / "missing.yaml", "does not exist"},
      {huge, "allowed"},
  };
  int n = 0;
  for (const auto& c : cases) {
    const fs::path out = dir_ / ("out" + std::to_string(n++));
    const Result r = run(c.path, out);
    EXPECT_EQ(r.status, 2) << c.path << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.path << ": " << r.err;
    EXPECT_EQ(r.err.find("particles, slope"), std::string::npos) << c.path << " ran a scene: " << r.err;
    EXPECT_FALSE(has_outputs(out)) << c.path;
    EXPECT_LT(r.seconds, 30) << c.path;
  }
}

// ------------------------------------------------------- --out

// An --out that cannot take the outputs is refused before a pile is built.
TEST_F(DemRunOut, UnusableOutIsRefusedFirst) {
  const fs::path scene = write("tiny.yaml", tiny_scene());
  const fs::path file = write("a_file", "keep\n");
  std::vector<std::string> outs = {file.string(), "/dev/null", "/proc/loader_dem_out", (file / "sub").string(),
                                   "/", "//", "/.", "/tmp/.."};
  for (const std::string& out : outs) {
    const Result r = run(scene, out);
    EXPECT_EQ(r.status, 2) << out << ": " << r.err;
    EXPECT_NE(r.err.find("--out"), std::string::npos) << out << ": " << r.err;
    EXPECT_EQ(r.err.find("placing"), std::string::npos) << out << ": built before checking: " << r.err;
  }
  EXPECT_EQ(read_text(file), "keep\n");
  // A folder without write permission (root ignores the mode bits).
  if (geteuid() != 0) {
    const fs::path ro = dir_ / "ro";
    fs::create_directory(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    const Result r = run(scene, ro);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_FALSE(has_outputs(ro));
  }
  // A missing folder is created, nested too.
  const Result ok = run(scene, dir_ / "new" / "nested");
  EXPECT_EQ(ok.status, 0) << ok.err;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "new" / "nested" / "summary.json"));
}

// A link planted at an output's name is neither followed nor replaced, nor
// is a directory or a FIFO there; nothing outside --out is written.
TEST_F(DemRunOut, PlantedLinksAndSpecialFilesAreNotWrittenThrough) {
  const fs::path scene = write("tiny.yaml", tiny_scene());
  const fs::path victim = write("victim.txt", "precious\n");
  for (const char* name : kRunOutputs) {
    const fs::path out = dir_ / (std::string("out_link_") + name);
    fs::create_directory(out);
    fs::create_symlink(victim, out / name);
    const Result r = run(scene, out);
    EXPECT_EQ(r.status, 2) << name << ": " << r.err;
    EXPECT_NE(r.err.find("symbolic link"), std::string::npos) << r.err;
    EXPECT_EQ(read_text(victim), "precious\n") << name;
    EXPECT_TRUE(fs::is_symlink(out / name));
    EXPECT_TRUE(temporaries(out).empty());
  }
  // The folder itself a planted link: refused, nothing written where it points.
  const fs::path elsewhere = dir_ / "elsewhere";
  fs::create_directory(elsewhere);
  fs::create_symlink(elsewhere, dir_ / "out_is_link");
  Result l = run(scene, dir_ / "out_is_link");
  EXPECT_EQ(l.status, 2) << l.err;
  EXPECT_NE(l.err.find("symbolic link"), std::string::npos) << l.err;
  EXPECT_TRUE(fs::is_empty(elsewhere));
  const fs::path out_dir = dir_ / "out_dir";
  fs::create_directories(out_dir / "forces.csv");
  Result r = run(scene, out_dir);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(fs::is_directory(out_dir / "forces.csv"));
  const fs::path out_fifo = dir_ / "out_fifo";
  fs::create_directory(out_fifo);
  ASSERT_EQ(mkfifo((out_fifo / "particles.csv").c_str(), 0600), 0);
  r = run(scene, out_fifo);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_LT(r.seconds, 30);
}

// ------------------------------------------------------- debris

// A new run in a folder first removes the previous run's outputs (and the
// temporaries of a run killed outright), so a run that then fails or is
// interrupted leaves no old file to be taken for its own.
TEST_F(DemRunOut, PreviousOutputsRemovedWhenARunStarts) {
  const fs::path out = dir_ / "out";
  fs::create_directory(out);
  for (const char* n : kRunOutputs) std::ofstream(out / n) << "OLD\n";
  std::ofstream(out / ".forces.csv.abc123.partial") << "debris\n";
  std::ofstream(out / "summary.json.partial") << "debris\n";
  std::ofstream(out / "notes.txt") << "mine\n";
  // Fails during the run: discs with no floor under them fall out of the domain.
  const fs::path scene = write("falls.yaml",
                               "particles:\n  source: list\n"
                               "  list: [[0.0, 0.006, 0.006, 0, 0, 0], [0.02, 0.006, 0.006, 0, 0, 0]]\n"
                               "walls: []\nbucket:\n  enabled: false\nmotion:\n  plan: none\n"
                               "domain:\n  y_min: -0.05\ntime:\n  duration: 1.0\n");
  const Result r = run(scene, out);
  EXPECT_EQ(r.status, 1) << r.err;
  for (const char* n : kRunOutputs) EXPECT_NE(read_text(out / n), "OLD\n") << n << " is the old run's";
  EXPECT_TRUE(temporaries(out).empty());
  EXPECT_EQ(read_text(out / "notes.txt"), "mine\n");
}

// The scene file itself is never removed as a previous output.
TEST_F(DemRunOut, SceneFileIsNotTakenForAnOldOutput) {
  const fs::path out = dir_ / "out";
  fs::create_directory(out);
  const fs::path scene = out / "summary.json";
  std::ofstream(scene) << tiny_scene();
  const Result r = run(scene, out);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(read_text(scene), tiny_scene());
}

// SIGINT / SIGTERM / SIGHUP during a run: the process ends with the signal,
// no temporary is left, and the previous run's outputs are already gone.
TEST_F(DemRunOut, SignalsLeaveNoDebris) {
  // Long enough to be caught mid-run: 2000 discs on a grid, no bucket, 100 s.
  std::ostringstream scene;
  scene << "particles:\n  source: list\n  list: [";
  for (int i = 0; i < 2000; ++i)
    scene << (i ? ", " : "") << "[" << -0.4 + 0.013 * (i % 50) << ", " << 0.006 + 0.013 * (i / 50) << ", 0.006, 0, 0, 0]";
  scene << "]\nbucket:\n  enabled: false\nmotion:\n  plan: none\nsleep:\n  enabled: false\n"
           "time:\n  duration: 100\n";
  const fs::path scene_path = write("long.yaml", scene.str());
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    const fs::path out = dir_ / ("out_sig" + std::to_string(sig));
    fs::create_directory(out);
    for (const char* n : kRunOutputs) std::ofstream(out / n) << "OLD\n";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string o = out.string(), s = scene_path.string();
      freopen("/dev/null", "w", stderr);
      execl(LOADER_DEM_DEM_RUN, LOADER_DEM_DEM_RUN, s.c_str(), "--out", o.c_str(), "--force", (char*)nullptr);
      _exit(127);
    }
    // Wait until the run writes (its temporaries exist), then interrupt it.
    const auto t0 = Clock::now();
    const std::size_t outputs = std::size(kRunOutputs);
    while (temporaries(out).size() < outputs && Clock::now() - t0 < std::chrono::seconds(30))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_EQ(temporaries(out).size(), outputs) << "signal " << sig;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    kill(pid, sig);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << "signal " << sig << " status " << status;
    EXPECT_TRUE(temporaries(out).empty()) << "signal " << sig << ": " << temporaries(out).front();
    EXPECT_FALSE(has_outputs(out)) << "signal " << sig;
  }
}

// ------------------------------------------------------- summary.json

// summary.json is JSON whatever the scene path holds, and says which bytes,
// command line and overrides made it.
TEST_F(DemRunOut, SummaryIsJsonAndRecordsItsOrigin) {
  const std::string text = tiny_scene();
  const fs::path scene = write("we\"ird\\name\t.yaml", text);
  const fs::path out = dir_ / "out";
  const Result r = run(scene, out, "--set output.particle_rate=10 --set 'material.eta_n=8.0'");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(j.at("scene").get<std::string>(), scene.string());
  EXPECT_EQ(j.at("scene_hash").get<std::string>(), fnv1a64_text(text));
  const std::vector<std::string> argv = j.at("command_line").get<std::vector<std::string>>();
  const std::vector<std::string> want = {LOADER_DEM_DEM_RUN, scene.string(), "--out", out.string(), "--set",
                                         "output.particle_rate=10", "--set", "material.eta_n=8.0"};
  EXPECT_EQ(argv, want);
  EXPECT_EQ(j.at("overrides").get<std::vector<std::string>>(),
            (std::vector<std::string>{"output.particle_rate=10", "material.eta_n=8.0"}));
  EXPECT_FALSE(j.at("run_failed").get<bool>());
  EXPECT_EQ(j.at("particle_count").get<int>(), 2);
  // The hash is of the bytes: one more byte, another hash.
  EXPECT_NE(fnv1a64_text(text + " "), fnv1a64_text(text));
  EXPECT_EQ(fnv1a64_text(""), "fnv1a64:cbf29ce484222325");  // the FNV-1a 64 offset basis
}

// Values that are not finite are written as null, never as inf or nan.
TEST_F(DemRunOut, NonFiniteValuesAreNull) {
  // No friction anywhere: no sticking spring, so no rotational dt limit (inf).
  const fs::path scene = write("frictionless.yaml", tiny_scene() +
                                                        "material:\n  friction_particle: 0\n  friction_bucket: 0\n"
                                                        "  friction_wall: 0\n");
  const fs::path out = dir_ / "out";
  const Result r = run(scene, out);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string text = read_text(out / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(text.find("inf"), std::string::npos) << text;
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  for (const auto& kv : j.items())
    if (kv.value().is_number_float()) EXPECT_TRUE(std::isfinite(kv.value().get<double>())) << kv.key();
  EXPECT_TRUE(j.at("rotational_dt_s").is_null() || j.at("rotational_dt_s").is_number()) << text;
}

// Whatever reaches the writer non-finite (a pile report gone wrong, a
// measure that divided by zero) is null in summary.json, and the file parses.
TEST_F(DemRunOut, WriterTurnsNonFiniteIntoNull) {
  Scene scene = load_scene_text(tiny_scene());
  PreparedScene p = prepare_scene(scene);
  p.pile.slope_deg = NAN;
  p.pile.packing_fraction = INFINITY;
  p.relax.initial_overlap = -INFINITY;
  p.plan.toe_x = NAN;
  const fs::path out = dir_ / "out";
  fs::create_directory(out);
  RunInfo info;
  info.scene_path = "quo\"te\\back\nline";
  run_scene(scene, p, out.string(), info);
  const std::string text = read_text(out / "summary.json");
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(text)) << text;
  EXPECT_TRUE(j.at("realized_slope_deg").is_null());
  EXPECT_TRUE(j.at("packing_fraction").is_null());
  EXPECT_TRUE(j.at("relax_initial_overlap_ratio").is_null());
  EXPECT_TRUE(j.at("toe_x_m").is_null());
  EXPECT_EQ(j.at("scene").get<std::string>(), info.scene_path);
  EXPECT_TRUE(j.at("particle_count").is_number_integer());
}

// A scoop writes regions.csv (every disc once per phase) and the regions,
// the failure plane at each X/L reached and the FEE comparison into
// summary.json; the regions' counts add up to the discs classified.
TEST_F(DemRunOut, ScoopWritesTheRegionsAndTheEarthmovingComparison) {
  Scene scene = load_scene_text(
      "pile: {count: 80, settle_time: 0.3}\nmotion: {penetration_speed: 0.5, lift_speed: 0.5}\n");
  PreparedScene p = prepare_scene(scene);
  const fs::path out = dir_ / "out";
  fs::create_directory(out);
  const RunSummary sum = run_scene(scene, p, out.string(), "scoop.yaml");
  ASSERT_FALSE(sum.failed) << sum.error;
  std::ifstream f(out / "regions.csv");
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "id,phase,region,x,y,radius,dx,dy,displacement");
  int pen = 0, lift = 0;
  while (std::getline(f, line)) {
    pen += line.find(",penetration,") != std::string::npos;
    lift += line.find(",lift,") != std::string::npos;
  }
  EXPECT_EQ(pen, sum.particles);
  EXPECT_EQ(lift, sum.particles);
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "summary.json"));
  for (const char* phase : {"penetration", "lift"}) {
    const auto& c = j.at("regions").at(phase).at("count");
    EXPECT_EQ(c.at("1").get<int>() + c.at("2").get<int>() + c.at("3").get<int>() + c.at("other").get<int>(),
              sum.particles) << phase;
  }
  // X/L 0.25, 0.5, 0.75, 1.0 where reached, and the end of the penetration.
  const double dl = j.at("D_over_L").get<double>();
  const auto& planes = j.at("failure_plane");
  ASSERT_EQ(int(planes.size()), 1 + int(dl >= 0.25) + int(dl >= 0.5) + int(dl >= 0.75) + int(dl >= 1.0));
  EXPECT_NEAR(planes.back().at("x_over_L").get<double>(), dl, 1e-12);
  const auto& fee = j.at("earthmoving");
  EXPECT_TRUE(fee.at("smooth_valid").get<bool>());
  EXPECT_EQ(int(fee.at("bins").size()), int(std::ceil(dl / 0.1 - 1e-9)));
  EXPECT_GT(fee.at("gamma_N_per_m3").get<double>(), 0.0);
}

// A run without a scoop has no regions: regions.csv is its header only.
TEST_F(DemRunOut, NoScoopNoRegions) {
  const fs::path scene = write("tiny.yaml", tiny_scene());
  const fs::path out = dir_ / "out";
  Scene s = load_scene_text(tiny_scene());
  PreparedScene p = prepare_scene(s);
  fs::create_directory(out);
  run_scene(s, p, out.string(), scene.string());
  EXPECT_EQ(read_text(out / "regions.csv"), "id,phase,region,x,y,radius,dx,dy,displacement\n");
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_TRUE(j.at("regions").is_null());
  EXPECT_TRUE(j.at("earthmoving").is_null());
}

// ------------------------------------------------------- meaningless runs

// A pile outside the domain, or a domain that cannot hold it: exit 2 before
// a step; a pile with no floor under it: exit 2 once settling carried it out.
TEST_F(DemRunOut, PileOutsideTheDomainIsBadInput) {
  const struct {
    std::string set, says;
  } cases[] = {
      {"--set pile.toe_x=1000", "pile.toe_x"},
      {"--set domain.x_max=1e-9", "pile.toe_x"},
      {"--set pile.floor_y=-5", "pile.floor_y"},
      {"--set domain.y_max=0.01", "pile.floor_y"},
      {"--set 'walls=[[[0.5, 0], [0.5, 1]]]' --set pile.count=30", "outside the domain"},
  };
  int n = 0;
  for (const auto& c : cases) {
    const fs::path out = dir_ / ("out" + std::to_string(n++));
    const Result r = run(kPaper, out, c.set);
    EXPECT_EQ(r.status, 2) << c.set << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.set << ": " << r.err;
    EXPECT_FALSE(has_outputs(out)) << c.set;
    // Nor the folder: the last case is refused after settling, once --out was made ready.
    EXPECT_FALSE(fs::exists(out)) << c.set;
  }
  // The folders made for a missing --out go again, up to the one that existed; one that already existed stays.
  const Result nested = run(kPaper, dir_ / "new" / "a" / "b", cases[4].set);
  EXPECT_EQ(nested.status, 2) << nested.err;
  EXPECT_FALSE(fs::exists(dir_ / "new"));
  fs::create_directory(dir_ / "kept");
  EXPECT_EQ(run(kPaper, dir_ / "kept", cases[4].set).status, 2);
  EXPECT_TRUE(fs::is_directory(dir_ / "kept"));
  const fs::path list = write("outside.yaml", "particles:\n  source: list\n"
                                              "  list: [[0.0, 0.006, 0.006, 0, 0, 0], [9.0, 0.006, 0.006, 0, 0, 0]]\n");
  const Result r = run(list, dir_ / "out_list");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("particles.list[1]"), std::string::npos) << r.err;
}

// A run that loses more than guard.max_removed_fraction of its discs fails
// (exit 1) and its summary says so; below the fraction it is a run.
TEST_F(DemRunOut, LosingTheDiscsIsARunFailure) {
  // Four discs; a floor under the first only: three of four fall out.
  const std::string text =
      "particles:\n  source: list\n"
      "  list: [[0.0, 0.006, 0.006, 0, 0, 0], [0.2, 0.006, 0.006, 0, 0, 0], [0.4, 0.006, 0.006, 0, 0, 0],"
      " [0.6, 0.006, 0.006, 0, 0, 0]]\n"
      "walls: [[[-0.05, 0], [0.05, 0]]]\nbucket:\n  enabled: false\nmotion:\n  plan: none\n"
      "domain:\n  y_min: -0.05\ntime:\n  duration: 1.0\n";
  const fs::path scene = write("three_fall.yaml", text);
  const fs::path out = dir_ / "out";
  Result r = run(scene, out);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("max_removed_fraction"), std::string::npos) << r.err;
  nlohmann::json j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_TRUE(j.at("run_failed").get<bool>());
  EXPECT_NE(j.at("error").get<std::string>().find("left the domain"), std::string::npos);
  // Drag holds a falling disc near 0.22 m/s: out of the domain after ~0.3 s.
  EXPECT_LT(j.at("sim_time_s").get<double>(), 0.9);  // stopped when it happened
  // Allowed to lose 90 %: the run goes to its end.
  r = run(scene, out, "--set guard.max_removed_fraction=0.9");
  EXPECT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_FALSE(j.at("run_failed").get<bool>());
  EXPECT_EQ(j.at("particles_removed").get<int>(), 3);
  // Losing all of them fails whatever the fraction.
  const fs::path none = write("all_fall.yaml", "particles:\n  source: list\n"
                                               "  list: [[0.0, 0.006, 0.006, 0, 0, 0]]\n"
                                               "walls: []\nbucket:\n  enabled: false\nmotion:\n  plan: none\n"
                                               "domain:\n  y_min: -0.05\ntime:\n  duration: 1.0\n");
  r = run(none, out, "--set guard.max_removed_fraction=1");
  EXPECT_EQ(r.status, 1) << r.err;
}

// ------------------------------------------------------- long runs

// A run above the step budget is refused at once (exit 2) unless --force;
// the cost is printed before a run starts.
TEST_F(DemRunOut, LongRunsAreRefusedUnlessForced) {
  const struct {
    std::string set;
  } cases[] = {
      {"--set time.duration=1e6"},
      {"--set motion.plan=waypoints --set 'motion.waypoints=[[0, -0.1, 0.05, 0], [1e5, 0.1, 0.05, 0]]'"},
      {"--set time.dt=auto --set material.k_n=1e12 --set material.k_s=1e12"},
  };
  for (const auto& c : cases) {
    const fs::path out = dir_ / "out";
    const Result r = run(kPaper, out, c.set);
    EXPECT_EQ(r.status, 2) << c.set << ": " << r.err;
    EXPECT_NE(r.err.find("--max-steps"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
    EXPECT_LT(r.seconds, 10) << c.set;
    EXPECT_FALSE(has_outputs(out));
  }
  // A small budget: 0.05 s at 1e-5 s is 5000 steps.
  const fs::path scene = write("tiny.yaml", tiny_scene(0.05));
  Result r = run(scene, dir_ / "small", "--max-steps 1000");
  EXPECT_EQ(r.status, 2) << r.err;
  r = run(scene, dir_ / "small", "--max-steps 1000 --force");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("5000 steps"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("of wall time"), std::string::npos) << r.err;  // the estimate
  // Not a terminal: plain progress lines with the ETA, at the interval asked for.
  r = run(scene, dir_ / "small", "--progress-every 0");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("dem_run: "), std::string::npos);
  EXPECT_NE(r.err.find("ETA"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("\r"), std::string::npos) << "a terminal bar on a file";
  for (const char* bad : {"--max-steps 0", "--max-steps lots", "--max-steps nan", "--progress-every -1"}) {
    r = run(scene, dir_ / "small", bad);
    EXPECT_EQ(r.status, 2) << bad;
  }
}

// --engine names one: an empty name ran the own engine, an unknown one was
// refused only after --out was made (an empty folder left).
TEST_F(DemRunOut, AnEmptyOrUnknownEngineIsRefusedAtOnce) {
  const fs::path scene = write("tiny.yaml", tiny_scene(0.05));
  for (const char* e : {"''", "foo", "lammps"}) {
    const fs::path out = dir_ / "out";
    const Result r = run(scene, out, std::string("--engine ") + e);
    EXPECT_EQ(r.status, 2) << e << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << e;
  }
}

// particles.csv is bounded as the steps are: 2000 discs at 1e5 Hz for 1 s
// is 2e8 rows (about 14 GB), which a run within its step budget wrote.
TEST_F(DemRunOut, HugeParticleOutputIsRefusedUnlessForced) {
  const fs::path out = dir_ / "out";
  const Result r = run(kPaper, out, "--set output.particle_rate=1e5 --set pile.count=2000 --set time.duration=1");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("output.particle_rate"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_LT(r.seconds, 10);
  EXPECT_FALSE(fs::exists(out));
  // The count: a snapshot of every disc at the start and every 1 / rate after.
  Scene s = load_scene_text(tiny_scene(0.05));
  s.particle_rate = 100;
  EXPECT_EQ(particle_rows(s, 0.05), (5 + 1) * 2.0);
  EXPECT_EQ(check_particle_rows(s, 0.05, 12), "");
  EXPECT_NE(check_particle_rows(s, 0.05, 11).find("output.particle_rate"), std::string::npos);
  s.particle_rate = 0;
  EXPECT_EQ(particle_rows(s, 1e6), 0.0);
}

// ------------------------------------------------------- slice thickness

// The width scale divides by the slice the run stands for: a listed pile's
// mean diameter (not pile.diameter), or the value given.
TEST_F(DemRunOut, SliceThicknessOfAListIsItsMeanDiameter) {
  const fs::path scene = write("list20.yaml",
                               "particles:\n  source: list\n"
                               "  list: [[0.0, 0.01, 0.01, 0, 0, 0], [0.03, 0.01, 0.01, 0, 0, 0]]\n"
                               "bucket:\n  enabled: false\nmotion:\n  plan: none\ntime:\n  duration: 0.01\n");
  const fs::path out = dir_ / "out";
  Result r = run(scene, out);
  ASSERT_EQ(r.status, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_NEAR(j.at("slice_thickness_m").get<double>(), 0.02, 1e-12);
  r = run(scene, out, "--set material.slice_thickness=0.05");
  ASSERT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_NEAR(j.at("slice_thickness_m").get<double>(), 0.05, 1e-12);
  r = run(scene, out, "--set material.slice_thickness=thick");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("material.slice_thickness"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace loader_dem

namespace loader_dem {
namespace {

// summary.json carries the planner's metrics (metrics.h): two discs resting
// in a still bucket are its payload, exactly, and a still bucket does no work.
TEST(RunSummaryMetrics, TwoDiscsInAStillBucket) {
  const double r = 0.006;
  std::ostringstream os;
  os << "particles:\n  source: list\n  list: [[0.24, 0.0625, " << r << ", 0, 0, 0], [0.265, 0.0625, " << r
     << ", 0, 0, 0]]\nmotion:\n  plan: waypoints\n  waypoints: [[0, 0.3, 0.05, 0]]\n"
        "time:\n  duration: 0.05\noutput:\n  particle_rate: 0\n";
  const Scene scene = load_scene_text(os.str());
  PreparedScene p = prepare_scene(scene);
  char tmpl[] = "/tmp/loader_dem_metrics_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const fs::path dir = tmpl;
  const RunSummary s = run_scene(scene, p, dir.string(), "inline");
  ASSERT_FALSE(s.failed) << s.error;
  const nlohmann::json j = nlohmann::json::parse(read_text(dir / "summary.json"));
  const double payload = 2 * scene.model.material.density * M_PI * r * r * scene.model.bucket.width;
  EXPECT_NEAR(j.at("payload_kg").get<double>(), payload, 1e-12);
  EXPECT_NEAR(j.at("fill_ratio").get<double>(), 2 * M_PI * r * r / scene.model.bucket.area(), 1e-12);
  EXPECT_EQ(j.at("work_J").get<double>(), 0.0);
  EXPECT_EQ(j.at("spilled_kg").get<double>(), 0.0);
  EXPECT_EQ(j.at("peak_resistive_force_N").get<double>(), 0.0);  // the tip never moves
  EXPECT_EQ(j.at("mean_resistive_force_N").get<double>(), 0.0);
  EXPECT_GT(j.at("max_torque_Nm").get<double>(), 0.0);  // the discs' weight about the tip
  EXPECT_EQ(j.at("payload_kg").get<double>(), s.metrics.payload);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace loader_dem

namespace loader_dem {
namespace {

// dem_run tallies the energy budget by default: energy.csv has a row per
// force sample, summary.json's energy block closes to within 1 % of the
// bucket's work (test_energy_budget holds the tighter bounds), and its
// width-scaled work is work_J. --set energy.track=false, or the scene's
// energy.track: false, turns it off.
TEST_F(DemRunOut, EnergyBudgetOfAScoopedRow) {
  std::ostringstream os;
  os << "particles:\n  source: list\n  list: [";
  for (int i = 0; i < 10; ++i) os << (i ? ", " : "") << "[" << 0.013 * i << ", 0.006, 0.006, 0, 0, 0]";
  os << "]\nmotion:\n  plan: waypoints\n  waypoints: [[0, -0.02, 0.001, 0], [0.3, 0.2, 0.001, 0], "
        "[0.4, 0.2, 0.05, 0.3]]\noutput:\n  particle_rate: 0\n  force_rate: 100\n";
  const fs::path scene = write("row.yaml", os.str());
  const fs::path out = dir_ / "on";
  const Result r = run(scene, out);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "summary.json"));
  const nlohmann::json& e = j.at("energy");
  ASSERT_TRUE(e.is_object());
  EXPECT_TRUE(e.at("tracked_every_step").get<bool>());
  const double w = e.at("bucket_work_J").get<double>();
  EXPECT_GT(w, 0.0);
  EXPECT_LT(std::abs(e.at("residual_fraction_of_work").get<double>()), 0.01);
  EXPECT_TRUE(e.at("penetration").is_null());  // waypoints: no scoop phases
  // The tally moves each contact point rigidly, work_J takes the tip's
  // velocity and the turn rate: equal to second order in the turn per step.
  const double w_width = e.at("bucket_work_width_J").get<double>();
  EXPECT_NEAR(w_width, j.at("work_J").get<double>(), 1e-6 * w_width);
  std::istringstream csv(read_text(out / "energy.csv"));
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t,kinetic,potential,elastic,bucket_work,", 0), 0u) << header;
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_GE(rows, 40);  // 100 Hz over 0.4 s, and the end

  const fs::path off = dir_ / "off";
  ASSERT_EQ(run(scene, off, "--set energy.track=false").status, 0);
  const nlohmann::json k = nlohmann::json::parse(read_text(off / "summary.json"));
  EXPECT_TRUE(k.at("energy").is_null());
  EXPECT_EQ(read_text(off / "energy.csv").find('\n') + 1, read_text(off / "energy.csv").size());  // header only
  EXPECT_EQ(k.at("work_J").get<double>(), j.at("work_J").get<double>());  // read-only

  // The scene's own energy.track: false is kept by dem_run too.
  const fs::path quiet = write("quiet.yaml", os.str() + "energy:\n  track: false\n");
  const fs::path off_file = dir_ / "off_file";
  ASSERT_EQ(run(quiet, off_file).status, 0);
  EXPECT_TRUE(nlohmann::json::parse(read_text(off_file / "summary.json")).at("energy").is_null());
}

}  // namespace
}  // namespace loader_dem

// The CSV writer's numbers are the bytes a stream at precision 9 gives
// (what the outputs were written with before, and what their readers parse).
TEST(CsvNumber, SameBytesAsAStreamAtPrecisionNine) {
  std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.1, 1e-5, 1.99442e-05, 123456789.0, 1234567890123.0,
                                1e-300, 4.9e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
                                std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN(),
                                0.000123456789012, 99999999.95, 999999999.5, 0.5, 1.0 / 3.0};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-1074, 1024);
  for (int k = 0; k < 200000; ++k) values.push_back(std::ldexp(mantissa(rng), exponent(rng)));
  for (double v : values) {
    std::ostringstream os;
    os.precision(9);
    os << v;
    std::string line;
    loader_dem::csv_put(line, v);
    ASSERT_EQ(line, os.str()) << "value " << std::hexfloat << v;
  }
  for (int32_t v : {0, 1, -1, 374, std::numeric_limits<int32_t>::max(), std::numeric_limits<int32_t>::min()}) {
    std::ostringstream os;
    os << v;
    std::string line;
    loader_dem::csv_put(line, v);
    EXPECT_EQ(line, os.str());
  }
  std::string row;
  loader_dem::csv_row(row, 0.5, int32_t(3), -2.0);
  EXPECT_EQ(row, "0.5,3,-2\n");
}
