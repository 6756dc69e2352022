#include "common/nn/linear.h"

#include <cmath>

#include "common/nn/gemm.h"

namespace rgmt::nn {

template <typename S>
Linear<S>::Linear(Index in, Index out, ParamLayout* layout, const std::string& name)
    : in_(in), out_(out) {
  RGMT_CHECK(in >= 1 && out >= 1) << name << ": " << in << " -> " << out;
  w_offset_ = layout->Add(name + ".weight", out, in);
  b_offset_ = layout->Add(name + ".bias", out, 1);
}

template <typename S>
void Linear<S>::Init(VecOut<S> params, InitRng* rng) const {
  const double bound = 1.0 / std::sqrt(static_cast<double>(in_));
  auto w = ParamMatrix<S>(params, w_offset_, out_, in_);
  // Row by row, like torch's row-major weight, so a seed draws the same matrix.
  for (Index r = 0; r < out_; ++r) {
    for (Index c = 0; c < in_; ++c) w(r, c) = static_cast<S>(rng->Uniform(-bound, bound));
  }
  auto b = ParamVector<S>(params, b_offset_, out_);
  for (Index r = 0; r < out_; ++r) b(r) = static_cast<S>(rng->Uniform(-bound, bound));
}

template <typename S>
void Linear<S>::Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y) const {
  RGMT_CHECK(x.rows() == in_ && y.rows() == out_ && y.cols() == x.cols())
      << "Linear " << in_ << "->" << out_ << ": x " << x.rows() << "x" << x.cols() << ", y "
      << y.rows() << "x" << y.cols();
  y.colwise() = ParamVector<S>(params, b_offset_, out_);
  MatMul<S>(ParamMatrix<S>(params, w_offset_, out_, in_), false, x, false, y, true);
}

template <typename S>
void Linear<S>::Backward(const VecIn<S>& params, const MatIn<S>& x, const MatIn<S>& dy,
                         MatOut<S> dx, VecOut<S> grads, Index dx_row) const {
  RGMT_CHECK(x.rows() == in_ && dy.rows() == out_ && dy.cols() == x.cols())
      << "Linear " << in_ << "->" << out_ << ": x " << x.rows() << "x" << x.cols() << ", dy "
      << dy.rows() << "x" << dy.cols();
  MatMul<S>(dy, false, x, true, ParamMatrix<S>(grads, w_offset_, out_, in_), true);
  ParamVector<S>(grads, b_offset_, out_) += dy.rowwise().sum();
  if (dx.size() == 0) return;
  RGMT_CHECK(dx_row >= 0 && dx_row + dx.rows() <= in_ && dx.cols() == dy.cols())
      << "Linear dx rows [" << dx_row << ", " << dx_row + dx.rows() << ") of " << in_;
  const auto w = ParamMatrix<S>(params, w_offset_, out_, in_);
  MatMul<S>(w.middleCols(dx_row, dx.rows()), true, dy, false, dx, false);
}

template class Linear<float>;
template class Linear<double>;

}  // namespace rgmt::nn
