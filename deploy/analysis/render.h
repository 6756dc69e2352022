// `rgmt render`: a policy's rollout (or the reference alone) as a video, drawn by MuJoCo's
// own renderer (mjr_*) in an offscreen OSMesa context (software GL: no display, no GPU) and
// encoded by ffmpeg. The robot is drawn solid, the reference as a translucent green ghost at
// its own world pose over it; a camera tracks the pelvis; the clip name, the time and the
// frame's MPJPE are written on every frame. One frame per policy step (50 Hz by default;
// RenderOptions::frame_stride thins them).
#ifndef RGMT_DEPLOY_ANALYSIS_RENDER_H_
#define RGMT_DEPLOY_ANALYSIS_RENDER_H_

#include <memory>
#include <string>

#include "common/motion/motion_view.h"
#include "common/nn/policy.h"
#include "common/util/status.h"
#include "proto/config.pb.h"
#include "proto/motion.pb.h"

namespace rgmt::deploy {

struct RenderOptions {
  int width = 640;
  int height = 480;
  bool replay = false;     // the reference alone (no policy, no physics)
  bool randomize = false;  // domain randomisation during the rollout
  uint64_t seed = 1;
  double max_seconds = 0;  // stop after this much clip time (0 = the clip's end or a fall)
  int crf = 23;            // x264 quality (lower = better, larger)
  int frame_stride = 1;    // one video frame every this many policy steps
  bool shadows = true;     // shadows and floor reflections (software GL: most of the time)
};

struct RenderReport {
  int frames = 0;       // video frames written
  double fps = 0;       // their rate: the policy rate / frame_stride
  bool fell = false;    // the rollout ended on the failure rule before the clip's end
  double mpjpe_mm = 0;  // mean over the rendered frames (root-relative, as rgmt eval)
  std::string clip_name;
};

// Renders clip `clip` of `library` to `out` (an .mp4, .webm, .gif or any container ffmpeg
// writes; written to a temp file beside it and renamed, so a failure leaves nothing). The
// policy (null with options.replay) runs from the clip's first frame with the config's env.
// kInvalidArgument for bad options, kUnavailable when no GL context or no ffmpeg.
StatusOr<RenderReport> RenderClip(const config::RunConfig& cfg, const nn::Policy* policy,
                                  std::shared_ptr<const motion::MotionLibrary> library,
                                  const motion::ClipRef& clip, const RenderOptions& options,
                                  const std::string& out);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ANALYSIS_RENDER_H_
