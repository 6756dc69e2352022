// Matrix products for the network. Every product runs single-threaded on the calling thread
// (parallelism is ours, over batch chunks, see parallel.h), so its bits depend on its shape,
// its operands and the backend's instruction set, never on the thread count. Packed products
// (both sides wider than one column) run on one of two backends (GemmBackend); matrix-vector
// and tiny products always run in Eigen.
//  - oneDNN (the default): oneDNN's sgemm, whose JIT kernels target the CPU it runs on
//    (AVX2, AVX-512, ...), chosen at run time, so one portable binary uses each node's best
//    instructions. May allocate packing buffers inside a product.
//  - Eigen: Eigen's GEBP kernel compiled for the binary's target (x86-64-v3), with packing
//    buffers owned by the calling thread: allocation-free once the thread's scratch is
//    reserved (the no-malloc test), depth blocking set by the depth alone.
#ifndef RGMT_COMMON_NN_GEMM_H_
#define RGMT_COMMON_NN_GEMM_H_

#include <string>

#include "common/nn/types.h"

namespace rgmt::nn {

enum class GemmBackend { kOneDnn, kEigen };

// The backend of every packed MatMul<float> in this process (default kOneDnn). Thread-safe;
// set it before the products whose bits must agree.
void SetGemmBackend(GemmBackend backend);
GemmBackend CurrentGemmBackend();
// The backend and the instruction set its products run on, e.g. "onednn avx512_core_bf16",
// "eigen avx2".
std::string GemmDescription();

// The precision of the calling thread's packed MatMul<float> products: kFp32, or kBf16 (both
// inputs rounded to bfloat16, products summed in FP32, the output FP32; oneDNN backend only).
enum class GemmPrecision { kFp32, kBf16 };

// Sets the calling thread's precision for its lifetime (nestable; CHECKs that kBf16 has the
// oneDNN backend). nn/parallel.h sets it per chunk from ParallelOptions::precision.
class GemmPrecisionScope {
 public:
  explicit GemmPrecisionScope(GemmPrecision precision);
  ~GemmPrecisionScope();
  GemmPrecisionScope(const GemmPrecisionScope&) = delete;
  GemmPrecisionScope& operator=(const GemmPrecisionScope&) = delete;

 private:
  GemmPrecision saved_;
};

GemmPrecision CurrentGemmPrecision();

// OK where products at `precision` run with the current backend on this CPU; else
// kFailedPrecondition saying why (BF16 on the Eigen backend, or a CPU without oneDNN's BF16).
Status GemmPrecisionStatus(GemmPrecision precision);

// Declares, for the calling thread and the scope's lifetime, that the floats [data, data +
// size) (a network's parameters during one forward / backward) do not change: BF16 products
// then round each weight block inside them to bfloat16 once and reuse it (the bits are those
// of rounding it every time). Not nestable: an inner scope ends the outer one's range.
class ConstantWeightsScope {
 public:
  ConstantWeightsScope(const float* data, Index size);
  ~ConstantWeightsScope();
  ConstantWeightsScope(const ConstantWeightsScope&) = delete;
  ConstantWeightsScope& operator=(const ConstantWeightsScope&) = delete;
};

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
// set. Shapes are CHECKed. Single-threaded; with the Eigen backend (and for double),
// allocation-free when the thread's scratch has been reserved for the shape. c must not alias
// a or b.
template <typename S>
void MatMul(const MatIn<S>& a, bool transpose_a, const MatIn<S>& b, bool transpose_b, MatOut<S> c,
            bool accumulate);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_GEMM_H_
