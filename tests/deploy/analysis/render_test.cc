// rgmt render (deploy/analysis/render.h) checked with ffprobe / ffmpeg: the file decodes, holds one
// frame per policy step for the rendered time, frames are not blank and change over time.
#include "deploy/analysis/render.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/motion/library.h"
#include "common/nn/policy.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

struct Decoded {
  int frames = 0;
  double duration_s = 0;
  std::vector<std::vector<unsigned char>> rgb;  // every frame, rgb24
};

Decoded Decode(const std::string& path, int w, int h) {
  Decoded d;
  auto [rc, probe] = testing::RunCommand(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=nb_read_frames,width,height:format=duration -of default=nw=1 " +
      Quote(path));
  EXPECT_EQ(rc, 0) << probe;
  EXPECT_NE(probe.find("width=" + std::to_string(w)), std::string::npos) << probe;
  EXPECT_NE(probe.find("height=" + std::to_string(h)), std::string::npos) << probe;
  const size_t f = probe.find("nb_read_frames="), t = probe.find("duration=");
  if (f != std::string::npos) d.frames = std::stoi(probe.substr(f + 15));
  if (t != std::string::npos) d.duration_s = std::stod(probe.substr(t + 9));
  const std::string raw = path + ".rgb";
  auto [rc2, out2] = testing::RunCommand("ffmpeg -nostdin -v error -y -i " + Quote(path) +
                                         " -f rawvideo -pix_fmt rgb24 " + Quote(raw));
  EXPECT_EQ(rc2, 0) << out2;
  FILE* in = std::fopen(raw.c_str(), "rb");
  const size_t size = static_cast<size_t>(w) * h * 3;
  std::vector<unsigned char> frame(size);
  while (in != nullptr && std::fread(frame.data(), 1, size, in) == size) d.rgb.push_back(frame);
  if (in != nullptr) std::fclose(in);
  return d;
}

double StdDev(const std::vector<unsigned char>& f) {
  double s = 0, s2 = 0;
  for (unsigned char c : f) {
    s += c;
    s2 += static_cast<double>(c) * c;
  }
  const double n = static_cast<double>(f.size()), m = s / n;
  return std::sqrt(std::max(0.0, s2 / n - m * m));
}

double MeanAbsDiff(const std::vector<unsigned char>& a, const std::vector<unsigned char>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i)
    s += std::abs(static_cast<int>(a[i]) - static_cast<int>(b[i]));
  return s / static_cast<double>(a.size());
}

struct Fixture {
  config::RunConfig cfg;
  std::shared_ptr<const motion::MotionLibrary> library;
  std::vector<motion::ClipRef> clips;
  Fixture() {
    StatusOr<config::RunConfig> c =
        config::LoadRunConfig(std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto");
    RGMT_CHECK(c.ok()) << c.status().ToString();
    cfg = *c;
    StatusOr<motion::MotionLibrary> lib = motion::LoadConfiguredLibrary(cfg.motions());
    RGMT_CHECK(lib.ok()) << lib.status().ToString();
    library = std::make_shared<const motion::MotionLibrary>(std::move(lib).value());
    clips = motion::AllClips(*library);
  }
  // The clip of the named motion.
  motion::ClipRef Clip(const std::string& name) const {
    for (const motion::ClipRef& c : clips) {
      if (library->motions(c.motion).name() == name) return c;
    }
    RGMT_CHECK(false) << "no motion " << name;
    return {};
  }
};

TEST(Render, ReplayOfTheReferenceIsOneFramePerStepAndMoves) {
  Fixture fx;
  testing::TempDir dir;
  const std::string out = dir.File("it's a squat.mp4");  // a name the shell must not split
  RenderOptions o;
  o.width = 160;
  o.height = 120;
  o.replay = true;
  o.max_seconds = 1.0;
  StatusOr<RenderReport> r = RenderClip(fx.cfg, nullptr, fx.library, fx.Clip("squat"), o, out);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 51);  // t = 0 .. 1 s at 50 Hz
  EXPECT_DOUBLE_EQ(r->fps, 50);
  const Decoded d = Decode(out, 160, 120);
  EXPECT_EQ(d.frames, r->frames);
  EXPECT_NEAR(d.duration_s, r->frames / r->fps, 0.03);
  ASSERT_EQ(static_cast<int>(d.rgb.size()), r->frames);
  for (size_t k = 0; k < d.rgb.size(); k += 10)
    EXPECT_GT(StdDev(d.rgb[k]), 10) << "frame " << k << " is blank";
  EXPECT_GT(MeanAbsDiff(d.rgb.front(), d.rgb.back()), 0.5) << "the squat does not move";
  EXPECT_FALSE(std::filesystem::exists(out + ".tmp.mp4"));
}

