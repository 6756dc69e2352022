#include "common/sim/model.h"

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>

#include "common/util/files.h"
#include "common/util/log.h"

namespace rgmt::sim {

const std::array<const char*, kNumJoints> kJointNames = {
    "left_hip_pitch_joint",      "left_hip_roll_joint",        "left_hip_yaw_joint",
    "left_knee_joint",           "left_ankle_pitch_joint",     "left_ankle_roll_joint",
    "right_hip_pitch_joint",     "right_hip_roll_joint",       "right_hip_yaw_joint",
    "right_knee_joint",          "right_ankle_pitch_joint",    "right_ankle_roll_joint",
    "waist_yaw_joint",           "waist_roll_joint",           "waist_pitch_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint",   "left_shoulder_yaw_joint",
    "left_elbow_joint",          "left_wrist_roll_joint",      "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",      "right_shoulder_pitch_joint", "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",  "right_elbow_joint",          "right_wrist_roll_joint",
    "right_wrist_pitch_joint",   "right_wrist_yaw_joint",
};

// N m: hip pitch/yaw 88, hip roll and knee 139, ankles 50, waist yaw 88, waist roll/pitch 50,
// shoulders, elbows and wrist roll 25, wrist pitch/yaw 5.
// clang-format off
const std::array<double, kNumJoints> kEffortLimit = {
    88, 139, 88, 139, 50, 50,  // left leg
    88, 139, 88, 139, 50, 50,  // right leg
    88, 50,  50,               // waist
    25, 25,  25, 25,  25, 5, 5,  // left arm
    25, 25,  25, 25,  25, 5, 5,  // right arm
};
// clang-format on

namespace {
constexpr double kArm7520x14 = 0.010177520;  // hip pitch/yaw, waist yaw
constexpr double kArm7520x22 = 0.025101925;  // hip roll, knee
constexpr double kArm5020x2 = 0.00721945;    // ankles, waist roll/pitch (two 5020 motors)
constexpr double kArm5020 = 0.003609725;     // shoulders, elbows, wrist roll
constexpr double kArm4010 = 0.00425;         // wrist pitch/yaw
}  // namespace

// clang-format off
const std::array<double, kNumJoints> kArmature = {
    kArm7520x14, kArm7520x22, kArm7520x14, kArm7520x22, kArm5020x2, kArm5020x2,
    kArm7520x14, kArm7520x22, kArm7520x14, kArm7520x22, kArm5020x2, kArm5020x2,
    kArm7520x14, kArm5020x2,  kArm5020x2,
    kArm5020,    kArm5020,    kArm5020,    kArm5020,    kArm5020,   kArm4010,   kArm4010,
    kArm5020,    kArm5020,    kArm5020,    kArm5020,    kArm5020,   kArm4010,   kArm4010,
};
// clang-format on

// clang-format off
const std::array<double, kNumJoints> kDefaultPose = {
    -0.312, 0.0, 0.0, 0.669, -0.363, 0.0,       // left leg
    -0.312, 0.0, 0.0, 0.669, -0.363, 0.0,       // right leg
    0.0,    0.0, 0.0,                           // waist
    0.2,    0.2, 0.0, 0.6,   0.0,    0.0, 0.0,  // left arm
    0.2,   -0.2, 0.0, 0.6,   0.0,    0.0, 0.0,  // right arm
};
// clang-format on

const std::array<const char*, kNumTracked> kTrackedBodies = {
    "pelvis",
    "left_hip_roll_link",
    "left_knee_link",
    "left_ankle_roll_link",
    "right_hip_roll_link",
    "right_knee_link",
    "right_ankle_roll_link",
    "torso_link",
    "left_shoulder_roll_link",
    "left_elbow_link",
    "left_wrist_yaw_link",
    "right_shoulder_roll_link",
    "right_elbow_link",
    "right_wrist_yaw_link",
};

namespace {

constexpr int kMaxWarningsPerKind = 3;  // logged each time; later ones at counts 10, 100, ...

std::mutex& HandlerMutex() {
  static std::mutex mu;
  return mu;
}

// Warnings of one kind differ only in their numbers (DOF index, time): drop the digits.
std::string WarningKind(const char* msg) {
  std::string kind;
  for (const char* p = msg; *p && kind.size() < 80; ++p) {
    if (!std::isdigit(static_cast<unsigned char>(*p))) kind.push_back(*p);
  }
  return kind;
}

bool IsPowerOfTen(int n) {
  while (n >= 10 && n % 10 == 0) n /= 10;
  return n == 1;
}

void OnMujocoWarning(const char* msg) {
  int count = 0;
  {
    std::lock_guard<std::mutex> lock(HandlerMutex());
    static auto* counts = new std::map<std::string, int>();  // never destroyed: exit-safe
    count = ++(*counts)[WarningKind(msg)];
  }
  if (count < kMaxWarningsPerKind) {
    RGMT_LOG(WARNING) << "MuJoCo warning: " << msg;
  } else if (count == kMaxWarningsPerKind) {
    RGMT_LOG(WARNING) << "MuJoCo warning: " << msg
                      << " (further ones of this kind are logged at 10, 100, ... only)";
  } else if (IsPowerOfTen(count)) {
    RGMT_LOG(WARNING) << "MuJoCo warning (" << count << " times): " << msg;
  }
}

// MuJoCo's own handler prints and waits for Enter on stdin; a worker must never do that.
void OnMujocoError(const char* msg) {
  RGMT_LOG(ERROR) << "MuJoCo fatal error: " << msg;
  std::abort();
}

// MuJoCo's error text spans lines and ends in a newline: one line, trimmed.
std::string OneLine(const char* text) {
  std::string out;
  bool space = false;
  for (const char* p = text; *p; ++p) {
    if (*p == '\n' || *p == '\r' || *p == '\t' || *p == ' ') {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(*p);
  }
  return out;
}

// Serializes model compilation: MuJoCo 2.2.2's compiler swaps the global error handlers
// while it runs, so two concurrent compilations could leave its handler installed.
std::mutex& LoadMutex() {
  static std::mutex mu;
  return mu;
}

}  // namespace

void InstallMujocoHandlers() {
  std::lock_guard<std::mutex> lock(HandlerMutex());
  mju_user_error = OnMujocoError;
  mju_user_warning = OnMujocoWarning;
}

StatusOr<ModelPtr> LoadModel(const std::string& path) {
  InstallMujocoHandlers();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return InvalidArgumentError(path + ": no such file");
  }
  char error[1024] = "";
  mjModel* m = nullptr;
  {
    std::lock_guard<std::mutex> lock(LoadMutex());
    m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  }
  InstallMujocoHandlers();
  if (m == nullptr) {
    const std::string text = OneLine(error);
    return InvalidArgumentError(path + ": " + (text.empty() ? "MuJoCo could not load it" : text));
  }
  if (error[0] != '\0') {
    RGMT_LOG(WARNING) << path << ": " << OneLine(error);
  }
  return ModelPtr(m);
}

StatusOr<ModelPtr> LoadG1Model() {
  const std::string path = AssetPath("g1_29dof.xml");
  RGMT_ASSIGN_OR_RETURN(ModelPtr m, LoadModel(path));
  RGMT_RETURN_IF_ERROR(ValidateG1Layout(m.get()).WithPrefix(path));
  return m;
}

namespace {

Status Mismatch(const std::string& what, long value, long expected) {
  return FailedPreconditionError(what + " (" + std::to_string(value) + ") must be " +
                                 std::to_string(expected));
}

Status ValidateJoint(const mjModel* m, int i) {
  const int j = i + 1;  // joint 0 is the free joint
  const char* name = mj_id2name(m, mjOBJ_JOINT, j);
  const std::string where = "joint " + std::to_string(j);
  if (name == nullptr || std::string(name) != kJointNames[i]) {
    return FailedPreconditionError(where + " is '" + (name ? name : "") + "', must be '" +
                                   kJointNames[i] + "'");
  }
  if (m->jnt_type[j] != mjJNT_HINGE)
    return FailedPreconditionError(where + " " + name + " must be a hinge");
  if (m->jnt_qposadr[j] != 7 + i) return Mismatch(where + " qposadr", m->jnt_qposadr[j], 7 + i);
  if (m->jnt_dofadr[j] != 6 + i) return Mismatch(where + " dofadr", m->jnt_dofadr[j], 6 + i);
  if (m->actuator_trntype[i] != mjTRN_JOINT || m->actuator_trnid[2 * i] != j) {
    return FailedPreconditionError("actuator " + std::to_string(i) + " must drive joint " + name);
  }
  return OkStatus();
}

}  // namespace

Status ValidateG1Layout(const mjModel* m) {
  if (m->nq != kNq) return Mismatch("nq", m->nq, kNq);
  if (m->nv != kNv) return Mismatch("nv", m->nv, kNv);
  if (m->nu != kNumJoints) return Mismatch("nu", m->nu, kNumJoints);
  if (m->njnt != kNumJoints + 1) return Mismatch("njnt", m->njnt, kNumJoints + 1);
  if (m->jnt_type[0] != mjJNT_FREE || m->jnt_bodyid[0] != 1) {
    return FailedPreconditionError("joint 0 must be the free joint of body 1 (the pelvis)");
  }
  for (int i = 0; i < kNumJoints; ++i) RGMT_RETURN_IF_ERROR(ValidateJoint(m, i));
  for (const char* body : kTrackedBodies) {
    if (mj_name2id(m, mjOBJ_BODY, body) < 0) {
      return FailedPreconditionError(std::string("tracked body '") + body + "' is missing");
    }
  }
  if (mj_name2id(m, mjOBJ_BODY, kTrackedBodies[0]) != 1) {
    return FailedPreconditionError("body 1 must be the pelvis");
  }
  for (const char* body : kFootBodies) {
    if (mj_name2id(m, mjOBJ_BODY, body) < 0) {
      return FailedPreconditionError(std::string("foot body '") + body + "' is missing");
    }
  }
  return OkStatus();
}

DataPtr MakeData(const mjModel* m) {
  RGMT_CHECK(m != nullptr) << "MakeData: null model";
  mjData* d = mj_makeData(m);
  RGMT_CHECK(d != nullptr) << "MakeData: mj_makeData failed (out of memory)";
  return DataPtr(d);
}

std::array<int, kNumTracked> TrackedBodyIds(const mjModel* m) {
  std::array<int, kNumTracked> ids{};
  for (int i = 0; i < kNumTracked; ++i) {
    ids[i] = mj_name2id(m, mjOBJ_BODY, kTrackedBodies[i]);
    RGMT_CHECK(ids[i] >= 0) << "TrackedBodyIds: no body " << kTrackedBodies[i];
  }
  return ids;
}

int AnchorBodyId(const mjModel* m) {
  const int id = mj_name2id(m, mjOBJ_BODY, kAnchorBody);
  RGMT_CHECK(id >= 0) << "AnchorBodyId: no body " << kAnchorBody;
  return id;
}

// Also resets the rest of `d` (mj_resetData: time 0, ctrl 0, warnings cleared).
void SetDefaultPose(const mjModel* m, mjData* d) {
  RGMT_CHECK(m->nq == kNq && m->nv == kNv) << "SetDefaultPose: nq " << m->nq << " nv " << m->nv;
  mj_resetData(m, d);
  d->qpos[0] = 0.0;
  d->qpos[1] = 0.0;
  d->qpos[2] = kDefaultBaseHeight;
  d->qpos[3] = 1.0;  // quat wxyz
  d->qpos[4] = 0.0;
  d->qpos[5] = 0.0;
  d->qpos[6] = 0.0;
  for (int i = 0; i < kNumJoints; ++i) d->qpos[7 + i] = kDefaultPose[i];
  mju_zero(d->qvel, m->nv);
  mj_forward(m, d);
}

}  // namespace rgmt::sim
