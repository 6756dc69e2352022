#include "common/nn/params.h"

#include <cmath>
#include <numbers>

namespace rgmt::nn {

Index ParamLayout::Add(const std::string& name, Index rows, Index cols) {
  RGMT_CHECK(rows >= 0 && cols >= 0) << name << ": " << rows << "x" << cols;
  RGMT_CHECK(Find(name) == nullptr) << "duplicate parameter name " << name;
  TensorSpec spec;
  spec.name = name;
  spec.offset = size_;
  spec.rows = rows;
  spec.cols = cols;
  tensors_.push_back(spec);
  size_ += rows * cols;
  return spec.offset;
}

const TensorSpec* ParamLayout::Find(const std::string& name) const {
  for (const TensorSpec& t : tensors_) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

double InitRng::Uniform() { return static_cast<double>(gen_() >> 11) * 0x1.0p-53; }

double InitRng::Normal() {
  // 1 - Uniform() is in (0, 1]: the log is finite.
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace rgmt::nn
