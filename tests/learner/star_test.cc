#include "learner/star.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <vector>

namespace rgmt::learner {
namespace {

constexpr uint8_t kAcq = static_cast<uint8_t>(Role::kAcquisition);
constexpr uint8_t kCon = static_cast<uint8_t>(Role::kConsolidation);

// 3 envs x 6 steps, time-major (i = t * 3 + e), 3 bins with p = [0.5, 0.4, 0.1], so
// w = B p = [1.5, 1.2, 0.3]: bins 0 and 1 are high-difficulty.
//   env 0 (acquisition): bins 0 0 1 1 0 2, A_raw 1 3 -2 0.5 2 -1, fails at t = 2
//   env 1 (acquisition): bins 1 0 0 2 1 1, A_raw 0 -1 4 1 2.5 1.5, times out at t = 3
//   env 2 (consolidation): ignored by STAR (bin 0, A_raw 100, fails at t = 1)
// Fragments: f0 = env 0 t 0-2, f1 = env 0 t 3-5, f2 = env 1 t 0-3, f3 = env 1 t 4-5.
struct Buffer {
  static constexpr int kEnvs = 3;
  static constexpr int kSteps = 6;
  std::vector<uint8_t> roles, failure, timeout, diverged;
  std::vector<int32_t> bins;
  std::vector<float> weights, adv;