TEST(Render, APolicyRolloutDrawsTheRobotAndTheGhost) {
  Fixture fx;
  StatusOr<std::unique_ptr<nn::Policy>> p = nn::Policy::Create(fx.cfg.policy(), nn::PolicyIo(), 3);
  ASSERT_TRUE(p.ok());
  testing::TempDir dir;
  const std::string out = dir.File("stand.gif");
  RenderOptions o;
  o.width = 192;
  o.height = 144;
  o.max_seconds = 0.5;
  StatusOr<RenderReport> r = RenderClip(fx.cfg, p->get(), fx.library, fx.Clip("stand"), o, out);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_GE(r->frames, 2);
  EXPECT_LE(r->frames, 26);
  EXPECT_GT(r->mpjpe_mm, 0);
  const Decoded d = Decode(out, 192, 144);
  EXPECT_EQ(static_cast<int>(d.rgb.size()), r->frames);
  // The ghost is green: some pixels are clearly greener than red and blue.
  int green = 0;
  for (size_t i = 0; i + 2 < d.rgb[0].size(); i += 3) {
    const int rr = d.rgb[0][i], g = d.rgb[0][i + 1], b = d.rgb[0][i + 2];
    green += g > rr + 25 && g > b + 25;
  }
  EXPECT_GT(green, 20);
}

TEST(Render, BadOptionsAreRefusedAndLeaveNoFile) {
  Fixture fx;
  testing::TempDir dir;
  RenderOptions o;
  o.replay = true;
  const std::string bad_ext = dir.File("v.avi");
  EXPECT_EQ(RenderClip(fx.cfg, nullptr, fx.library, fx.clips[0], o, bad_ext).status().code(),
            StatusCode::kInvalidArgument);
  o.width = 161;
  EXPECT_EQ(
      RenderClip(fx.cfg, nullptr, fx.library, fx.clips[0], o, dir.File("v.mp4")).status().code(),
      StatusCode::kInvalidArgument);
  o.width = 640;
  o.replay = false;
  EXPECT_EQ(
      RenderClip(fx.cfg, nullptr, fx.library, fx.clips[0], o, dir.File("v.mp4")).status().code(),
      StatusCode::kInvalidArgument);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  // The command: --replay with a checkpoint, and a clip out of range.
  auto [rc, out] = testing::RunCommand(testing::BinPath("rgmt") +
                                       " render --replay --checkpoint x.rgmtw --motion m -o " +
                                       dir.File("a.mp4"));
  EXPECT_EQ(rc, 2) << out;
  auto [rc2, out2] = testing::RunCommand(
      testing::BinPath("rgmt") + " render --replay --motion " + std::string(RGMT_SOURCE_DIR) +
      "/common/assets/motions/stand.csv --fps 50 --clip 7 -o " + dir.File("b.mp4"));
  EXPECT_EQ(rc2, 2) << out2;
  EXPECT_NE(out2.find("--clip (7) must be in [0, 1)"), std::string::npos) << out2;
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace rgmt::deploy
