#include "deploy/analysis/render.h"

#include <GL/osmesa.h>
#include <mujoco/mujoco.h>

#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "common/env/env.h"
#include "common/eval/evaluate.h"
#include "common/metrics/metrics.h"
#include "common/sim/model.h"

namespace rgmt::deploy {
namespace {

// SIGPIPE ignored while it lives: an ffmpeg that dies makes writes fail instead of killing
// the process.
class IgnoreSigpipe {
 public:
  IgnoreSigpipe() { old_ = std::signal(SIGPIPE, SIG_IGN); }
  ~IgnoreSigpipe() { std::signal(SIGPIPE, old_); }

 private:
  void (*old_)(int);
};

// An OSMesa (software) GL context current on this thread for its lifetime; MuJoCo's loader
// finds it through OSMesaGetProcAddress.
class OffscreenGl {
 public:
  static StatusOr<std::unique_ptr<OffscreenGl>> Create(int width, int height) {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           24,
                           OSMESA_STENCIL_BITS,
                           8,
                           OSMESA_PROFILE,
                           OSMESA_COMPAT_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           2,
                           0};
    OSMesaContext ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (ctx == nullptr) return UnavailableError("render: OSMesa could not create a GL context");
    auto gl = std::unique_ptr<OffscreenGl>(new OffscreenGl(ctx, width, height));
    if (!OSMesaMakeCurrent(ctx, gl->buffer_.data(), GL_UNSIGNED_BYTE, width, height)) {
      return UnavailableError("render: OSMesa could not make its GL context current");
    }
    return gl;
  }
  ~OffscreenGl() { OSMesaDestroyContext(ctx_); }

 private:
  OffscreenGl(OSMesaContext ctx, int width, int height)
      : ctx_(ctx), buffer_(static_cast<size_t>(width) * height * 4) {}
  OSMesaContext ctx_;
  std::vector<unsigned char> buffer_;
};

// MuJoCo's scene and render context, with the ghost pass.
class Renderer {
 public:
  Renderer(const mjModel* m, int width, int height, bool shadows)
      : m_(m), rect_{0, 0, width, height} {
    mjv_defaultScene(&scene_);
    mjv_defaultCamera(&camera_);
    mjv_defaultOption(&option_);
    mjr_defaultContext(&context_);
    mjv_makeScene(m, &scene_, 2 * m->ngeom + 100);
    mjr_makeContext(m, &context_, mjFONTSCALE_150);
    mjr_setBuffer(mjFB_OFFSCREEN, &context_);
    scene_.flags[mjRND_SHADOW] = shadows;
    scene_.flags[mjRND_REFLECTION] = shadows;
    camera_.type = mjCAMERA_TRACKING;
    camera_.trackbodyid = mj_name2id(m, mjOBJ_BODY, "pelvis");
    camera_.distance = 3.2;
    camera_.elevation = -12;
    camera_.azimuth = 125;
    rgb_.resize(static_cast<size_t>(width) * height * 3);
  }
  ~Renderer() {
    mjr_freeContext(&context_);
    mjv_freeScene(&scene_);
  }
  bool ok() const { return context_.offWidth >= rect_.width && context_.offHeight >= rect_.height; }

  // The robot (`robot`, solid) and the reference (`ghost`, translucent; solid when robot is
  // null: the replay) with the text;
  // returns the frame, rgb24, bottom row first (as glReadPixels).
  const std::vector<unsigned char>& Draw(const mjData* robot, const mjData* ghost,
                                         const std::string& top_left, const std::string& top_right,
                                         const std::string& bottom) {
    const mjData* main = robot != nullptr ? robot : ghost;
    mjv_updateScene(m_, const_cast<mjData*>(main), &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
    if (robot != nullptr && ghost != nullptr) {
      const int first = scene_.ngeom;
      mjv_addGeoms(m_, const_cast<mjData*>(ghost), &option_, nullptr, mjCAT_DYNAMIC, &scene_);
      for (int g = first; g < scene_.ngeom; ++g) {
        scene_.geoms[g].rgba[0] = 0.2f;
        scene_.geoms[g].rgba[1] = 0.9f;
        scene_.geoms[g].rgba[2] = 0.3f;
        scene_.geoms[g].rgba[3] = 0.35f;
        scene_.geoms[g].segid = -1;  // no shadow-casting from the ghost
      }
    }
    mjr_render(rect_, &scene_, &context_);
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, rect_, top_left.c_str(), nullptr, &context_);
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPRIGHT, rect_, top_right.c_str(), nullptr, &context_);
    mjr_overlay(mjFONT_NORMAL, mjGRID_BOTTOMLEFT, rect_, bottom.c_str(), nullptr, &context_);
    mjr_readPixels(rgb_.data(), nullptr, rect_, &context_);
    return rgb_;
  }

