// Helpers shared by the motion tests: the G1 model once per process and synthetic frames.
#ifndef RGMT_TESTS_COMMON_MOTION_MOTION_TESTING_H_
#define RGMT_TESTS_COMMON_MOTION_MOTION_TESTING_H_

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <functional>

#include "common/motion/csv_reader.h"
#include "common/sim/model.h"

namespace rgmt::motion::motion_testing {

// The shipped G1 model, loaded once (aborts the test binary if it does not load).
inline const mjModel* G1() {
  static const mjModel* m = [] {
    StatusOr<sim::ModelPtr> model = sim::LoadG1Model();
    if (!model.ok()) {
      ADD_FAILURE() << model.status().ToString();
      std::abort();
    }
    return std::move(model).value().release();
  }();
  return m;
}

// qpos (36, MuJoCo order, quat wxyz) at time t (s), written by the callback.
using QposFn = std::function<void(double t, double* qpos)>;

// The default standing qpos.
inline void DefaultQpos(double* qpos) {
  qpos[0] = 0;
  qpos[1] = 0;
  qpos[2] = sim::kDefaultBaseHeight;
  qpos[3] = 1;
  qpos[4] = qpos[5] = qpos[6] = 0;
  for (int j = 0; j < sim::kNumJoints; ++j) qpos[7 + j] = sim::kDefaultPose[j];
}

// `n` CSV frames sampled from `fn` at `fps` (CSV order: quat x y z w).
inline CsvMotion SampleCsv(int n, double fps, const QposFn& fn) {
  CsvMotion csv;
  csv.num_frames = n;
  csv.values.resize(static_cast<size_t>(n) * kCsvColumns);
  for (int i = 0; i < n; ++i) {
    double q[sim::kNq];
    DefaultQpos(q);
    fn(i / fps, q);
    double* f = csv.values.data() + static_cast<size_t>(i) * kCsvColumns;
    f[0] = q[0];
    f[1] = q[1];
    f[2] = q[2];
    f[3] = q[4];
    f[4] = q[5];
    f[5] = q[6];
    f[6] = q[3];
    for (int j = 0; j < sim::kNumJoints; ++j) f[7 + j] = q[7 + j];
  }
  return csv;
}

// Quaternion (wxyz) of a rotation by `angle` (rad) about unit `axis`.
inline void AxisAngle(const double axis[3], double angle, double q[4]) {
  q[0] = std::cos(angle / 2);
  for (int k = 0; k < 3; ++k) q[1 + k] = axis[k] * std::sin(angle / 2);
}

}  // namespace rgmt::motion::motion_testing

#endif  // RGMT_TESTS_COMMON_MOTION_MOTION_TESTING_H_
