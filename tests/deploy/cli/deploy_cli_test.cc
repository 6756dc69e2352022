// `rgmt deploy` and `rgmt stream` as processes: a live mocap stream over Fast DDS shared
// memory on this test's own domain, followed by the policy runner.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>

#include "common/config/config.h"
#include "common/nn/network_io.h"
#include "common/util/files.h"
#include "tests/common/bus/bus_test_util.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

const std::string kConfig = std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto";
const std::string kSquat =
    std::string(RGMT_SOURCE_DIR) + "/common/assets/motions/squat.csv";  // 200 frames, 50 Hz

struct Result {
  int code = -1;
  std::string out, err;
};

class DeployCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    run_ = bus::testing::UniqueRunId("deploy");
    common_ = " --config " + kConfig + " --set run_id=" + run_ +
              " --set runtime.bus.dds_domain_id=" + std::to_string(bus::testing::TestDomainId());
    checkpoint_ = dir_.File("policy.rgmtw");
    SavePolicy({}, checkpoint_);
  }

  static void SavePolicy(const std::vector<std::string>& sets, const std::string& path) {
    const config::RunConfig cfg = config::LoadRunConfig(kConfig, sets).value();
    nn::PolicyIo io;
    io.history_length = cfg.env().observation().history_length();
    io.ref_tokens = 2 * cfg.env().observation().ref_half_window() + 1;
    auto policy = nn::Policy::Create(cfg.policy(), io, 3).value();
    ASSERT_TRUE(nn::SavePolicy(path, *policy, nullptr).ok());
  }

  Result Rgmt(const std::string& args) {
    const std::string out = dir_.File("stdout.txt"), err = dir_.File("stderr.txt");
    const std::string cmd =
        "timeout -s KILL 180 " + testing::BinPath("rgmt") + " " + args + " >" + out + " 2>" + err;
    const int rc = std::system(cmd.c_str());
    Result r;
    r.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = ReadFile(out).ok() ? *ReadFile(out) : "";
    r.err = ReadFile(err).ok() ? *ReadFile(err) : "";
    return r;
  }

  bool StartStream(const std::vector<std::string>& extra) {
    std::vector<std::string> argv = {
        testing::BinPath("rgmt"),
        "stream",
        "--motion",
        kSquat,
        "--fps",
        "50",
        "--config",
        kConfig,
        "--set",
        "run_id=" + run_,
        "--set",
        "runtime.bus.dds_domain_id=" + std::to_string(bus::testing::TestDomainId())};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return stream_.Start(argv);
  }

  // A number from the runner's JSON report.
  static double Field(const std::string& json, const std::string& key) {
    const size_t at = json.find("\"" + key + "\": ");
    if (at == std::string::npos) return -1e9;
    return std::atof(json.c_str() + at + key.size() + 4);
  }

  testing::TempDir dir_;
  std::string run_, common_, checkpoint_;
  bus::testing::ChildProcess stream_;
};

TEST_F(DeployCliTest, FixedMotionRunsToItsEnd) {
  const Result r = Rgmt("deploy --checkpoint " + checkpoint_ + " --motion " + kSquat +
                        " --fps 50 --no-realtime --format json" + common_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Field(r.out, "steps"), 200) << r.out;
  EXPECT_GT(Field(r.out, "latency_p50_ms"), 0);
  EXPECT_GT(Field(r.out, "mpjpe_mm"), 0);
}

TEST_F(DeployCliTest, LiveStreamOnLoopbackIsFollowedToTheEnd) {
  ASSERT_TRUE(StartStream({"--jitter-ms", "5"}));
  // 4 s of stream; the runner follows 0.2 s behind, then 0.4 s more of hold / fade.
  const Result r = Rgmt("deploy --checkpoint " + checkpoint_ +
                        " --stream --duration 4.6 --format json" + common_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Field(r.out, "steps"), 230) << r.out;
  EXPECT_EQ(Field(r.out, "stream_received"), 200) << r.out;
  EXPECT_EQ(Field(r.out, "stream_gaps"), 0);
  EXPECT_EQ(Field(r.out, "stream_malformed"), 0);
  EXPECT_EQ(stream_.Wait(30), 0);
}

TEST_F(DeployCliTest, AKilledStreamMakesTheRunnerFallBackToStanding) {
  ASSERT_TRUE(StartStream({"--stop-after", "60"}));  // dies after 1.2 s of motion, no goodbye
  const Result r = Rgmt("deploy --checkpoint " + checkpoint_ +
                        " --stream --duration 3.5 --format json" + common_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Field(r.out, "steps"), 175) << r.out;
  EXPECT_GE(Field(r.out, "stream_received"), 50) << r.out;
  EXPECT_LE(Field(r.out, "stream_received"), 60) << r.out;
  EXPECT_GE(Field(r.out, "stream_stalls"), 1) << r.out;
  EXPECT_EQ(Field(r.out, "final_fade"), 1) << "not standing at the end: " << r.out;
}

TEST_F(DeployCliTest, BadInputIsRefusedWithExit2) {
  const std::string other = dir_.File("h5.rgmtw");
  SavePolicy({"env.observation.history_length=5"}, other);
  Result r = Rgmt("deploy --checkpoint " + other + " --motion " + kSquat +
                  " --fps 50 --no-realtime" + common_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the policy takes history 5 x 64"), std::string::npos) << r.err;
  r = Rgmt("deploy --checkpoint " + checkpoint_ + common_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("give exactly one of --motion FILE and --stream"), std::string::npos)
      << r.err;
  r = Rgmt("deploy --checkpoint " + checkpoint_ + " --motion " + kSquat +
           common_);  // 50 Hz file read as 30 Hz
  EXPECT_EQ(r.code, 0) << "a CSV at another rate is resampled on import: " << r.err;
  r = Rgmt("stream --motion " + kSquat + " --drop 1.5" + common_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--drop (1.500000) must be in [0, 1)"), std::string::npos) << r.err;
  r = Rgmt("deploy --checkpoint " + dir_.File("missing.rgmtw") + " --stream" + common_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("missing.rgmtw"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace rgmt::deploy
