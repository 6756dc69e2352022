#include "deploy/launch/trainer.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/config/config.h"
#include "common/metrics_log/event_reader.h"
#include "common/nn/weights_io.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "deploy/analysis/stratify.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

// The small config shrunk further: 1 actor x 4 envs, horizon 8.
config::RunConfig Tiny(const std::vector<std::string>& extra = {}) {
  std::vector<std::string> sets = {"runtime.num_actors=1", "runtime.envs_per_actor=4",
                                   "ppo.horizon=8", "runtime.checkpoint_every=1",
                                   "runtime.threads=1"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  StatusOr<config::RunConfig> c =
      config::LoadRunConfig(std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto", sets);
  EXPECT_TRUE(c.ok()) << c.status().message();
  return *c;
}

Status Train(const config::RunConfig& cfg, const std::string& dir, int64_t iterations,
             bool resume = false, const std::string& from = "") {
  TrainOptions o;
  o.config = cfg;
  o.run_dir = dir;
  o.iterations = iterations;
  o.resume = resume;
  o.from_checkpoint = from;
  return TrainInProcess(o);
}

TEST(TrainerTest, StageOneWritesEveryArtifact) {
  testing::TempDir dir;
  ASSERT_TRUE(Train(Tiny(), dir.path(), 2).ok());
  namespace fs = std::filesystem;
  EXPECT_TRUE(fs::exists(dir.File("config.textproto")));
  EXPECT_TRUE(fs::exists(CheckpointPath(dir.path(), 1)));
  EXPECT_TRUE(fs::exists(CheckpointPath(dir.path(), 2)));
  EXPECT_TRUE(fs::exists(LatestCheckpointPath(dir.path())));
  StatusOr<nn::WeightsFile> ckpt = nn::ReadWeightsFile(LatestCheckpointPath(dir.path()));
  ASSERT_TRUE(ckpt.ok()) << ckpt.status().message();
  EXPECT_EQ(ckpt->GetInt("learner.version").value_or(-1), 2);
  EXPECT_NE(ckpt->FindBlock("critic"), nullptr);
  EXPECT_NE(ckpt->FindBlock("actor.adam.m"), nullptr);
  // Database: run, motions, clips, iterations, bins.
  auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
  EXPECT_EQ(db->ListIterations()->size(), 2u);
  EXPECT_EQ(db->ListMotions()->size(), 5u);
  EXPECT_GE(db->ListClips()->size(), 5u);
  // The coordinator's bins: 1 s bins over every shipped clip, a probability table summing to 1.
  const std::vector<store::BinRow> bins = db->ListBins("acquisition").value();
  ASSERT_GE(bins.size(), 5u);
  double p = 0;
  for (const store::BinRow& b : bins) p += b.probability;
  EXPECT_NEAR(p, 1.0, 1e-9);
  EXPECT_EQ(db->ListRuns()->at(0).run_id, "small");
  // CSV: header + 2 rows; TensorBoard: every tag at steps 1 and 2.
  StatusOr<std::string> csv = ReadFile(dir.File("metrics.csv"));
  ASSERT_TRUE(csv.ok());
  EXPECT_EQ(std::count(csv->begin(), csv->end(), '\n'), 3);
  EXPECT_NE(csv->find("pace/lambda_con"), std::string::npos);
  auto files = metrics_log::ListEventFiles(dir.path());
  ASSERT_TRUE(files.ok());
  ASSERT_EQ(files->size(), 1u);
  auto events = metrics_log::ReadEventFile(files->at(0));
  ASSERT_TRUE(events.ok()) << events.status().message();
  int kl_points = 0;
  for (const auto& s : events->scalars) kl_points += s.tag == "ppo/kl";
  EXPECT_EQ(kl_points, 2);
}

TEST(TrainerTest, ResumeContinuesFromTheLatestCheckpoint) {
  testing::TempDir dir;
  ASSERT_TRUE(Train(Tiny(), dir.path(), 2).ok());
  ASSERT_TRUE(Train(Tiny(), dir.path(), 1, /*resume=*/true).ok());
  auto ckpt = nn::ReadWeightsFile(LatestCheckpointPath(dir.path()));
  ASSERT_TRUE(ckpt.ok());
  EXPECT_EQ(ckpt->GetInt("learner.version").value_or(-1), 3);
  auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
  const auto its = db->ListIterations().value();
  ASSERT_EQ(its.size(), 3u);
  EXPECT_EQ(its.back().iteration, 3);
  StatusOr<std::string> csv = ReadFile(dir.File("metrics.csv"));
  EXPECT_EQ(std::count(csv->begin(), csv->end(), '\n'), 4);
}

TEST(TrainerTest, StageTwoNeedsABaseAndTheSets) {
  testing::TempDir dir;
  const Status no_base = Train(Tiny({"stage=STAGE_2", "variant=FULL"}), dir.path(), 1);
  EXPECT_EQ(no_base.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(no_base.message().find("--from CKPT"), std::string::npos) << no_base.message();
  testing::TempDir base;
  ASSERT_TRUE(Train(Tiny(), base.path(), 1).ok());
  // No stratification in the Stage II folder yet.
  const Status no_sets = Train(Tiny({"stage=STAGE_2", "variant=FULL"}), dir.path(), 1, false,
                               LatestCheckpointPath(base.path()));
  EXPECT_EQ(no_sets.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(no_sets.message().find("rgmt stratify"), std::string::npos) << no_sets.message();
}

TEST(TrainerTest, StratifyThenStageTwoFull) {
  testing::TempDir base, stage2;
  ASSERT_TRUE(Train(Tiny(), base.path(), 1).ok());
  const std::string ckpt = LatestCheckpointPath(base.path());
  StratifyOptions so;
  so.config = Tiny({"stratify.rollouts_per_clip=2"});
  so.checkpoint = ckpt;
  so.run_dir = stage2.path();
  so.threads = 1;
  StatusOr<StratifyReport> report = Stratify(so);
  ASSERT_TRUE(report.ok()) << report.status().message();
  ASSERT_EQ(report->clips.size(), 5u);
  for (const ClipStratum& c : report->clips) {
    EXPECT_GE(c.completion, 0.0);
    EXPECT_LE(c.completion, 1.0);
    EXPECT_EQ(c.mastered, c.completion >= 0.8);
  }
  EXPECT_NE(report->Table().find("Role-Specific Motion Sets"), std::string::npos);
  // An untrained policy masters little: force a split so that both roles have clips.
  {
    auto db = store::RunDb::Open(stage2.File("run.db"), store::Mode::kReadWrite).value();
    auto clips = db->ListClips().value();
    ASSERT_EQ(clips.size(), 5u);
    for (size_t i = 0; i < clips.size(); ++i)
      clips[i].set = i < 3 ? store::ClipSet::kMastered : store::ClipSet::kChallenging;
    ASSERT_TRUE(db->UpsertClips(clips).ok());
  }
  const config::RunConfig cfg = Tiny({"stage=STAGE_2", "variant=FULL", "runtime.envs_per_actor=5",
                                      "eval.every_updates=2", "eval.clips_per_set=2"});
  ASSERT_TRUE(Train(cfg, stage2.path(), 2, false, ckpt).ok());
  auto db = store::RunDb::Open(stage2.File("run.db"), store::Mode::kReadOnly).value();
  const auto its = db->ListIterations().value();
  ASSERT_EQ(its.size(), 2u);
  // xi = 0.8 of 5 envs: 4 acquisition, 1 consolidation.
  EXPECT_EQ(its[0].acquisition_samples.value_or(0), 4 * 8);
  EXPECT_EQ(its[0].consolidation_samples.value_or(0), 8);
  EXPECT_GE(its[0].lambda_con.value_or(0), 0.3);
  EXPECT_TRUE(its[0].rho_bar.has_value());
  // Generalist (mastered) and specialist (challenging) evaluation at update 2 only.
  EXPECT_FALSE(its[0].generalist_success.has_value());
  ASSERT_TRUE(its[1].generalist_success.has_value());
  ASSERT_TRUE(its[1].specialist_success.has_value());
  EXPECT_GE(*its[1].generalist_success, 0.0);
  EXPECT_LE(*its[1].specialist_success, 1.0);
  EXPECT_GT(its[1].generalist_mpjpe.value_or(0), 0.0);
  auto stage2_ckpt = nn::ReadWeightsFile(LatestCheckpointPath(stage2.path()));
  ASSERT_TRUE(stage2_ckpt.ok());
  EXPECT_NE(stage2_ckpt->FindBlock("reference"), nullptr);  // pi_ref travels with the run
}

}  // namespace
}  // namespace rgmt::deploy
