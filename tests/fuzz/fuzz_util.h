// Shared helpers of the fuzz targets (docs/fuzzing.md). Each target's input starts with a
// mode byte where the format has a checksum: mode bit 0 set means "the rest is the payload;
// the target frames it with a valid header and CRC", so mutations reach past the checksum
// into the parser, as a corrupted-but-checksummed file would; clear means "the rest is the
// file's bytes as read".
#ifndef RGMT_TESTS_FUZZ_FUZZ_UTIL_H_
#define RGMT_TESTS_FUZZ_FUZZ_UTIL_H_

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace rgmt::fuzz {

// A property the code promises; on failure prints `what` and aborts (a finding).
inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz property violated: %s\n", what);
    std::abort();
  }
}

inline std::string_view Bytes(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace rgmt::fuzz

#endif  // RGMT_TESTS_FUZZ_FUZZ_UTIL_H_
