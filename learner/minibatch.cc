#include "learner/minibatch.h"

#include <algorithm>
#include <limits>
#include <utility>

#include "common/util/status.h"

namespace rgmt::learner {

uint64_t UniformIndex(std::mt19937_64& rng, uint64_t n) {
  RGMT_CHECK(n >= 1) << "n " << n << " must be >= 1";
  // accept r below the largest multiple of n representable, so r % n is unbiased
  const uint64_t max = std::numeric_limits<uint64_t>::max();
  const uint64_t limit = max - (max % n + 1) % n;
  uint64_t r = rng();
  while (r > limit) r = rng();
  return r % n;
}

double UniformUnit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

void Shuffle(std::span<int32_t> items, std::mt19937_64& rng) {
  for (size_t i = items.size(); i > 1; --i) {
    const auto j = static_cast<size_t>(UniformIndex(rng, i));
    std::swap(items[i - 1], items[j]);
  }
}

std::vector<int32_t> ChunkSizes(int64_t n, int k) {
  RGMT_CHECK(k >= 1 && n >= 0) << "k " << k << " must be >= 1 and n " << n << " >= 0";
  std::vector<int32_t> sizes(static_cast<size_t>(k), static_cast<int32_t>(n / k));
  for (int64_t i = 0; i < n % k; ++i) ++sizes[static_cast<size_t>(i)];
  return sizes;
}

int MiniBatch::num_from_pool() const {
  return static_cast<int>(std::count(from_pool.begin(), from_pool.end(), uint8_t{1}));
}

void PartitionMiniBatches(std::span<const int32_t> items, int num_mini_batches, int epoch,
                          std::mt19937_64& rng, std::vector<MiniBatch>* out) {
  RGMT_CHECK(out != nullptr) << "out is null";
  std::vector<int32_t> order(items.begin(), items.end());
  Shuffle(order, rng);
  const std::vector<int32_t> sizes =
      ChunkSizes(static_cast<int64_t>(order.size()), num_mini_batches);
  size_t cursor = 0;
  for (int b = 0; b < num_mini_batches; ++b) {
    MiniBatch mb;
    mb.epoch = epoch;
    mb.index = b;
    const auto size = static_cast<size_t>(sizes[static_cast<size_t>(b)]);
    mb.indices.assign(order.begin() + static_cast<std::ptrdiff_t>(cursor),
                      order.begin() + static_cast<std::ptrdiff_t>(cursor + size));
    mb.from_pool.assign(size, 0);
    cursor += size;
    out->push_back(std::move(mb));
  }
}

}  // namespace rgmt::learner
