#include "common/nn/activation.h"

#include <cmath>
#include <numbers>

namespace rgmt::nn {

template <typename S>
Activation<S>::Activation(config::Activation kind) : kind_(kind) {
  RGMT_CHECK(kind == config::ELU || kind == config::RELU || kind == config::TANH ||
             kind == config::GELU || kind == config::IDENTITY)
      << "activation " << static_cast<int>(kind);
}

template <typename S>
void Activation<S>::Forward(const MatIn<S>& x, MatOut<S> y) const {
  RGMT_CHECK(x.rows() == y.rows() && x.cols() == y.cols())
      << "Activation: x " << x.rows() << "x" << x.cols() << ", y " << y.rows() << "x" << y.cols();
  switch (kind_) {
    case config::ELU:
      // max(x, exp(min(x, 0)) - 1): x for x > 0, exp(x) - 1 otherwise (exp(x) - 1 >= x);
      // branch-free, so Eigen vectorizes it.
      y.array() = x.array().max((x.array().min(S(0))).exp() - S(1));
      break;
    case config::RELU:
      y.array() = x.array().max(S(0));
      break;
    case config::TANH:
      y.array() = x.array().tanh();
      break;
    case config::GELU:
      y = x.unaryExpr(
          [](S v) { return S(0.5) * v * (S(1) + std::erf(v * S(std::numbers::sqrt2 / 2))); });
      break;
    default:
      y = x;
      break;
  }
}

template <typename S>
void Activation<S>::Backward(const MatIn<S>& x, const MatIn<S>& y, const MatIn<S>& dy,
                             MatOut<S> dx) const {
  RGMT_CHECK(y.rows() == dy.rows() && y.cols() == dy.cols() && dx.rows() == dy.rows() &&
             dx.cols() == dy.cols())
      << "Activation::Backward: y " << y.rows() << "x" << y.cols() << ", dy " << dy.rows() << "x"
      << dy.cols();
  switch (kind_) {
    case config::ELU:
      // f' = 1 for x > 0 (where y > 0), else exp(x) = y + 1: min(y + 1, 1) either way.
      dx.array() = dy.array() * (y.array() + S(1)).min(S(1));
      break;
    case config::RELU:
      // f' = 1 where y > 0, else 0.
      dx.array() = dy.array() * (y.array() > S(0)).template cast<S>();
      break;
    case config::TANH:
      dx.array() = dy.array() * (S(1) - y.array().square());
      break;
    case config::GELU: {
      RGMT_CHECK(x.rows() == dy.rows() && x.cols() == dy.cols()) << "GELU backward needs x";
      const S inv_sqrt2 = S(std::numbers::sqrt2 / 2);
      const S inv_sqrt_2pi = S(0.5 * std::numbers::inv_sqrtpi * std::numbers::sqrt2);
      dx = dy.binaryExpr(x, [inv_sqrt2, inv_sqrt_2pi](S g, S v) {
        const S cdf = S(0.5) * (S(1) + std::erf(v * inv_sqrt2));
        return g * (cdf + v * inv_sqrt_2pi * std::exp(S(-0.5) * v * v));
      });
      break;
    }
    default:
      dx = dy;
      break;
  }
}

template class Activation<float>;
template class Activation<double>;

}  // namespace rgmt::nn
