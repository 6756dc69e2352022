// Motion import: G1 CSV frames -> a library Motion at the policy rate (docs/motions.md).
//   validate (quaternion norm, joint ranges) -> reorder to MuJoCo qpos (quat wxyz, unit)
//   -> resample by time (lerp positions and joints, slerp the root quaternion)
//   -> finite-difference velocities -> mj_kinematics of the tracked bodies per frame
//   -> body velocities by finite differences -> clips of <= max_clip_s.
#ifndef RGMT_COMMON_MOTION_IMPORT_H_
#define RGMT_COMMON_MOTION_IMPORT_H_

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "common/motion/csv_reader.h"
#include "common/sim/model.h"
#include "common/util/status.h"
#include "proto/config.pb.h"
#include "proto/motion.pb.h"

namespace rgmt::motion {

struct ImportOptions {
  double source_fps = 50.0;                // frame rate of the input (Hz), > 0
  double fps = 50.0;                       // frame rate of the imported motion (Hz), > 0
  double max_clip_s = 10.0;                // clip length limit (s), > 0
  double joint_range_tolerance_rad = 0.5;  // refuse a joint further outside its range (rad)
  double quaternion_norm_tolerance = 0.1;  // refuse a root quat with | |q| - 1 | above this
  std::string source = "unknown";          // source tag stored with the motion, nonempty

  // The MotionConfig's fps, clip and tolerance figures with `source_fps` and `source`.
  static ImportOptions FromConfig(const config::MotionConfig& config, double source_fps,
                                  const std::string& source);
  // kInvalidArgument naming the field and the rule: "fps (0) must be > 0".
  Status Validate() const;
};

// Frames the resampler produces from n input frames: the samples t = k / fps_out that lie
// in [0, (n - 1) / fps_in] (1 for n == 1). Both rates > 0, n >= 1.
int ResampledFrameCount(int n, double fps_in, double fps_out);

// MuJoCo qpos frames (36 per frame: pos, quat wxyz normalised, joints) of CSV frames.
std::vector<double> CsvToQpos(const CsvMotion& csv);

// Resamples qpos frames (36 per frame) from fps_in to fps_out: output frame k is the input at
// time k / fps_out, linear between neighbours for positions and joints, slerp (shorter arc)
// for the quaternion. Equal rates return the input unchanged.
std::vector<double> ResampleQpos(const std::vector<double>& qpos, double fps_in, double fps_out);

// Clips of at most floor(max_clip_s * fps) frames (at least 1) covering [0, num_frames) in
// order; the last takes the remainder: 1250 frames at 50 Hz, 10 s -> 500, 500, 250.
std::vector<Clip> CutClips(int num_frames, double fps, double max_clip_s);

// Fills root_lin_vel, root_ang_vel (world) and joint_vel of `motion` from qpos frames at
// `fps`: central differences inside, one-sided at the ends, zero for a single frame.
void FillRootVelocities(const std::vector<double>& qpos, double fps, Motion* motion);

// Imports motions with one G1 model and one mjData: not thread-safe, one per thread.
class Importer {
 public:
  // Uses `model` (not owned; must pass sim::ValidateG1Layout and outlive the importer).
  explicit Importer(const mjModel* model);
  // An importer over the shipped G1 model (sim::LoadG1Model errors pass through).
  static StatusOr<std::unique_ptr<Importer>> Create();
  Importer(const Importer&) = delete;
  Importer& operator=(const Importer&) = delete;

  // Checks parsed CSV frames against the model: the root quaternion norm (zero, or further
  // than the tolerance from 1) and every joint against its range widened by the tolerance.
  // kInvalidArgument naming `filename`, the line and the column(s):
  //   "walk.csv:12: column 11 (left_knee_joint) is 3.900 rad, outside the range
  //    [-0.087, 2.880] by more than 0.5 rad".
  Status ValidateCsv(const CsvMotion& csv, const ImportOptions& options,
                     const std::string& filename) const;

  // Reads, validates and imports the CSV at `path`; the motion is named after the file stem
  // and `origin` records `path`. Errors name the file (kNotFound, kInvalidArgument).
  StatusOr<Motion> ImportCsvFile(const std::string& path, const ImportOptions& options);

  // Validates and imports already parsed frames (messages name `filename`).
  StatusOr<Motion> ImportCsv(const CsvMotion& csv, const std::string& name,
                             const std::string& filename, const ImportOptions& options);

  // Builds a motion from qpos frames already at options.fps (no resampling, no checks):
  // velocities, kinematics and clips.
  Motion FromQpos(const std::vector<double>& qpos, const std::string& name,
                  const ImportOptions& options);

  const mjModel* model() const { return m_; }

 private:
  // Runs mj_kinematics per frame and fills body_pos/quat and their velocities.
  void FillBodyKinematics(const std::vector<double>& qpos, double fps, Motion* motion);

  sim::ModelPtr owned_model_;
  const mjModel* m_;
  sim::DataPtr d_;
  std::array<int, sim::kNumTracked> body_ids_{};
  std::array<double, 2 * sim::kNumJoints> joint_range_{};  // lo, hi per joint (rad)
  std::array<bool, sim::kNumJoints> joint_limited_{};
};

// A motion library file, or (a path ending in ".csv") a G1 CSV imported with `csv_options` as
// a library of that one motion. Errors name the file.
StatusOr<MotionLibrary> ReadLibraryOrCsv(const std::string& path, const ImportOptions& csv_options);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_IMPORT_H_
