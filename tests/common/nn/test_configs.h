// Small policy configs for the gradient checks and the paper's for shape checks.
#ifndef RGMT_TESTS_COMMON_NN_TEST_CONFIGS_H_
#define RGMT_TESTS_COMMON_NN_TEST_CONFIGS_H_

#include <Eigen/Core>

#include "common/nn/policy_config.h"
#include "proto/config.pb.h"
#include "tests/common/nn/gradcheck.h"

namespace rgmt::nn::testing {

// H = 3, 3 reference tokens, o_prop 5, action 3, reference token 4: obs_dim 36.
inline PolicyIo SmallIo() {
  PolicyIo io;
  io.history_length = 3;
  io.ref_tokens = 3;
  io.prop_dim = 5;
  io.action_dim = 3;
  io.ref_dim = 4;
  return io;
}

// Token size 8, 2 history blocks of 2 heads, FSQ 2 x 4 dims with 5 levels.
inline config::PolicyConfig SmallConfig() {
  config::PolicyConfig c;
  for (int d : {5, 7, 8}) c.add_state_encoder_dims(d);
  for (int d : {3, 6, 8}) c.add_action_encoder_dims(d);
  for (int d : {4, 6, 8}) c.add_command_encoder_dims(d);
  for (int d : {9, 7}) c.add_actor_hidden_dims(d);
  for (int d : {10, 6}) c.add_critic_hidden_dims(d);
  c.set_history_layers(2);
  c.set_history_heads(2);
  c.set_history_ff_dim(10);
  c.set_cross_attention_heads(2);
  c.set_fsq_tokens(2);
  c.set_fsq_token_dim(4);
  c.set_fsq_levels(5);
  c.set_init_noise_std(0.8);
  ApplyPolicyDefaults(&c);
  return c;
}

inline config::PolicyConfig PaperConfig() {
  config::PolicyConfig c;
  ApplyPolicyDefaults(&c);
  return c;
}

// A batch of observations with entries in [-1, 1).
inline Eigen::MatrixXd RandomObs(const PolicyIo& io, Eigen::Index batch, uint64_t seed) {
  return RandomMatrix(io.obs_dim(), batch, seed);
}

}  // namespace rgmt::nn::testing

#endif  // RGMT_TESTS_COMMON_NN_TEST_CONFIGS_H_
