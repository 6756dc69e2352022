#include "common/nn/gemm_onednn.h"

#include <immintrin.h>
#include <oneapi/dnnl/dnnl.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cstring>
#include <map>
#include <memory>
#include <tuple>
#include <vector>

namespace rgmt::nn::onednn {
namespace {

// Holds oneDNN's OpenMP team at one thread for the scope: outside a parallel region oneDNN
// would start omp_get_max_threads() threads (inside one it runs on the caller alone).
class OneThread {
 public:
  OneThread() {
#ifdef _OPENMP
    threads_ = omp_get_max_threads();
    if (threads_ != 1) omp_set_num_threads(1);
#endif
  }
  ~OneThread() {
#ifdef _OPENMP
    if (threads_ != 1) omp_set_num_threads(threads_);
#endif
  }
  OneThread(const OneThread&) = delete;
  OneThread& operator=(const OneThread&) = delete;

 private:
  int threads_ = 1;
};

#define RGMT_DNNL_CHECK(call)                                                 \
  do {                                                                        \
    const dnnl_status_t rgmt_dnnl_status = (call);                            \
    RGMT_CHECK(rgmt_dnnl_status == dnnl_success)                              \
        << #call << ": oneDNN status " << static_cast<int>(rgmt_dnnl_status); \
  } while (0)

dnnl_engine_t Engine() {
  static dnnl_engine_t engine = [] {
    dnnl_engine_t e = nullptr;
    RGMT_DNNL_CHECK(dnnl_engine_create(&e, dnnl_cpu, 0));
    return e;
  }();
  return engine;
}

// One matmul primitive of a shape, with its memory objects (buffers set per call). The
// problem is column-major c = op(a) op(b) read row-major: c^T (n x m) = op(b)^T op(a)^T, so
// oneDNN's src is op(b)^T (n x k), its weights op(a)^T (k x m), its dst c^T with row stride ldc.
// a and b are copied as bfloat16 with their own orientation and leading dimension = rows.
class Bf16Matmul {
 public:
  Bf16Matmul(Index m, Index n, Index k, bool transpose_a, bool transpose_b, Index ldc,
             bool accumulate) {
    dnnl_memory_desc_t src, weights, dst;
    const dnnl_dims_t src_dims = {n, k}, weights_dims = {k, m}, dst_dims = {n, m};
    const dnnl_dims_t src_strides = {transpose_b ? 1 : k, transpose_b ? n : 1};
    const dnnl_dims_t weights_strides = {transpose_a ? 1 : m, transpose_a ? k : 1};
    const dnnl_dims_t dst_strides = {ldc, 1};
    RGMT_DNNL_CHECK(dnnl_memory_desc_init_by_strides(&src, 2, src_dims, dnnl_bf16, src_strides));
    RGMT_DNNL_CHECK(
        dnnl_memory_desc_init_by_strides(&weights, 2, weights_dims, dnnl_bf16, weights_strides));
    RGMT_DNNL_CHECK(dnnl_memory_desc_init_by_strides(&dst, 2, dst_dims, dnnl_f32, dst_strides));
    dnnl_matmul_desc_t desc;
    RGMT_DNNL_CHECK(dnnl_matmul_desc_init(&desc, &src, &weights, nullptr, &dst));
    dnnl_primitive_attr_t attr = nullptr;
    RGMT_DNNL_CHECK(dnnl_primitive_attr_create(&attr));
    dnnl_post_ops_t post_ops = nullptr;
    if (accumulate) {
      RGMT_DNNL_CHECK(dnnl_post_ops_create(&post_ops));
      RGMT_DNNL_CHECK(dnnl_post_ops_append_sum(post_ops, 1.0f));
      RGMT_DNNL_CHECK(dnnl_primitive_attr_set_post_ops(attr, post_ops));
    }
    dnnl_primitive_desc_t pd = nullptr;
    status_ = dnnl_primitive_desc_create(&pd, &desc, attr, Engine(), nullptr);
    if (post_ops != nullptr) dnnl_post_ops_destroy(post_ops);
    dnnl_primitive_attr_destroy(attr);
    if (status_ != dnnl_success) return;
    RGMT_DNNL_CHECK(dnnl_primitive_create(&primitive_, pd));
    dnnl_primitive_desc_destroy(pd);
    RGMT_DNNL_CHECK(dnnl_memory_create(&src_, &src, Engine(), DNNL_MEMORY_NONE));
    RGMT_DNNL_CHECK(dnnl_memory_create(&weights_, &weights, Engine(), DNNL_MEMORY_NONE));
    RGMT_DNNL_CHECK(dnnl_memory_create(&dst_, &dst, Engine(), DNNL_MEMORY_NONE));
  }
  ~Bf16Matmul() {
    for (dnnl_memory_t mem : {src_, weights_, dst_}) {
      if (mem != nullptr) dnnl_memory_destroy(mem);
    }
    if (primitive_ != nullptr) dnnl_primitive_destroy(primitive_);
  }
  Bf16Matmul(const Bf16Matmul&) = delete;
  Bf16Matmul& operator=(const Bf16Matmul&) = delete;

