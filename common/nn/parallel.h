// Batch-parallel execution over OpenMP threads, and over the ranks of a SlotGroup (the
// learner's MPI ranks), that gives the same bits for any thread and rank count: the batch is
// cut into `slots` balanced, contiguous sample ranges, each slot runs its range in chunks of
// at most chunk_size samples, in order, on one thread, and accumulates into its own gradient
// vector, and the slot vectors are summed in slot order. The result depends on the batch size,
// chunk_size and slots, never on threads or ranks.
#ifndef RGMT_COMMON_NN_PARALLEL_H_
#define RGMT_COMMON_NN_PARALLEL_H_

#include <functional>
#include <type_traits>
#include <vector>

#include "common/nn/gemm.h"
#include "common/nn/types.h"

namespace rgmt::nn {

class SlotGroup;

struct ParallelOptions {
  Index chunk_size = 512;      // samples per forward/backward call (>= 1)
  int slots = 8;               // gradient accumulators (>= 1); with chunk_size, fixes the bits
  int threads = 0;             // OpenMP threads; 0 = omp_get_max_threads() (1 without OpenMP)
  SlotGroup* group = nullptr;  // ranks sharing the slots; nullptr = this process runs them all
  GemmPrecision precision = GemmPrecision::kFp32;  // of the products inside each chunk's fn
  // Parameters that stay constant while the chunks run (with BF16 products, a
  // ConstantWeightsScope on each thread); set by the networks' parallel paths, null = none.
  const float* constant_weights = nullptr;
  Index constant_size = 0;
};

// `options` with `params` (float) as its constant weights; unchanged for double.
template <typename S>
ParallelOptions WithConstantWeights(const ParallelOptions& options, const VecX<S>& params) {
  ParallelOptions o = options;
  if constexpr (std::is_same_v<S, float>) {
    o.constant_weights = params.data();
    o.constant_size = params.size();
  }
  return o;
}

// The processes that share the slots of one ForwardBackward (learner/learner_ranks.h: MPI).
// Rank r owns slots [r * slots / size, (r + 1) * slots / size). Every rank calls each method
// the same number of times in the same order (they are collective).
class SlotGroup {
 public:
  virtual ~SlotGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // out += slots[0] + slots[1] + ... + slots[n - 1], element by element in slot order, where
  // this rank holds slots [first, end) (others' entries are not read); zeroes them. Every rank
  // ends with the same out, bit for bit what DrainSlots gives in one process.
  virtual void ReduceSlots(std::vector<VecX<float>>* slots, int first, int end,
                           VecOut<float> out) = 0;
  virtual void ReduceSlots(std::vector<VecX<double>>* slots, int first, int end,
                           VecOut<double> out) = 0;
  // values[i] = the sum over ranks of values[i]: exact when each entry is non-zero on one rank
  // at most (per-slot losses and statistics).
  virtual void SumDisjoint(double* values, size_t count) = 0;
};

// The thread count `options` resolves to (>= 1).
int ResolveThreads(const ParallelOptions& options);

// `options` for a batch of n samples: slots = min(ceil(n / chunk_size), options.slots), so
// small batches leave no slot empty and large ones are cut into options.slots.
ParallelOptions ForBatch(const ParallelOptions& options, Index n);

// The slots this process runs: [first, end) of [0, options.slots).
struct SlotRange {
  int first = 0, end = 0;
};
SlotRange OwnSlots(const ParallelOptions& options);
// The slot whose sample range holds sample `index` of [0, total).
int SlotOf(Index index, Index total, int slots);

// Calls fn(thread, slot, begin, count) for every chunk [begin, begin + count) of this
// process's slots of [0, total): slot s holds samples [s * total / slots, (s + 1) * total /
// slots). A slot's chunks run in order on one thread; slots run concurrently, so fn must
// only touch per-thread and per-slot state. `thread` is in [0, ResolveThreads(options)).
void ForEachSlotChunk(
    Index total, const ParallelOptions& options,
    const std::function<void(int thread, int slot, Index begin, Index count)>& fn);

// out += the slots' sum in slot order (DrainSlots here, SlotGroup::ReduceSlots over ranks);
// zeroes this process's slots.
template <typename S>
void ReduceSlots(std::vector<VecX<S>>* slots, VecOut<S> out, const ParallelOptions& options);
// SlotGroup::SumDisjoint over the group (nothing without one).
void SumDisjoint(std::vector<double>* values, const ParallelOptions& options);

// Calls fn(thread, begin, count) for every chunk of [0, total), concurrently.
void ForEachChunk(Index total, const ParallelOptions& options,
                  const std::function<void(int thread, Index begin, Index count)>& fn);

// out += slots[0] + slots[1] + ... in that order for every element (parallel over elements),
// then zeroes the slots for the next use.
template <typename S>
void DrainSlots(std::vector<VecX<S>>* slots, VecOut<S> out, int threads);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_PARALLEL_H_
