#include "common/nn/fsq.h"

#include <cmath>

namespace rgmt::nn {

template <typename S>
Fsq<S>::Fsq(int levels, bool round) : levels_(levels), round_(round) {
  RGMT_CHECK(levels >= 2) << "Fsq levels " << levels;
  const double half_l = (levels - 1) * (1.0 + 1e-3) / 2.0;
  const double offset = levels % 2 == 0 ? 0.5 : 0.0;
  half_l_ = static_cast<S>(half_l);
  offset_ = static_cast<S>(offset);
  shift_ = static_cast<S>(std::atanh(offset / half_l));
  inv_half_width_ = static_cast<S>(1.0 / (levels / 2));
}

template <typename S>
void Fsq<S>::Forward(const MatIn<S>& z, MatOut<S> y, Cache* cache) const {
  RGMT_CHECK(y.rows() == z.rows() && y.cols() == z.cols())
      << "Fsq: z " << z.rows() << "x" << z.cols() << ", y " << y.rows() << "x" << y.cols();
  cache->rows = z.rows();
  cache->cols = z.cols();
  auto slope = cache->slope.Get(z.rows(), z.cols());
  // slope holds t = tanh(z + shift) until y is written, then bound'(z) / floor(L / 2).
  for (Index c = 0; c < z.cols(); ++c) {
    auto t = slope.col(c).array();
    t = (z.col(c).array() + shift_).tanh();
    if (round_) {
      y.col(c).array() = (t * half_l_ - offset_).rint() * inv_half_width_;
    } else {
      y.col(c).array() = (t * half_l_ - offset_) * inv_half_width_;
    }
    t = (S(1) - t.square()) * (half_l_ * inv_half_width_);
  }
}

template <typename S>
void Fsq<S>::Backward(const MatIn<S>& dy, const Cache& cache, MatOut<S> dz) const {
  RGMT_CHECK(dy.rows() == cache.rows && dy.cols() == cache.cols && dz.rows() == cache.rows &&
             dz.cols() == cache.cols)
      << "Fsq::Backward: dy " << dy.rows() << "x" << dy.cols() << ", cached " << cache.rows << "x"
      << cache.cols;
  dz.array() = dy.array() * cache.slope.View(cache.rows, cache.cols).array();
}

template class Fsq<float>;
template class Fsq<double>;

}  // namespace rgmt::nn
