#include "tests/learner/tiny_learner.h"

#include <random>

#include "common/nn/gaussian.h"
#include "common/util/log.h"

namespace rgmt::learner::tiny {

nn::PolicyIo TinyIo() {
  nn::PolicyIo io;
  io.history_length = 2;
  io.ref_tokens = 3;
  io.prop_dim = 5;
  io.action_dim = 3;
  io.ref_dim = 4;
  return io;
}

config::RunConfig TinyConfig(config::Variant variant) {
  config::RunConfig c;
  c.set_seed(7);
  c.set_variant(variant);
  c.mutable_ppo()->set_horizon(kHorizon);
  c.mutable_ppo()->set_num_mini_batches(2);
  c.mutable_ppo()->set_num_epochs(2);
  c.mutable_runtime()->set_threads(1);
  config::PolicyConfig* p = c.mutable_policy();
  for (int d : {5, 8, 8}) p->add_state_encoder_dims(d);
  for (int d : {3, 8, 8}) p->add_action_encoder_dims(d);
  for (int d : {4, 8, 8}) p->add_command_encoder_dims(d);
  for (int d : {16}) p->add_actor_hidden_dims(d);
  for (int d : {16}) p->add_critic_hidden_dims(d);
  p->set_history_layers(1);
  p->set_history_heads(2);
  p->set_history_ff_dim(8);
  p->set_cross_attention_heads(2);
  p->set_fsq_tokens(2);
  p->set_fsq_token_dim(4);
  return c;
}

LearnerOptions TinyOptions(config::Variant variant, int64_t inspect, std::string path) {
  LearnerOptions o;
  o.config = TinyConfig(variant);
  o.io = TinyIo();
  o.critic_dim = kCritic;
  o.num_envs = kEnvs;
  o.num_acquisition_bins = 4;
  o.inspect_update = inspect;
  o.inspect_path = path;
  return o;
}

std::unique_ptr<PpoLearner> MakeLearner(config::Variant variant, int64_t inspect,
                                        std::string path) {
  StatusOr<std::unique_ptr<PpoLearner>> l =
      PpoLearner::Create(TinyOptions(variant, inspect, std::move(path)));
  RGMT_CHECK(l.ok()) << l.status().message();
  return std::move(l).value();
}

void FillRollout(PpoLearner* l, uint64_t seed, Eigen::MatrixXf* last_critic) {
  RolloutStorage& s = l->storage();
  s.Clear();
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0, 1);
  const nn::Policy& p = l->policy();
  const int obs = p.obs_dim(), A = p.action_dim();
  Eigen::MatrixXf o(obs, kEnvs), c(kCritic, kEnvs), mean(A, kEnvs), noise(A, kEnvs), act(A, kEnvs);
  Eigen::VectorXf logp(kEnvs), rew(kEnvs), zero = Eigen::VectorXf::Zero(kEnvs);
  Eigen::MatrixXf stdm = p.log_std().array().exp().matrix().replicate(1, kEnvs);
  nn::Policy inf(p.config(), p.io(), 0);
  inf.params() = p.params();
  for (int t = 0; t < kHorizon; ++t) {
    for (int i = 0; i < o.size(); ++i) o.data()[i] = n(rng);
    for (int i = 0; i < c.size(); ++i) c.data()[i] = n(rng);
    for (int i = 0; i < noise.size(); ++i) noise.data()[i] = n(rng);
    inf.ForwardInference(o, mean);
    nn::GaussianSample<float>(mean, p.log_std(), noise, act);
    nn::GaussianLogProb<float>(mean, p.log_std(), act, logp);
    for (int e = 0; e < kEnvs; ++e)
      rew[e] = 0.1f * act(0, e) - 0.05f * act.col(e).squaredNorm() + 0.01f * c(0, e);
    std::vector<uint8_t> fail(kEnvs, 0), to(kEnvs, 0), div(kEnvs, 0), role(kEnvs, 0);
    std::vector<int32_t> clip(kEnvs, 0), bin(kEnvs);
    std::vector<int64_t> ver(kEnvs, l->version());
    for (int e = 0; e < kEnvs; ++e) {
      fail[e] = (t == 3 && e % 3 == 0) || (t == 6 && e == 1);
      to[e] = t == 5 && e == 2;
      role[e] = e >= kEnvs - 2 ? 1 : 0;
      // Consolidation bins index their own (larger) layout, outside the acquisition table.
      bin[e] = role[e] ? 10 + t : (t + e) % 4;
    }
    s.Add(t, {o, c, act, mean, stdm, logp, zero, rew, fail, to, div, role, clip, bin, ver});
  }
  last_critic->resize(kCritic, kEnvs);
  for (int i = 0; i < last_critic->size(); ++i) last_critic->data()[i] = n(rng);
}

}  // namespace rgmt::learner::tiny
