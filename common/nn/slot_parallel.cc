#include "common/nn/slot_parallel.h"

namespace rgmt::nn {

template <typename S>
double SlotParallelGradient(
    Index cols, Index num_params, const ParallelOptions& options, std::vector<VecX<S>>* slot_grads,
    VecOut<S> grads,
    const std::function<double(int thread, Index begin, Index count, VecOut<S> slot_grad)>& chunk) {
  slot_grads->resize(options.slots);
  const SlotRange own = OwnSlots(options);
  for (int s = own.first; s < own.end; ++s) {
    if ((*slot_grads)[s].size() != num_params) (*slot_grads)[s] = VecX<S>::Zero(num_params);
  }
  std::vector<double> slot_loss(options.slots, 0.0);
  ForEachSlotChunk(cols, options, [&](int t, int s, Index begin, Index count) {
    slot_loss[s] += chunk(t, begin, count, (*slot_grads)[s]);
  });
  ReduceSlots<S>(slot_grads, grads, options);
  SumDisjoint(&slot_loss, options);
  double total = 0;
  for (double l : slot_loss) total += l;
  return total;
}

template double SlotParallelGradient<float>(
    Index, Index, const ParallelOptions&, std::vector<VecX<float>>*, VecOut<float>,
    const std::function<double(int, Index, Index, VecOut<float>)>&);
template double SlotParallelGradient<double>(
    Index, Index, const ParallelOptions&, std::vector<VecX<double>>*, VecOut<double>,
    const std::function<double(int, Index, Index, VecOut<double>)>&);

}  // namespace rgmt::nn
