#include "common/config/config.h"

#include <gtest/gtest.h>

#include <google/protobuf/text_format.h>

#include <filesystem>

#include "proto/options.pb.h"
#include "tests/testing/testing.h"

namespace rgmt::config {
namespace {

std::string Error(const std::string& text, const std::vector<std::string>& sets = {}) {
  StatusOr<RunConfig> c = ParseRunConfig(text, "run.textproto", sets);
  EXPECT_FALSE(c.ok()) << text;
  return c.ok() ? "" : c.status().message();
}

TEST(ConfigTest, DefaultsAreThePapersValues) {
  StatusOr<RunConfig> c = ParseRunConfig("", "empty");
  ASSERT_TRUE(c.ok()) << c.status().message();
  // Table "Architecture and Optimization Hyperparameters".
  EXPECT_EQ(c->ppo().horizon(), 24);
  EXPECT_EQ(c->ppo().num_epochs(), 5);
  EXPECT_EQ(c->ppo().num_mini_batches(), 4);
  EXPECT_DOUBLE_EQ(c->ppo().learning_rate(), 1e-3);
  EXPECT_EQ(c->ppo().schedule(), ADAPTIVE_KL);
  EXPECT_DOUBLE_EQ(c->ppo().desired_kl(), 0.01);
  EXPECT_DOUBLE_EQ(c->ppo().gamma(), 0.99);
  EXPECT_DOUBLE_EQ(c->ppo().gae_lambda(), 0.95);
  EXPECT_DOUBLE_EQ(c->ppo().clip_param(), 0.2);
  EXPECT_DOUBLE_EQ(c->ppo().entropy_coef(), 0.005);
  EXPECT_DOUBLE_EQ(c->pace().xi(), 0.8);
  EXPECT_EQ(std::vector<int>(c->policy().state_encoder_dims().begin(),
                             c->policy().state_encoder_dims().end()),
            (std::vector<int>{64, 128, 64}));
  EXPECT_EQ(std::vector<int>(c->policy().action_encoder_dims().begin(),
                             c->policy().action_encoder_dims().end()),
            (std::vector<int>{29, 64, 64}));
  EXPECT_EQ(std::vector<int>(c->policy().command_encoder_dims().begin(),
                             c->policy().command_encoder_dims().end()),
            (std::vector<int>{38, 128, 64}));
  EXPECT_EQ(std::vector<int>(c->policy().actor_hidden_dims().begin(),
                             c->policy().actor_hidden_dims().end()),
            (std::vector<int>{1024, 1024, 512, 256}));
  EXPECT_EQ(std::vector<int>(c->policy().critic_hidden_dims().begin(),
                             c->policy().critic_hidden_dims().end()),
            (std::vector<int>{1024, 1024, 512, 512}));
  // PACE.
  EXPECT_DOUBLE_EQ(c->pace().beta(), 0.99);
  EXPECT_DOUBLE_EQ(c->pace().lambda_base(), 0.3);
  EXPECT_DOUBLE_EQ(c->pace().kappa(), 5.0);
  EXPECT_DOUBLE_EQ(c->pace().rho_ref(), 0.6);
  // STAR.
  EXPECT_DOUBLE_EQ(c->star().rho_topk(), 0.05);
  EXPECT_DOUBLE_EQ(c->star().rho_star(), 0.25);
  // Reward table.
  const RewardConfig& r = c->env().reward();
  EXPECT_DOUBLE_EQ(r.anchor_orientation_weight(), 0.5);
  EXPECT_DOUBLE_EQ(r.body_position_weight(), 1.0);
  EXPECT_DOUBLE_EQ(r.action_rate_weight(), -0.1);
  EXPECT_DOUBLE_EQ(r.joint_limit_weight(), -10.0);
  EXPECT_DOUBLE_EQ(r.undesired_contacts_weight(), -0.1);
  EXPECT_DOUBLE_EQ(r.feet_slip_weight(), -0.1);
  // Randomization table (a sample of rows).
  const RandomizationConfig& dr = c->env().randomization();
  EXPECT_DOUBLE_EQ(dr.friction_min(), 0.10);
  EXPECT_DOUBLE_EQ(dr.friction_max(), 1.75);
  EXPECT_DOUBLE_EQ(dr.added_base_mass_min_kg(), -3);
  EXPECT_DOUBLE_EQ(dr.added_base_mass_max_kg(), 6);
  EXPECT_DOUBLE_EQ(dr.armature_scale_max(), 1.05);
  EXPECT_DOUBLE_EQ(dr.noise_joint_velocity_radps(), 0.5);
  EXPECT_DOUBLE_EQ(dr.command_angular_velocity_radps(), 0.52);
  // Control, termination, stratification.
  EXPECT_DOUBLE_EQ(c->env().control().physics_dt_s(), 0.002);
  EXPECT_EQ(c->env().control().decimation(), 10);
  EXPECT_EQ(c->env().observation().history_length(), 10);
  EXPECT_EQ(c->env().observation().ref_half_window(), 10);
  EXPECT_DOUBLE_EQ(c->env().termination().root_height_threshold_m(), 0.2);
  EXPECT_DOUBLE_EQ(c->stratify().clip_s(), 10);
  EXPECT_EQ(c->stratify().rollouts_per_clip(), 5);
  EXPECT_DOUBLE_EQ(c->stratify().mastered_threshold(), 0.8);
  EXPECT_EQ(c->eval().num_seeds(), 5);
}

TEST(ConfigTest, OutOfRangeNamesFileLineFieldValueAndRule) {
  EXPECT_EQ(Error("seed: 3\nppo {\n  num_mini_batches: 0\n}\n"),
            "run.textproto:3: ppo.num_mini_batches (0) must be >= 1");
  EXPECT_EQ(Error("ppo { gamma: 1.5 }"), "run.textproto:1: ppo.gamma (1.5) must be <= 1");
}

TEST(ConfigTest, ListsEveryProblem) {
  const std::string e = Error("ppo { horizon: 0 }\npace { xi: 2 }\n");
  EXPECT_NE(e.find("run.textproto:1: ppo.horizon (0) must be >= 1"), std::string::npos) << e;
  EXPECT_NE(e.find("run.textproto:2: pace.xi (2) must be <= 1"), std::string::npos) << e;
}

TEST(ConfigTest, UnknownFieldAndTypeErrors) {
  EXPECT_NE(Error("ppo {\n gama: 0.9\n}").find("run.textproto:2: unknown field 'gama'"),
            std::string::npos);
  EXPECT_EQ(Error("ppo {\n num_epochs: abc\n}"),
            "run.textproto:2: num_epochs (abc) must be an integer");
  EXPECT_NE(Error("ppo { schedule: SOMETIMES }").find("run.textproto:1:"), std::string::npos);
}

TEST(ConfigTest, CrossFieldRules) {
  EXPECT_EQ(Error("env { randomization { friction_min: 2.0 } }"),
            "run.textproto:1: env.randomization.friction_min (2) must be <= "
            "env.randomization.friction_max (1.75)");
  EXPECT_NE(Error("policy { state_encoder_dims: [63, 64] }")
                .find("policy.state_encoder_dims[0] (63) must be 64"),
            std::string::npos);
  EXPECT_NE(Error("runtime { sync: false }")
                .find("runtime.max_policy_lag (0) must be >= 1 in async mode"),
            std::string::npos);
  EXPECT_NE(Error("runtime { gemm_backend: GEMM_EIGEN learner_precision: BF16 }")
                .find("runtime.learner_precision (BF16) needs runtime.gemm_backend GEMM_ONEDNN"),
            std::string::npos);
  EXPECT_NE(Error("runtime { gemm_backend: GEMM_BACKEND_UNSET }").find("runtime.gemm_backend"),
            std::string::npos);
}

// Found by fuzzing (tests/fuzz/regressions/config): zero heads were refused by their bound
// and then divided the latent size (SIGFPE); huge FSQ sizes overflowed their product.
TEST(ConfigTest, ZeroHeadsAndHugeFsqSizesAreRefusedNotACrash) {
  EXPECT_NE(Error("policy { history_heads: 0 }").find("policy.history_heads (0) must be >= 1"),
            std::string::npos);
  EXPECT_NE(Error("policy { cross_attention_heads: 0 }")
                .find("policy.cross_attention_heads (0) must be >= 1"),
            std::string::npos);
  EXPECT_NE(Error("policy { fsq_tokens: 65536 fsq_token_dim: 65536 }")
                .find("policy.fsq_token_dim (65536) times"),
            std::string::npos);
}

TEST(ConfigTest, SetOverrides) {
  StatusOr<RunConfig> c =
      ParseRunConfig("ppo { gamma: 0.9 }", "f",
                     {"ppo.gamma=0.98", "policy.actor_hidden_dims=[256,128]",
                      "runtime.bus.transport=UDP", "runtime.bus.discovery_server=127.0.0.1:11811",
                      "run_id=abc", "motions.library=a.motionlib,dir/b.motionlib"});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->ppo().gamma(), 0.98);
  ASSERT_EQ(c->policy().actor_hidden_dims_size(), 2);
  EXPECT_EQ(c->policy().actor_hidden_dims(1), 128);
  EXPECT_EQ(c->runtime().bus().transport(), UDP);
  EXPECT_EQ(c->run_id(), "abc");
  ASSERT_EQ(c->motions().library_size(), 2);
  EXPECT_EQ(c->motions().library(1), "dir/b.motionlib");
}

TEST(ConfigTest, SetErrors) {
  EXPECT_EQ(Error("", {"ppo.gama=1"}), "--set ppo.gama=1: no field 'gama' in ppo");
  EXPECT_EQ(Error("", {"ppo.gamma=abc"}), "--set ppo.gamma=abc: ppo.gamma (abc) must be a number");
  EXPECT_EQ(Error("", {"ppo=1"}), "--set ppo=1: ppo is a message; set one of its fields");
  EXPECT_EQ(Error("", {"ppo.gamma"}), "--set ppo.gamma: must be path=value");
  EXPECT_EQ(Error("", {"ppo.gamma=2"}), "--set ppo.gamma: ppo.gamma (2) must be <= 1");
}

TEST(ConfigTest, ToTextRoundTrips) {
  StatusOr<RunConfig> c = ParseRunConfig("seed: 7", "f", {"ppo.gamma=0.97"});
  ASSERT_TRUE(c.ok());
  const std::string text = ToText(*c);
  EXPECT_NE(text.find("entropy_coef: 0.005"), std::string::npos);
  StatusOr<RunConfig> again = ParseRunConfig(text, "printed");
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->SerializeAsString(), ParseRunConfig(ToText(*again), "p2")->SerializeAsString());
  EXPECT_DOUBLE_EQ(again->ppo().gamma(), 0.97);
  EXPECT_EQ(again->seed(), 7u);
}