 private:
  const mjModel* m_;
  mjrRect rect_;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_;
  std::vector<unsigned char> rgb_;
};

// `s` as one single-quoted shell word.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// ffmpeg reading raw rgb24 frames on stdin, writing `path` (the container from its name).
class Encoder {
 public:
  static StatusOr<std::unique_ptr<Encoder>> Open(const std::string& path, const std::string& format,
                                                 int width, int height, double fps, int crf) {
    const bool gif = format == "gif";
    std::string codec = gif ? "-vf 'vflip,split[a][b];[a]palettegen[p];[b][p]paletteuse'"
                            : "-vf vflip -pix_fmt yuv420p -c:v libx264 -preset veryfast -crf " +
                                  std::to_string(crf) + " -movflags +faststart";
    if (format == "webm")
      codec = "-vf vflip -pix_fmt yuv420p -c:v libvpx-vp9 -b:v 0 -crf 35 -deadline realtime";
    char rate[32];
    std::snprintf(rate, sizeof(rate), "%.6g", fps);
    const std::string cmd = "ffmpeg -nostdin -y -loglevel error -f rawvideo -pix_fmt rgb24 -s " +
                            std::to_string(width) + "x" + std::to_string(height) + " -r " + rate +
                            " -i - " + codec + " -f " + format + " " + ShellQuote(path) + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "w");
    if (pipe == nullptr) return UnavailableError("render: cannot start ffmpeg");
    return std::unique_ptr<Encoder>(new Encoder(pipe));
  }
  ~Encoder() {
    if (pipe_ != nullptr) pclose(pipe_);
  }
  bool Write(const std::vector<unsigned char>& rgb) {
    return fwrite(rgb.data(), 1, rgb.size(), pipe_) == rgb.size();
  }
  // ffmpeg's exit status.
  int Close() {
    const int status = pclose(pipe_);
    pipe_ = nullptr;
    return status;
  }

 private:
  explicit Encoder(FILE* pipe) : pipe_(pipe) {}
  FILE* pipe_;
};

std::string Extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  return ext.empty() ? "" : ext.substr(1);
}

std::string Fmt(const char* fmt, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}

// What RenderClip refuses before it starts anything (the size, the container, the policy);
// else the container format, `out`'s extension.
StatusOr<std::string> CheckRequest(const nn::Policy* policy, const motion::ClipRef& clip,
                                   const RenderOptions& o, const std::string& out) {
  if (o.width < 64 || o.height < 64 || o.width > 4096 || o.height > 4096 || o.width % 2 ||
      o.height % 2) {
    return InvalidArgumentError("render: --width / --height (" + std::to_string(o.width) + " x " +
                                std::to_string(o.height) + ") must be even and in [64, 4096]");
  }
  const std::string format = Extension(out);
  if (format != "mp4" && format != "webm" && format != "gif" && format != "mkv") {
    return InvalidArgumentError("render: " + out +
                                ": the output must end in .mp4, .webm, .mkv or .gif");
  }
  if (!o.replay && policy == nullptr)
    return InvalidArgumentError("render: a policy is needed unless --replay");
  if (o.frame_stride < 1)
    return InvalidArgumentError("render: frame_stride (" + std::to_string(o.frame_stride) +
                                ") must be >= 1");
  if (clip.num_frames < 2) return InvalidArgumentError("render: the clip has fewer than 2 frames");
  return format;
}

// The root-relative MPJPE of the robot against the reference at `frame` (mm), added to
// `tracker`.
double TrackFrame(const env::BatchedEnv& env, int frame, metrics::RolloutTracker* tracker) {
  env::BodyState robot, ref;
  env.RobotBodies(0, &robot);
  env.ReferenceBodies(0, frame, &ref);
  std::vector<double> robot_pos(3 * sim::kNumTracked), ref_pos(3 * sim::kNumTracked);
  for (int b = 0; b < sim::kNumTracked; ++b) {
    for (int j = 0; j < 3; ++j) {
      robot_pos[3 * b + j] = robot.pos[b][j];
      ref_pos[3 * b + j] = ref.pos[b][j];
    }
  }
  tracker->AddFrame(robot_pos, ref_pos);
  return tracker->last_frame_mpjpe_mm();
}

}  // namespace

