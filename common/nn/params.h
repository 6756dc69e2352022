// The flat parameter vector of a network: every tensor of every layer is a slice of one
// contiguous vector (what Adam updates, what the weights file stores and what the gradient
// checks perturb). Layers register their tensors in a ParamLayout at construction and map
// their slices out of the vector on each call.
#ifndef RGMT_COMMON_NN_PARAMS_H_
#define RGMT_COMMON_NN_PARAMS_H_

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "common/nn/types.h"

namespace rgmt::nn {

// Where one tensor lives in the flat vector; stored column-major (element (r, c) at
// offset + r + c * rows).
struct TensorSpec {
  std::string name;  // e.g. "actor.0.weight"
  Index offset = 0;  // first element in the flat vector
  Index rows = 0;
  Index cols = 0;  // 1 for vectors
  Index size() const { return rows * cols; }
};

// The tensors of one network in registration order; the flat vector is their concatenation.
class ParamLayout {
 public:
  // Appends a rows x cols tensor; returns its offset. CHECK-fails on a duplicate name.
  Index Add(const std::string& name, Index rows, Index cols);
  // Total number of scalars.
  Index size() const { return size_; }
  const std::vector<TensorSpec>& tensors() const { return tensors_; }
  // The tensor called `name`, or nullptr.
  const TensorSpec* Find(const std::string& name) const;

 private:
  std::vector<TensorSpec> tensors_;
  Index size_ = 0;
};

// Seeded random numbers for initialisation, identical on every platform: raw mt19937_64
// output turned into numbers here (std:: distributions differ between standard libraries).
class InitRng {
 public:
  explicit InitRng(uint64_t seed) : gen_(seed) {}
  // Uniform in [0, 1), 53 random bits.
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal (Box-Muller, one draw per call).
  double Normal();

 private:
  std::mt19937_64 gen_;
};

// Column-major views of a tensor's slice of a flat vector.
template <typename S>
Eigen::Map<const MatX<S>> ParamMatrix(const VecIn<S>& params, Index offset, Index rows,
                                      Index cols) {
  return Eigen::Map<const MatX<S>>(params.data() + offset, rows, cols);
}
template <typename S>
Eigen::Map<MatX<S>> ParamMatrix(VecOut<S>& params, Index offset, Index rows, Index cols) {
  return Eigen::Map<MatX<S>>(params.data() + offset, rows, cols);
}
template <typename S>
Eigen::Map<const VecX<S>> ParamVector(const VecIn<S>& params, Index offset, Index size) {
  return Eigen::Map<const VecX<S>>(params.data() + offset, size);
}
template <typename S>
Eigen::Map<VecX<S>> ParamVector(VecOut<S>& params, Index offset, Index size) {
  return Eigen::Map<VecX<S>>(params.data() + offset, size);
}

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_PARAMS_H_