  dnnl_status_t status() const { return status_; }

  void Run(dnnl_stream_t stream, const uint16_t* b, const uint16_t* a, float* c) const {
    RGMT_DNNL_CHECK(dnnl_memory_set_data_handle(src_, const_cast<uint16_t*>(b)));
    RGMT_DNNL_CHECK(dnnl_memory_set_data_handle(weights_, const_cast<uint16_t*>(a)));
    RGMT_DNNL_CHECK(dnnl_memory_set_data_handle(dst_, c));
    const dnnl_exec_arg_t args[3] = {
        {DNNL_ARG_SRC, src_}, {DNNL_ARG_WEIGHTS, weights_}, {DNNL_ARG_DST, dst_}};
    RGMT_DNNL_CHECK(dnnl_primitive_execute(primitive_, stream, 3, args));
    RGMT_DNNL_CHECK(dnnl_stream_wait(stream));
  }

 private:
  dnnl_status_t status_ = dnnl_success;
  dnnl_primitive_t primitive_ = nullptr;
  dnnl_memory_t src_ = nullptr, weights_ = nullptr, dst_ = nullptr;
};

// The calling thread's stream, primitives and bfloat16 copies.
struct Bf16Thread {
  using Key = std::tuple<Index, Index, Index, bool, bool, Index, bool>;
  using BlockKey = std::tuple<const float*, Index, Index, Index>;  // data, rows, cols, ld
  dnnl_stream_t stream = nullptr;
  std::map<Key, std::unique_ptr<Bf16Matmul>> primitives;
  std::vector<uint16_t> a, b;
  // SetConstantRange: the range and the copies of its blocks.
  const float* constant_begin = nullptr;
  const float* constant_end = nullptr;
  // A block's copy is current when its range is the range now set (generation); buffers stay
  // for the next range over the same blocks (the next step's weights), and are dropped once
  // unused for kKeepRanges ranges.
  struct Copy {
    std::vector<uint16_t> bits;
    int64_t generation = -1;
  };
  static constexpr int64_t kKeepRanges = 16;
  std::map<BlockKey, Copy> constant_copies;
  int64_t generation = 0;
  int64_t constant_hits = 0;

  Bf16Thread() {
    RGMT_DNNL_CHECK(dnnl_stream_create(&stream, Engine(), dnnl_stream_default_flags));
  }
  ~Bf16Thread() {
    primitives.clear();
    dnnl_stream_destroy(stream);
  }
  const Bf16Matmul& Get(const Key& key) {
    std::unique_ptr<Bf16Matmul>& p = primitives[key];
    if (p == nullptr) {
      const auto [m, n, k, ta, tb, ldc, accumulate] = key;
      p = std::make_unique<Bf16Matmul>(m, n, k, ta, tb, ldc, accumulate);
      RGMT_CHECK(p->status() == dnnl_success)
          << "oneDNN has no BF16 matmul here (" << IsaName() << "), status "
          << static_cast<int>(p->status()) << ": check Bf16Status() first";
    }
    return *p;
  }
};

Bf16Thread& ThisThread() {
  thread_local Bf16Thread t;
  return t;
}

// ToBf16 over n values, branch-free so that it vectorises on any target.
void ConvertPortable(const float* x, Index n, uint16_t* out) {
  for (Index i = 0; i < n; ++i) {
    uint32_t u;
    std::memcpy(&u, x + i, sizeof(u));
    const uint32_t rounded = (u + 0x7fffu + ((u >> 16) & 1u)) >> 16;
    const uint32_t nan = (u >> 16) | 0x0040u;
    const uint32_t zero = (u >> 16) & 0x8000u;
    const bool is_nan = (u & 0x7fffffffu) > 0x7f800000u;
    const bool is_small = (u & 0x7f800000u) == 0;
    out[i] = static_cast<uint16_t>(is_nan ? nan : is_small ? zero : rounded);
  }
}

// The same with AVX512-BF16's conversion (32 values per instruction): its rounding, NaN and
// denormal rules are ToBf16's.
__attribute__((target("avx512f,avx512vl,avx512bf16"))) void ConvertAvx512Bf16(const float* x,
                                                                              Index n,
                                                                              uint16_t* out) {
  Index i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m512bh r = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(x + i + 16), _mm512_loadu_ps(x + i));
    _mm512_storeu_si512(out + i, reinterpret_cast<const __m512i&>(r));
  }
  ConvertPortable(x + i, n - i, out + i);
}

bool HasAvx512Bf16() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512bf16") != 0;
  }();
  return has;
}