StatusOr<RenderReport> RenderClip(const config::RunConfig& cfg, const nn::Policy* policy,
                                  std::shared_ptr<const motion::MotionLibrary> library,
                                  const motion::ClipRef& clip, const RenderOptions& o,
                                  const std::string& out) {
  RGMT_ASSIGN_OR_RETURN(const std::string format, CheckRequest(policy, clip, o, out));
  const motion::Motion& motion = library->motions(clip.motion);
  const motion::MotionView view(motion);
  RenderReport report;
  report.clip_name = motion.name();
  if (motion.clips_size() > 1) report.clip_name.append("#").append(std::to_string(clip.clip));

  // The simulated robot: one environment on the clip, from its first frame.
  env::EnvOptions eo;
  eo.env = eval::EvalEnv(cfg);
  eo.env.mutable_randomization()->set_enabled(o.randomize);
  eo.num_envs = 1;
  eo.seed = o.seed;
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<env::BatchedEnv> env,
                        env::BatchedEnv::Create(eo, library, {clip}, {}));
  env->ResetEnvTo(0, 0, 0);
  const mjModel* m = env->model(0);
  const double dt = cfg.env().control().physics_dt_s() * cfg.env().control().decimation();
  report.fps = 1.0 / (dt * o.frame_stride);
  sim::DataPtr ghost = sim::MakeData(m);

  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<OffscreenGl> gl, OffscreenGl::Create(o.width, o.height));
  Renderer renderer(m, o.width, o.height, o.shadows);
  if (!renderer.ok()) {
    return InvalidArgumentError("render: the model's offscreen buffer is smaller than " +
                                std::to_string(o.width) + " x " + std::to_string(o.height) +
                                " (visual/global offwidth, offheight)");
  }
  const IgnoreSigpipe sigpipe;
  const std::string tmp = out + ".tmp." + Extension(out);
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<Encoder> enc,
                        Encoder::Open(tmp, format == "mkv" ? "matroska" : format, o.width, o.height,
                                      report.fps, o.crf));
  auto fail = [&](Status s) -> Status {
    enc.reset();
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return s;
  };

  std::unique_ptr<nn::Policy> pi;
  if (policy != nullptr) {
    pi = std::make_unique<nn::Policy>(policy->config(), policy->io(), 0);
    pi->params() = policy->params();
    pi->ReserveInference(1);
  }
  metrics::RolloutTracker tracker(sim::kNumTracked);
  Eigen::MatrixXf mean(env::kActionDim, 1);
  const int last = clip.num_frames - 1;
  const int max_frames =
      o.max_seconds > 0 ? static_cast<int>(std::floor(o.max_seconds / dt)) + 1 : clip.num_frames;
  const std::string mode =
      o.replay ? "reference (replay)" : "robot (solid), reference (green ghost)";
  double mpjpe_sum = 0;
  int steps = 0;  // policy steps (frames of the clip) gone through
  for (int k = 0;; ++k) {
    const int frame = o.replay ? k : env->frame(0);
    view.Qpos(clip.start_frame + frame, ghost->qpos);
    mj_kinematics(m, ghost.get());
    std::string err = "MPJPE -";
    if (!o.replay) {
      const double e = TrackFrame(*env, frame, &tracker);
      mpjpe_sum += e;
      err = "MPJPE " + Fmt("%.0f mm", e);
    }
    if (k % o.frame_stride == 0) {
      const auto& rgb =
          renderer.Draw(o.replay ? nullptr : env->data(0), ghost.get(), report.clip_name,
                        "t = " + Fmt("%.2f s", frame * dt) + "\n" + err, "rgmt render: " + mode);
      if (!enc->Write(rgb))
        return fail(
            UnavailableError("render: ffmpeg stopped taking frames (see its message above)"));
      ++report.frames;
    }
    ++steps;
    if (steps >= max_frames || (o.replay && k >= last)) break;
    if (o.replay) continue;
    pi->ForwardInference(env->actor_obs(), mean);
    env->Step(mean);
    const env::StepResult& r = env->result();
    if (r.failure[0] || r.diverged[0]) {
      report.fell = true;
      break;
    }
    if (r.timeout[0]) break;
  }
  report.mpjpe_mm = o.replay ? 0 : mpjpe_sum / std::max(1, steps);
  const int status = enc->Close();
  if (status != 0)
    return fail(UnavailableError("render: ffmpeg failed (status " + std::to_string(status) + ")"));
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec)
    return fail(InternalError("render: cannot rename " + tmp + " to " + out + ": " + ec.message()));
  return report;
}

}  // namespace rgmt::deploy
