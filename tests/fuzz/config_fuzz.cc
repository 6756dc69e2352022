// The config text format and the --set overlay: the input is the config text, then up to 8
// "path=value" overrides, separated by NUL bytes. ParseRunConfig refuses what is wrong with
// a Status; a config it accepts prints (as `rgmt train` writes RUN/config.textproto for its
// children) to text that parses back to the same config.
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>

#include <string>
#include <vector>

#include "common/config/config.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in = fuzz::Bytes(data, size);
  std::vector<std::string> parts;
  size_t b = 0;
  for (;;) {
    const size_t e = in.find('\0', b);
    parts.emplace_back(in.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b));
    if (e == std::string_view::npos || parts.size() > 8) break;
    b = e + 1;
  }
  const std::string text = parts.front();
  const std::vector<std::string> overrides(parts.begin() + 1, parts.end());
  const StatusOr<config::RunConfig> cfg = config::ParseRunConfig(text, "fuzz.textproto", overrides);
  if (!cfg.ok()) {
    fuzz::Require(!cfg.status().message().empty(), "a refused config says why");
    return 0;
  }
  std::string printed;
  fuzz::Require(google::protobuf::TextFormat::PrintToString(*cfg, &printed),
                "an accepted config prints");
  const StatusOr<config::RunConfig> back = config::ParseRunConfig(printed, "printed.textproto");
  fuzz::Require(back.ok(), "the printed config parses again");
  fuzz::Require(google::protobuf::util::MessageDifferencer::Equals(*cfg, *back),
                "print / parse keeps the config");
  return 0;
}
