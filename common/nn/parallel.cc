#include "common/nn/parallel.h"

#include <algorithm>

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

}  // namespace

int ResolveThreads(const ParallelOptions& options) {
  if (options.threads > 0) return options.threads;
#ifdef _OPENMP
  return std::max(1, omp_get_max_threads());
#else
  return 1;
#endif
}

void ForEachSlotChunk(Index total, const ParallelOptions& options,
                      const std::function<void(int, int, Index, Index)>& fn) {
  RGMT_CHECK(options.chunk_size >= 1 && options.slots >= 1)
      << "chunk_size " << options.chunk_size << ", slots " << options.slots;
  const Index chunk = options.chunk_size;
  const Index chunks = (total + chunk - 1) / chunk;
  const int slots = options.slots;
  const int threads = ResolveThreads(options);
  // Slot s owns chunks [s * chunks / slots, (s + 1) * chunks / slots).
  auto run_slot = [&](int s) {
    const Index first = s * chunks / slots;
    const Index last = (s + 1) * chunks / slots;
    for (Index c = first; c < last; ++c) {
      const Index begin = c * chunk;
      fn(ThreadId(), s, begin, std::min(chunk, total - begin));
    }
  };
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int s = 0; s < slots; ++s) run_slot(s);
#else
  (void)threads;
  for (int s = 0; s < slots; ++s) run_slot(s);
#endif
}

void ForEachChunk(Index total, const ParallelOptions& options,
                  const std::function<void(int, Index, Index)>& fn) {
  RGMT_CHECK(options.chunk_size >= 1) << "chunk_size " << options.chunk_size;
  const Index chunk = options.chunk_size;
  const Index chunks = (total + chunk - 1) / chunk;
  const int threads = ResolveThreads(options);
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (Index c = 0; c < chunks; ++c) {
    fn(ThreadId(), c * chunk, std::min(chunk, total - c * chunk));
  }
#else
  (void)threads;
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

}  // namespace rgmt::nn
