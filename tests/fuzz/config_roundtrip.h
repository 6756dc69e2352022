// The property of every fuzz target that ends in a run config: refused with a message, or
// accepted, printed (as `rgmt train` writes RUN/config.textproto for its children) and parsed
// back to the same message.
#ifndef RGMT_TESTS_FUZZ_CONFIG_ROUNDTRIP_H_
#define RGMT_TESTS_FUZZ_CONFIG_ROUNDTRIP_H_

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>

#include <string>

#include "common/config/config.h"
#include "tests/fuzz/fuzz_util.h"

namespace rgmt::fuzz {

inline void RequireRefusedOrRoundTrips(const StatusOr<config::RunConfig>& cfg) {
  if (!cfg.ok()) {
    Require(!cfg.status().message().empty(), "a refused config says why");
    return;
  }
  std::string printed;
  Require(google::protobuf::TextFormat::PrintToString(*cfg, &printed), "an accepted config prints");
  const StatusOr<config::RunConfig> back = config::ParseRunConfig(printed, "printed.textproto");
  Require(back.ok(), "the printed config parses again");
  Require(google::protobuf::util::MessageDifferencer::Equals(*cfg, *back),
          "print / parse keeps the config");
}

}  // namespace rgmt::fuzz

#endif  // RGMT_TESTS_FUZZ_CONFIG_ROUNDTRIP_H_
