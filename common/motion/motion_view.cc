#include "common/motion/motion_view.h"

#include <mujoco/mujoco.h>

#include "common/util/status.h"

namespace rgmt::motion {

const float* MotionView::At(const google::protobuf::RepeatedField<float>& a, int frame, int width) {
  RGMT_CHECK(frame >= 0 && static_cast<int64_t>(frame + 1) * width <= a.size())
      << "frame " << frame << " of " << a.size() / width;
  return a.data() + static_cast<size_t>(frame) * width;
}

const float* MotionView::Body(const google::protobuf::RepeatedField<float>& a, int frame, int body,
                              int width) {
  RGMT_CHECK(body >= 0 && body < sim::kNumTracked) << "body " << body;
  return At(a, frame, width * sim::kNumTracked) + body * width;
}

void MotionView::Qpos(int frame, double* qpos) const {
  const float* p = root_pos(frame);
  const float* q = root_quat(frame);
  const float* j = joint_pos(frame);
  for (int k = 0; k < 3; ++k) qpos[k] = p[k];
  for (int k = 0; k < 4; ++k) qpos[3 + k] = q[k];
  mju_normalize4(qpos + 3);
  for (int k = 0; k < sim::kNumJoints; ++k) qpos[7 + k] = j[k];
}

void MotionView::Qvel(int frame, double* qvel) const {
  const float* v = root_lin_vel(frame);
  const float* w = root_ang_vel(frame);
  const float* jv = joint_vel(frame);
  const float* q = root_quat(frame);
  double quat[4] = {q[0], q[1], q[2], q[3]};
  mju_normalize4(quat);
  double inv[4];
  mju_negQuat(inv, quat);
  const double w_world[3] = {w[0], w[1], w[2]};
  for (int k = 0; k < 3; ++k) qvel[k] = v[k];
  // body frame: w_body = R^T w_world
  mju_rotVecQuat(qvel + 3, w_world, inv);
  for (int k = 0; k < sim::kNumJoints; ++k) qvel[6 + k] = jv[k];
}

std::vector<ClipRef> AllClips(const MotionLibrary& library) {
  std::vector<ClipRef> out;
  for (int m = 0; m < library.motions_size(); ++m) {
    const Motion& motion = library.motions(m);
    for (int c = 0; c < motion.clips_size(); ++c) {
      out.push_back({m, c, motion.clips(c).start_frame(), motion.clips(c).num_frames()});
    }
  }
  return out;
}

}  // namespace rgmt::motion
