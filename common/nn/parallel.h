// Batch-parallel execution over OpenMP threads that gives the same bits for any thread
// count: the batch is cut into fixed-size chunks, consecutive chunks are grouped into a
// fixed number of slots, each slot runs its chunks in order on one thread and accumulates
// into its own gradient vector, and the slot vectors are summed in slot order. The result
// depends on chunk_size and slots, never on threads.
#ifndef RGMT_COMMON_NN_PARALLEL_H_
#define RGMT_COMMON_NN_PARALLEL_H_

#include <functional>
#include <vector>

#include "common/nn/types.h"

namespace rgmt::nn {

struct ParallelOptions {
  Index chunk_size = 512;  // samples per chunk (>= 1)
  int slots = 8;           // gradient accumulators (>= 1); with chunk_size, fixes the bits
  int threads = 0;         // OpenMP threads; 0 = omp_get_max_threads() (1 without OpenMP)
};

// The thread count `options` resolves to (>= 1).
int ResolveThreads(const ParallelOptions& options);

// Calls fn(thread, slot, begin, count) for every chunk [begin, begin + count) of
// [0, total). A slot's chunks run in order on one thread; slots run concurrently, so fn must
// only touch per-thread and per-slot state. `thread` is in [0, ResolveThreads(options)).
void ForEachSlotChunk(Index total, const ParallelOptions& options,
                      const std::function<void(int thread, int slot, Index begin, Index count)>& fn);

// Calls fn(thread, begin, count) for every chunk of [0, total), concurrently.
void ForEachChunk(Index total, const ParallelOptions& options,
                  const std::function<void(int thread, Index begin, Index count)>& fn);

// out += slots[0] + slots[1] + ... in that order for every element (parallel over elements),
// then zeroes the slots for the next use.
template <typename S>
void DrainSlots(std::vector<VecX<S>>* slots, VecOut<S> out, int threads);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_PARALLEL_H_
