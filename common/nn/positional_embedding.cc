#include "common/nn/positional_embedding.h"

namespace rgmt::nn {

template <typename S>
PositionalEmbedding<S>::PositionalEmbedding(Index dim, Index tokens, ParamLayout* layout,
                                            const std::string& name)
    : dim_(dim), tokens_(tokens) {
  RGMT_CHECK(dim >= 1 && tokens >= 1) << name << ": " << dim << "x" << tokens;
  offset_ = layout->Add(name, dim, tokens);
}

template <typename S>
void PositionalEmbedding<S>::Init(VecOut<S> params, InitRng* rng) const {
  auto p = ParamMatrix<S>(params, offset_, dim_, tokens_);
  for (Index t = 0; t < tokens_; ++t) {
    for (Index r = 0; r < dim_; ++r) p(r, t) = static_cast<S>(0.02 * rng->Normal());
  }
}

template <typename S>
void PositionalEmbedding<S>::Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y) const {
  RGMT_CHECK(x.rows() == dim_ && x.cols() % tokens_ == 0 && y.rows() == dim_ &&
             y.cols() == x.cols())
      << "PositionalEmbedding " << dim_ << "x" << tokens_ << ": x " << x.rows() << "x" << x.cols()
      << ", y " << y.rows() << "x" << y.cols();
  const auto p = ParamMatrix<S>(params, offset_, dim_, tokens_);
  for (Index c = 0; c < x.cols(); c += tokens_) {
    y.middleCols(c, tokens_) = x.middleCols(c, tokens_) + p;
  }
}

template <typename S>
void PositionalEmbedding<S>::Backward(const MatIn<S>& dy, VecOut<S> grads) const {
  RGMT_CHECK(dy.rows() == dim_ && dy.cols() % tokens_ == 0)
      << "PositionalEmbedding::Backward: dy " << dy.rows() << "x" << dy.cols();
  auto dp = ParamMatrix<S>(grads, offset_, dim_, tokens_);
  for (Index c = 0; c < dy.cols(); c += tokens_) dp += dy.middleCols(c, tokens_);
}

template class PositionalEmbedding<float>;
template class PositionalEmbedding<double>;

}  // namespace rgmt::nn
