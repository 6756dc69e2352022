// Plain PPO mini-batches (STAR off, and the consolidation samples) and the portable random
// helpers both mini-batch builders use. std::mt19937_64 is fully specified by the standard;
// the draws below avoid the implementation-defined std distributions and std::shuffle, so a
// seed gives the same mini-batches with every standard library.
#ifndef RGMT_LEARNER_MINIBATCH_H_
#define RGMT_LEARNER_MINIBATCH_H_

#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace rgmt::learner {

// A uniform integer in [0, n) (rejection sampling, no modulo bias); n >= 1.
uint64_t UniformIndex(std::mt19937_64& rng, uint64_t n);
// A uniform double in [0, 1) with 53 random bits.
double UniformUnit(std::mt19937_64& rng);
// Fisher-Yates shuffle of `items` in place.
void Shuffle(std::span<int32_t> items, std::mt19937_64& rng);

// Sizes of `k` chunks splitting `n` items as evenly as possible: the first n % k chunks
// hold n / k + 1, the rest n / k (so nothing is dropped). Aborts unless k >= 1, n >= 0.
std::vector<int32_t> ChunkSizes(int64_t n, int k);

// One mini-batch: transition indices into the rollout buffer.
struct MiniBatch {
  int32_t epoch = 0;               // epoch it belongs to
  int32_t index = 0;               // position in its epoch
  std::vector<int32_t> indices;    // buffer indices; a STAR batch puts its pool draws last
  std::vector<uint8_t> from_pool;  // per index: 1 = drawn from STAR's pool P
  // Number of pool draws.
  int num_from_pool() const;
};

// Appends one epoch of plain mini-batches to *out: a shuffled copy of `items` split into
// `num_mini_batches` chunks of ChunkSizes(items.size(), num_mini_batches). Every item lands
// in exactly one batch; with fewer items than batches some batches are empty.
void PartitionMiniBatches(std::span<const int32_t> items, int num_mini_batches, int epoch,
                          std::mt19937_64& rng, std::vector<MiniBatch>* out);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_MINIBATCH_H_
