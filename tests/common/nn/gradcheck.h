// Jacobian checks against central differences with torch.autograd.gradcheck's defaults
// (double, eps 1e-6, |analytic - numeric| <= atol 1e-5 + rtol 1e-3 * |numeric| per entry).
#ifndef RGMT_TESTS_COMMON_NN_GRADCHECK_H_
#define RGMT_TESTS_COMMON_NN_GRADCHECK_H_

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <random>
#include <sstream>

namespace rgmt::nn::testing {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct GradcheckOptions {
  double eps = 1e-6;
  double atol = 1e-5;
  double rtol = 1e-3;
};

// f maps x (n) to y (m); vjp(dy) returns dy^T J at x0 (n). Every entry of J is compared:
// row i from vjp(e_i), column j from (f(x0 + eps e_j) - f(x0 - eps e_j)) / (2 eps).
inline ::testing::AssertionResult CheckJacobian(const std::function<VectorXd(const VectorXd&)>& f,
                                                const std::function<VectorXd(const VectorXd&)>& vjp,
                                                const VectorXd& x0,
                                                const GradcheckOptions& options = {}) {
  const VectorXd y0 = f(x0);
  const Eigen::Index m = y0.size(), n = x0.size();
  MatrixXd numeric(m, n), analytic(m, n);
  VectorXd x = x0;
  for (Eigen::Index j = 0; j < n; ++j) {
    x(j) = x0(j) + options.eps;
    const VectorXd plus = f(x);
    x(j) = x0(j) - options.eps;
    const VectorXd minus = f(x);
    x(j) = x0(j);
    numeric.col(j) = (plus - minus) / (2 * options.eps);
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    VectorXd e = VectorXd::Zero(m);
    e(i) = 1;
    const VectorXd row = vjp(e);
    if (row.size() != n) {
      return ::testing::AssertionFailure()
             << "vjp returned " << row.size() << " entries, want " << n;
    }
    analytic.row(i) = row.transpose();
  }
  int bad = 0;
  std::ostringstream first;
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const double a = analytic(i, j), num = numeric(i, j);
      if (!(std::abs(a - num) <= options.atol + options.rtol * std::abs(num))) {
        if (bad++ == 0)
          first << "J(" << i << ", " << j << "): analytic " << a << ", numeric " << num;
      }
    }
  }
  if (bad > 0) {
    return ::testing::AssertionFailure()
           << bad << " of " << m * n << " Jacobian entries differ; first " << first.str();
  }
  if (analytic.cwiseAbs().maxCoeff() == 0) {
    return ::testing::AssertionFailure() << "the Jacobian is all zero: nothing was checked";
  }
  return ::testing::AssertionSuccess();
}

// A layer's gradients for one output gradient.
struct LayerGrads {
  MatrixXd dx;  // same shape as x (may be empty when the input gradient is not computed)
  VectorXd dp;  // same size as the parameters
};

// Checks a layer y = fwd(p, x) w.r.t. the input x (unless it returns an empty dx) and the
// parameters p. bwd(p, x, dy) runs the forward (to fill its cache) and the backward.
inline ::testing::AssertionResult CheckLayer(
    const MatrixXd& x0, const VectorXd& p0,
    const std::function<MatrixXd(const VectorXd& p, const MatrixXd& x)>& fwd,
    const std::function<LayerGrads(const VectorXd& p, const MatrixXd& x, const MatrixXd& dy)>& bwd,
    const GradcheckOptions& options = {}) {
  const Eigen::Index rows = x0.rows(), cols = x0.cols();
  const MatrixXd y0 = fwd(p0, x0);
  const LayerGrads probe = bwd(p0, x0, MatrixXd::Zero(y0.rows(), y0.cols()));
  const bool with_x = probe.dx.size() > 0;
  const Eigen::Index nx = with_x ? x0.size() : 0, np = p0.size();
  VectorXd z0(nx + np);
  if (with_x) z0.head(nx) = x0.reshaped();
  z0.tail(np) = p0;
  auto split = [&](const VectorXd& z, MatrixXd* x, VectorXd* p) {
    *x = with_x ? MatrixXd(z.head(nx).reshaped(rows, cols)) : x0;
    *p = z.tail(np);
  };
  auto f = [&](const VectorXd& z) {
    MatrixXd x;
    VectorXd p;
    split(z, &x, &p);
    return VectorXd(fwd(p, x).reshaped());
  };
  auto vjp = [&](const VectorXd& dy) {
    const LayerGrads g = bwd(p0, x0, dy.reshaped(y0.rows(), y0.cols()));
    VectorXd out(nx + np);
    if (with_x) out.head(nx) = g.dx.reshaped();
    out.tail(np) = g.dp;
    return out;
  };
  return CheckJacobian(f, vjp, z0, options);
}

// Uniform [lo, hi) entries from a seeded generator.
inline MatrixXd RandomMatrix(Eigen::Index rows, Eigen::Index cols, uint64_t seed, double lo = -1,
                             double hi = 1) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> dist(lo, hi);
  MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = dist(gen);
  return m;
}

// Random entries kept at least `margin` away from zero (for kinks at 0: ReLU, ELU).
inline MatrixXd RandomAwayFromZero(Eigen::Index rows, Eigen::Index cols, uint64_t seed,
                                   double margin = 0.05) {
  MatrixXd m = RandomMatrix(rows, cols, seed, -2, 2);
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    double& v = m.data()[i];
    if (std::abs(v) < margin) v = v < 0 ? v - margin : v + margin;
  }
  return m;
}

}  // namespace rgmt::nn::testing

#endif  // RGMT_TESTS_COMMON_NN_GRADCHECK_H_
