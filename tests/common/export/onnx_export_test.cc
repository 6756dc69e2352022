// rgmt export (common/export/onnx_export.h), checked by the real tools: the ONNX reference
// checker and strict shape inference (Debian's python3-onnx) and ONNX Runtime (npm
// onnxruntime-node, installed by deploy/test.sh), against Policy::ForwardInference on
// observations recorded from real MuJoCo rollouts, for the small config, the paper config
// and both architecture ablations.
#include "common/export/onnx_export.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cmath>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>

#include "common/config/config.h"
#include "common/env/env.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/nn/network_io.h"
#include "common/sim/model.h"
#include "common/util/files.h"
#include "onnx/onnx.pb.h"
#include "tests/testing/testing.h"

namespace rgmt::exporter {
namespace {

using nn::Index;

struct Case {
  const char* name;
  const char* config;  // relative to the source tree; "" = the embedded (paper) defaults
};
const Case kCases[] = {
    {"small", "deploy/configs/small.textproto"},
    {"paper", ""},
    {"unified_encoder", "deploy/configs/experiments/unified_encoder.textproto"},
    {"no_fsq", "deploy/configs/experiments/no_fsq.textproto"},
};

config::RunConfig LoadConfig(const std::string& relative) {
  StatusOr<config::RunConfig> cfg =
      config::LoadRunConfig(relative.empty() ? "" : std::string(RGMT_SOURCE_DIR) + "/" + relative);
  RGMT_CHECK(cfg.ok()) << cfg.status().ToString();
  return *cfg;
}

nn::PolicyIo IoOf(const config::RunConfig& cfg) {
  nn::PolicyIo io;
  io.history_length = cfg.env().observation().history_length();
  io.ref_tokens = 2 * cfg.env().observation().ref_half_window() + 1;
  return io;
}

// A policy whose every tensor differs from its initialisation (LayerNorm gains and shifts,
// positional embeddings, the input normalisation), so that a mis-wired tensor shows.
std::unique_ptr<nn::Policy> MakePolicy(const config::RunConfig& cfg, uint64_t seed) {
  StatusOr<std::unique_ptr<nn::Policy>> p = nn::Policy::Create(cfg.policy(), IoOf(cfg), seed);
  RGMT_CHECK(p.ok()) << p.status().ToString();
  std::unique_ptr<nn::Policy> policy = std::move(p).value();
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal;
  for (const nn::TensorSpec& t : policy->layout().tensors()) {
    auto v = policy->params().segment(t.offset, t.size());
    if (t.name == "log_std") continue;
    if (t.name.ends_with(".inv_std")) {
      for (Index i = 0; i < v.size(); ++i) v[i] = std::exp(0.5f * normal(rng));
      continue;
    }
    const float rms = std::max(0.05f, std::sqrt(v.squaredNorm() / static_cast<float>(v.size())));
    for (Index i = 0; i < v.size(); ++i) v[i] += 0.3f * rms * normal(rng);
  }
  return policy;
}

// Actor observations from rollouts of `policy` in the real environment (shipped motions,
// the config's randomisation), `steps` policy steps of `envs` environments.
Eigen::MatrixXf RecordObservations(const config::RunConfig& cfg, nn::Policy* policy, int envs,
                                   int steps) {
  StatusOr<motion::MotionLibrary> lib = motion::LoadConfiguredLibrary(cfg.motions());
  RGMT_CHECK(lib.ok()) << lib.status().ToString();
  auto library = std::make_shared<const motion::MotionLibrary>(std::move(lib).value());
  env::EnvOptions o;
  o.env = cfg.env();
  o.sampling = cfg.sampling();
  o.num_envs = envs;
  o.seed = 3;
  StatusOr<std::unique_ptr<env::BatchedEnv>> e =
      env::BatchedEnv::Create(o, library, motion::AllClips(*library), {});
  RGMT_CHECK(e.ok()) << e.status().ToString();
  env::BatchedEnv& env = **e;
  env.Reset();
  Eigen::MatrixXf obs(policy->obs_dim(), static_cast<Index>(envs) * steps);
  Eigen::MatrixXf mean(policy->action_dim(), envs);
  for (int k = 0; k < steps; ++k) {
    obs.middleCols(static_cast<Index>(k) * envs, envs) = env.actor_obs();
    policy->ForwardInference(env.actor_obs(), mean);
    env.Step(mean);
  }
  return obs;
}

// The FSQ input after bounding, before rounding, exactly as nn/fsq.cc computes it.
Eigen::MatrixXf Bounded(const nn::Policy& policy, const Eigen::MatrixXf& obs) {
  nn::Policy::Cache cache;
  Eigen::MatrixXf mean(policy.action_dim(), obs.cols());
  policy.Forward(obs, &cache, mean);
  const Index dim =
      policy.config().state_encoder_dims(policy.config().state_encoder_dims_size() - 1);
  const int levels = policy.config().fsq_levels();
  const double half_l_d = (levels - 1) * (1.0 + 1e-3) / 2.0;
  const double offset_d = levels % 2 == 0 ? 0.5 : 0.0;
  const float half_l = static_cast<float>(half_l_d), offset = static_cast<float>(offset_d);
  const float shift = static_cast<float>(std::atanh(offset_d / half_l_d));
  Eigen::MatrixXf u = cache.u.View(dim, obs.cols());
  return ((u.array() + shift).tanh() * half_l - offset).matrix();
}

// Shifts the cross-attention's output bias so that FSQ dimension j of sample j (j < count)
// lands on a rounding boundary (a half-integer after bounding): the recorded set then holds
// observations on which the two runtimes' last-bit differences decide a level.
void PlaceOnBoundaries(nn::Policy* policy, const Eigen::MatrixXf& obs, int count) {
  nn::Policy::Cache cache;
  Eigen::MatrixXf mean(policy->action_dim(), obs.cols());
  policy->Forward(obs, &cache, mean);
  const config::PolicyConfig& pc = policy->config();
  const Index dim = pc.state_encoder_dims(pc.state_encoder_dims_size() - 1);
  const int levels = pc.fsq_levels();
  const double half_l = (levels - 1) * (1.0 + 1e-3) / 2.0;
  const double offset = levels % 2 == 0 ? 0.5 : 0.0;
  const double shift = std::atanh(offset / half_l);
  const nn::TensorSpec* bias = policy->layout().Find("cross.out.bias");
  ASSERT_NE(bias, nullptr);
  const auto u = cache.u.View(dim, obs.cols());
  for (int j = 0; j < count && j < dim; ++j) {
    const double z = u(j, j);
    const double b = std::tanh(z + shift) * half_l - offset;
    const double lim = std::floor(half_l - offset) - 1.5;  // well inside the range
    const double target = std::clamp(std::floor(b) + 0.5, -lim, lim);
    const double z_star = std::atanh((target + offset) / half_l) - shift;
    policy->params()[bias->offset + j] += static_cast<float>(z_star - z);
  }
}

std::string ReadBinary(const std::string& path) {
  StatusOr<std::string> bytes = ReadFile(path);
  RGMT_CHECK(bytes.ok()) << bytes.status().ToString();
  return *bytes;
}

Eigen::MatrixXf ReadMatrix(const std::string& path, Index rows_per_col, Index cols) {
  const std::string bytes = ReadBinary(path);
  RGMT_CHECK(static_cast<Index>(bytes.size()) == rows_per_col * cols * 4)
      << path << ": " << bytes.size() << " bytes, want " << rows_per_col * cols * 4;
  Eigen::MatrixXf m(rows_per_col, cols);
  std::memcpy(m.data(), bytes.data(), bytes.size());
  return m;
}

std::string Metadata(const onnx::ModelProto& model, const std::string& key) {
  for (const onnx::StringStringEntryProto& e : model.metadata_props()) {
    if (e.key() == key) return e.value();
  }
  return "";
}

TEST(OnnxExport, ModelStructureAndMetadata) {
  const config::RunConfig cfg = LoadConfig("deploy/configs/small.textproto");
  std::unique_ptr<nn::Policy> policy = MakePolicy(cfg, 1);
  StatusOr<std::string> bytes = PolicyToOnnx(*policy, cfg);
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  onnx::ModelProto model;
  ASSERT_TRUE(model.ParseFromString(*bytes));
  EXPECT_EQ(model.ir_version(), kOnnxIrVersion);
  ASSERT_EQ(model.opset_import_size(), 1);
  EXPECT_EQ(model.opset_import(0).version(), kOnnxOpset);
  const onnx::GraphProto& g = model.graph();
  ASSERT_EQ(g.input_size(), 1);
  EXPECT_EQ(g.input(0).name(), kOnnxInput);
  EXPECT_EQ(g.input(0).type().tensor_type().shape().dim(1).dim_value(), policy->obs_dim());
  ASSERT_EQ(g.output_size(), 1);
  EXPECT_EQ(g.output(0).name(), kOnnxOutput);
  EXPECT_EQ(g.output(0).type().tensor_type().shape().dim(1).dim_value(), 29);
  // Every parameter but log_std is an initializer holding the policy's values.
  std::set<std::string> exported;
  for (const onnx::TensorProto& t : g.initializer()) {
    const nn::TensorSpec* spec = policy->layout().Find(t.name());
    if (spec == nullptr) continue;
    exported.insert(t.name());
    ASSERT_EQ(t.raw_data().size(), static_cast<size_t>(spec->size()) * 4) << t.name();
    EXPECT_EQ(std::memcmp(t.raw_data().data(), policy->params().data() + spec->offset,
                          t.raw_data().size()),
              0)
        << t.name();
  }
  for (const nn::TensorSpec& t : policy->layout().tensors()) {
    EXPECT_EQ(exported.count(t.name), t.name == "log_std" ? 0u : 1u) << t.name;
  }
  // Metadata a deploy stack reads: joint order, gains and scales of env::PdGains, layout.
  const env::PdGains gains = env::PdGains::FromConfig(cfg.env().control());
  const std::string joints = Metadata(model, "joint_names");
  EXPECT_EQ(joints.substr(0, 26), "left_hip_pitch_joint,left_");
  EXPECT_EQ(std::count(joints.begin(), joints.end(), ','), 28);
  std::istringstream kp(Metadata(model, "joint_stiffness")), scale(Metadata(model, "action_scale"));
  for (int j = 0; j < sim::kNumJoints; ++j) {
    std::string a, b;
    ASSERT_TRUE(std::getline(kp, a, ',') && std::getline(scale, b, ',')) << "joint " << j;
    EXPECT_NEAR(std::stod(a), gains.kp[j], 1e-6 * gains.kp[j]) << "joint " << j;
    EXPECT_NEAR(std::stod(b), gains.action_scale[j], 1e-6 * gains.action_scale[j]) << "joint " << j;
  }
  EXPECT_EQ(Metadata(model, "policy_rate_hz"), "50");
  EXPECT_EQ(Metadata(model, "obs_dim"), std::to_string(policy->obs_dim()));
  EXPECT_EQ(Metadata(model, "observation_layout"),
            "prop_history:0:640,action_history:640:290,reference:930:798");
  EXPECT_EQ(Metadata(model, "config"), config::ToText(cfg));
  EXPECT_FALSE(Metadata(model, "rgmt_version").empty());
}

TEST(OnnxExport, RefusesAConfigOfAnotherObservationLayout) {
  const config::RunConfig cfg = LoadConfig("deploy/configs/small.textproto");
  std::unique_ptr<nn::Policy> policy = MakePolicy(cfg, 1);
  config::RunConfig other = cfg;
  other.mutable_env()->mutable_observation()->set_history_length(5);
  testing::TempDir dir;
  const std::string path = dir.File("p.onnx");
  const Status s = ExportPolicyOnnx(*policy, other, path);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("history_length 5"), std::string::npos) << s.message();
  EXPECT_FALSE(std::filesystem::exists(path));
}

// `rgmt export` takes RUN/config.textproto beside RUN/checkpoints/CKPT; bad input exits 2
// and leaves no file.
TEST(OnnxExport, CommandUsesTheRunConfigBesideTheCheckpointAndRefusesBadInput) {
  config::RunConfig cfg = LoadConfig("deploy/configs/small.textproto");
  cfg.mutable_env()->mutable_control()->set_action_scale(0.5);
  std::unique_ptr<nn::Policy> policy = MakePolicy(cfg, 2);
  testing::TempDir dir;
  ASSERT_TRUE(MakeDirs(dir.File("run/checkpoints")).ok());
  testing::WriteText(dir.File("run/config.textproto"), config::ToText(cfg));
  const std::string ckpt = dir.File("run/checkpoints/latest.rgmtw");
  ASSERT_TRUE(nn::SavePolicy(ckpt, *policy, nullptr).ok());
  const std::string out = dir.File("policy.onnx");
  auto [rc, text] = testing::RunCommand(testing::BinPath("rgmt") + " export --checkpoint " + ckpt +
                                        " --onnx " + out);
  ASSERT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("run/config.textproto"), std::string::npos) << text;
  onnx::ModelProto model;
  ASSERT_TRUE(model.ParseFromString(ReadBinary(out)));
  EXPECT_EQ(Metadata(model, "config"), config::ToText(cfg));
  const env::PdGains gains = env::PdGains::FromConfig(cfg.env().control());
  EXPECT_NEAR(std::stod(Metadata(model, "action_scale")), gains.action_scale[0],
              1e-6 * gains.action_scale[0]);

