#include "common/nn/mlp.h"

#include <algorithm>

namespace rgmt::nn {

template <typename S>
Mlp<S>::Mlp(const std::vector<int>& dims, config::Activation activation, ParamLayout* layout,
            const std::string& name)
    : activation_(activation) {
  RGMT_CHECK(dims.size() >= 2) << name << ": " << dims.size() << " dims";
  for (size_t i = 0; i + 1 < dims.size(); ++i) {
    layers_.emplace_back(dims[i], dims[i + 1], layout, name + "." + std::to_string(i));
  }
  for (int d : dims) max_width_ = std::max<Index>(max_width_, d);
}

template <typename S>
void Mlp<S>::Reserve(Index cols, Cache* cache) const {
  const size_t hidden = layers_.size() - 1;
  cache->pre.resize(hidden);
  cache->post.resize(hidden);
  for (size_t i = 0; i < hidden; ++i) {
    if (activation_.NeedsInput()) cache->pre[i].Reserve(layers_[i].out() * cols);
    cache->post[i].Reserve(layers_[i].out() * cols);
  }
  cache->grad_a.Reserve(max_width_ * cols);
  cache->grad_b.Reserve(max_width_ * cols);
}

template <typename S>
void Mlp<S>::Init(VecOut<S> params, InitRng* rng) const {
  for (const Linear<S>& l : layers_) l.Init(params, rng);
}

template <typename S>
void Mlp<S>::Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y, Cache* cache) const {
  const Index n = x.cols();
  Reserve(n, cache);
  cache->cols = n;
  const size_t hidden = layers_.size() - 1;
  for (size_t i = 0; i < hidden; ++i) {
    const Linear<S>& l = layers_[i];
    auto post = cache->post[i].View(l.out(), n);
    if (activation_.NeedsInput()) {
      auto pre = cache->pre[i].View(l.out(), n);
      l.Forward(params, i == 0 ? x : cache->post[i - 1].View(l.in(), n), pre);
      activation_.Forward(pre, post);
    } else {
      l.Forward(params, i == 0 ? x : cache->post[i - 1].View(l.in(), n), post);
      activation_.Forward(post, post);
    }
  }
  const Linear<S>& l = layers_.back();
  l.Forward(params, hidden == 0 ? x : cache->post[hidden - 1].View(l.in(), n), y);
}

template <typename S>
void Mlp<S>::Backward(const VecIn<S>& params, const MatIn<S>& x, const MatIn<S>& dy, Cache* cache,
                      MatOut<S> dx, VecOut<S> grads, Index dx_row) const {
  const Index n = cache->cols;
  RGMT_CHECK(x.cols() == n && dy.cols() == n && dy.rows() == out())
      << "Mlp::Backward: x " << x.rows() << "x" << x.cols() << ", dy " << dy.rows() << "x"
      << dy.cols() << ", cached " << n;
  // Layer i leaves the gradient w.r.t. its input's pre-activation in buffer i % 2.
  auto grad_buffer = [cache](Index i) -> Buffer<S>& {
    return (i % 2) ? cache->grad_a : cache->grad_b;
  };
  auto step = [&](Index i, const MatIn<S>& dout) {
    const Linear<S>& l = layers_[i];
    if (i == 0) {
      l.Backward(params, x, dout, dx, grads, dx_row);
      return;
    }
    const auto input = cache->post[i - 1].View(l.in(), n);
    auto dpost = grad_buffer(i).View(l.in(), n);
    l.Backward(params, input, dout, dpost, grads);
    if (activation_.NeedsInput()) {
      activation_.Backward(cache->pre[i - 1].View(l.in(), n), input, dpost, dpost);
    } else {
      activation_.Backward(ConstMatMap<S>(nullptr, 0, 0), input, dpost, dpost);
    }
  };
  const Index last = static_cast<Index>(layers_.size()) - 1;
  step(last, dy);
  for (Index i = last - 1; i >= 0; --i) {
    step(i, grad_buffer(i + 1).View(layers_[i].out(), n));
  }
}

template <typename S>
double Mlp<S>::ForwardMacs(Index cols) const {
  double macs = 0;
  for (const Linear<S>& l : layers_) macs += l.ForwardMacs(cols);
  return macs;
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace rgmt::nn
