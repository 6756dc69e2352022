#include "common/nn/gemm.h"

#include <algorithm>
#include <atomic>
#include <type_traits>

#include "common/nn/gemm_onednn.h"

// The allocation-free path drives Eigen 3.4's internal GEBP product directly (the same
// kernel `c.noalias() = a * b` uses, minus its heap-allocated packing buffers and its OpenMP
// split). Other Eigen versions fall back to plain Eigen products.
#if EIGEN_VERSION_AT_LEAST(3, 4, 0) && !EIGEN_VERSION_AT_LEAST(3, 4, 90)
#define RGMT_NN_DIRECT_GEBP 1
#else
#define RGMT_NN_DIRECT_GEBP 0
#endif

namespace rgmt::nn {
namespace {

// Eigen's blocking heuristic keeps a packed rhs block within half of its 1.5 MB "actual L2"
// (kc * nc * sizeof(S) <= 768 KiB), and tiny products (all sizes < 48) within 48 * 48.
constexpr Index kRhsBytes = 1572864 / 2;
constexpr Index kTinyProduct = 48 * 48;

template <typename S>
Index RhsCapacity() {
  return std::max<Index>(kRhsBytes / static_cast<Index>(sizeof(S)), kTinyProduct);
}

// Eigen's threshold below which it uses a coefficient-based product.
constexpr Index kLazyThreshold = 20;

#if RGMT_NN_DIRECT_GEBP
template <typename S>
class PresetBlocking : public Eigen::internal::level3_blocking<S, S> {
 public:
  PresetBlocking(Index kc, Index mc, Index nc, S* block_a, S* block_b) {
    this->m_kc = kc;
    this->m_mc = mc;
    this->m_nc = nc;
    this->m_blockA = block_a;
    this->m_blockB = block_b;
  }
};

template <typename S>
void BlockingSizes(Index m, Index n, Index k, Index* kc, Index* mc, Index* nc) {
  *kc = k;
  *mc = m;
  *nc = n;
  Eigen::internal::computeProductBlockingSizes<S, S, 1, Index>(*kc, *mc, *nc, Index(1));
}

template <typename S, int kLhsOrder, int kRhsOrder>
void Gebp(Index m, Index n, Index k, const S* a, Index lda, const S* b, Index ldb, S* c,
          Index ldc) {
  Index kc = 0, mc = 0, nc = 0;
  BlockingSizes<S>(m, n, k, &kc, &mc, &nc);
  GemmScratch<S>& scratch = ThreadGemmScratch<S>();
  PresetBlocking<S> blocking(kc, mc, nc, scratch.Lhs(kc * std::min(m, mc)),
                             scratch.Rhs(kc * std::min(n, nc)));
  Eigen::internal::general_matrix_matrix_product<Index, S, kLhsOrder, false, S, kRhsOrder, false,
                                                 Eigen::ColMajor, 1>::run(m, n, k, a, lda, b, ldb,
                                                                          c, 1, ldc, S(1), blocking,
                                                                          nullptr);
}
#endif

template <typename S, typename A, typename B>
void EigenProduct(const A& a, const B& b, MatOut<S>& c, bool accumulate) {
  const Index k = a.cols();
  if (k + c.rows() + c.cols() < kLazyThreshold) {
    if (accumulate) {
      c += a.lazyProduct(b);
    } else {
      c = a.lazyProduct(b);
    }
  } else if (accumulate) {
    c.noalias() += a * b;
  } else {
    c.noalias() = a * b;
  }
}

std::atomic<GemmBackend> g_backend{GemmBackend::kOneDnn};
thread_local GemmPrecision t_precision = GemmPrecision::kFp32;

const char* EigenIsaName() {
#if defined(EIGEN_VECTORIZE_AVX512)
  return "avx512";
#elif defined(EIGEN_VECTORIZE_AVX2)
  return "avx2";
#elif defined(EIGEN_VECTORIZE_AVX)
  return "avx";
#else
  return "sse";
#endif
}

// Packed products of float on the oneDNN backend; false = not taken (run in Eigen).
template <typename S>
bool TryDnnl(const MatIn<S>& a, bool transpose_a, const MatIn<S>& b, bool transpose_b, MatOut<S>& c,
             bool accumulate) {
  if constexpr (!std::is_same_v<S, float>) {
    return false;
  } else {
    if (g_backend.load(std::memory_order_relaxed) != GemmBackend::kOneDnn) return false;
    const Index k = transpose_a ? a.rows() : a.cols();
    auto* gemm = t_precision == GemmPrecision::kBf16 ? &onednn::Bf16Gemm : &onednn::Sgemm;
    gemm(c.rows(), c.cols(), k, a.data(), a.outerStride(), transpose_a, b.data(), b.outerStride(),
         transpose_b, c.data(), c.outerStride(), accumulate);
    return true;
  }
}

template <typename S>
S* GrowAligned(S* old, Index* size, Index needed) {
  if (needed <= *size) return old;
  Eigen::internal::aligned_free(old);
  *size = needed;
  return static_cast<S*>(Eigen::internal::aligned_malloc(sizeof(S) * needed));
}

}  // namespace

void SetGemmBackend(GemmBackend backend) { g_backend.store(backend); }

GemmBackend CurrentGemmBackend() { return g_backend.load(); }

std::string GemmDescription() {
  if (CurrentGemmBackend() == GemmBackend::kOneDnn) return "onednn " + onednn::IsaName();
  return std::string("eigen ") + EigenIsaName();
}

GemmPrecisionScope::GemmPrecisionScope(GemmPrecision precision) : saved_(t_precision) {
  RGMT_CHECK(precision == GemmPrecision::kFp32 || CurrentGemmBackend() == GemmBackend::kOneDnn)
      << "BF16 products run on the oneDNN backend only";
  t_precision = precision;
}

GemmPrecisionScope::~GemmPrecisionScope() { t_precision = saved_; }

GemmPrecision CurrentGemmPrecision() { return t_precision; }

ConstantWeightsScope::ConstantWeightsScope(const float* data, Index size) {
  onednn::SetConstantRange(data, size);
}

ConstantWeightsScope::~ConstantWeightsScope() { onednn::ClearConstantRange(); }

Status GemmPrecisionStatus(GemmPrecision precision) {
  if (precision == GemmPrecision::kFp32) return OkStatus();
  if (CurrentGemmBackend() != GemmBackend::kOneDnn) {
    return FailedPreconditionError(
        "BF16 products run on the oneDNN backend only (the backend is Eigen)");
  }
  return onednn::Bf16Status();
}

template <typename S>
GemmScratch<S>::~GemmScratch() {
  Eigen::internal::aligned_free(lhs_);
  Eigen::internal::aligned_free(rhs_);
}

template <typename S>
void GemmScratch<S>::Reserve(Index rows, Index depth) {
#if RGMT_NN_DIRECT_GEBP
  // Eigen blocks the depth only (kc depends on k alone; mc <= rows for any column count):
  // kc(k) = k up to its largest block, then smaller. The widest block of any depth <= `depth`
  // is the first k where blocking starts (or depth itself).
  Index widest = 1;
  for (Index k = 1; k <= depth; ++k) {
    Index kc = 0, mc = 0, nc = 0;
    BlockingSizes<S>(rows, Index(1) << 20, k, &kc, &mc, &nc);
    widest = std::max(widest, kc);
    if (kc < k) break;
  }
  Lhs(rows * widest);
  Rhs(RhsCapacity<S>());
#endif
}

template <typename S>
S* GemmScratch<S>::Lhs(Index size) {
  lhs_ = GrowAligned(lhs_, &lhs_size_, size);
  return lhs_;
}

template <typename S>
S* GemmScratch<S>::Rhs(Index size) {
  rhs_ = GrowAligned(rhs_, &rhs_size_, std::max(size, RhsCapacity<S>()));
  return rhs_;
}

template <typename S>
GemmScratch<S>& ThreadGemmScratch() {
  thread_local GemmScratch<S> scratch;
  return scratch;
}

template <typename S>
void MatMul(const MatIn<S>& a, bool transpose_a, const MatIn<S>& b, bool transpose_b, MatOut<S> c,
            bool accumulate) {
  const Index m = transpose_a ? a.cols() : a.rows();
  const Index k = transpose_a ? a.rows() : a.cols();
  const Index kb = transpose_b ? b.cols() : b.rows();
  const Index n = transpose_b ? b.rows() : b.cols();
  RGMT_CHECK(k == kb && c.rows() == m && c.cols() == n)
      << "MatMul: op(a) " << m << "x" << k << " * op(b) " << kb << "x" << n << " -> c " << c.rows()
      << "x" << c.cols();
  if (m == 0 || n == 0) return;
  if (k == 0) {
    if (!accumulate) c.setZero();
    return;
  }
  // Matrix-vector shapes and tiny products do not pack: Eigen's GEMV / lazy product.
  const bool packed = m > 1 && n > 1 && m + n + k >= kLazyThreshold;
  if (packed && TryDnnl<S>(a, transpose_a, b, transpose_b, c, accumulate)) return;
#if RGMT_NN_DIRECT_GEBP
  if (packed) {
    if (!accumulate) c.setZero();
    constexpr int kCol = Eigen::ColMajor;
    constexpr int kRow = Eigen::RowMajor;
    const S* pa = a.data();
    const S* pb = b.data();
    const Index lda = a.outerStride();
    const Index ldb = b.outerStride();
    if (!transpose_a && !transpose_b) {
      Gebp<S, kCol, kCol>(m, n, k, pa, lda, pb, ldb, c.data(), c.outerStride());
    } else if (transpose_a && !transpose_b) {
      Gebp<S, kRow, kCol>(m, n, k, pa, lda, pb, ldb, c.data(), c.outerStride());
    } else if (!transpose_a && transpose_b) {
      Gebp<S, kCol, kRow>(m, n, k, pa, lda, pb, ldb, c.data(), c.outerStride());
    } else {
      Gebp<S, kRow, kRow>(m, n, k, pa, lda, pb, ldb, c.data(), c.outerStride());
    }
    return;
  }
#endif
  if (!transpose_a && !transpose_b) {
    EigenProduct<S>(a, b, c, accumulate);
  } else if (transpose_a && !transpose_b) {
    EigenProduct<S>(a.transpose(), b, c, accumulate);
  } else if (!transpose_a && transpose_b) {
    EigenProduct<S>(a, b.transpose(), c, accumulate);
  } else {
    EigenProduct<S>(a.transpose(), b.transpose(), c, accumulate);
  }
}

template class GemmScratch<float>;
template class GemmScratch<double>;
template GemmScratch<float>& ThreadGemmScratch<float>();
template GemmScratch<double>& ThreadGemmScratch<double>();
template void MatMul<float>(const MatIn<float>&, bool, const MatIn<float>&, bool, MatOut<float>,
                            bool);
template void MatMul<double>(const MatIn<double>&, bool, const MatIn<double>&, bool, MatOut<double>,
                             bool);

}  // namespace rgmt::nn