  Buffer() {
    const int b[3][6] = {{0, 0, 1, 1, 0, 2}, {1, 0, 0, 2, 1, 1}, {0, 0, 0, 0, 0, 0}};
    const float a[3][6] = {
        {1, 3, -2, 0.5f, 2, -1}, {0, -1, 4, 1, 2.5f, 1.5f}, {100, 100, 100, 100, 100, 100}};
    for (int t = 0; t < kSteps; ++t) {
      for (int e = 0; e < kEnvs; ++e) {
        roles.push_back(e == 2 ? kCon : kAcq);
        failure.push_back((e == 0 && t == 2) || (e == 2 && t == 1));
        timeout.push_back(e == 1 && t == 3);
        diverged.push_back(0);
        bins.push_back(b[e][t]);
        adv.push_back(a[e][t]);
      }
    }
    weights.resize(bins.size());
    const std::vector<double> probs = {0.5, 0.4, 0.1};
    DifficultyWeights(bins, probs, 3, weights);
  }
  StarInputs Inputs() const {
    return StarInputs{.num_envs = kEnvs,
                      .horizon = kSteps,
                      .roles = roles,
                      .failure = failure,
                      .timeout = timeout,
                      .diverged = diverged,
                      .bins = bins,
                      .weights = weights,
                      .raw_advantages = adv};
  }
};

int Pos(const StarPlan& plan, int index) {
  auto it = std::find(plan.transitions.begin(), plan.transitions.end(), index);
  EXPECT_NE(it, plan.transitions.end()) << index;
  return static_cast<int>(it - plan.transitions.begin());
}

TEST(StarTest, DifficultyWeights) {
  Buffer buf;
  EXPECT_FLOAT_EQ(buf.weights[0], 1.5f);   // env 0 t 0, bin 0
  EXPECT_FLOAT_EQ(buf.weights[1], 1.2f);   // env 1 t 0, bin 1
  EXPECT_FLOAT_EQ(buf.weights[10], 0.3f);  // env 1 t 3, bin 2
}

TEST(StarTest, SeparateNormalisationOfHAndE) {
  Buffer buf;
  std::vector<float> out(18, -9.0f);
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{}, out);
  EXPECT_EQ(plan.transitions, (std::vector<int32_t>{0, 1, 3, 4, 6, 7, 9, 10, 12, 13, 15, 16}));
  // H: 1 3 -2 0.5 2 (env 0) and 0 -1 4 2.5 1.5 (env 1): mean 11.5 / 10 = 1.15, squared
  // deviations sum to 30.525, unbiased std sqrt(30.525 / 9) = 1.8416478.
  EXPECT_EQ(plan.high_stats.count, 10);
  EXPECT_NEAR(plan.high_stats.mean, 1.15, 1e-9);
  EXPECT_NEAR(plan.high_stats.std, 1.8416478, 1e-6);
  // E: -1 (env 0 t 5) and 1 (env 1 t 3): mean 0, std sqrt(2).
  EXPECT_EQ(plan.easy_stats.count, 2);
  EXPECT_NEAR(plan.easy_stats.mean, 0.0, 1e-12);
  EXPECT_NEAR(plan.easy_stats.std, 1.4142136, 1e-6);
  EXPECT_EQ(plan.high[Pos(plan, 15)], 0);
  EXPECT_EQ(plan.high[Pos(plan, 10)], 0);
  EXPECT_EQ(plan.high[Pos(plan, 0)], 1);
  // (A - 1.15) / 1.8416478: 3 -> 1.0045352, -2 -> -1.7104247, 4 -> 1.5475271.
  EXPECT_NEAR(out[3], 1.0045352f, 1e-6);   // env 0 t 1
  EXPECT_NEAR(out[6], -1.7104247f, 1e-6);  // env 0 t 2
  EXPECT_NEAR(out[7], 1.5475271f, 1e-6);   // env 1 t 2
  EXPECT_NEAR(out[15], -0.7071068f, 1e-6);
  EXPECT_NEAR(out[10], 0.7071068f, 1e-6);
  EXPECT_FLOAT_EQ(out[2], -9.0f);  // consolidation entries untouched
  EXPECT_FLOAT_EQ(plan.normalized_advantages[Pos(plan, 7)], out[7]);
}

TEST(StarTest, FragmentsEndAtEpisodeEnds) {
  Buffer buf;
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
  ASSERT_EQ(plan.fragments.size(), 4u);
  const int want[4][4] = {{0, 0, 2, 1}, {0, 3, 5, 0}, {1, 0, 3, 1}, {1, 4, 5, 0}};
  for (int f = 0; f < 4; ++f) {
    EXPECT_EQ(plan.fragments[f].env, want[f][0]) << f;
    EXPECT_EQ(plan.fragments[f].first_step, want[f][1]) << f;
    EXPECT_EQ(plan.fragments[f].last_step, want[f][2]) << f;
    EXPECT_EQ(plan.fragments[f].ends_episode, want[f][3] == 1) << f;
  }
  EXPECT_EQ(plan.fragment_of[Pos(plan, 6)], 0);  // the failing transition closes f0
  EXPECT_EQ(plan.fragment_of[Pos(plan, 9)], 1);  // the next one opens f1
  EXPECT_EQ(plan.fragment_of[Pos(plan, 10)], 2);
  EXPECT_EQ(plan.fragment_of[Pos(plan, 13)], 3);
  // eta = mean w: f0 (1.5 + 1.5 + 1.2) / 3 = 1.4, f1 (1.2 + 1.5 + 0.3) / 3 = 1,
  // f2 (1.2 + 1.5 + 1.5 + 0.3) / 4 = 1.125, f3 1.2.
  EXPECT_NEAR(plan.fragments[0].eta, 1.4, 1e-6);
  EXPECT_NEAR(plan.fragments[1].eta, 1.0, 1e-6);
  EXPECT_NEAR(plan.fragments[2].eta, 1.125, 1e-6);
  EXPECT_NEAR(plan.fragments[3].eta, 1.2, 1e-6);
}

TEST(StarTest, RoleChangesAndDivergenceAlsoCutFragments) {
  // 1 env x 6 steps: roles a a c a a a, diverged at t = 3 -> [0, 1], [3, 3], [4, 5].
  std::vector<uint8_t> roles = {kAcq, kAcq, kCon, kAcq, kAcq, kAcq};
  std::vector<uint8_t> zeros(6, 0);
  std::vector<uint8_t> diverged = {0, 0, 0, 1, 0, 0};
  std::vector<int32_t> bins(6, 0);
  std::vector<float> w(6, 2.0f);
  std::vector<float> adv = {1, 2, 3, 4, 5, 6};
  const StarPlan plan = PlanStar(StarInputs{.num_envs = 1,
                                            .horizon = 6,
                                            .roles = roles,
                                            .failure = zeros,
                                            .timeout = zeros,
                                            .diverged = diverged,
                                            .bins = bins,
                                            .weights = w,
                                            .raw_advantages = adv},
                                 StarOptions{});
  ASSERT_EQ(plan.fragments.size(), 3u);
  EXPECT_EQ(plan.fragments[0].last_step, 1);
  EXPECT_FALSE(plan.fragments[0].ends_episode);
  EXPECT_EQ(plan.fragments[1].first_step, 3);
  EXPECT_TRUE(plan.fragments[1].ends_episode);
  EXPECT_EQ(plan.fragments[2].first_step, 4);
  // One bin, 3 pairs: q = 1.5, 4, 5.5; k = 1 keeps f2 -> pool = t 4, 5.
  ASSERT_EQ(plan.selections.size(), 1u);
  EXPECT_EQ(plan.selections[0].kept_fragments, (std::vector<int32_t>{2}));
  EXPECT_EQ(plan.pool, (std::vector<int32_t>{4, 5}));
}

TEST(StarTest, TopKPerBinWithTieBreakAndPool) {
  Buffer buf;
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
  // bin 0: q(f0) = (1 + 3) / 2 = 2, q(f1) = 2, q(f2) = (-1 + 4) / 2 = 1.5; n = 3,
  //   k = max(ceil(0.15), 1) = 1; f0 and f1 tie, the lower id f0 wins.
  // bin 1: q(f0) = -2, q(f1) = 0.5, q(f2) = 0, q(f3) = (2.5 + 1.5) / 2 = 2; n = 4, k = 1: f3.
  ASSERT_EQ(plan.selections.size(), 2u);
  EXPECT_EQ(plan.selections[0].bin, 0);
  EXPECT_EQ(plan.selections[0].num_pairs, 3);
  EXPECT_EQ(plan.selections[0].k, 1);
  EXPECT_EQ(plan.selections[0].kept_fragments, (std::vector<int32_t>{0}));
  EXPECT_EQ(plan.selections[1].bin, 1);
  EXPECT_EQ(plan.selections[1].num_pairs, 4);
  EXPECT_EQ(plan.selections[1].kept_fragments, (std::vector<int32_t>{3}));
  const Fragment& f1 = plan.fragments[1];
  ASSERT_EQ(f1.scores.size(), 2u);
  EXPECT_EQ(f1.scores[0].bin, 0);
  EXPECT_DOUBLE_EQ(f1.scores[0].q, 2.0);
  EXPECT_EQ(f1.scores[0].rank, 1);
  EXPECT_FALSE(f1.scores[0].kept);
  EXPECT_DOUBLE_EQ(f1.scores[1].q, 0.5);
  EXPECT_EQ(f1.scores[1].rank, 1);
  EXPECT_EQ(plan.fragments[0].scores[1].rank, 3);  // bin 1, q = -2: last
  EXPECT_TRUE(plan.fragments[0].kept);
  EXPECT_FALSE(plan.fragments[1].kept);
  EXPECT_FALSE(plan.fragments[2].kept);
  EXPECT_TRUE(plan.fragments[3].kept);
  // P = f0 (indices 0, 3, 6) + f3 (13, 16); omega = eta / (3 * 1.4 + 2 * 1.2 = 6.6):
  // 7/33 for f0's, 6/33 for f3's.
  EXPECT_EQ(plan.pool, (std::vector<int32_t>{0, 3, 6, 13, 16}));
  const double want[] = {7.0 / 33, 7.0 / 33, 7.0 / 33, 6.0 / 33, 6.0 / 33};
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(plan.pool_weights[k], want[k], 1e-6);
}

TEST(StarTest, LargerRetentionKeepsMorePairs) {
  // rho_topk 0.5: bin 0 k = ceil(1.5) = 2 (f0, f1), bin 1 k = ceil(2) = 2 (f3, f1).
  Buffer buf;
  StarOptions options;
  options.rho_topk = 0.5;
  const StarPlan plan = PlanStar(buf.Inputs(), options);
  EXPECT_EQ(plan.selections[0].kept_fragments, (std::vector<int32_t>{0, 1}));
  EXPECT_EQ(plan.selections[1].kept_fragments, (std::vector<int32_t>{3, 1}));
  EXPECT_EQ(plan.pool, (std::vector<int32_t>{0, 3, 6, 9, 12, 13, 15, 16}));
}

TEST(StarTest, MixedMiniBatchComposition) {
  // |D| = 12, K = 4: M = 3, M* = min(3, max(floor(0.75), 1)) = 1, so 2 from D + 1 from P.
  // Over 3 epochs the D stream serves 24 = 2 x 12: every D transition exactly twice.
  Buffer buf;
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
  StarMiniBatchSampler sampler(plan, 4);
  EXPECT_EQ(sampler.mini_batch_size(0), 3);
  EXPECT_EQ(sampler.pool_draws(0), 1);
  std::mt19937_64 rng(3);
  std::vector<MiniBatch> batches;
  for (int epoch = 0; epoch < 3; ++epoch) sampler.NextEpoch(epoch, rng, &batches);
  ASSERT_EQ(batches.size(), 12u);
  std::map<int32_t, int> d_uses;
  for (const MiniBatch& mb : batches) {
    ASSERT_EQ(mb.indices.size(), 3u);
    EXPECT_EQ(mb.from_pool, (std::vector<uint8_t>{0, 0, 1}));
    EXPECT_EQ(mb.num_from_pool(), 1);
    EXPECT_TRUE(std::binary_search(plan.pool.begin(), plan.pool.end(), mb.indices[2]));
    ++d_uses[mb.indices[0]];
    ++d_uses[mb.indices[1]];
  }
  ASSERT_EQ(d_uses.size(), 12u);
  for (const auto& [index, uses] : d_uses) EXPECT_EQ(uses, 2) << index;
  EXPECT_EQ(batches[5].epoch, 1);
  EXPECT_EQ(batches[5].index, 1);
}

TEST(StarTest, PoolDrawsFollowOmega) {
  // K = 1: M = 12, M* = 3 per epoch; 6000 epochs = 18000 draws. f0's three entries should
  // take 21/33 = 0.636 of them, each 7/33 = 0.212; f3's each 6/33 = 0.182.
  Buffer buf;
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
  StarMiniBatchSampler sampler(plan, 1);
  ASSERT_EQ(sampler.pool_draws(0), 3);
  std::mt19937_64 rng(11);
  std::map<int32_t, int> counts;
  int draws = 0;
  for (int epoch = 0; epoch < 6000; ++epoch) {
    std::vector<MiniBatch> batches;
    sampler.NextEpoch(epoch, rng, &batches);
    for (size_t j = 0; j < batches[0].indices.size(); ++j) {
      if (batches[0].from_pool[j]) {
        ++counts[batches[0].indices[j]];
        ++draws;
      }
    }
  }
  ASSERT_EQ(draws, 18000);
  EXPECT_NEAR(counts[0] / 18000.0, 7.0 / 33, 0.015);
  EXPECT_NEAR(counts[6] / 18000.0, 7.0 / 33, 0.015);
  EXPECT_NEAR(counts[16] / 18000.0, 6.0 / 33, 0.015);
  EXPECT_EQ(counts.size(), 5u);
}

TEST(StarTest, UniformTableGivesNoPoolAndPlainMiniBatches) {
  // w = 3 * (1/3) rounds to 1 and 1 + 1 ulp stays within the tolerance: everything is E.
  Buffer buf;
  const std::vector<double> uniform = {1.0 / 3, 1.0 / 3, 1.0 / 3};
  DifficultyWeights(buf.bins, uniform, 3, buf.weights);
  buf.weights[0] = 1.0000001f;
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
  EXPECT_EQ(plan.high_stats.count, 0);
  EXPECT_EQ(plan.easy_stats.count, 12);
  EXPECT_TRUE(plan.selections.empty());
  EXPECT_TRUE(plan.pool.empty());
  StarMiniBatchSampler sampler(plan, 4);
  EXPECT_EQ(sampler.pool_draws(0), 0);
  std::mt19937_64 a(5);
  std::mt19937_64 b(5);
  std::vector<MiniBatch> star_batches;
  std::vector<MiniBatch> plain_batches;
  for (int epoch = 0; epoch < 2; ++epoch) {
    sampler.NextEpoch(epoch, a, &star_batches);
    PartitionMiniBatches(plan.transitions, 4, epoch, b, &plain_batches);
  }
  ASSERT_EQ(star_batches.size(), plain_batches.size());
  for (size_t k = 0; k < star_batches.size(); ++k) {
    EXPECT_EQ(star_batches[k].indices, plain_batches[k].indices);
    EXPECT_EQ(star_batches[k].num_from_pool(), 0);
  }
}

TEST(StarTest, DeterministicForAFixedSeed) {
  Buffer buf;
  auto run = [&](uint64_t seed) {
    const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
    StarMiniBatchSampler sampler(plan, 4);
    std::mt19937_64 rng(seed);
    std::vector<MiniBatch> batches;
    for (int epoch = 0; epoch < 5; ++epoch) sampler.NextEpoch(epoch, rng, &batches);
    std::vector<int32_t> flat;
    for (const MiniBatch& mb : batches)
      flat.insert(flat.end(), mb.indices.begin(), mb.indices.end());
    return flat;
  };
  EXPECT_EQ(run(17), run(17));
  EXPECT_NE(run(17), run(18));
}

TEST(StarTest, EmptyAcquisitionSideGivesEmptyBatches) {
  Buffer buf;
  std::fill(buf.roles.begin(), buf.roles.end(), kCon);
  const StarPlan plan = PlanStar(buf.Inputs(), StarOptions{});
  EXPECT_TRUE(plan.transitions.empty());
  EXPECT_TRUE(plan.fragments.empty());
  StarMiniBatchSampler sampler(plan, 4);
  std::mt19937_64 rng(1);
  std::vector<MiniBatch> batches;
  sampler.NextEpoch(0, rng, &batches);
  ASSERT_EQ(batches.size(), 4u);
  for (const MiniBatch& mb : batches) EXPECT_TRUE(mb.indices.empty());
}

TEST(StarTest, OptionsFromConfigValidateAndShapeErrors) {
  config::StarConfig star;
  const StarOptions o = StarOptions::FromConfig(star);
  EXPECT_DOUBLE_EQ(o.rho_topk, 0.05);
  EXPECT_DOUBLE_EQ(o.rho_star, 0.25);
  EXPECT_DOUBLE_EQ(o.advantage_eps, 1e-8);
  EXPECT_TRUE(o.Validate().ok());
  StarOptions bad = o;
  bad.rho_topk = 0.0;
  EXPECT_NE(bad.Validate().message().find("rho_topk (0.0"), std::string::npos);
  Buffer buf;
  StarInputs in = buf.Inputs();
  in.bins = in.bins.first(5);
  EXPECT_DEATH(PlanStar(in, o), "bins has 5 entries, want 18");
  const std::vector<double> two = {0.5, 0.5};
  EXPECT_DEATH(DifficultyWeights(buf.bins, two, 2, buf.weights), "bin 2 of transition 10");
}

}  // namespace
}  // namespace rgmt::learner
