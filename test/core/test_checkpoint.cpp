// Checkpoints (checkpoint.h): save, load, step is bit-identical to stepping
// on (State::hash), raw and through the guard; a bad, short, foreign or
// absurd file throws CheckpointError and never touches the state.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "../../fuzz/fuzz_model.h"
#include "loader_dem/checkpoint.h"
#include "loader_dem/guard.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/scene_file.h"
#include "stages.h"

namespace loader_dem {
namespace {

// A small pile with the bucket scooping and sleeping on: contact histories,
// bucket contacts and sleepers are all in the state when it is saved.
PreparedScene small_scoop() {
  static const PreparedScene p = prepare_scene(load_scene_text(
      "pile:\n  count: 60\n  settle_time: 0.3\nsleep:\n  enabled: true\n"
      "motion:\n  penetration_speed: 0.5\n  lift_speed: 0.5\n  start_gap: 0.002\n"
      "bucket:\n  shape: [[0, 0], [-0.04, 0], [-0.04, 0.03]]\noutput:\n  particle_rate: 0\n"));
  return p;
}

void run(const Model& m, State& s, Scratch& sc, const Trajectory& tr, int steps) {
  for (int k = 0; k < steps; ++k) step(m, s, sc, tr.pose_at(s.time + m.dt));
}

std::string temp_path(const char* name) { return ::testing::TempDir() + "/" + name; }

TEST(Checkpoint, SaveLoadStepIsBitIdentical) {
  PreparedScene p = small_scoop();
  const Model& m = p.model;
  State s = p.state;
  Scratch sc;
  run(m, s, sc, p.trajectory, 6000);  // the bucket is in the pile by now
  ASSERT_GT(s.pairs.size(), 0u);
  ASSERT_GT(s.bucket_contacts.size(), 0u) << "pick a later save point: no bucket contact yet";
  const std::string path = temp_path("scoop.ckp");
  save_checkpoint(path, m, s);
  EXPECT_FALSE(std::ifstream(path + ".partial").good());  // renamed into place
  State loaded = load_checkpoint(path, m);
  EXPECT_EQ(loaded.hash(), s.hash());
  // Stepping on with the warm scratch, and the loaded copy with a fresh one.
  run(m, s, sc, p.trajectory, 3000);
  Scratch fresh;
  run(m, loaded, fresh, p.trajectory, 3000);
  EXPECT_EQ(loaded.hash(), s.hash());
  EXPECT_EQ(loaded.step, s.step);
}

TEST(Checkpoint, GuardedRunResumesBitIdentical) {
  PreparedScene p = small_scoop();
  const Model& m = p.model;
  State s = p.state;
  GuardedStepper a(m);
  const auto pose = [&](double t) { return p.trajectory.pose_at(t); };
  const auto none = [](const StepRecord&) {};
  ASSERT_TRUE(a.advance(s, 0.05, pose, none));
  std::stringstream bytes;
  write_checkpoint(bytes, m, s);
  ASSERT_TRUE(a.advance(s, 0.08, pose, none));
  State r = read_checkpoint(bytes, m);
  GuardedStepper b(m);
  ASSERT_TRUE(b.advance(r, 0.08, pose, none));
  EXPECT_EQ(a.status().recoveries, 0);
  EXPECT_EQ(r.hash(), s.hash());
}

std::string checkpoint_bytes(const Model& m, const State& s) {
  std::ostringstream o;
  write_checkpoint(o, m, s);
  return o.str();
}

void expect_rejected(const Model& m, const std::string& bytes, const char* why) {
  std::istringstream in(bytes);
  try {
    read_checkpoint(in, m);
    ADD_FAILURE() << "accepted: " << why;
  } catch (const CheckpointError&) {
  } catch (const std::exception& e) {
    ADD_FAILURE() << why << ": threw " << e.what() << " instead of CheckpointError";
  }
}

TEST(Checkpoint, EveryTruncationIsRejected) {
  PreparedScene p = small_scoop();
  State s = p.state;
  Scratch sc;
  run(p.model, s, sc, p.trajectory, 200);
  const std::string good = checkpoint_bytes(p.model, s);
  for (size_t n = 0; n < good.size(); n += (n < 256 ? 1 : 97)) expect_rejected(p.model, good.substr(0, n), "truncated");
  // Nor is a longer one: a checkpoint with bytes appended, or two run together, loaded as the first.
  expect_rejected(p.model, good + std::string(1, '\0'), "one byte appended");
  expect_rejected(p.model, good + good, "two checkpoints");
}

// One flipped bit anywhere in a checkpoint of a scoop in the pile: refused
// with CheckpointError, or loaded into a state that 300 guarded steps leave
// finite (every 31st bit).
TEST(Checkpoint, AFlippedBitIsRefusedOrStepsFinite) {
  PreparedScene p = small_scoop();
  const Model& m = p.model;
  State s = p.state;
  Scratch sc;
  run(m, s, sc, p.trajectory, 6000);
  ASSERT_GT(s.bucket_contacts.size(), 0u);
  const std::string good = checkpoint_bytes(m, s);
  const auto pose = [&](double t) { return p.trajectory.pose_at(t); };
  int loaded = 0, refused = 0;
  for (size_t bit = 0; bit < 8 * good.size(); bit += 31) {
    std::string b = good;
    b[bit / 8] = char(b[bit / 8] ^ (1 << (bit % 8)));
    std::istringstream in(b);
    State r;
    try {
      r = read_checkpoint(in, m);
    } catch (const CheckpointError&) {
      ++refused;
      continue;
    }
    ++loaded;
    GuardedStepper g(m);
    bool finite = true;
    g.advance(r, r.time + 300 * m.dt, pose, [&](const StepRecord& rec) {
      finite = finite && std::isfinite(rec.report.fx) && std::isfinite(rec.report.fy);
    });
    for (int i = 0; i < r.size(); ++i) finite = finite && std::isfinite(r.x[i]) && std::isfinite(r.vx[i]);
    EXPECT_TRUE(finite) << "bit " << bit;
  }
  EXPECT_GT(loaded, 0);
  EXPECT_GT(refused, 0);
}

TEST(Checkpoint, ForeignOrCorruptFilesAreRejected) {
  PreparedScene p = small_scoop();
  const Model& m = p.model;
  State s = p.state;
  Scratch sc;
  run(m, s, sc, p.trajectory, 200);
  const std::string good = checkpoint_bytes(m, s);
  Model other = m;
  other.material.k_n *= 2;
  expect_rejected(other, good, "another model");
  std::string bad = good;
  bad[0] = 'X';
  expect_rejected(m, bad, "bad magic");
  // A non-finite position: the x array follows time, step, removed and the id array.
  const size_t n = s.x.size(), x0 = 8 + 8 + 24 + 8 + 4 * n + 8;
  bad = good;
  const double nan = NAN;
  std::memcpy(&bad[x0], &nan, 8);
  expect_rejected(m, bad, "NaN position");
  // A contact pointing past the last particle.
  State c = s;
  ASSERT_FALSE(c.pairs.empty());
  c.pairs.back().j = int32_t(n) + 5;
  expect_rejected(m, checkpoint_bytes(m, c), "contact index out of range");
  // A failed load leaves the state being restored into as it was.
  State target = s;
  const uint64_t before = target.hash();
  try {
    std::istringstream in(bad);
    target = read_checkpoint(in, m);
  } catch (const CheckpointError&) {
  }
  EXPECT_EQ(target.hash(), before);
}

// A 200-byte file that claims a billion contacts: rejected as truncated,
// without first allocating the 24 GB it claims.
TEST(Checkpoint, AbsurdSizesDoNotAllocate) {
  const Model m;
  State empty;
  const std::string head = checkpoint_bytes(m, empty).substr(0, 8 + 8 + 24);
  std::string bytes = head;
  const uint64_t zero = 0, billion = 1000000000ull;
  for (int k = 0; k < 12; ++k) bytes.append(reinterpret_cast<const char*>(&zero), 8);  // particle arrays
  bytes.append(reinterpret_cast<const char*>(&billion), 8);                           // pairs
  bytes.append(64, '\0');
  std::istringstream in(bytes);
  try {
    read_checkpoint(in, m);
    FAIL() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  // Beyond the hard limit: rejected from the size alone.
  bytes = head;
  const uint64_t huge = ~uint64_t(0);
  bytes.append(reinterpret_cast<const char*>(&huge), 8);
  expect_rejected(m, bytes, "size beyond the limit");
}


// Every field's range: a checkpoint whose numbers are finite but impossible
// (one flipped exponent bit in the time, a negative count, a disc far outside
// the domain) is refused before anything uses it.
TEST(Checkpoint, FieldsOutOfRangeAreRejected) {
  PreparedScene p = small_scoop();
  const Model& m = p.model;
  State s = p.state;
  Scratch sc;
  run(m, s, sc, p.trajectory, 200);
  {
    std::istringstream in(checkpoint_bytes(m, s));
    EXPECT_NO_THROW(read_checkpoint(in, m));  // the unmodified state loads
  }
  auto with = [&](auto change) {
    State c = s;
    change(c);
    return checkpoint_bytes(m, c);
  };
  expect_rejected(m, with([](State& c) { c.time = 1e10; }), "time 1e10");
  expect_rejected(m, with([](State& c) { c.time = -0.01; }), "negative time");
  expect_rejected(m, with([](State& c) { c.time = kMaxCheckpointTime * 2; c.step = int64_t(4e15); }),
                  "time beyond the bound with a matching step count");
  expect_rejected(m, with([](State& c) { c.step = -1; }), "negative step");
  expect_rejected(m, with([](State& c) { c.step = 3; }), "time more than its steps can reach");
  expect_rejected(m, with([](State& c) { c.step = 0; }), "steps 0 but time > 0");
  expect_rejected(m, with([](State& c) { c.removed = -4; }), "negative removed count");
  expect_rejected(m, with([&](State& c) { c.x[0] = m.domain.x_max + 1.0; }), "disc outside the domain");
  expect_rejected(m, with([&](State& c) { c.y[1] = -1e300; }), "disc at -1e300");
  expect_rejected(m, with([](State& c) { c.vx[0] = 1e9; }), "speed 1e9 m/s");
  expect_rejected(m, with([](State& c) { c.omega[0] = 1e12; }), "spin 1e12 rad/s");
  expect_rejected(m, with([](State& c) { c.radius[0] = 1e6; }), "radius 1e6 m");
  expect_rejected(m, with([](State& c) { c.rest_time[0] = -1; }), "negative rest time");
  expect_rejected(m, with([](State& c) { c.bucket.x = 1e12; }), "bucket at 1e12 m");
  expect_rejected(m, with([](State& c) { c.bucket_prev.angle = 1e9; }), "bucket angle 1e9 rad");
  // A stored time whose top exponent bit is flipped.
  std::string flipped = checkpoint_bytes(m, s);
  double t;
  std::memcpy(&t, &flipped[16], 8);
  ASSERT_EQ(t, s.time);
  uint64_t bits;
  std::memcpy(&bits, &t, 8);
  bits ^= uint64_t(1) << 62;
  std::memcpy(&flipped[16], &bits, 8);
  expect_rejected(m, flipped, "time with a flipped exponent bit");
}

// load_checkpoint opens regular files only, with a size limit, and
// save_checkpoint never writes through a link or onto a special file.
TEST(Checkpoint, FilesAreRegularAndBounded) {
  PreparedScene p = small_scoop();
  const Model& m = p.model;
  const State& s = p.state;
  const std::string dir = ::testing::TempDir() + "/ckp_files_" + std::to_string(::getpid());
  ASSERT_EQ(::mkdir(dir.c_str(), 0700), 0);
  const std::string good = dir + "/good.ckp";
  save_checkpoint(good, m, s);
  EXPECT_EQ(load_checkpoint(good, m).hash(), s.hash());
  const std::size_t size = checkpoint_bytes(m, s).size();
  EXPECT_THROW(load_checkpoint(good, m, size - 1), FileError);  // over the limit
  EXPECT_EQ(load_checkpoint(good, m, size).hash(), s.hash());
  const std::string fifo = dir + "/fifo.ckp";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THROW(load_checkpoint(fifo, m), FileError);  // returns at once, no writer needed
  const std::string link = dir + "/link.ckp";
  ASSERT_EQ(::symlink(good.c_str(), link.c_str()), 0);
  EXPECT_THROW(load_checkpoint(link, m), FileError);
  EXPECT_THROW(load_checkpoint(dir + "/missing.ckp", m), FileError);
  EXPECT_THROW(load_checkpoint(dir, m), FileError);
  // Saving onto the link or the FIFO is refused, and the link's target is untouched.
  State other = s;
  other.time = 0;
  other.x[0] += 1e-4;
  EXPECT_THROW(save_checkpoint(link, m, other), FileError);
  EXPECT_THROW(save_checkpoint(fifo, m, other), FileError);
  EXPECT_EQ(load_checkpoint(good, m).hash(), s.hash());
  EXPECT_EQ(path_kind(link), PathKind::kSymlink);
  // A regular file that is not a checkpoint (empty, shorter than the magic,
  // anything else) is not replaced; a checkpoint is.
  const std::string foreign = dir + "/foreign.ckp";
  for (const std::string text : {"", "LDEM", "keep this\n"}) {
    { std::ofstream(foreign, std::ios::binary) << text; }
    try {
      save_checkpoint(foreign, m, other);
      ADD_FAILURE() << "replaced '" << text << "'";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find("not a loader_dem checkpoint"), std::string::npos) << e.what();
    }
    std::ifstream in(foreign, std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), text);
  }
  save_checkpoint(good, m, other);
  EXPECT_EQ(load_checkpoint(good, m).hash(), other.hash());
  for (const char* f : {"good.ckp", "fifo.ckp", "link.ckp", "foreign.ckp"}) ::unlink((dir + "/" + f).c_str());
  ::rmdir(dir.c_str());
}

// The fuzzer's seed corpus: the valid seeds still load into fuzz_model()
// (the range checks refuse nothing the stepper makes), every bad one and
// every regression throws CheckpointError.
TEST(Checkpoint, FuzzCorpusSeedsLoadOrAreRefused) {
  const Model m = fuzz_model();
  const std::string dir = std::string(LOADER_DEM_SOURCE_DIR) + "/fuzz/corpus/checkpoint/";
  for (const char* good : {"empty.ckp", "heap3.ckp", "bucket_contact.ckp", "asleep.ckp"}) {
    std::ifstream in(dir + good, std::ios::binary);
    ASSERT_TRUE(in.good()) << good;
    EXPECT_NO_THROW(read_checkpoint(in, m)) << good;
  }
  for (const char* bad : {"truncated.ckp", "other_model.ckp", "regress_absurd_pairs_count.ckp",
                          "regress_grid_overflow.ckp", "regress_wall_contact_on_bucket_segment.ckp",
                          "regress_time_1e10.ckp", "regress_time_exponent_flip.ckp", "regress_negative_time.ckp",
                          "regress_negative_step.ckp", "regress_negative_removed.ckp",
                          "regress_disc_far_away.ckp"}) {
    std::ifstream in(dir + bad, std::ios::binary);
    ASSERT_TRUE(in.good()) << bad;
    std::ostringstream bytes;
    bytes << in.rdbuf();
    expect_rejected(m, bytes.str(), bad);
  }
}

}  // namespace
}  // namespace loader_dem
