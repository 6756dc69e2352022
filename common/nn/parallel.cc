#include "common/nn/parallel.h"

#include <algorithm>
#include <optional>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace rgmt::nn {
namespace {

int ThreadId() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

// What each thread of a parallel loop holds while it runs its share: the products'
// precision, and (for BF16 products, the only ones that use it) the parameters that stay
// constant meanwhile.
class ThreadScopes {
 public:
  explicit ThreadScopes(const ParallelOptions& options) : precision_(options.precision) {
    if (options.constant_weights != nullptr && options.precision == GemmPrecision::kBf16) {
      constant_.emplace(options.constant_weights, options.constant_size);
    }
  }

 private:
  GemmPrecisionScope precision_;
  std::optional<ConstantWeightsScope> constant_;
};

}  // namespace

int ResolveThreads(const ParallelOptions& options) {
  if (options.threads > 0) return options.threads;
#ifdef _OPENMP
  return std::max(1, omp_get_max_threads());
#else
  return 1;
#endif
}

ParallelOptions ForBatch(const ParallelOptions& options, Index n) {
  ParallelOptions o = options;
  o.slots = static_cast<int>(
      std::clamp<Index>((n + options.chunk_size - 1) / options.chunk_size, 1, options.slots));
  return o;
}

SlotRange OwnSlots(const ParallelOptions& options) {
  if (options.group == nullptr) return {0, options.slots};
  const int64_t r = options.group->rank(), k = options.group->size();
  return {static_cast<int>(r * options.slots / k), static_cast<int>((r + 1) * options.slots / k)};
}

int SlotOf(Index index, Index total, int slots) {
  // The largest s with s * total / slots <= index.
  int s = static_cast<int>(std::min<Index>(slots - 1, index * slots / std::max<Index>(total, 1)));
  while (s + 1 < slots && (s + 1) * total / slots <= index) ++s;
  while (s > 0 && s * total / slots > index) --s;
  return s;
}

void ForEachSlotChunk(Index total, const ParallelOptions& options,
                      const std::function<void(int, int, Index, Index)>& fn) {
  RGMT_CHECK(options.chunk_size >= 1 && options.slots >= 1)
      << "chunk_size " << options.chunk_size << ", slots " << options.slots;
  const Index chunk = options.chunk_size;
  const int slots = options.slots;
  const int threads = ResolveThreads(options);
  const SlotRange own = OwnSlots(options);
  auto run_slot = [&](int s) {
    const Index first = s * total / slots;
    const Index last = (s + 1) * total / slots;
    for (Index begin = first; begin < last; begin += chunk)
      fn(ThreadId(), s, begin, std::min(chunk, last - begin));
  };
#ifdef _OPENMP
#pragma omp parallel num_threads(threads)
  {
    const ThreadScopes scopes(options);
#pragma omp for schedule(dynamic, 1)
    for (int s = own.first; s < own.end; ++s) run_slot(s);
  }
#else
  (void)threads;
  const ThreadScopes scopes(options);
  for (int s = own.first; s < own.end; ++s) run_slot(s);
#endif
}

template <typename S>
void ReduceSlots(std::vector<VecX<S>>* slots, VecOut<S> out, const ParallelOptions& options) {
  if (options.group == nullptr) {
    DrainSlots<S>(slots, out, ResolveThreads(options));
    return;
  }
  const SlotRange own = OwnSlots(options);
  options.group->ReduceSlots(slots, own.first, own.end, out);
}

void SumDisjoint(std::vector<double>* values, const ParallelOptions& options) {
  if (options.group != nullptr) options.group->SumDisjoint(values->data(), values->size());
}

void ForEachChunk(Index total, const ParallelOptions& options,
                  const std::function<void(int, Index, Index)>& fn) {
  RGMT_CHECK(options.chunk_size >= 1) << "chunk_size " << options.chunk_size;
  const Index chunk = options.chunk_size;
  const Index chunks = (total + chunk - 1) / chunk;
  const int threads = ResolveThreads(options);
#ifdef _OPENMP
#pragma omp parallel num_threads(threads)
  {
    const ThreadScopes scopes(options);
#pragma omp for schedule(dynamic, 1)
    for (Index c = 0; c < chunks; ++c)
      fn(ThreadId(), c * chunk, std::min(chunk, total - c * chunk));
  }
#else
  (void)threads;
  const ThreadScopes scopes(options);
  for (Index c = 0; c < chunks; ++c) fn(0, c * chunk, std::min(chunk, total - c * chunk));
#endif
}

template <typename S>
void DrainSlots(std::vector<VecX<S>>* slots, VecOut<S> out, int threads) {
  for (const VecX<S>& s : *slots) {
    RGMT_CHECK(s.size() == out.size()) << "DrainSlots: slot " << s.size() << " vs " << out.size();
  }
  constexpr Index kBlock = 1 << 14;
  const Index blocks = (out.size() + kBlock - 1) / kBlock;
  auto sum_block = [&](Index blk) {
    const Index begin = blk * kBlock;
    const Index len = std::min(kBlock, out.size() - begin);
    for (VecX<S>& s : *slots) {
      out.segment(begin, len) += s.segment(begin, len);
      s.segment(begin, len).setZero();
    }
  };
#ifdef _OPENMP
#pragma omp parallel for schedule(static) num_threads(std::max(1, threads))
  for (Index blk = 0; blk < blocks; ++blk) sum_block(blk);
#else
  (void)threads;
  for (Index blk = 0; blk < blocks; ++blk) sum_block(blk);
#endif
}

template void DrainSlots<float>(std::vector<VecX<float>>*, VecOut<float>, int);
template void DrainSlots<double>(std::vector<VecX<double>>*, VecOut<double>, int);
template void ReduceSlots<float>(std::vector<VecX<float>>*, VecOut<float>, const ParallelOptions&);
template void ReduceSlots<double>(std::vector<VecX<double>>*, VecOut<double>,
                                  const ParallelOptions&);

}  // namespace rgmt::nn
