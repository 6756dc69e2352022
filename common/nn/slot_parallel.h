// The slot-parallel gradient of one network over a batch, shared by Policy's and Critic's
// ForwardBackward: the batch is cut into ParallelOptions::slots fixed sample ranges, each
// slot's chunks accumulate into that slot's own gradient vector, and the slots are added in
// slot order (over every rank of a SlotGroup), so the result is bitwise the same for any
// thread and rank count.
#ifndef RGMT_COMMON_NN_SLOT_PARALLEL_H_
#define RGMT_COMMON_NN_SLOT_PARALLEL_H_

#include <functional>
#include <vector>

#include "common/nn/parallel.h"

namespace rgmt::nn {

// Runs chunk(thread, begin, count, slot_grad) for every chunk of this process's slots of
// [0, cols) (ForEachSlotChunk); slot_grad is that slot's gradient (num_params, zero before
// the slot's first chunk) and the return value the chunk's loss. Then grads += the slots in
// slot order, and the losses of all slots (all ranks) are summed and returned.
// `slot_grads` is the caller's workspace, kept across calls.
template <typename S>
double SlotParallelGradient(
    Index cols, Index num_params, const ParallelOptions& options, std::vector<VecX<S>>* slot_grads,
    VecOut<S> grads,
    const std::function<double(int thread, Index begin, Index count, VecOut<S> slot_grad)>& chunk);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_SLOT_PARALLEL_H_