// A column-major rows x cols matrix with outer stride ld, as contiguous bfloat16 (ld = rows).
void CopyToBf16(const float* x, Index rows, Index cols, Index ld, std::vector<uint16_t>* out) {
  out->resize(static_cast<size_t>(rows * cols));
  if (ld == rows) {
    ToBf16(x, rows * cols, out->data());
    return;
  }
  for (Index j = 0; j < cols; ++j) ToBf16(x + j * ld, rows, out->data() + j * rows);
}

}  // namespace

uint16_t ToBf16(float x) {
  uint16_t out;
  ConvertPortable(&x, 1, &out);
  return out;
}

void ToBf16(const float* x, Index n, uint16_t* out) {
  if (HasAvx512Bf16()) {
    ConvertAvx512Bf16(x, n, out);
  } else {
    ConvertPortable(x, n, out);
  }
}

void Sgemm(Index m, Index n, Index k, const float* a, Index lda, bool transpose_a, const float* b,
           Index ldb, bool transpose_b, float* c, Index ldc, bool accumulate) {
  // Row-major sgemm with the operands swapped (see Bf16Matmul).
  OneThread one;
  RGMT_DNNL_CHECK(dnnl_sgemm(transpose_b ? 'T' : 'N', transpose_a ? 'T' : 'N', n, m, k, 1.0f, b,
                             ldb, a, lda, accumulate ? 1.0f : 0.0f, c, ldc));
}

void Bf16Gemm(Index m, Index n, Index k, const float* a, Index lda, bool transpose_a,
              const float* b, Index ldb, bool transpose_b, float* c, Index ldc, bool accumulate) {
  Bf16Thread& t = ThisThread();
  const Index a_rows = transpose_a ? k : m, a_cols = transpose_a ? m : k;
  const uint16_t* a16 = nullptr;
  const auto at = reinterpret_cast<uintptr_t>(a);
  const auto last = reinterpret_cast<uintptr_t>(a + lda * (a_cols - 1) + a_rows);
  if (at >= reinterpret_cast<uintptr_t>(t.constant_begin) &&
      last <= reinterpret_cast<uintptr_t>(t.constant_end)) {
    Bf16Thread::Copy& copy = t.constant_copies[{a, a_rows, a_cols, lda}];
    if (copy.generation != t.generation) {
      CopyToBf16(a, a_rows, a_cols, lda, &copy.bits);
      copy.generation = t.generation;
    } else {
      ++t.constant_hits;
    }
    a16 = copy.bits.data();
  } else {
    CopyToBf16(a, a_rows, a_cols, lda, &t.a);
    a16 = t.a.data();
  }
  CopyToBf16(b, transpose_b ? n : k, transpose_b ? k : n, ldb, &t.b);
  const Bf16Matmul& mm = t.Get({m, n, k, transpose_a, transpose_b, ldc, accumulate});
  OneThread one;
  mm.Run(t.stream, t.b.data(), a16, c);
}

void SetConstantRange(const float* begin, Index size) {
  ClearConstantRange();
  Bf16Thread& t = ThisThread();
  t.constant_begin = begin;
  t.constant_end = begin + size;
}

void ClearConstantRange() {
  Bf16Thread& t = ThisThread();
  ++t.generation;
  std::erase_if(t.constant_copies, [&t](const auto& entry) {
    return entry.second.generation < t.generation - Bf16Thread::kKeepRanges;
  });
  t.constant_begin = t.constant_end = nullptr;
}

int64_t ConstantRangeHits() { return ThisThread().constant_hits; }

Status Bf16Status() {
  static const dnnl_status_t status = Bf16Matmul(16, 16, 16, false, false, 16, false).status();
  if (status == dnnl_success) return OkStatus();
  return FailedPreconditionError(
      "BF16 products need a CPU where oneDNN runs BF16 matmul (AVX-512); here it dispatches to " +
      IsaName() + " and has none (status " + std::to_string(static_cast<int>(status)) + ")");
}

std::string IsaName() {
  switch (dnnl_get_effective_cpu_isa()) {
    case dnnl_cpu_isa_sse41:
      return "sse41";
    case dnnl_cpu_isa_avx:
      return "avx";
    case dnnl_cpu_isa_avx2:
      return "avx2";
    case dnnl_cpu_isa_avx2_vnni:
      return "avx2_vnni";
    case dnnl_cpu_isa_avx512_core:
      return "avx512_core";
    case dnnl_cpu_isa_avx512_core_vnni:
      return "avx512_core_vnni";
    case dnnl_cpu_isa_avx512_core_bf16:
      return "avx512_core_bf16";
    case dnnl_cpu_isa_avx512_core_amx:
      return "avx512_core_amx";
    default:
      return "other";
  }
}

}  // namespace rgmt::nn::onednn
