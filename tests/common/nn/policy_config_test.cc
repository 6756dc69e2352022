#include "common/nn/policy_config.h"

#include <gtest/gtest.h>

#include <google/protobuf/util/message_differencer.h>

namespace rgmt::nn {
namespace {

std::vector<int> Dims(const google::protobuf::RepeatedField<int32_t>& f) {
  return std::vector<int>(f.begin(), f.end());
}

TEST(PolicyConfigTest, DefaultsAreThePapers) {
  config::PolicyConfig c;
  ApplyPolicyDefaults(&c);
  EXPECT_EQ(Dims(c.state_encoder_dims()), (std::vector<int>{64, 128, 64}));
  EXPECT_EQ(Dims(c.action_encoder_dims()), (std::vector<int>{29, 64, 64}));
  EXPECT_EQ(Dims(c.command_encoder_dims()), (std::vector<int>{38, 128, 64}));
  EXPECT_EQ(Dims(c.actor_hidden_dims()), (std::vector<int>{1024, 1024, 512, 256}));
  EXPECT_EQ(Dims(c.critic_hidden_dims()), (std::vector<int>{1024, 1024, 512, 512}));
  EXPECT_TRUE(c.has_fsq_levels());
  EXPECT_EQ(c.fsq_levels(), 7);
  EXPECT_EQ(c.activation(), config::ELU);
  EXPECT_TRUE(ValidatePolicyConfig(c, PolicyIo()).ok());
  // Idempotent, and an unset field compares equal to its explicit default afterwards.
  config::PolicyConfig again = c;
  ApplyPolicyDefaults(&again);
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(c, again));
}

TEST(PolicyConfigTest, KeepsGivenDims) {
  config::PolicyConfig c;
  c.add_actor_hidden_dims(256);
  ApplyPolicyDefaults(&c);
  EXPECT_EQ(Dims(c.actor_hidden_dims()), (std::vector<int>{256}));
}

config::PolicyConfig Defaults() {
  config::PolicyConfig c;
  ApplyPolicyDefaults(&c);
  return c;
}

std::string Error(const config::PolicyConfig& c, const PolicyIo& io = PolicyIo()) {
  const Status s = ValidatePolicyConfig(c, io);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  return s.message();
}

TEST(PolicyConfigTest, RejectsSizesThatDoNotFitTheObservation) {
  config::PolicyConfig c = Defaults();
  c.set_state_encoder_dims(0, 63);
  EXPECT_EQ(Error(c), "policy.state_encoder_dims[0] (63) must be 64 (the o_prop size)");
  c = Defaults();
  c.set_action_encoder_dims(0, 12);
  EXPECT_EQ(Error(c), "policy.action_encoder_dims[0] (12) must be 29 (the action size)");
  c = Defaults();
  PolicyIo io;
  io.ref_dim = 40;
  EXPECT_EQ(Error(c, io),
            "policy.command_encoder_dims[0] (38) must be 40 (the reference token size)");
  io = PolicyIo();
  io.history_length = 0;
  EXPECT_EQ(Error(c, io), "policy io history_length (0) must be >= 1");
}

TEST(PolicyConfigTest, RejectsInconsistentNetworks) {
  config::PolicyConfig c = Defaults();
  c.set_action_encoder_dims(2, 32);
  EXPECT_EQ(Error(c),
            "policy.action_encoder_dims[2] (32) must equal policy.state_encoder_dims[2] (64) "
            "(the token size)");
  c.set_unified_encoder(true);  // the action encoder is not used then
  EXPECT_TRUE(ValidatePolicyConfig(c, PolicyIo()).ok());
  c = Defaults();
  c.set_history_heads(5);
  EXPECT_EQ(Error(c), "policy.history_heads (5) must divide the token size 64");
  c = Defaults();
  c.set_fsq_token_dim(16);
  EXPECT_EQ(Error(c),
            "policy.fsq_tokens * policy.fsq_token_dim (2 * 16) must equal the token size 64");
  c.set_use_fsq(false);
  EXPECT_TRUE(ValidatePolicyConfig(c, PolicyIo()).ok());
  c = Defaults();
  c.clear_state_encoder_dims();
  c.add_state_encoder_dims(64);
  EXPECT_EQ(Error(c), "policy.state_encoder_dims has 1 entries, must have >= 2");
  c = Defaults();
  c.set_actor_hidden_dims(1, 0);
  EXPECT_EQ(Error(c), "policy.actor_hidden_dims[1] (0) must be >= 1");
  c = Defaults();
  c.set_history_layers(0);
  EXPECT_EQ(Error(c), "policy.history_layers (0) must be in [1, 16]");
  c = Defaults();
  c.set_fsq_levels(1);
  EXPECT_EQ(Error(c), "policy.fsq_levels (1) must be in [2, 256]");
}

}  // namespace
}  // namespace rgmt::nn
