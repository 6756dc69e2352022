// Shared Eigen types of common/nn. One layout everywhere: column-major, features x batch
// (a flat [B][D] buffer is a D x B matrix through Eigen::Map). Sequences of T tokens per
// sample are D x (T*B) with column b*T + t: the tokens of one sample are contiguous.
#ifndef RGMT_COMMON_NN_TYPES_H_
#define RGMT_COMMON_NN_TYPES_H_

#include <Eigen/Core>

#include "common/util/status.h"

namespace rgmt::nn {

using Index = Eigen::Index;

template <typename S>
using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <typename S>
using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;
// Inputs are passed as `const MatIn<S>&`, outputs as `MatOut<S>` (both zero-copy views).
template <typename S>
using MatIn = Eigen::Ref<const MatX<S>>;
template <typename S>
using MatOut = Eigen::Ref<MatX<S>>;
template <typename S>
using VecIn = Eigen::Ref<const VecX<S>>;
template <typename S>
using VecOut = Eigen::Ref<VecX<S>>;
template <typename S>
using MatMap = Eigen::Map<MatX<S>>;
template <typename S>
using ConstMatMap = Eigen::Map<const MatX<S>>;

// An empty output: passed as a `din` it means "do not compute this input gradient".
template <typename S>
MatMap<S> NoGrad() {
  return MatMap<S>(nullptr, 0, 0);
}

// Scratch memory whose leading part is viewed as a matrix. Reserve() is the only call that
// allocates (when it grows); View() never does. Not thread-safe.
template <typename S>
class Buffer {
 public:
  // Makes room for `size` scalars; the contents are not preserved when it grows.
  void Reserve(Index size) {
    if (size > data_.size()) data_.resize(size);
  }
  Index capacity() const { return data_.size(); }
  // The first rows*cols scalars as a rows x cols matrix; CHECK-fails beyond the capacity.
  MatMap<S> View(Index rows, Index cols) {
    RGMT_CHECK(rows * cols <= data_.size())
        << "Buffer::View " << rows << "x" << cols << " > capacity " << data_.size();
    return MatMap<S>(data_.data(), rows, cols);
  }
  ConstMatMap<S> View(Index rows, Index cols) const {
    RGMT_CHECK(rows * cols <= data_.size())
        << "Buffer::View " << rows << "x" << cols << " > capacity " << data_.size();
    return ConstMatMap<S>(data_.data(), rows, cols);
  }
  // Reserve(rows * cols) then View(rows, cols).
  MatMap<S> Get(Index rows, Index cols) {
    Reserve(rows * cols);
    return View(rows, cols);
  }

 private:
  VecX<S> data_;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_TYPES_H_
