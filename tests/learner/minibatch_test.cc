#include "learner/minibatch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <vector>

namespace rgmt::learner {
namespace {

TEST(MiniBatchTest, ChunkSizesSpreadTheRemainder) {
  EXPECT_EQ(ChunkSizes(12, 4), (std::vector<int32_t>{3, 3, 3, 3}));
  EXPECT_EQ(ChunkSizes(10, 4), (std::vector<int32_t>{3, 3, 2, 2}));
  EXPECT_EQ(ChunkSizes(2, 4), (std::vector<int32_t>{1, 1, 0, 0}));
  EXPECT_EQ(ChunkSizes(0, 2), (std::vector<int32_t>{0, 0}));
}

TEST(MiniBatchTest, PartitionCoversEveryItemOnce) {
  std::vector<int32_t> items(10);
  std::iota(items.begin(), items.end(), 100);
  std::mt19937_64 rng(7);
  std::vector<MiniBatch> batches;
  PartitionMiniBatches(items, 4, 2, rng, &batches);
  ASSERT_EQ(batches.size(), 4u);
  std::vector<int32_t> seen;
  for (int b = 0; b < 4; ++b) {
    EXPECT_EQ(batches[b].epoch, 2);
    EXPECT_EQ(batches[b].index, b);
    EXPECT_EQ(batches[b].indices.size(), b < 2 ? 3u : 2u);
    EXPECT_EQ(batches[b].num_from_pool(), 0);
    EXPECT_EQ(batches[b].from_pool.size(), batches[b].indices.size());
    seen.insert(seen.end(), batches[b].indices.begin(), batches[b].indices.end());
  }
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(seen, items);
}

TEST(MiniBatchTest, SameSeedSameBatchesOtherSeedOtherOrder) {
  std::vector<int32_t> items(64);
  std::iota(items.begin(), items.end(), 0);
  auto run = [&](uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<MiniBatch> out;
    for (int epoch = 0; epoch < 3; ++epoch) PartitionMiniBatches(items, 4, epoch, rng, &out);
    std::vector<int32_t> flat;
    for (const MiniBatch& mb : out) flat.insert(flat.end(), mb.indices.begin(), mb.indices.end());
    return flat;
  };
  EXPECT_EQ(run(1), run(1));
  EXPECT_NE(run(1), run(2));
}

TEST(MiniBatchTest, PortableDrawsAreInRangeAndFixedForASeed) {
  std::mt19937_64 rng(42);
  std::vector<int> counts(3, 0);
  for (int i = 0; i < 30000; ++i) ++counts[UniformIndex(rng, 3)];
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
  for (int i = 0; i < 1000; ++i) {
    const double u = UniformUnit(rng);
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
  // mt19937_64 is specified by the standard: its 10000th output from the default seed.
  std::mt19937_64 standard;
  standard.discard(9999);
  EXPECT_EQ(standard(), 9981545732273789042ull);
}

}  // namespace
}  // namespace rgmt::learner