// A config written before RuntimeConfig's sub-messages (an old run folder, a script's --set)
// reads as the new places, and prints only those.
TEST(ConfigTest, MovedRuntimeFieldsReadAsTheirNewPlaces) {
  StatusOr<RunConfig> c = ParseRunConfig(
      "runtime {\n  num_actors: 3\n  peer_lost_s: 7\n  security_dir: \"keys/actor\"\n"
      "  transport: UDP\n  initial_peers: \"10.0.0.1\"\n}\n",
      "old_run/config.textproto", {"runtime.max_restarts=9"});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->runtime().num_actors(), 3);
  EXPECT_DOUBLE_EQ(c->runtime().timing().peer_lost_s(), 7);
  EXPECT_EQ(c->runtime().security().dir(), "keys/actor");
  EXPECT_EQ(c->runtime().bus().transport(), UDP);
  EXPECT_EQ(c->runtime().supervision().max_restarts(), 9);
  // The old places are left unset, and the printed config names the new ones alone.
  const std::string text = ToText(*c);
  EXPECT_NE(text.find("timing {"), std::string::npos) << text;
  EXPECT_EQ(text.find("security_dir"), std::string::npos) << text;
  StatusOr<RunConfig> again = ParseRunConfig(text, "printed");
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_DOUBLE_EQ(again->runtime().timing().peer_lost_s(), 7);
  EXPECT_EQ(again->runtime().security().dir(), "keys/actor");
  EXPECT_EQ(again->SerializeAsString(), ParseRunConfig(ToText(*again), "p2")->SerializeAsString());
  // A bad value at the old place is refused naming the new path and the line it came from.
  const std::string e = Error("runtime {\n  peer_lost_s: -1\n}\n");
  EXPECT_NE(e.find("run.textproto:2"), std::string::npos) << e;
  EXPECT_NE(e.find("runtime.timing.peer_lost_s (-1) must be > 0"), std::string::npos) << e;
}

