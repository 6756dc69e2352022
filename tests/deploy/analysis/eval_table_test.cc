#include "deploy/analysis/eval_table.h"

#include <gtest/gtest.h>

#include <map>
#include <string>

namespace rgmt::deploy {
namespace {

motion::MotionLibrary TwoMotions() {
  motion::MotionLibrary lib;
  motion::Motion* walk = lib.add_motions();
  walk->set_name("walk");
  walk->set_source("lafan1");
  for (int start : {0, 100}) {
    motion::Clip* c = walk->add_clips();
    c->set_start_frame(start);
    c->set_num_frames(100);
  }
  motion::Clip* tail = walk->add_clips();  // one frame: not evaluable
  tail->set_start_frame(200);
  tail->set_num_frames(1);
  motion::Motion* flip = lib.add_motions();
  flip->set_name("flip");
  flip->set_source("srb");
  motion::Clip* c = flip->add_clips();
  c->set_start_frame(0);
  c->set_num_frames(50);
  return lib;
}

eval::RolloutResult Rollout(int clip, uint64_t seed, bool success, int frames, double mpjpe) {
  eval::RolloutResult r;
  r.clip = clip;
  r.seed = seed;
  r.metrics.success = success;
  r.metrics.frames = frames;
  r.metrics.mpjpe_mm = mpjpe;
  return r;
}

// group -> column -> cell text.
std::map<std::string, std::map<std::string, std::string>> Cells(const store::Table& t) {
  std::map<std::string, std::map<std::string, std::string>> out;
  for (const auto& row : t.rows) {
    for (size_t i = 0; i < t.columns.size(); ++i) out[row[0]][t.columns[i]] = row[i];
  }
  return out;
}

TEST(EvalTableTest, EvaluableClipsLeaveOutSingleFrameClips) {
  const motion::MotionLibrary lib = TwoMotions();
  const std::vector<motion::ClipRef> clips = EvaluableClips(lib);
  ASSERT_EQ(clips.size(), 3u);
  EXPECT_EQ(clips[0].motion, 0);
  EXPECT_EQ(clips[1].clip, 1);
  EXPECT_EQ(clips[2].motion, 1);
}

TEST(EvalTableTest, GroupsBySourceSetAndClipWithMeansOverSeeds) {
  const motion::MotionLibrary lib = TwoMotions();
  const std::vector<motion::ClipRef> clips = EvaluableClips(lib);
  // Two seeds; walk#0 succeeds in both, walk#1 in seed 1 only (falls at frame 25 in seed 2),
  // flip fails in both at frame 10.
  const std::vector<eval::RolloutResult> results = {
      Rollout(0, 1, true, 99, 40),  Rollout(0, 2, true, 99, 60),  Rollout(1, 1, true, 99, 50),
      Rollout(1, 2, false, 25, 30), Rollout(2, 1, false, 10, 90), Rollout(2, 2, false, 10, 110),
  };
  const ClipSets sets = {{{"walk", 0}, "D_m"}, {{"flip", 0}, "D_c"}};
  const auto cells = Cells(EvaluationTable(lib, clips, results, sets));

  ASSERT_EQ(cells.size(), 8u);  // all, 2 sources, 2 sets, 3 clips
  // Seed 1: 2 of 3 succeed, seed 2: 1 of 3; mean 50 %, std over the seeds (n in the
  // denominator, as eval::SummarizeOverSeeds) of (66.7, 33.3).
  EXPECT_EQ(cells.at("all").at("rollouts"), "6");
  EXPECT_NEAR(std::stod(cells.at("all").at("success_pct")), 50.0, 1e-9);
  EXPECT_NEAR(std::stod(cells.at("all").at("success_std")), 16.67, 0.01);
  EXPECT_NEAR(std::stod(cells.at("source:lafan1").at("success_pct")), 75.0, 1e-9);
  EXPECT_NEAR(std::stod(cells.at("source:srb").at("success_pct")), 0.0, 1e-9);
  EXPECT_NEAR(std::stod(cells.at("set:D_m").at("success_pct")), 100.0, 1e-9);
  EXPECT_EQ(cells.at("set:D_c").at("rollouts"), "2");
  // Clip names: "#k" only where the motion has several clips.
  EXPECT_EQ(cells.count("clip:walk#0"), 1u);
  EXPECT_EQ(cells.count("clip:walk#1"), 1u);
  EXPECT_EQ(cells.count("clip:flip"), 1u);
  EXPECT_NEAR(std::stod(cells.at("clip:walk#0").at("mpjpe_mm")), 50.0, 1e-9);
  // survived_pct: the mean share of the clip's frames reached, (99 + 25) / 2 of 100 frames.
  EXPECT_NEAR(std::stod(cells.at("clip:walk#1").at("survived_pct")), 62.0, 1e-9);
  EXPECT_NEAR(std::stod(cells.at("clip:flip").at("survived_pct")), 20.0, 1e-9);
}

}  // namespace
}  // namespace rgmt::deploy
