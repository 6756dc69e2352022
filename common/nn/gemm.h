// Matrix products for the network: Eigen's own GEBP kernel, called single-threaded with
// packing buffers owned by the calling thread, so that
//  - a product allocates nothing once the thread's scratch is reserved (the no-malloc test),
//  - no product ever starts Eigen's internal OpenMP threads (results do not depend on the
//    thread count; parallelism is ours, over batch chunks, see parallel.h),
//  - the depth blocking depends only on the depth, not on the batch size.
#ifndef RGMT_COMMON_NN_GEMM_H_
#define RGMT_COMMON_NN_GEMM_H_

#include "common/nn/types.h"

namespace rgmt::nn {

// Packing buffers of one thread. Grows on demand (the only allocation); Reserve() ahead of
// an allocation-free section.
template <typename S>
class GemmScratch {
 public:
  GemmScratch() = default;
  ~GemmScratch();
  GemmScratch(const GemmScratch&) = delete;
  GemmScratch& operator=(const GemmScratch&) = delete;

  // Makes room for every product whose output has at most `rows` rows and whose depth is
  // at most `depth`, for any number of columns.
  void Reserve(Index rows, Index depth);
  // Buffers of at least `size` scalars, 64-byte aligned (grow when smaller).
  S* Lhs(Index size);
  S* Rhs(Index size);

 private:
  S* lhs_ = nullptr;
  S* rhs_ = nullptr;
  Index lhs_size_ = 0;
  Index rhs_size_ = 0;
};

// The calling thread's scratch (thread_local).
template <typename S>
GemmScratch<S>& ThreadGemmScratch();

// c = op(a) * op(b), or c += op(a) * op(b) when `accumulate`; op(x) = x^T when the flag is
// set. Shapes are CHECKed. Single-threaded; allocation-free when the thread's scratch has
// been reserved for the shape. c must not alias a or b.
template <typename S>
void MatMul(const MatIn<S>& a, bool transpose_a, const MatIn<S>& b, bool transpose_b,
            MatOut<S> c, bool accumulate);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_GEMM_H_