  // A truncated checkpoint: exit 2, the file named, no output written.
  const std::string bytes = ReadBinary(ckpt);
  const std::string bad = dir.File("bad.rgmtw");
  testing::WriteText(bad, bytes.substr(0, bytes.size() / 2));
  const std::string bad_out = dir.File("bad.onnx");
  auto [bad_rc, bad_text] = testing::RunCommand(testing::BinPath("rgmt") + " export --checkpoint " +
                                                bad + " --onnx " + bad_out);
  EXPECT_EQ(bad_rc, 2) << bad_text;
  EXPECT_NE(bad_text.find("bad.rgmtw"), std::string::npos) << bad_text;
  EXPECT_FALSE(std::filesystem::exists(bad_out));
}

// The tools: python3-onnx and onnxruntime-node. A missing tool fails (deploy/test.sh installs
// both); it is never a silent skip.
class OnnxRuntimeTest : public ::testing::TestWithParam<Case> {};

TEST_P(OnnxRuntimeTest, CheckerAcceptsAndOnnxRuntimeMatchesForwardInference) {
  const Case& c = GetParam();
  const config::RunConfig cfg = LoadConfig(c.config);
  std::unique_ptr<nn::Policy> policy = MakePolicy(cfg, 11);
  const int envs = 8, steps = 16;
  Eigen::MatrixXf obs = RecordObservations(cfg, policy.get(), envs, steps);
  const bool fsq = policy->config().use_fsq();
  constexpr int kBoundary = 6;
  if (fsq) PlaceOnBoundaries(policy.get(), obs, kBoundary);
  const Index n = obs.cols(), d = policy->obs_dim(), a = policy->action_dim();
  Eigen::MatrixXf mean(a, n);
  policy->ForwardInference(obs, mean);

  testing::TempDir dir;
  const std::string model = dir.File(std::string(c.name) + ".onnx");
  ASSERT_TRUE(ExportPolicyOnnx(*policy, cfg, model).ok());
  // With the bounded FSQ input as a second output, to explain any disagreement.
  StatusOr<std::string> bytes = PolicyToOnnx(*policy, cfg);
  ASSERT_TRUE(bytes.ok());
  onnx::ModelProto debug;
  ASSERT_TRUE(debug.ParseFromString(*bytes));
  if (fsq) {
    onnx::ValueInfoProto* out = debug.mutable_graph()->add_output();
    out->set_name("fsq.bounded");
    auto* t = out->mutable_type()->mutable_tensor_type();
    t->set_elem_type(onnx::TensorProto::FLOAT);
  }
  const std::string debug_model = dir.File("debug.onnx");
  ASSERT_TRUE(WriteFileAtomic(debug_model, debug.SerializeAsString()).ok());

  // 1. The reference checker and strict shape inference.
  auto [check_rc, check_out] = testing::RunCommand(std::string(RGMT_SYSTEM_PYTHON3) + " " +
                                                   RGMT_EXPORT_TOOLS + "/check_onnx.py " + model);
  ASSERT_EQ(check_rc, 0) << check_out;
  EXPECT_NE(check_out.find("\"output_shapes\": {\"actions\": [\"batch\", 29]}"), std::string::npos)
      << check_out;
  EXPECT_NE(check_out.find("\"opset\": 17"), std::string::npos) << check_out;

  // 2. ONNX Runtime on the recorded observations.
  const std::string obs_path = dir.File("obs.bin");
  ASSERT_TRUE(WriteFileAtomic(obs_path, std::string_view(reinterpret_cast<const char*>(obs.data()),
                                                         obs.size() * 4))
                  .ok());
  const std::string prefix = dir.File("ort");
  auto [ort_rc, ort_out] =
      testing::RunCommand("NODE_PATH=" + std::string(RGMT_NODE_MODULES) + " node " +
                          RGMT_EXPORT_TOOLS + "/ort_run.js " + debug_model + " " + obs_path + " " +
                          std::to_string(n) + " " + std::to_string(d) + " " + prefix);
  ASSERT_EQ(ort_rc, 0) << ort_out << "\n(onnxruntime-node missing? deploy/test.sh installs it into "
                       << RGMT_NODE_MODULES << ")";
  const Eigen::MatrixXf ort = ReadMatrix(prefix + ".actions.bin", a, n);

  // 3. Agreement: normwise relative error <= 1e-5 per sample, unless an FSQ level differs
  // between the runtimes, and then only where rgmt's bounded value is within float noise of a
  // rounding boundary.
  const Index dim =
      policy->config().state_encoder_dims(policy->config().state_encoder_dims_size() - 1);
  Eigen::MatrixXf ours_b, ort_b;
  if (fsq) {
    ours_b = Bounded(*policy, obs);
    ort_b = ReadMatrix(prefix + ".fsq.bounded.bin", dim, n);
  }
  double worst = 0;
  int on_boundary = 0, flipped = 0;
  for (Index s = 0; s < n; ++s) {
    const double scale = std::max(1e-6f, mean.col(s).cwiseAbs().maxCoeff());
    const double rel = (ort.col(s) - mean.col(s)).cwiseAbs().maxCoeff() / scale;
    double margin = 1;  // distance of the nearest bounded value to a half-integer
    bool flip = false;
    if (fsq) {
      for (Index j = 0; j < dim; ++j) {
        const double b = ours_b(j, s);
        margin = std::min(margin, std::abs(b - std::floor(b) - 0.5));
        if (std::rint(ours_b(j, s)) != std::rint(ort_b(j, s))) {
          flip = true;
          EXPECT_LT(std::abs(b - std::floor(b) - 0.5), 1e-4)
              << c.name << " sample " << s << " dim " << j << ": the runtimes round " << b
              << " and " << ort_b(j, s) << " differently away from a boundary";
        }
      }
    }
    on_boundary += margin < 1e-4;
    if (flip) {
      ++flipped;  // one level apart by construction of the inputs: explained, not an error
      continue;
    }
    worst = std::max(worst, rel);
    EXPECT_LE(rel, 1e-5) << c.name << " sample " << s << ": |onnx - rgmt| / |rgmt| = " << rel;
  }
  if (fsq) {
    EXPECT_GE(on_boundary, kBoundary)
        << c.name << ": the boundary samples did not land on boundaries";
  }
  std::cout << "[ onnx ] " << c.name << ": " << n
            << " recorded observations, max normwise relative error " << worst << ", "
            << on_boundary << " on an FSQ rounding boundary (" << flipped
            << " rounded to another level by ONNX Runtime)\n"
            << "         checker: " << check_out << "         ort: " << ort_out;
}

INSTANTIATE_TEST_SUITE_P(Configs, OnnxRuntimeTest, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(info.param.name);
                         });

}  // namespace
}  // namespace rgmt::exporter
