// The bounds on what a client can make the node keep (src/ros/bounds.h):
// the checkpoint folder's budget and the tf buffer's frames and samples,
// with no master. The node's use of them: test/ros/test_bounds.py.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <tf2/buffer_core.h>
#include <unistd.h>

#include "bounds.h"

namespace loader_dem {
namespace {

class Folder {
 public:
  Folder() {
    char tmpl[] = "/tmp/test_bounds_XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~Folder() {
    for (const std::string& f : made_) std::remove(f.c_str());
    ::rmdir(path_.c_str());
  }
  void file(const std::string& name, std::size_t bytes) {
    std::ofstream(made(name), std::ios::binary) << std::string(bytes, 'x');
  }
  std::string made(const std::string& name) {
    made_.insert(made_.begin(), path_ + "/" + name);
    return made_.front();
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string> made_;
};

constexpr int64_t kSecond = 1000000000;

TEST(DirUsage, CountsRegularFilesOnlyAndLeavesOutTheOneReplaced) {
  Folder d;
  d.file("a.ckp", 100);
  d.file("b.ckp", 250);
  d.file(".b.ckp.1234.partial", 7);  // a temporary left by an interrupted save is the node's too
  ASSERT_EQ(::symlink("/etc/passwd", d.made("link").c_str()), 0);
  ASSERT_EQ(::mkdir(d.made("sub").c_str(), 0700), 0);
  DirUsage u = dir_usage(d.path(), "");
  EXPECT_EQ(u.files, 3u);
  EXPECT_EQ(u.bytes, 357u);
  EXPECT_TRUE(u.error.empty());
  u = dir_usage(d.path(), "b.ckp");
  EXPECT_EQ(u.files, 2u);
  EXPECT_EQ(u.bytes, 107u);
  EXPECT_FALSE(dir_usage(d.path() + "/missing", "").error.empty());
}

TEST(StateBudget, RefusesTheFileBeyondTheCountNamingTheParameter) {
  Folder d;
  d.file("a.ckp", 10);
  d.file("b.ckp", 10);
  EXPECT_EQ(check_state_budget(d.path(), "c.ckp", 10, 3, 1000), "");  // the third of three
  d.file("c.ckp", 10);
  const std::string why = check_state_budget(d.path(), "d.ckp", 10, 3, 1000);
  EXPECT_NE(why.find("limits/max_saved_states"), std::string::npos) << why;
  EXPECT_NE(why.find("3 other files"), std::string::npos) << why;
  // Overwriting one of them does not count twice.
  EXPECT_EQ(check_state_budget(d.path(), "b.ckp", 10, 3, 1000), "");
}

TEST(StateBudget, RefusesTheBytesBeyondTheBudgetCountingAReplacedFileOnce) {
  Folder d;
  d.file("a.ckp", 600);
  d.file("b.ckp", 300);
  // 600 + 300 + 100 = 1000: exactly the budget.
  EXPECT_EQ(check_state_budget(d.path(), "c.ckp", 100, 10, 1000), "");
  const std::string why = check_state_budget(d.path(), "c.ckp", 101, 10, 1000);
  EXPECT_NE(why.find("limits/max_state_dir_bytes"), std::string::npos) << why;
  EXPECT_NE(why.find("900 bytes"), std::string::npos) << why;
  // b.ckp replaced at 400 bytes: 600 + 400, its old 300 not counted.
  EXPECT_EQ(check_state_budget(d.path(), "b.ckp", 400, 10, 1000), "");
  EXPECT_NE(check_state_budget(d.path(), "b.ckp", 401, 10, 1000), "");
  // A checkpoint larger than the whole budget, without overflowing the sum.
  EXPECT_NE(check_state_budget(d.path(), "c.ckp", UINT64_MAX, 10, 1000), "");
  EXPECT_NE(check_state_budget(d.path() + "/missing", "c.ckp", 1, 10, 1000).find("state_dir"), std::string::npos);
}

TEST(TfBounds, RefusesTransformsNamingFramesBeyondTheLimit) {
  TfBounds b(4, 1000.0);
  std::string why;
  ASSERT_EQ(b.check("pile", "bucket", 1 * kSecond, false, &why), TfBounds::Verdict::kAdmit);
  b.note("pile", "bucket", 1 * kSecond, false, true);
  b.note("world", "pile", 0, true, true);
  EXPECT_EQ(b.frames(), 3u);
  // One new frame fits (the fourth), two do not.
  EXPECT_EQ(b.check("pile", "boom", kSecond, false, &why), TfBounds::Verdict::kAdmit);
  EXPECT_EQ(b.check("arm", "boom", kSecond, false, &why), TfBounds::Verdict::kTooManyFrames);
  EXPECT_NE(why.find("tf_max_frames"), std::string::npos) << why;
  b.note("pile", "boom", kSecond, false, true);
  EXPECT_EQ(b.frames(), 4u);
  EXPECT_EQ(b.check("boom", "stick", kSecond, false, &why), TfBounds::Verdict::kTooManyFrames);
  // Frames already held keep coming, however many were refused; "/pile" is tf2's "pile".
  EXPECT_EQ(b.check("/pile", "bucket", 2 * kSecond, false, &why), TfBounds::Verdict::kAdmit);
  EXPECT_EQ(b.check("world", "boom", 2 * kSecond, true, &why), TfBounds::Verdict::kAdmit);
}

TEST(TfBounds, ThinsAFrameToItsRateAndKeepsItsSamplesInOrder) {
  TfBounds b(100, 1000.0);  // 1 ms apart at least
  std::string why;
  b.note("pile", "bucket", 10 * kSecond, false, true);
  EXPECT_EQ(b.check("pile", "bucket", 10 * kSecond + 999999, false, &why), TfBounds::Verdict::kTooFast);
  EXPECT_NE(why.find("tf_max_rate"), std::string::npos) << why;
  EXPECT_EQ(b.check("pile", "bucket", 10 * kSecond, false, &why), TfBounds::Verdict::kTooFast);  // repeated
  EXPECT_EQ(b.check("pile", "bucket", 9 * kSecond, false, &why), TfBounds::Verdict::kTooFast);   // older
  EXPECT_EQ(b.check("pile", "bucket", 10 * kSecond + 1000000, false, &why), TfBounds::Verdict::kAdmit);
  // Another frame, and a static transform, are not held to bucket's newest.
  EXPECT_EQ(b.check("pile", "boom", 10 * kSecond, false, &why), TfBounds::Verdict::kAdmit);
  EXPECT_EQ(b.check("pile", "bucket", 10 * kSecond, true, &why), TfBounds::Verdict::kAdmit);
  // A sample tf2 did not store (old data) does not move the newest.
  b.note("pile", "bucket", 20 * kSecond, false, false);
  EXPECT_EQ(b.check("pile", "bucket", 11 * kSecond, false, &why), TfBounds::Verdict::kAdmit);
  // After the buffer is cleared (the clock went back), older stamps come in again; the frames stay.
  b.clear_samples();
  EXPECT_EQ(b.check("pile", "bucket", 1 * kSecond, false, &why), TfBounds::Verdict::kAdmit);
  EXPECT_EQ(b.frames(), 2u);
}

geometry_msgs::TransformStamped transform(const std::string& parent, const std::string& child, int64_t ns) {
  geometry_msgs::TransformStamped t;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.header.stamp.fromNSec(uint64_t(ns));
  t.transform.rotation.w = 1.0;
  return t;
}

// The node's admission in front of a real tf2 buffer: a publisher of
// ever new frames, one flooding a frame with stamps a microsecond apart,
// and one repeating old stamps, grow it no further than the bounds, and the
// pile -> bucket chain is still looked up.
TEST(TfBounds, KeepsATf2BufferWithinItsFramesAndSamples) {
  tf2::BufferCore buffer(ros::Duration(30.0));
  TfBounds b(50, 100.0);
  std::size_t refused_frames = 0, thinned = 0, not_stored = 0;
  auto offer = [&](const geometry_msgs::TransformStamped& t) {
    std::string why;
    const int64_t ns = int64_t(t.header.stamp.toNSec());
    const TfBounds::Verdict v = b.check(t.header.frame_id, t.child_frame_id, ns, false, &why);
    if (v == TfBounds::Verdict::kTooManyFrames) ++refused_frames;
    if (v == TfBounds::Verdict::kTooFast) ++thinned;
    if (v != TfBounds::Verdict::kAdmit) return;
    const bool stored = buffer.setTransform(t, "test", false);
    if (!stored) ++not_stored;  // tf2 also prints a warning for each (TF_REPEATED_DATA, TF_OLD_DATA)
    b.note(t.header.frame_id, t.child_frame_id, ns, false, stored);
  };
  const int64_t t0 = 1000 * kSecond;
  offer(transform("pile", "bucket", t0));
  for (int k = 0; k < 500; ++k) offer(transform("pile", "hostile_" + std::to_string(k), t0));
  std::vector<std::string> names;
  buffer._getFrameStrings(names);
  EXPECT_EQ(names.size(), 50u);  // tf2's own count: the bound's
  EXPECT_EQ(b.frames(), 50u);
  EXPECT_EQ(refused_frames, 452u);  // 2 + 48 hostile frames fit
  // 1e5 samples of one frame 1 us apart over 0.1 s: 100 Hz lets every 10000th in.
  for (int k = 1; k <= 100000; ++k) offer(transform("pile", "hostile_0", t0 + int64_t(k) * 1000));
  EXPECT_EQ(thinned, 100000u - 10u);
  // Repeated and older stamps are thinned before tf2 sees them, so tf2 refuses none.
  for (int k = 0; k < 1000; ++k) offer(transform("pile", "hostile_1", t0 - int64_t(k % 3) * kSecond));
  EXPECT_EQ(thinned, 100000u - 10u + 1000u);  // hostile_1 already holds t0
  EXPECT_EQ(not_stored, 0u);
  offer(transform("pile", "bucket", t0 + kSecond / 2));
  const auto got = buffer.lookupTransform("pile", "bucket", ros::Time().fromNSec(uint64_t(t0 + kSecond / 4)));
  EXPECT_DOUBLE_EQ(got.transform.rotation.w, 1.0);
}

}  // namespace
}  // namespace loader_dem
