// Built with EIGEN_RUNTIME_NO_MALLOC (and rollout_storage.cc compiled into this target with
// it): an Eigen heap allocation inside Add() while malloc is forbidden aborts the test.
#include <gtest/gtest.h>

#include <vector>

#include "learner/rollout_storage.h"

namespace rgmt::learner {
namespace {

TEST(RolloutStorageNoMallocTest, AddAndSetLastValuesAllocateNothing) {
  constexpr int kEnvs = 8;
  constexpr int kSteps = 24;
  RolloutStorage s(kEnvs, kSteps, 40, 50, 29);
  const Eigen::MatrixXf obs = Eigen::MatrixXf::Random(40, kEnvs);
  const Eigen::MatrixXf critic = Eigen::MatrixXf::Random(50, kEnvs);
  const Eigen::MatrixXf act = Eigen::MatrixXf::Random(29, kEnvs);
  const Eigen::MatrixXf heads = Eigen::MatrixXf::Random(3, kEnvs);
  const std::vector<uint8_t> flags(kEnvs, 0);
  const std::vector<int32_t> ids(kEnvs, 3);
  const std::vector<int64_t> version(kEnvs, 1);
  // a flat [E][D] buffer viewed as D x E, as the actor's messages arrive
  std::vector<float> flat_obs(40 * kEnvs, 0.5f);
  const Eigen::Map<const Eigen::MatrixXf> mapped(flat_obs.data(), 40, kEnvs);
  auto add = [&](int t, const MatrixView& actor_obs) {
    s.Add(t, StepBatch{.actor_obs = actor_obs,
                       .critic_obs = critic,
                       .actions = act,
                       .action_mean = act,
                       .action_std = act,
                       .log_prob = heads.row(0),
                       .value = heads.row(1),
                       .reward = heads.row(2),
                       .failure = flags,
                       .timeout = flags,
                       .diverged = flags,
                       .role = flags,
                       .clip = ids,
                       .bin = ids,
                       .policy_version = version});
  };
  Eigen::internal::set_is_malloc_allowed(false);
  for (int t = 0; t < kSteps; ++t) {
    if (t % 2 == 0) {
      add(t, mapped);
    } else {
      add(t, obs);
    }
  }
  s.SetLastValues(heads.row(1));
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_TRUE(s.complete());
  EXPECT_FLOAT_EQ(s.actor_obs()(3, s.Index(0, 2)), 0.5f);
  EXPECT_FLOAT_EQ(s.actor_obs()(3, s.Index(1, 2)), obs(3, 2));
  EXPECT_FLOAT_EQ(s.values()[s.Index(5, 7)], heads(1, 7));
}

}  // namespace
}  // namespace rgmt::learner
