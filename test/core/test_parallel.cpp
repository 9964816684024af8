// The worker pool and the chunked loops (parallel.h): every index visited
// once, fixed contiguous chunks, and a step that gives the same bits for
// one to three threads.
#include <gtest/gtest.h>

#include <atomic>
#include <vector>

#include "fixtures.h"
#include "parallel.h"
#include "stages.h"

namespace loader_dem {
namespace {

using test_fixtures::floor_model;
using test_fixtures::lattice;

TEST(Parallel, PoolVisitsEveryIndexOnceInFixedChunks) {
  for (int threads = 1; threads <= 3; ++threads) {
    WorkerPool pool(threads);
    ASSERT_EQ(pool.threads(), threads);
    for (int64_t n : {0, 1, 2, 7, 1000, 4099}) {
      std::vector<std::atomic<int>> hits(static_cast<size_t>(n));
      std::vector<int64_t> begin(threads, -1), end(threads, -1);
      for (int round = 0; round < 3; ++round) {
        pool.run(n, [&](int c, int64_t b, int64_t e) {
          for (int64_t i = b; i < e; ++i) hits[size_t(i)]++;
          if (round == 0) {
            begin[c] = b;
            end[c] = e;
          } else {
            EXPECT_EQ(begin[c], b) << "chunk " << c << " moved";
            EXPECT_EQ(end[c], e) << "chunk " << c << " moved";
          }
        });
      }
      for (int64_t i = 0; i < n; ++i) ASSERT_EQ(hits[size_t(i)].load(), 3) << "index " << i << ", threads " << threads;
      // Contiguous chunks in chunk order, covering [0, n).
      EXPECT_EQ(begin[0], 0);
      for (int c = 1; c < threads; ++c) EXPECT_EQ(begin[c], end[c - 1]);
      EXPECT_EQ(end[threads - 1], n);
    }
  }
}

TEST(Parallel, ForChunksRunsSeriallyBelowTheThreshold) {
  Model m = floor_model();
  m.parallel.threads = 3;
  m.parallel.min_contacts = 100;
  Scratch sc;
  int calls = 0;
  EXPECT_EQ(for_chunks(m, sc, 99, [&](int c, int64_t b, int64_t e) {
              ++calls;
              EXPECT_EQ(c, 0);
              EXPECT_EQ(b, 0);
              EXPECT_EQ(e, 99);
            }),
            1);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(pool_for(m, sc, 99), nullptr);
  std::atomic<int> visited{0};
  EXPECT_EQ(for_chunks(m, sc, 300, [&](int, int64_t b, int64_t e) { visited += int(e - b); }), 3);
  EXPECT_EQ(visited.load(), 300);
  EXPECT_GE(sc.chunk_overlap.size(), 3u);
  ASSERT_NE(pool_for(m, sc, 300), nullptr);
  EXPECT_EQ(pool_for(m, sc, 300)->threads(), 3);
}

// A lattice on the floor stepped with 1, 2 and 3 threads (every loop
// parallel): the same state hash after every 100 steps.
TEST(Parallel, StepGivesTheSameBitsForOneToThreeThreads) {
  std::vector<uint64_t> hashes[3];
  for (int threads = 1; threads <= 3; ++threads) {
    Model m = floor_model();
    m.parallel.threads = threads;
    m.parallel.min_contacts = 1;
    State s = lattice(m, 20, 8);
    s.vx[5] = 0.3;  // something moving
    Stepper stepper;
    for (int k = 0; k < 1000; ++k) {
      stepper.step(m, s, s.bucket);
      if (k % 100 == 99) hashes[threads - 1].push_back(s.hash());
    }
  }
  EXPECT_EQ(hashes[0], hashes[1]);
  EXPECT_EQ(hashes[0], hashes[2]);
}

}  // namespace
}  // namespace loader_dem
