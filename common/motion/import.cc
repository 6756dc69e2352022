#include "common/motion/import.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/motion/library.h"
#include "common/motion/quat.h"

namespace rgmt::motion {
namespace {

constexpr int kNq = sim::kNq;
constexpr int kNumJoints = sim::kNumJoints;
constexpr int kB = sim::kNumTracked;

std::string Fixed3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

// out[i] for frame-major arrays of width d: central differences inside, one-sided at ends.
// diff(a, b, h, out) writes the rate from frame a to frame b over h seconds.
template <typename Diff>
void FiniteDifference(int n, double fps, Diff diff) {
  const double dt = 1.0 / fps;
  for (int i = 0; i < n; ++i) {
    if (n == 1) {
      diff(i, i, i, 1.0);
    } else if (i == 0) {
      diff(i, 0, 1, dt);
    } else if (i == n - 1) {
      diff(i, n - 2, n - 1, dt);
    } else {
      diff(i, i - 1, i + 1, 2 * dt);
    }
  }
}

void AppendFloats(const double* v, int count, google::protobuf::RepeatedField<float>* out) {
  for (int k = 0; k < count; ++k) out->Add(static_cast<float>(v[k]));
}

}  // namespace

ImportOptions ImportOptions::FromConfig(const config::MotionConfig& config, double source_fps,
                                        const std::string& source) {
  ImportOptions o;
  o.source_fps = source_fps;
  o.fps = config.fps();
  o.max_clip_s = config.max_clip_s();
  o.joint_range_tolerance_rad = config.joint_range_tolerance_rad();
  o.quaternion_norm_tolerance = config.quaternion_norm_tolerance();
  o.source = source;
  return o;
}

Status ImportOptions::Validate() const {
  auto positive = [](const char* name, double v) -> Status {
    if (!(v > 0) || !std::isfinite(v)) {
      return InvalidArgumentError(std::string(name) + " (" + Num(v) + ") must be > 0");
    }
    return OkStatus();
  };
  RGMT_RETURN_IF_ERROR(positive("fps", source_fps));
  RGMT_RETURN_IF_ERROR(positive("target fps", fps));
  RGMT_RETURN_IF_ERROR(positive("max_clip_s", max_clip_s));
  RGMT_RETURN_IF_ERROR(positive("quaternion_norm_tolerance", quaternion_norm_tolerance));
  if (!(joint_range_tolerance_rad >= 0)) {
    return InvalidArgumentError("joint_range_tolerance_rad (" + Num(joint_range_tolerance_rad) +
                                ") must be >= 0");
  }
  if (source.empty()) return InvalidArgumentError("source tag must not be empty");
  return OkStatus();
}

int ResampledFrameCount(int n, double fps_in, double fps_out) {
  RGMT_CHECK(n >= 1 && fps_in > 0 && fps_out > 0)
      << "n " << n << " fps " << fps_in << " -> " << fps_out;
  if (fps_in == fps_out) return n;
  const double duration_s = (n - 1) / fps_in;
  return static_cast<int>(std::floor(duration_s * fps_out + 1e-9)) + 1;
}

std::vector<double> CsvToQpos(const CsvMotion& csv) {
  std::vector<double> qpos(static_cast<size_t>(csv.num_frames) * kNq);
  for (int i = 0; i < csv.num_frames; ++i) {
    const double* f = csv.frame(i);
    double* q = &qpos[static_cast<size_t>(i) * kNq];
    q[0] = f[0];
    q[1] = f[1];
    q[2] = f[2];
    const double xyzw_to_wxyz[4] = {f[kCsvQuatColumn + 3], f[kCsvQuatColumn], f[kCsvQuatColumn + 1],
                                    f[kCsvQuatColumn + 2]};
    QuatNormalize(xyzw_to_wxyz, q + 3);
    std::copy(f + kCsvJointColumn, f + kCsvColumns, q + 7);
  }
  return qpos;
}

std::vector<double> ResampleQpos(const std::vector<double>& qpos, double fps_in, double fps_out) {
  RGMT_CHECK(!qpos.empty() && qpos.size() % kNq == 0) << "qpos size " << qpos.size();
  const int n = static_cast<int>(qpos.size() / kNq);
  if (fps_in == fps_out) return qpos;
  const int m = ResampledFrameCount(n, fps_in, fps_out);
  std::vector<double> out(static_cast<size_t>(m) * kNq);
  for (int k = 0; k < m; ++k) {
    // input position of output sample k, snapped to a frame when within rounding error
    const double s = k * fps_in / fps_out;
    int i = static_cast<int>(std::floor(s + 1e-9));
    double a = s - i;
    if (a < 1e-9) a = 0;
    if (i >= n - 1) {
      i = n - 1;
      a = 0;
    }
    const double* p = &qpos[static_cast<size_t>(i) * kNq];
    double* q = &out[static_cast<size_t>(k) * kNq];
    if (a == 0) {
      std::copy(p, p + kNq, q);
      continue;
    }
    const double* r = p + kNq;
    for (int c = 0; c < kNq; ++c) q[c] = (1 - a) * p[c] + a * r[c];
    QuatSlerp(p + 3, r + 3, a, q + 3);
  }
  return out;
}

std::vector<Clip> CutClips(int num_frames, double fps, double max_clip_s) {
  const int max_frames = std::max(1, static_cast<int>(std::floor(max_clip_s * fps + 1e-9)));
  std::vector<Clip> clips;
  for (int start = 0; start < num_frames; start += max_frames) {
    Clip& c = clips.emplace_back();
    c.set_start_frame(start);
    c.set_num_frames(std::min(max_frames, num_frames - start));
  }
  return clips;
}

void FillRootVelocities(const std::vector<double>& qpos, double fps, Motion* motion) {
  const int n = static_cast<int>(qpos.size() / kNq);
  auto* lin = motion->mutable_root_lin_vel();
  auto* ang = motion->mutable_root_ang_vel();
  auto* jvel = motion->mutable_joint_vel();
  lin->Reserve(3 * n);
  ang->Reserve(3 * n);
  jvel->Reserve(kNumJoints * n);
  FiniteDifference(n, fps, [&](int i, int a, int b, double h) {
    const double* qa = &qpos[static_cast<size_t>(a) * kNq];
    const double* qb = &qpos[static_cast<size_t>(b) * kNq];
    double v[kNq];
    for (int c = 0; c < kNq; ++c) v[c] = a == b ? 0.0 : (qb[c] - qa[c]) / h;
    double w[3] = {0, 0, 0};
    if (a != b) QuatWorldAngularVelocity(qa + 3, qb + 3, h, w);
    AppendFloats(v, 3, lin);
    AppendFloats(w, 3, ang);
    AppendFloats(v + 7, kNumJoints, jvel);
  });
}

Importer::Importer(const mjModel* model) : m_(model), d_(sim::MakeData(model)) {
  const Status layout = sim::ValidateG1Layout(model);
  RGMT_CHECK(layout.ok()) << layout.message();
  body_ids_ = sim::TrackedBodyIds(model);
  for (int j = 0; j < kNumJoints; ++j) {
    const int id = mj_name2id(model, mjOBJ_JOINT, sim::kJointNames[j]);
    RGMT_CHECK(id >= 0) << sim::kJointNames[j];
    joint_limited_[j] = model->jnt_limited[id] != 0;
    joint_range_[2 * j] = model->jnt_range[2 * id];
    joint_range_[2 * j + 1] = model->jnt_range[2 * id + 1];
  }
}

StatusOr<std::unique_ptr<Importer>> Importer::Create() {
  RGMT_ASSIGN_OR_RETURN(sim::ModelPtr model, sim::LoadG1Model());
  auto importer = std::make_unique<Importer>(model.get());
  importer->owned_model_ = std::move(model);
  return importer;
}

Status Importer::ValidateCsv(const CsvMotion& csv, const ImportOptions& options,
                             const std::string& filename) const {
  const double tol = options.joint_range_tolerance_rad;
  for (int i = 0; i < csv.num_frames; ++i) {
    const double* f = csv.frame(i);
    const std::string where = filename + ":" + std::to_string(i + 1) + ": ";
    const double* q = f + kCsvQuatColumn;
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (norm < 1e-12) {
      return InvalidArgumentError(where + "columns 4-7 (root quaternion x y z w) are all zero");
    }
    if (std::abs(norm - 1.0) > options.quaternion_norm_tolerance) {
      return InvalidArgumentError(where + "columns 4-7 (root quaternion x y z w) have norm " +
                                  Fixed3(norm) + ", must be within " +
                                  Num(options.quaternion_norm_tolerance) + " of 1");
    }
    for (int j = 0; j < kNumJoints; ++j) {
      if (!joint_limited_[j]) continue;
      const double v = f[kCsvJointColumn + j];
      const double lo = joint_range_[2 * j];
      const double hi = joint_range_[2 * j + 1];
      if (v < lo - tol || v > hi + tol) {
        return InvalidArgumentError(where + "column " + std::to_string(kCsvJointColumn + j + 1) +
                                    " (" + sim::kJointNames[j] + ") is " + Fixed3(v) +
                                    " rad, outside the range [" + Fixed3(lo) + ", " + Fixed3(hi) +
                                    "] by more than " + Num(tol) + " rad");
      }
    }
  }
  return OkStatus();
}

StatusOr<Motion> Importer::ImportCsvFile(const std::string& path, const ImportOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s.WithPrefix(path);
  RGMT_ASSIGN_OR_RETURN(const CsvMotion csv, ReadMotionCsv(path));
  return ImportCsv(csv, std::filesystem::path(path).stem().string(), path, options);
}

StatusOr<Motion> Importer::ImportCsv(const CsvMotion& csv, const std::string& name,
                                     const std::string& filename, const ImportOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s.WithPrefix(filename);
  if (csv.num_frames == 0) return InvalidArgumentError(filename + ": file is empty (no frames)");
  RGMT_RETURN_IF_ERROR(ValidateCsv(csv, options, filename));
  const std::vector<double> qpos = ResampleQpos(CsvToQpos(csv), options.source_fps, options.fps);
  Motion motion = FromQpos(qpos, name, options);
  motion.set_origin(filename);
  motion.set_source_fps(options.source_fps);
  motion.set_source_frames(csv.num_frames);
  return motion;
}

Motion Importer::FromQpos(const std::vector<double>& qpos, const std::string& name,
                          const ImportOptions& options) {
  RGMT_CHECK(!qpos.empty() && qpos.size() % kNq == 0) << "qpos size " << qpos.size();
  const int n = static_cast<int>(qpos.size() / kNq);
  Motion motion;
  motion.set_name(name);
  motion.set_source(options.source);
  motion.set_fps(options.fps);
  motion.set_num_frames(n);
  motion.set_source_fps(options.fps);
  motion.set_source_frames(n);
  auto* root_pos = motion.mutable_root_pos();
  auto* root_quat = motion.mutable_root_quat();
  auto* joint_pos = motion.mutable_joint_pos();
  root_pos->Reserve(3 * n);
  root_quat->Reserve(4 * n);
  joint_pos->Reserve(kNumJoints * n);
  for (int i = 0; i < n; ++i) {
    const double* q = &qpos[static_cast<size_t>(i) * kNq];
    AppendFloats(q, 3, root_pos);
    AppendFloats(q + 3, 4, root_quat);
    AppendFloats(q + 7, kNumJoints, joint_pos);
  }
  FillRootVelocities(qpos, options.fps, &motion);
  FillBodyKinematics(qpos, options.fps, &motion);
  for (const Clip& c : CutClips(n, options.fps, options.max_clip_s)) *motion.add_clips() = c;
  return motion;
}

void Importer::FillBodyKinematics(const std::vector<double>& qpos, double fps, Motion* motion) {
  const int n = static_cast<int>(qpos.size() / kNq);
  // world poses of the tracked bodies, double, frame-major
  std::vector<double> pos(static_cast<size_t>(n) * kB * 3);
  std::vector<double> quat(static_cast<size_t>(n) * kB * 4);
  for (int i = 0; i < n; ++i) {
    mju_copy(d_->qpos, &qpos[static_cast<size_t>(i) * kNq], kNq);
    mj_kinematics(m_, d_.get());
    for (int b = 0; b < kB; ++b) {
      mju_copy3(&pos[(static_cast<size_t>(i) * kB + b) * 3], d_->xpos + 3 * body_ids_[b]);
      mju_copy4(&quat[(static_cast<size_t>(i) * kB + b) * 4], d_->xquat + 4 * body_ids_[b]);
    }
  }
  auto* body_pos = motion->mutable_body_pos();
  auto* body_quat = motion->mutable_body_quat();
  auto* body_lin = motion->mutable_body_lin_vel();
  auto* body_ang = motion->mutable_body_ang_vel();
  body_pos->Reserve(kB * 3 * n);
  body_quat->Reserve(kB * 4 * n);
  body_lin->Reserve(kB * 3 * n);
  body_ang->Reserve(kB * 3 * n);
  AppendFloats(pos.data(), static_cast<int>(pos.size()), body_pos);
  AppendFloats(quat.data(), static_cast<int>(quat.size()), body_quat);
  FiniteDifference(n, fps, [&](int i, int a, int b, double h) {
    for (int k = 0; k < kB; ++k) {
      double v[3] = {0, 0, 0};
      double w[3] = {0, 0, 0};
      if (a != b) {
        const double* pa = &pos[(static_cast<size_t>(a) * kB + k) * 3];
        const double* pb = &pos[(static_cast<size_t>(b) * kB + k) * 3];
        for (int c = 0; c < 3; ++c) v[c] = (pb[c] - pa[c]) / h;
        QuatWorldAngularVelocity(&quat[(static_cast<size_t>(a) * kB + k) * 4],
                                 &quat[(static_cast<size_t>(b) * kB + k) * 4], h, w);
      }
      AppendFloats(v, 3, body_lin);
      AppendFloats(w, 3, body_ang);
    }
  });
}

StatusOr<MotionLibrary> ReadLibraryOrCsv(const std::string& path,
                                         const ImportOptions& csv_options) {
  if (!path.ends_with(".csv")) return ReadLibrary(path);
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<Importer> importer, Importer::Create());
  RGMT_ASSIGN_OR_RETURN(Motion m, importer->ImportCsvFile(path, csv_options));
  MotionLibrary one;
  *one.add_motions() = std::move(m);
  return one;
}

}  // namespace rgmt::motion
