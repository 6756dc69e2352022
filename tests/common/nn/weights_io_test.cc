// The weights file: bit-exact round trips of networks and optimizer state, and clear errors
// for another config, truncation, corruption, another format or version.
#include "common/nn/weights_io.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <regex>
#include <sstream>
#include <vector>

#include "common/nn/network_io.h"
#include "common/util/files.h"
#include "tests/common/nn/test_configs.h"
#include "tests/testing/testing.h"

namespace rgmt::nn {
namespace {

using Eigen::VectorXf;
using testing::SmallConfig;
using testing::SmallIo;

bool BitEqual(const VectorXf& a, const VectorXf& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

struct Nets {
  Nets(uint64_t seed) : actor(SmallConfig(), SmallIo(), seed), critic(SmallConfig(), 6, seed + 1) {}
  Policy actor;
  Critic critic;
};

std::string Message(const Status& s) { return s.ToString(); }

TEST(WeightsIoTest, NetworksRoundTripBitExactly) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("policy.rgmtw");
  Nets saved(1);
  ASSERT_TRUE(SavePolicy(path, saved.actor, &saved.critic).ok());
  Nets loaded(100);
  ASSERT_FALSE(BitEqual(saved.actor.params(), loaded.actor.params()));
  auto file = ReadWeightsFile(path);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  ASSERT_TRUE(LoadNetworks(*file, path, &loaded.actor, &loaded.critic).ok());
  EXPECT_TRUE(BitEqual(saved.actor.params(), loaded.actor.params()));
  EXPECT_TRUE(BitEqual(saved.critic.params(), loaded.critic.params()));
  // Encoding what was decoded gives the same bytes.
  auto bytes = ReadFile(path);
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(EncodeWeights(*file), *bytes);
  // LoadPolicy rebuilds the actor from the file alone.
  auto policy = LoadPolicy(path);
  ASSERT_TRUE(policy.ok()) << policy.status().ToString();
  EXPECT_TRUE(BitEqual((*policy)->params(), saved.actor.params()));
  EXPECT_EQ((*policy)->io().history_length, 3);
}

TEST(WeightsIoTest, CheckpointRoundTripsOptimizerState) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("ckpt.rgmtw");
  Nets nets(2);
  Adam adam(nets.actor.num_params(), AdamOptions());
  VectorXf grads = VectorXf::Ones(nets.actor.num_params());
  adam.Step(nets.actor.params(), grads);
  adam.Step(nets.actor.params(), grads);
  adam.set_learning_rate(3e-4);
  WeightsFile file = MakeWeightsFile(nets.actor, &nets.critic);
  AddAdamState("actor", adam, &file);
  file.SetInt("learner.iteration", 42);
  file.SetDouble("learner.rho_bar", 0.625);
  ASSERT_TRUE(WriteWeightsFile(path, file).ok());
  auto read = ReadWeightsFile(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  Adam restored(nets.actor.num_params(), AdamOptions());
  ASSERT_TRUE(LoadAdamState(*read, path, "actor", &restored).ok());
  EXPECT_EQ(restored.step(), 2);
  EXPECT_EQ(restored.learning_rate(), 3e-4);
  EXPECT_TRUE(BitEqual(restored.first_moment(), adam.first_moment()));
  EXPECT_TRUE(BitEqual(restored.second_moment(), adam.second_moment()));
  EXPECT_EQ(read->GetInt("learner.iteration"), 42);
  EXPECT_EQ(read->GetDouble("learner.rho_bar"), 0.625);
  EXPECT_FALSE(read->GetDouble("learner.iteration").has_value());
  const Status missing = LoadAdamState(*read, path, "critic", &restored);
  EXPECT_NE(Message(missing).find("no complete optimizer state for critic"), std::string::npos);
}

TEST(WeightsIoTest, AnotherConfigIsRefused) {
  Nets nets(3);
  const WeightsFile file = MakeWeightsFile(nets.actor, &nets.critic);
  config::PolicyConfig other = SmallConfig();
  other.set_actor_hidden_dims(0, 11);
  Policy actor(other, SmallIo(), 3);
  const VectorXf before = actor.params();
  const Status s = LoadNetworks(file, "x.rgmtw", &actor, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(Message(s).find("x.rgmtw: made for another policy config"), std::string::npos)
      << Message(s);
  EXPECT_NE(Message(s).find("actor_hidden_dims[0]: 9 -> 11"), std::string::npos) << Message(s);
  EXPECT_TRUE(BitEqual(before, actor.params()));
  // A different init_noise_std is the same network.
  config::PolicyConfig noise = SmallConfig();
  noise.set_init_noise_std(0.3);
  Policy same(noise, SmallIo(), 3);
  EXPECT_TRUE(LoadNetworks(file, "x.rgmtw", &same, nullptr).ok());
  // Other observation sizes or critic input.
  PolicyIo io = SmallIo();
  io.history_length = 4;
  Policy longer(SmallConfig(), io, 3);
  EXPECT_NE(Message(LoadNetworks(file, "x.rgmtw", &longer, nullptr))
                .find("io.history_length is 3 in the file, 4 in this network"),
            std::string::npos);
  Critic wide(SmallConfig(), 7, 1);
  EXPECT_NE(Message(LoadNetworks(file, "x.rgmtw", &nets.actor, &wide))
                .find("critic.input_dim is 6 in the file, 7 in this network"),
            std::string::npos);
}

// Found by fuzzing (tests/fuzz/regressions/weights): a file whose config or sizes describe a
// huge network made PolicyFromFile allocate it (25 GB) before comparing it with the file.
// Now the sizes are bounded and the layout is checked against the actor block first.
TEST(WeightsIoTest, AFileAskingForAnotherNetworkSizeIsRefusedBeforeAllocating) {
  Nets nets(3);
  const WeightsFile file = MakeWeightsFile(nets.actor, &nets.critic);
  StatusOr<std::unique_ptr<Policy>> ok = PolicyFromFile(file, "x.rgmtw");
  ASSERT_TRUE(ok.ok()) << Message(ok.status());
  EXPECT_TRUE(BitEqual((*ok)->params(), nets.actor.params()));
  StatusOr<Index> n = Policy::NumParamsOf(SmallConfig(), SmallIo());
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, nets.actor.num_params());

  WeightsFile huge = file;
  huge.config.set_actor_hidden_dims(0, 1 << 20);  // ~10^12 parameters
  const Status s = PolicyFromFile(huge, "x.rgmtw").status();
  EXPECT_NE(
      Message(s).find("x.rgmtw: block 'actor' holds " + std::to_string(nets.actor.num_params()) +
                      " parameters; the file's config and sizes make a network of"),
      std::string::npos)
      << Message(s);
  WeightsFile long_history = file;
  long_history.SetInt("io.history_length", int64_t{1} << 33);
  EXPECT_NE(Message(PolicyFromFile(long_history, "x.rgmtw").status())
                .find("io.history_length is 8589934592, outside 1..16384"),
            std::string::npos);
}

TEST(WeightsIoTest, TruncatedCorruptedAndForeignFilesAreRefused) {
  Nets nets(4);
  const std::string bytes = EncodeWeights(MakeWeightsFile(nets.actor, &nets.critic));
  ASSERT_TRUE(DecodeWeights(bytes, "w").ok());

  auto error = [](const std::string& b) {
    auto r = DecodeWeights(b, "w.rgmtw");
    EXPECT_FALSE(r.ok());
    return r.ok() ? std::string() : r.status().ToString();
  };
  const std::string truncated = error(bytes.substr(0, bytes.size() - 10));
  EXPECT_NE(truncated.find("data loss: w.rgmtw: truncated: the header says"), std::string::npos)
      << truncated;
  EXPECT_NE(error(bytes.substr(0, 20)).find("truncated"), std::string::npos);
  EXPECT_NE(error(bytes + "xx").find("2 unexpected bytes after the end"), std::string::npos);

  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  EXPECT_NE(error(flipped).find("checksum mismatch"), std::string::npos);
  EXPECT_NE(error(flipped).find("the file is corrupted"), std::string::npos);

  std::string magic = bytes;
  magic[0] = 'X';
  EXPECT_NE(error(magic).find("invalid argument: w.rgmtw: not an rgmt weights file"),
            std::string::npos);
  EXPECT_NE(error("hello").find("truncated"), std::string::npos);

  std::string version = bytes;
  version[8] = 2;
  EXPECT_NE(error(version).find("weights format version 2, this build reads version 1"),
            std::string::npos);

  EXPECT_EQ(ReadWeightsFile("/nonexistent/w.rgmtw").status().code(), StatusCode::kNotFound);
}

TEST(WeightsIoTest, Crc32IsZlibs) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
}

// docs/weights_format.md's "Tensors of the actor" table lists the paper actor's tensors in
// file order: `<l>` rows repeat per history block, `a.0` ... `a.4` expands to a range.
TEST(WeightsIoTest, TheDocumentsTensorTableIsTheFileOrder) {
  StatusOr<std::string> doc = ReadFile(std::string(RGMT_DOCS_DIR) + "/weights_format.md");
  ASSERT_TRUE(doc.ok()) << doc.status().ToString();
  const size_t begin = doc->find("## Tensors of the actor");
  ASSERT_NE(begin, std::string::npos);
  const size_t end = doc->find("\n## ", begin + 1);
  std::istringstream lines(doc->substr(begin, end - begin));
  config::PolicyConfig cfg;  // the paper's network
  ApplyPolicyDefaults(&cfg);
  const Policy actor(cfg, PolicyIo(), 1);
  // Rows -> names; a run of `<l>` rows is one group repeated for every block.
  std::vector<std::string> documented;
  std::vector<std::string> group;
  auto flush = [&] {
    for (int l = 0; l < cfg.history_layers(); ++l) {
      for (const std::string& g : group)
        documented.push_back(std::regex_replace(g, std::regex("<l>"), std::to_string(l)));
    }
    group.clear();
  };
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("| `", 0) != 0) continue;
    const std::string first = line.substr(2, line.find(" |", 2) - 2);
    std::vector<std::string> names;
    const std::regex tick("`([^`]+)`");
    for (auto it = std::sregex_iterator(first.begin(), first.end(), tick);
         it != std::sregex_iterator(); ++it) {
      names.push_back((*it)[1]);
    }
    std::smatch range;
    if (names.size() == 2 && first.find("...") != std::string::npos &&
        std::regex_match(names[0], range, std::regex("(.*)\\.(\\d+)"))) {
      const std::string stem = range[1];
      const int lo = std::stoi(range[2]);
      const int hi = std::stoi(names[1].substr(stem.size() + 1));
      names.clear();
      for (int i = lo; i <= hi; ++i) names.push_back(stem + "." + std::to_string(i));
    }
    const bool per_block = first.find("<l>") != std::string::npos;
    if (!per_block) flush();
    for (const std::string& n : names) (per_block ? group : documented).push_back(n);
  }
  flush();
  // The file's order: tensor names without their .weight / .bias / .mean / .inv_std.
  const WeightsFile file = MakeWeightsFile(actor, nullptr);
  std::vector<std::string> actual;
  for (const TensorSpec& t : file.FindBlock("actor")->tensors) {
    const std::string stem =
        std::regex_replace(t.name, std::regex("\\.(weight|bias|mean|inv_std)$"), "");
    if (actual.empty() || actual.back() != stem) actual.push_back(stem);
  }
  EXPECT_EQ(documented, actual);
}

