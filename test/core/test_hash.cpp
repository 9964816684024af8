// FNV-1a (include/loader_dem/hash.h): the published test vectors, and the
// state hash and model fingerprint pinned, so a change to either is seen.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loader_dem/checkpoint.h"
#include "loader_dem/hash.h"
#include "loader_dem/state.h"

namespace loader_dem {
namespace {

uint64_t fnv(const std::string& s) {
  Fnv1a f;
  f.bytes(s.data(), s.size());
  return f.h;
}

TEST(Hash, PublishedVectors) {
  EXPECT_EQ(fnv(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv("foobar"), 0x85944171f73967e8ull);
}

TEST(Hash, VecHashesTheCountThenTheElements) {
  const std::vector<double> v{1.0, -2.5};
  Fnv1a a, b;
  a.vec(v);
  b.pod(v.size());
  b.bytes(v.data(), 2 * sizeof(double));
  EXPECT_EQ(a.h, b.h);
  Fnv1a c;
  c.vec(std::vector<double>{});
  Fnv1a d;
  d.pod(std::size_t(0));
  EXPECT_EQ(c.h, d.h);
}

TEST(Hash, StateHashAndModelFingerprintArePinned) {
  // Recorded hashes (bench/results, checkpoints) were made with these: the
  // values below are the ones the engine has always given. The model is
  // pinned as it was built when they were recorded: no bucket outline.
  Model m;
  m.bucket.outline.points.clear();
  State s;
  s.add_particle(m, 0.1, 0.2, 0.01, 0.5, -0.25, 2.0);
  s.add_particle(m, 0.13, 0.2, 0.012);
  s.time = 0.25;
  s.step = 25000;
  s.bucket = {0.3, 0.1, 0.2};
  s.bucket_prev = {0.29, 0.1, 0.2};
  EXPECT_EQ(s.hash(), 0xe688ed5a7d60915aull);
  EXPECT_EQ(model_fingerprint(m), 0x462e12610948c502ull);
}

}  // namespace
}  // namespace loader_dem
