// Read-only access to one library Motion in the simulator's terms: qpos / qvel in MuJoCo's
// layout and the tracked bodies' world poses and velocities at a frame. Cheap to copy; the
// Motion must outlive the view and have passed ValidateLibrary. Thread-safe (const only).
#ifndef RGMT_COMMON_MOTION_MOTION_VIEW_H_
#define RGMT_COMMON_MOTION_MOTION_VIEW_H_

#include <string>
#include <vector>

#include "common/sim/model.h"
#include "proto/motion.pb.h"

namespace rgmt::motion {

class MotionView {
 public:
  explicit MotionView(const Motion& motion) : m_(&motion) {}

  const std::string& name() const { return m_->name(); }
  const std::string& source() const { return m_->source(); }
  double fps() const { return m_->fps(); }
  double dt_s() const { return 1.0 / m_->fps(); }
  int num_frames() const { return m_->num_frames(); }
  // num_frames / fps (s): each frame stands for one 1/fps step.
  double duration_s() const { return m_->num_frames() / m_->fps(); }
  int num_clips() const { return m_->clips_size(); }
  const Clip& clip(int c) const { return m_->clips(c); }
  const Motion& motion() const { return *m_; }

  // qpos (sim::kNq = 36) of `frame`: root pos (m), root quat wxyz, 29 joint angles (rad).
  void Qpos(int frame, double* qpos) const;
  // qvel (sim::kNv = 35) of `frame` in MuJoCo's free-joint convention: root linear velocity
  // in the WORLD frame (m/s), root angular velocity in the BODY (root) frame (rad/s), then
  // the 29 joint velocities (rad/s).
  void Qvel(int frame, double* qvel) const;

  // Pointers into the stored float arrays at `frame` (see proto/motion.proto).
  const float* root_pos(int frame) const { return At(m_->root_pos(), frame, 3); }
  const float* root_quat(int frame) const { return At(m_->root_quat(), frame, 4); }
  const float* joint_pos(int frame) const { return At(m_->joint_pos(), frame, sim::kNumJoints); }
  const float* root_lin_vel(int frame) const { return At(m_->root_lin_vel(), frame, 3); }
  // World frame (rad/s).
  const float* root_ang_vel(int frame) const { return At(m_->root_ang_vel(), frame, 3); }
  const float* joint_vel(int frame) const { return At(m_->joint_vel(), frame, sim::kNumJoints); }

  // Tracked body `body` (sim::kTrackedBodies order) at `frame`, world frame.
  const float* body_pos(int frame, int body) const { return Body(m_->body_pos(), frame, body, 3); }
  const float* body_quat(int frame, int body) const {
    return Body(m_->body_quat(), frame, body, 4);
  }
  const float* body_lin_vel(int frame, int body) const {
    return Body(m_->body_lin_vel(), frame, body, 3);
  }
  const float* body_ang_vel(int frame, int body) const {
    return Body(m_->body_ang_vel(), frame, body, 3);
  }

 private:
  static const float* At(const google::protobuf::RepeatedField<float>& a, int frame, int width);
  static const float* Body(const google::protobuf::RepeatedField<float>& a, int frame, int body,
                           int width);
  const Motion* m_;
};

// One clip of one motion of a library.
struct ClipRef {
  int motion = 0;       // index in MotionLibrary.motions
  int clip = 0;         // index in that motion's clips
  int start_frame = 0;  // first frame of the clip in the motion
  int num_frames = 0;
};

// Every clip of `library`, motion by motion, in order.
std::vector<ClipRef> AllClips(const MotionLibrary& library);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_MOTION_VIEW_H_