#ifdef RGMT_PYTHON3
// docs/read_weights.py (python3 standard library) reads what C++ wrote: names, shapes, sums.
TEST(WeightsIoTest, ThePythonReaderReadsTheFile) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("policy.rgmtw");
  Nets nets(5);
  WeightsFile file = MakeWeightsFile(nets.actor, &nets.critic);
  Adam adam(nets.critic.num_params(), AdamOptions());
  AddAdamState("critic", adam, &file);
  ASSERT_TRUE(WriteWeightsFile(path, file).ok());
  const std::string cmd =
      std::string(RGMT_PYTHON3) + " " + RGMT_NN_DOCS_DIR + "/read_weights.py --sums " + path;
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), pipe)) out.append(buf, n);
  ASSERT_EQ(pclose(pipe), 0) << out;
  EXPECT_NE(out.find("crc ok"), std::string::npos) << out;
  EXPECT_NE(out.find("scalar io.history_length int 3"), std::string::npos) << out;
  EXPECT_NE(out.find("block critic.adam.m"), std::string::npos) << out;
  int checked = 0;
  std::istringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream in(line);
    std::string kind, block, name;
    long rows = 0, cols = 0;
    double sum = 0;
    if (!(in >> kind) || kind != "tensor") continue;
    in >> block >> name >> rows >> cols >> sum;
    const WeightsBlock* b = file.FindBlock(block);
    ASSERT_NE(b, nullptr) << line;
    const TensorSpec* t = nullptr;
    for (const TensorSpec& s : b->tensors) {
      if (s.name == name) t = &s;
    }
    ASSERT_NE(t, nullptr) << line;
    EXPECT_EQ(rows, t->rows) << line;
    EXPECT_EQ(cols, t->cols) << line;
    double want = 0;
    for (Index i = 0; i < t->size(); ++i) want += b->data(t->offset + i);
    EXPECT_NEAR(sum, want, 1e-9 * (1 + std::abs(want))) << line;
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(nets.actor.layout().tensors().size() +
                                      nets.critic.layout().tensors().size()));
}
#endif

}  // namespace
}  // namespace rgmt::nn
