// nn's oneDNN backend (gemm.h's GemmBackend::kOneDnn): column-major products with outer
// strides, c (m x n) = op(a) op(b), or c += op(a) op(b) when `accumulate`. Each runs on the
// calling thread alone (oneDNN's own OpenMP team is held at one thread and the caller's thread
// count restored), with the kernels oneDNN's JIT picks for the CPU at run time.
#ifndef RGMT_COMMON_NN_GEMM_ONEDNN_H_
#define RGMT_COMMON_NN_GEMM_ONEDNN_H_

#include <cstdint>
#include <string>

#include "common/nn/types.h"

namespace rgmt::nn::onednn {

// FP32 throughout (oneDNN's sgemm).
void Sgemm(Index m, Index n, Index k, const float* a, Index lda, bool transpose_a, const float* b,
           Index ldb, bool transpose_b, float* c, Index ldc, bool accumulate);

// a and b rounded to bfloat16 (nearest, ties to even), products summed in FP32, c FP32
// (oneDNN's matmul primitive, one per shape and thread, made on first use). Needs
// Bf16Status().ok().
void Bf16Gemm(Index m, Index n, Index k, const float* a, Index lda, bool transpose_a,
              const float* b, Index ldb, bool transpose_b, float* c, Index ldc, bool accumulate);

// The calling thread's constant range: while set, Bf16Gemm keeps the bfloat16 copy of every
// left operand that lies inside [begin, begin + size) and reuses it for later products on the
// same block (same address, shape and stride). The caller promises the range does not change
// until ClearConstantRange, which drops the copies. Setting a range clears the previous one.
void SetConstantRange(const float* begin, Index size);
void ClearConstantRange();
// Conversions of left operands Bf16Gemm skipped on this thread thanks to the range (a count).
int64_t ConstantRangeHits();

// OK where this CPU runs oneDNN's BF16 products; else kFailedPrecondition naming the ISA.
Status Bf16Status();

// The instruction set oneDNN dispatches to here, e.g. "avx512_core_bf16".
std::string IsaName();

// x rounded to the nearest bfloat16, as its bits: ties to even, NaN stays a (quiet) NaN,
// denormals become zero of their sign (the rules of AVX512-BF16's vcvtneps2bf16).
uint16_t ToBf16(float x);
// The same for n values, with AVX512-BF16's instructions where the CPU has them.
void ToBf16(const float* x, Index n, uint16_t* out);

}  // namespace rgmt::nn::onednn

#endif  // RGMT_COMMON_NN_GEMM_ONEDNN_H_
