// The weights / checkpoint reader: DecodeWeights refuses a damaged file with a Status; a file
// it accepts encodes again (EncodeWeights CHECKs every tensor lies in its block); building the
// actor the file describes (PolicyFromFile, as `rgmt deploy` / `rgmt eval` / `rgmt export`
// do) either fails with a Status or gives a policy that runs; loading it into a fixed small
// network (as --resume / --from do) and its Adam state fails cleanly or succeeds. Mode byte:
// see fuzz_util.h (bit 0: the target appends the CRC-32 trailer).
#include <memory>

#include "common/nn/adam.h"
#include "common/nn/critic.h"
#include "common/nn/network_io.h"
#include "common/nn/policy.h"
#include "common/nn/weights_io.h"
#include "tests/common/nn/test_configs.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::string bytes(fuzz::Bytes(data + 1, size - 1));
  if (data[0] & 1) {
    const uint32_t crc = nn::Crc32(bytes);
    for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((crc >> (8 * i)) & 0xff));
  }
  const StatusOr<nn::WeightsFile> file = nn::DecodeWeights(bytes, "fuzz.rgmtw");
  if (!file.ok()) return 0;
  const std::string encoded = nn::EncodeWeights(*file);
  fuzz::Require(nn::DecodeWeights(encoded, "again.rgmtw").ok(),
                "an accepted file encodes to a file that decodes");

  StatusOr<std::unique_ptr<nn::Policy>> policy = nn::PolicyFromFile(*file, "fuzz.rgmtw");
  if (policy.ok()) {
    const nn::PolicyIo& io = (*policy)->io();
    Eigen::MatrixXf obs = Eigen::MatrixXf::Zero(io.obs_dim(), 1);
    Eigen::MatrixXf mean(io.action_dim, 1);
    (*policy)->ForwardInference(obs, mean);
  }
  static const config::PolicyConfig kConfig = nn::testing::SmallConfig();
  static const nn::PolicyIo kIo = nn::testing::SmallIo();
  nn::Policy actor(kConfig, kIo, /*seed=*/1);
  nn::Critic critic(kConfig, kIo.obs_dim(), /*seed=*/2);
  if (nn::LoadNetworks(*file, "fuzz.rgmtw", &actor, &critic).ok()) {
    nn::Adam adam(actor.num_params(), nn::AdamOptions());
    (void)nn::LoadAdamState(*file, "fuzz.rgmtw", "actor", &adam);
  }
  return 0;
}
