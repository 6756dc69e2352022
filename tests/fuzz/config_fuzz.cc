// The config text format and the --set overlay: the input is the config text, then up to 8
// "path=value" overrides, separated by NUL bytes. ParseRunConfig refuses what is wrong with
// a Status; a config it accepts prints (as `rgmt train` writes RUN/config.textproto for its
// children) to text that parses back to the same config.
#include <string>
#include <vector>

#include "common/config/config.h"
#include "tests/fuzz/config_roundtrip.h"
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
  fuzz::RequireRefusedOrRoundTrips(config::ParseRunConfig(text, "fuzz.textproto", overrides));
  return 0;
}
