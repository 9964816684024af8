// Staged values (staged.h): released oldest first up to a time, discarded
// after a time, each value once.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "loader_dem/staged.h"

namespace loader_dem {
namespace {

TEST(Staged, ReleasesInOrderUpToATime) {
  StagedValues<std::string> v;
  EXPECT_TRUE(v.empty());
  v.stage(0.1, "a");
  v.stage(0.2, "b");
  v.stage(0.3, "c");
  EXPECT_EQ(v.size(), 3u);
  std::vector<std::pair<double, std::string>> got;
  auto take = [&](double t, const std::string& s) { got.emplace_back(t, s); };
  v.release(0.2, take);  // at or before 0.2
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], std::make_pair(0.1, std::string("a")));
  EXPECT_EQ(got[1], std::make_pair(0.2, std::string("b")));
  v.release(0.2, take);  // nothing twice
  EXPECT_EQ(got.size(), 2u);
  EXPECT_EQ(v.size(), 1u);
  v.release(1.0, take);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[2].second, "c");
  EXPECT_TRUE(v.empty());
}

// A rollback to t voids what was staged after t; what is at or before t
// stays and is released later.
TEST(Staged, DiscardDropsOnlyWhatCameAfter) {
  StagedValues<int> v;
  for (int k = 1; k <= 5; ++k) v.stage(0.25 * k, k);
  v.discard_after(0.75);
  EXPECT_EQ(v.size(), 3u);
  v.stage(0.8, 40);  // the re-run
  std::vector<int> got;
  v.release(2.0, [&](double, int x) { got.push_back(x); });
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3, 40}));
  v.discard_after(0.0);
  EXPECT_TRUE(v.empty());
}

}  // namespace
}  // namespace loader_dem