TEST(ConfigTest, EveryMovedFieldNamesAFieldOfItsType) {
  // Each moved field, set at its old place to its new place's default, reads back there
  // (MigrateMovedFields fails with kInternal on a path that names no field of the same type).
  namespace pb = google::protobuf;
  const RuntimeConfig defaults;
  const pb::Descriptor* d = RuntimeConfig::descriptor();
  int moved = 0;
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (!f->options().HasExtension(moved_to)) continue;
    ++moved;
    EXPECT_TRUE(f->options().deprecated()) << f->name();
    const std::string to = f->options().GetExtension(moved_to);
    const size_t dot = to.find('.');
    ASSERT_NE(dot, std::string::npos) << to;
    const pb::FieldDescriptor* group = d->FindFieldByName(to.substr(0, dot));
    ASSERT_NE(group, nullptr) << to;
    const pb::Message& sub = defaults.GetReflection()->GetMessage(defaults, group);
    const pb::FieldDescriptor* target = sub.GetDescriptor()->FindFieldByName(to.substr(dot + 1));
    ASSERT_NE(target, nullptr) << to;
    std::string value;
    pb::TextFormat::PrintFieldValueToString(sub, target, -1, &value);
    StatusOr<RunConfig> c = ParseRunConfig("runtime { " + f->name() + ": " + value + " }", "f");
    ASSERT_TRUE(c.ok()) << f->name() << ": " << c.status().message();
    const pb::Message& got = c->runtime().GetReflection()->GetMessage(c->runtime(), group);
    EXPECT_TRUE(got.GetReflection()->HasField(got, target)) << to;
    EXPECT_FALSE(c->runtime().GetReflection()->HasField(c->runtime(), f)) << f->name();
  }
  EXPECT_EQ(moved, 20);
}

