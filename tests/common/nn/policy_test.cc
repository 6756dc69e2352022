// The whole actor and critic: gradient checks on small configs (double, batch 1 and 5, every
// ablation), shapes at the paper's size, batched == per-sample, and the parallel paths.
#include "common/nn/policy.h"

#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <set>

#include "common/nn/critic.h"
#include "tests/common/nn/gradcheck.h"
#include "tests/common/nn/test_configs.h"

namespace rgmt::nn {
namespace {

using Eigen::MatrixXd;
using Eigen::MatrixXf;
using Eigen::VectorXd;
using Eigen::VectorXf;
using testing::CheckJacobian;
using testing::PaperConfig;
using testing::RandomMatrix;
using testing::RandomObs;
using testing::SmallConfig;
using testing::SmallIo;

constexpr Index kBatches[] = {1, 5};

// Indices of the trained parameters: everything but the input normalisation, whose
// statistics the learner sets (their gradient must be exactly zero).
std::vector<Index> TrainedIndices(const ParamLayout& layout, std::vector<Index>* frozen) {
  std::vector<Index> trained;
  for (const TensorSpec& t : layout.tensors()) {
    const bool norm = t.name.find("input_norm.") != std::string::npos;
    for (Index k = 0; k < t.size(); ++k) (norm ? *frozen : trained).push_back(t.offset + k);
  }
  return trained;
}

// Non-trivial normalisation statistics: mean in [-0.5, 0.5], inv_std in [0.5, 2].
template <typename Net>
void RandomizeNorm(Net* net, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  for (const TensorSpec& t : net->layout().tensors()) {
    if (t.name.find("input_norm.mean") != std::string::npos) {
      for (Index k = 0; k < t.size(); ++k) net->params()[t.offset + k] = u(rng) - 0.5;
    } else if (t.name.find("input_norm.inv_std") != std::string::npos) {
      for (Index k = 0; k < t.size(); ++k) net->params()[t.offset + k] = 0.5 + 1.5 * u(rng);
    }
  }
}

// CheckJacobian over the trained parameters of a network whose full vector is p0; the
// frozen ones must get exactly zero gradient.
::testing::AssertionResult CheckTrained(const ParamLayout& layout, const VectorXd& p0,
                                        const std::function<VectorXd(const VectorXd&)>& f,
                                        const std::function<VectorXd(const VectorXd&)>& vjp) {
  std::vector<Index> frozen;
  const std::vector<Index> trained = TrainedIndices(layout, &frozen);
  auto scatter = [&](const VectorXd& sub) {
    VectorXd p = p0;
    for (size_t k = 0; k < trained.size(); ++k) p[trained[k]] = sub[static_cast<Index>(k)];
    return p;
  };
  VectorXd x0(static_cast<Index>(trained.size()));
  for (size_t k = 0; k < trained.size(); ++k) x0[static_cast<Index>(k)] = p0[trained[k]];
  bool frozen_zero = true;
  auto sub_vjp = [&](const VectorXd& dy) {
    const VectorXd g = vjp(dy);
    for (Index k : frozen) frozen_zero &= g[k] == 0.0;
    VectorXd out(static_cast<Index>(trained.size()));
    for (size_t k = 0; k < trained.size(); ++k) out[static_cast<Index>(k)] = g[trained[k]];
    return out;
  };
  ::testing::AssertionResult r =
      CheckJacobian([&](const VectorXd& x) { return f(scatter(x)); }, sub_vjp, x0);
  if (!r) return r;
  if (!frozen_zero)
    return ::testing::AssertionFailure() << "the input normalisation got a gradient";
  return ::testing::AssertionSuccess();
}

// Checks d[mean; log_std]/d params of the whole actor.
void CheckActor(const config::PolicyConfig& config) {
  const PolicyIo io = SmallIo();
  for (Index batch : kBatches) {
    PolicyT<double> policy(config, io, /*seed=*/3);
    policy.set_fsq_rounding(false);
    // Non-trivial LayerNorm gains and biases, and normalisation statistics.
    policy.params() += RandomMatrix(policy.num_params(), 1, 60, -0.1, 0.1).col(0);
    RandomizeNorm(&policy, 64);
    const VectorXd p0 = policy.params();
    const MatrixXd obs = RandomObs(io, batch, 61);
    const Index a = io.action_dim;
    PolicyT<double>::Cache cache;
    auto f = [&](const VectorXd& p) {
      policy.params() = p;
      MatrixXd mean(a, batch);
      policy.Forward(obs, &cache, mean);
      VectorXd out(a * batch + a);
      out << mean.reshaped(), policy.log_std();
      return out;
    };
    auto vjp = [&](const VectorXd& dy) {
      policy.params() = p0;
      MatrixXd mean(a, batch);
      policy.Forward(obs, &cache, mean);
      VectorXd grads = VectorXd::Zero(p0.size());
      policy.Backward(dy.head(a * batch).reshaped(a, batch), dy.tail(a), &cache, grads);
      return grads;
    };
    EXPECT_TRUE(CheckTrained(policy.layout(), p0, f, vjp)) << "batch " << batch;
  }
}

TEST(PolicyGradcheckTest, WithoutFsq) {
  config::PolicyConfig c = SmallConfig();
  c.set_use_fsq(false);
  CheckActor(c);
}

TEST(PolicyGradcheckTest, WithFsqStraightThrough) { CheckActor(SmallConfig()); }

TEST(PolicyGradcheckTest, UnifiedEncoder) {
  config::PolicyConfig c = SmallConfig();
  c.set_unified_encoder(true);
  CheckActor(c);
}

TEST(PolicyGradcheckTest, OneHistoryBlockTanh) {
  config::PolicyConfig c = SmallConfig();
  c.set_history_layers(1);
  c.set_activation(config::TANH);
  CheckActor(c);
}

TEST(CriticGradcheckTest, Params) {
  for (Index batch : kBatches) {
    CriticT<double> critic(SmallConfig(), /*input_dim=*/6, /*seed=*/4);
    RandomizeNorm(&critic, 65);
    const VectorXd p0 = critic.params();
    const MatrixXd obs = RandomMatrix(6, batch, 62, -2, 2);
    CriticT<double>::Cache cache;
    auto f = [&](const VectorXd& p) {
      critic.params() = p;
      MatrixXd v(1, batch);
      critic.Forward(obs, &cache, v);
      return VectorXd(v.reshaped());
    };
    auto vjp = [&](const VectorXd& dy) {
      critic.params() = p0;
      MatrixXd v(1, batch);
      critic.Forward(obs, &cache, v);
      VectorXd grads = VectorXd::Zero(p0.size());
      critic.Backward(dy.transpose(), &cache, grads);
      return grads;
    };
    EXPECT_TRUE(CheckTrained(critic.layout(), p0, f, vjp)) << "batch " << batch;
  }
}

TEST(PolicyTest, PaperSizeShapesAndTensors) {
  const PolicyIo io;
  auto policy = Policy::Create(config::PolicyConfig(), io, 1);
  ASSERT_TRUE(policy.ok()) << policy.status().ToString();
  const Policy& p = **policy;
  EXPECT_EQ(p.obs_dim(), 1728);
  EXPECT_EQ(io.a_hist_offset(), 640);
  EXPECT_EQ(io.ref_offset(), 930);
  EXPECT_EQ(p.action_dim(), 29);
  std::set<std::string> names;
  for (const TensorSpec& t : p.layout().tensors()) EXPECT_TRUE(names.insert(t.name).second);
  ASSERT_NE(p.layout().Find("actor.0.weight"), nullptr);
  EXPECT_EQ(p.layout().Find("actor.0.weight")->cols, 64 + 29 + 64);
  EXPECT_EQ(p.layout().Find("actor.4.weight")->rows, 29);
  EXPECT_EQ(p.layout().Find("history.pos")->cols, 20);
  EXPECT_EQ(p.layout().Find("command_pos")->cols, 21);
  EXPECT_EQ(p.layout().Find("state_encoder.1.weight")->rows, 64);
  EXPECT_NE(p.layout().Find("history.1.attn.q.weight"), nullptr);
  EXPECT_EQ(p.layout().Find("history.2.attn.q.weight"), nullptr);
  EXPECT_NEAR(p.log_std()(0), 0.0, 1e-7);  // log(init_noise_std = 1)
  MatrixXf mean(29, 3);
  Policy::Cache cache;
  p.Forward(RandomObs(io, 3, 63).cast<float>(), &cache, mean);
  EXPECT_TRUE(mean.allFinite());
  Critic critic(PaperConfig(), 300, 2);
  EXPECT_EQ(
      critic.num_params(),
      (300 + 1) * 1024 + 1025 * 1024 + 1025 * 512 + 513 * 512 + 513 * 1 + 2 * 300);  // + input norm
  EXPECT_EQ(p.layout().Find("actor_input_norm.mean")->rows, 64 + 29);
}

TEST(InputNormTest, NormalisesClampsAndLeavesTheRestAlone) {
  ParamLayout layout;
  InputNorm<float> norm(2, &layout, "n");
  VectorXf params(layout.size());
  norm.Init(params);
  MatrixXf x(3, 2);
  x << 1, 2, 3, 4, 5, 6;
  MatrixXf y = x;
  norm.Apply(params, y);
  EXPECT_EQ(y, x);  // identity at init
  norm.Set(Eigen::Vector2d(1, -1), Eigen::Vector2d(4, 0), params);
  norm.Apply(params, y);
  EXPECT_NEAR(y(0, 0), (1 - 1) / (2 + kNormStdEps), 1e-6);
  EXPECT_NEAR(y(0, 1), (2 - 1) / (2 + kNormStdEps), 1e-6);
  EXPECT_FLOAT_EQ(y(1, 0), static_cast<float>(kNormClip));  // (3 + 1) / 0.01 = 400 -> clamped
  EXPECT_EQ(y.row(2), x.row(2));                            // beyond dim(): untouched
}

TEST(InputNormTest, RunningMomentsMergeBatchesExactly) {
  const MatrixXf a = RandomMatrix(3, 7, 70, -2, 3).cast<float>(),
                 b = RandomMatrix(3, 11, 71, 0, 5).cast<float>();
  RunningMoments m(3);
  m.Add(a);
  m.Add(b);
  MatrixXf all(3, 18);
  all << a, b;
  const Eigen::MatrixXd d = all.cast<double>();
  const Eigen::VectorXd mean = d.rowwise().mean();
  const Eigen::VectorXd var = (d.colwise() - mean).rowwise().squaredNorm() / 18.0;
  EXPECT_EQ(m.count(), 18);
  EXPECT_LT((m.mean() - mean).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((m.variance() - var).cwiseAbs().maxCoeff(), 1e-4);
  RunningMoments r(3);
  ASSERT_TRUE(r.Restore(m.count(), m.State()).ok());
  r.Add(a);
  m.Add(a);
  EXPECT_EQ(r.State(), m.State());  // a restored state goes on bit for bit
  EXPECT_FALSE(r.Restore(1, VectorXf::Zero(5)).ok());
}

TEST(PolicyTest, InitIsSeeded) {
  const Policy a(SmallConfig(), SmallIo(), 5), b(SmallConfig(), SmallIo(), 5),
      c(SmallConfig(), SmallIo(), 6);
  EXPECT_EQ(a.params(), b.params());
  EXPECT_NE(a.params(), c.params());
  EXPECT_NEAR(a.log_std()(0), std::log(0.8f), 1e-6);
}

TEST(PolicyTest, CreateReportsAnInvalidConfig) {
  config::PolicyConfig c;
  c.add_state_encoder_dims(63);
  c.add_state_encoder_dims(64);
  auto policy = Policy::Create(c, PolicyIo(), 1);
  ASSERT_FALSE(policy.ok());
  EXPECT_NE(policy.status().message().find(
                "policy.state_encoder_dims[0] (63) must be 64 (the o_prop size)"),
            std::string::npos)
      << policy.status().ToString();
}

TEST(PolicyTest, BatchedEqualsPerSampleAtPaperSize) {
  const PolicyIo io;
  for (bool unified : {false, true}) {
    config::PolicyConfig c = PaperConfig();
    c.set_unified_encoder(unified);
    Policy policy(c, io, 7);
    policy.ReserveInference(7);
    const MatrixXf obs = RandomObs(io, 7, 64).cast<float>();
    MatrixXf batched(29, 7), single(29, 1);
    policy.ForwardInference(obs, batched);
    for (Index b = 0; b < 7; ++b) {
      policy.ForwardInference(obs.col(b), single);
      const float scale = 1.0f + batched.col(b).cwiseAbs().maxCoeff();
      EXPECT_LT((single.col(0) - batched.col(b)).cwiseAbs().maxCoeff(), 2e-5f * scale)
          << "sample " << b << " unified " << unified;
    }
    // The training path computes the same.
    MatrixXf mean(29, 7);
    Policy::Cache cache;
    policy.Forward(obs, &cache, mean);
    EXPECT_EQ(mean, batched);
  }
}

TEST(PolicyTest, BatchedEqualsPerSampleInDouble) {
  const PolicyT<double> policy(SmallConfig(), SmallIo(), 8);
  const MatrixXd obs = RandomObs(SmallIo(), 9, 65);
  MatrixXd batched(3, 9), single(3, 1);
  PolicyT<double>::Cache cache;
  policy.Forward(obs, &cache, batched);
  for (Index b = 0; b < 9; ++b) {
    policy.Forward(obs.col(b), &cache, single);
    EXPECT_LT((single.col(0) - batched.col(b)).cwiseAbs().maxCoeff(), 1e-12) << b;
  }
}

TEST(PolicyTest, ParallelForwardBackwardIsThreadCountInvariant) {
  const PolicyIo io = SmallIo();
  const PolicyT<double> policy(SmallConfig(), io, 9);
  const Index batch = 37, a = io.action_dim;
  const MatrixXd obs = RandomObs(io, batch, 66);
  const MatrixXd target = RandomMatrix(a, batch, 67);
  // A loss touching mean and log_std: sum_i ||mean_i - target_i||^2 / B + 0.1 sum(log_std).
  PolicyT<double>::LossFn loss = [&](Index begin, const MatIn<double>& mean,
                                     const VecIn<double>& log_std, MatOut<double> dmean,
                                     VecOut<double> dlog_std) {
    const MatrixXd diff = mean - target.middleCols(begin, mean.cols());
    dmean += 2.0 / batch * diff;
    dlog_std.array() += 0.1 * mean.cols() / batch;
    return diff.squaredNorm() / batch + 0.1 * log_std.sum() * mean.cols() / batch;
  };
  ParallelOptions options;
  options.chunk_size = 4;
  options.slots = 3;
  VectorXd g1 = VectorXd::Zero(policy.num_params()), g2 = g1;
  PolicyT<double>::Workspace ws1, ws2;
  options.threads = 1;
  const double l1 = policy.ForwardBackward(obs, loss, g1, options, &ws1);
  options.threads = 2;
  const double l2 = policy.ForwardBackward(obs, loss, g2, options, &ws2);
  EXPECT_EQ(l1, l2);
  EXPECT_EQ(g1, g2);
  // The workspace is reusable: a second call gives the same again.
  VectorXd g3 = VectorXd::Zero(policy.num_params());
  EXPECT_EQ(policy.ForwardBackward(obs, loss, g3, options, &ws2), l1);
  EXPECT_EQ(g3, g1);
  // And it equals one serial pass over the whole batch.
  MatrixXd mean(a, batch);
  PolicyT<double>::Cache cache;
  policy.Forward(obs, &cache, mean);
  MatrixXd dmean = MatrixXd::Zero(a, batch);
  VectorXd dls = VectorXd::Zero(a);
  const double l0 = loss(0, mean, policy.log_std(), dmean, dls);
  VectorXd g0 = VectorXd::Zero(policy.num_params());
  policy.Backward(dmean, dls, &cache, g0);
  EXPECT_NEAR(l0, l1, 1e-12);
  EXPECT_LT((g0 - g1).cwiseAbs().maxCoeff(), 1e-12);
  MatrixXd par(a, batch);
  policy.ForwardParallel(obs, par, options, &ws1);
  EXPECT_LT((par - mean).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(CriticTest, ParallelForwardBackwardIsThreadCountInvariant) {
  const CriticT<double> critic(SmallConfig(), 6, 10);
  const Index batch = 29;
  const MatrixXd obs = RandomMatrix(6, batch, 68);
  CriticT<double>::LossFn loss = [&](Index begin, const VecIn<double>& v, VecOut<double> dv) {
    dv += 2.0 / batch * v;
    return v.squaredNorm() / batch;
  };
  ParallelOptions options;
  options.chunk_size = 5;
  options.slots = 4;
  VectorXd g1 = VectorXd::Zero(critic.num_params()), g2 = g1;
  CriticT<double>::Workspace ws;
  options.threads = 1;
  const double l1 = critic.ForwardBackward(obs, loss, g1, options, &ws);
  options.threads = 2;
  const double l2 = critic.ForwardBackward(obs, loss, g2, options, &ws);
  EXPECT_EQ(l1, l2);
  EXPECT_EQ(g1, g2);
  MatrixXd v(1, batch), vp(1, batch);
  CriticT<double>::Cache cache;
  critic.Forward(obs, &cache, v);
  critic.ForwardParallel(obs, vp, options, &ws);
  EXPECT_LT((v - vp).cwiseAbs().maxCoeff(), 1e-14);
  VectorXd g0 = VectorXd::Zero(critic.num_params());
  critic.Backward(2.0 / batch * v, &cache, g0);
  EXPECT_LT((g0 - g1).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PolicyTest, FlopCountsAtPaperSize) {
  const Policy policy(PaperConfig(), PolicyIo(), 1);
  // The actor MLP alone: 157*1024 + 1024*1024 + 1024*512 + 512*256 + 256*29.
  EXPECT_GT(policy.ForwardMacsPerSample(), 1872128.0);
  EXPECT_LT(policy.ForwardMacsPerSample(), 5e6);
  EXPECT_GT(policy.TrainMacsPerSample(), 2.5 * policy.ForwardMacsPerSample());
}

}  // namespace
}  // namespace rgmt::nn
