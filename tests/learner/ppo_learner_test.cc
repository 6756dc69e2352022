#include "learner/ppo_learner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "common/config/config.h"
#include "common/nn/gaussian.h"
#include "common/util/files.h"
#include "tests/learner/tiny_learner.h"
#include "tests/testing/testing.h"

namespace rgmt::learner {
namespace {

using tiny::FillRollout;
using tiny::kCritic;
using tiny::kEnvs;
using tiny::kHorizon;
using tiny::kProbs;
using tiny::MakeLearner;
using tiny::TinyConfig;
using tiny::TinyIo;

TEST(PpoLearnerTest, ValidTransitionsDropFailedFragments) {
  auto l = MakeLearner(config::STAGE1);
  Eigen::MatrixXf last;
  FillRollout(l.get(), 1, &last);
  const std::vector<uint8_t> v = ValidTransitions(l->storage());
  const RolloutStorage& s = l->storage();
  // Env 0 fails at t = 3: steps 0..3 invalid, 4..7 valid (the rollout ends, not a failure).
  for (int t = 0; t <= 3; ++t) EXPECT_EQ(v[s.Index(t, 0)], 0) << t;
  for (int t = 4; t < kHorizon; ++t) EXPECT_EQ(v[s.Index(t, 0)], 1) << t;
  // Env 1 fails at t = 6: steps 0..6 invalid. Env 2 times out at t = 5: all valid.
  for (int t = 0; t <= 6; ++t) EXPECT_EQ(v[s.Index(t, 1)], 0) << t;
  EXPECT_EQ(v[s.Index(7, 1)], 1);
  for (int t = 0; t < kHorizon; ++t) EXPECT_EQ(v[s.Index(t, 2)], 1);
}

TEST(PpoLearnerTest, PolicyLossOfAFixedBatchMatchesAnIndependentComputation) {
  // One epoch, one mini-batch: the reported surrogate is computed by the forward pass before
  // the step, i.e. with the rollout policy itself, so r = 1 and the loss is -mean(A_norm)
  // over the acquisition samples; and the entropy is the Gaussian's of the initial log_std.
  auto l = MakeLearner(config::STAGE1);
  config::RunConfig c = TinyConfig(config::STAGE1);
  LearnerOptions o;
  c.mutable_ppo()->set_num_epochs(1);
  c.mutable_ppo()->set_num_mini_batches(1);
  o.config = c;
  o.io = TinyIo();
  o.critic_dim = kCritic;
  o.num_envs = kEnvs;
  auto one = std::move(PpoLearner::Create(o)).value();
  Eigen::MatrixXf last;
  FillRollout(one.get(), 3, &last);
  const Eigen::VectorXf log_std0 = one->policy().log_std();
  const UpdateStats st = one->Update(last, kProbs);
  // Normalised advantages have mean 0 over the acquisition set: the surrogate is ~0.
  const RolloutStorage& s = one->storage();
  double mean_adv = 0;
  int n = 0;
  for (int i = 0; i < s.size(); ++i) {
    if (s.roles()[i] == 0) {
      mean_adv += s.normalized_advantages()[i];
      ++n;
    }
  }
  mean_adv /= n;
  EXPECT_NEAR(st.policy_loss, -mean_adv, 1e-5);
  EXPECT_NEAR(mean_adv, 0.0, 1e-5);
  const double entropy = log_std0.cast<double>().sum() + 0.5 * 3 * (1 + std::log(2 * M_PI));
  EXPECT_NEAR(st.entropy, entropy, 1e-5);
  EXPECT_EQ(st.clip_fraction, 0.0);
  EXPECT_NEAR(st.kl, 0.0, 1e-6);
  EXPECT_EQ(st.acquisition_samples, 4 * kHorizon);
  EXPECT_EQ(st.consolidation_samples, 2 * kHorizon);
  EXPECT_EQ(st.failures, 3);
  EXPECT_EQ(st.timeouts, 1);
}

TEST(PpoLearnerTest, UpdatesChangeTheWeightsAndCountVersions) {
  auto l = MakeLearner(config::STAGE1);
  const Eigen::VectorXf before = l->policy().params();
  Eigen::MatrixXf last;
  FillRollout(l.get(), 5, &last);
  const UpdateStats st = l->Update(last, kProbs);
  EXPECT_EQ(st.update, 1);
  EXPECT_EQ(l->version(), 1);
  EXPECT_GT((l->policy().params() - before).norm(), 0.0f);
  EXPECT_TRUE(std::isfinite(st.value_loss));
  EXPECT_GT(st.value_loss, 0.0);
  EXPECT_EQ(st.lambda_con, 0.0);  // Stage I: no consolidation
}

TEST(PpoLearnerTest, InputNormalisationFollowsTheRolloutsAfterEachUpdate) {
  auto l = MakeLearner(config::STAGE1);
  const nn::PolicyIo io = TinyIo();
  const nn::InputNorm<float>& an = l->policy().input_norm();
  const nn::InputNorm<float>& cn = l->critic().input_norm();
  ASSERT_EQ(an.dim(), io.prop_dim + io.action_dim);
  ASSERT_EQ(cn.dim(), kCritic);
  EXPECT_EQ(an.mean(l->policy().params()).norm(), 0.0f);  // identity before any data
  Eigen::MatrixXf last, obs_all(l->policy().obs_dim(), 0), crit_all(kCritic, 0);
  for (uint64_t k = 0; k < 2; ++k) {
    FillRollout(l.get(), 20 + k, &last);
    Eigen::MatrixXf o(obs_all.rows(), obs_all.cols() + l->storage().size());
    o << obs_all, l->storage().actor_obs();
    obs_all = o;
    Eigen::MatrixXf c(kCritic, crit_all.cols() + l->storage().size());
    c << crit_all, l->storage().critic_obs();
    crit_all = c;
    l->Update(last, kProbs);
  }
  // After two updates: the statistics of both rollouts, o_t and a_{t-1} rows only.
  for (int r = 0; r < io.prop_dim; ++r) {
    EXPECT_NEAR(an.mean(l->policy().params())[r], obs_all.row(io.o_t_offset() + r).mean(), 1e-5)
        << r;
  }
  for (int r = 0; r < io.action_dim; ++r) {
    const Eigen::ArrayXf x = obs_all.row(io.a_prev_offset() + r).array();
    const double sd = std::sqrt((x - x.mean()).square().mean());
    EXPECT_NEAR(an.inv_std(l->policy().params())[io.prop_dim + r], 1.0 / (sd + nn::kNormStdEps),
                1e-4)
        << r;
  }
  for (int r = 0; r < kCritic; ++r)
    EXPECT_NEAR(cn.mean(l->critic().params())[r], crit_all.row(r).mean(), 1e-5);
}

TEST(PpoLearnerTest, ResumedLearnerMakesTheSameNextUpdate) {
  auto a = MakeLearner(config::FULL);
  auto base = MakeLearner(config::STAGE1);
  ASSERT_TRUE(a->InitFromBase(base->Checkpoint(), "base").ok());
  Eigen::MatrixXf last;
  for (uint64_t k = 0; k < 2; ++k) {
    FillRollout(a.get(), 10 + k, &last);
    a->Update(last, kProbs);
  }
  const nn::WeightsFile ckpt = a->Checkpoint();
  testing::TempDir dir;
  ASSERT_TRUE(nn::WriteWeightsFile(dir.File("c.rgmtw"), ckpt).ok());
  FillRollout(a.get(), 99, &last);
  const UpdateStats sa = a->Update(last, kProbs);

  auto b = MakeLearner(config::FULL);
  StatusOr<nn::WeightsFile> read = nn::ReadWeightsFile(dir.File("c.rgmtw"));
  ASSERT_TRUE(read.ok()) << read.status().message();
  ASSERT_TRUE(b->Restore(*read, "c.rgmtw").ok());
  EXPECT_EQ(b->version(), 2);
  FillRollout(b.get(), 99, &last);
  const UpdateStats sb = b->Update(last, kProbs);
  ASSERT_EQ(a->policy().params().size(), b->policy().params().size());
  EXPECT_EQ(std::memcmp(a->policy().params().data(), b->policy().params().data(),
                        sizeof(float) * a->policy().params().size()),
            0);
  EXPECT_EQ(sa.policy_loss, sb.policy_loss);
  EXPECT_EQ(sa.l_con, sb.l_con);
  EXPECT_EQ(sa.rho_bar, sb.rho_bar);
  EXPECT_EQ(sa.learning_rate, sb.learning_rate);
}

TEST(PpoLearnerTest, RestoreRefusesAnotherNetworkAndLeavesStateAlone) {
  auto a = MakeLearner(config::STAGE1);
  config::RunConfig other = TinyConfig(config::STAGE1);
  other.mutable_policy()->set_actor_hidden_dims(0, 32);
  LearnerOptions o;
  o.config = other;
  o.io = TinyIo();
  o.critic_dim = kCritic;
  o.num_envs = kEnvs;
  auto b = std::move(PpoLearner::Create(o)).value();
  const Eigen::VectorXf before = a->policy().params();
  const Status s = a->Restore(b->Checkpoint(), "other.rgmtw");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("other.rgmtw"), std::string::npos) << s.message();
  EXPECT_EQ(a->policy().params(), before);
  EXPECT_EQ(a->version(), 0);
}

TEST(PpoLearnerTest, FullVariantConsolidatesTowardsTheFrozenBase) {
  auto base = MakeLearner(config::STAGE1);
  auto l = MakeLearner(config::FULL);
  ASSERT_TRUE(l->InitFromBase(base->Checkpoint(), "base").ok());
  EXPECT_EQ(l->policy().params(), base->policy().params());
  Eigen::MatrixXf last;
  double l_con_sum = 0;
  for (uint64_t k = 0; k < 3; ++k) {
    FillRollout(l.get(), 20 + k, &last);
    const UpdateStats st = l->Update(last, kProbs);
    // 4 acquisition + 2 consolidation envs; rho over valid samples, lambda from rho_bar.
    EXPECT_GE(st.lambda_con, 0.3);
    EXPECT_LE(st.lambda_con, 1.0);
    EXPECT_NEAR(st.lambda_con, std::min(1.0, 0.3 + 5.0 * std::max(0.0, st.rho_bar - 0.6)), 1e-12);
    EXPECT_GT(st.star_pool, 0);
    l_con_sum += st.l_con;
  }
  // The policy moved away from pi_ref, so the action-matching loss is positive.
  EXPECT_GT(l_con_sum, 0.0);
}

TEST(PpoLearnerTest, StageTwoVariantsNeedTheirPieces) {
  auto no_star = MakeLearner(config::NO_STAR);
  auto base = MakeLearner(config::STAGE1);
  ASSERT_TRUE(no_star->InitFromBase(base->Checkpoint(), "base").ok());
  Eigen::MatrixXf last;
  FillRollout(no_star.get(), 30, &last);
  EXPECT_EQ(no_star->Update(last, kProbs).star_pool, 0);
  auto no_lcon = MakeLearner(config::NO_LCON);
  ASSERT_TRUE(no_lcon->InitFromBase(base->Checkpoint(), "base").ok());
  FillRollout(no_lcon.get(), 31, &last);
  const UpdateStats st = no_lcon->Update(last, kProbs);
  EXPECT_EQ(st.lambda_con, 0.0);
  EXPECT_EQ(st.l_con, 0.0);
  auto fixed = MakeLearner(config::FIXED_LAMBDA);
  ASSERT_TRUE(fixed->InitFromBase(base->Checkpoint(), "base").ok());
  FillRollout(fixed.get(), 32, &last);
  EXPECT_DOUBLE_EQ(fixed->Update(last, kProbs).lambda_con, 0.5);
}

TEST(PpoLearnerTest, InspectedUpdateIsWrittenAsJson) {
  testing::TempDir dir;
  const std::string path = dir.File("inspect.json");
  auto base = MakeLearner(config::STAGE1);
  auto l = MakeLearner(config::FULL, /*inspect=*/2, path);
  ASSERT_TRUE(l->InitFromBase(base->Checkpoint(), "base").ok());
  Eigen::MatrixXf last;
  FillRollout(l.get(), 40, &last);
  l->Update(last, kProbs);
  EXPECT_FALSE(ReadFile(path).ok());  // not update 2 yet
  FillRollout(l.get(), 41, &last);
  const UpdateStats st = l->Update(last, kProbs);
  StatusOr<std::string> json = ReadFile(path);
  ASSERT_TRUE(json.ok());
  EXPECT_NE(json->find("\"update\": 2"), std::string::npos);
  EXPECT_NE(json->find("\"lambda_con\": " + std::to_string(st.lambda_con)), std::string::npos);
  EXPECT_NE(json->find("\"rho_bar\": " + std::to_string(st.rho_bar)), std::string::npos);
  EXPECT_NE(json->find("\"pool\":{\"size\":" + std::to_string(st.star_pool)), std::string::npos)
      << *json;
  // 2 epochs x 2 mini-batches.
  size_t batches = 0;
  for (size_t p = json->find("\"num_from_pool\""); p != std::string::npos;
       p = json->find("\"num_from_pool\"", p + 1))
    ++batches;
  EXPECT_EQ(batches, 4u);
}

}  // namespace
}  // namespace rgmt::learner