TEST(ConfigTest, ShippedConfigsAreValid) {
  const std::filesystem::path dir = std::filesystem::path(RGMT_SOURCE_DIR) / "deploy" / "configs";
  int count = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.path().extension() != ".textproto") continue;
    ++count;
    StatusOr<RunConfig> c = LoadRunConfig(e.path().string());
    EXPECT_TRUE(c.ok()) << e.path() << ": " << c.status().message();
  }
  EXPECT_GE(count, 2);
}

TEST(ConfigTest, LayersReplaceWhatTheySetAndErrorsNameTheirFile) {
  const std::string base =
      "ppo { gamma: 0.98 horizon: 32 }\npolicy { actor_hidden_dims: [64, 32] }\n";
  const std::string overlay =
      "variant: NO_STAR\nppo { horizon: 16 }\npolicy { actor_hidden_dims: [8] }\n";
  StatusOr<RunConfig> c =
      ParseRunConfigLayers({{base, "base.textproto"}, {overlay, "exp.textproto"}});
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->ppo().gamma(), 0.98);  // kept from the base
  EXPECT_EQ(c->ppo().horizon(), 16);         // the later layer wins
  ASSERT_EQ(c->policy().actor_hidden_dims_size(), 1)
      << "a repeated field is replaced, not appended";
  EXPECT_EQ(c->policy().actor_hidden_dims(0), 8);
  EXPECT_EQ(c->variant(), NO_STAR);
  const StatusOr<RunConfig> bad =
      ParseRunConfigLayers({{base, "base.textproto"}, {"ppo {\n gamma: 2\n}\n", "exp.textproto"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("exp.textproto:2: ppo.gamma (2)"), std::string::npos)
      << bad.status().message();
  // From files: a comma-separated list.
  testing::TempDir dir;
  testing::WriteText(dir.File("a.textproto"), base);
  testing::WriteText(dir.File("b.textproto"), overlay);
  StatusOr<RunConfig> f =
      LoadRunConfig(dir.File("a.textproto") + "," + dir.File("b.textproto"), {"ppo.horizon=12"});
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_EQ(f->ppo().horizon(), 12);
  EXPECT_EQ(f->policy().actor_hidden_dims_size(), 1);
  EXPECT_EQ(LoadRunConfig(dir.File("a.textproto") + ",").status().code(),
            StatusCode::kInvalidArgument);
}

TEST(ConfigTest, MissingFileIsNotFound) {
  StatusOr<RunConfig> c = LoadRunConfig("/nonexistent/x.textproto");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace rgmt::config
