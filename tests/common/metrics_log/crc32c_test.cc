#include "common/metrics_log/crc32c.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace rgmt::metrics_log {
namespace {

std::string Bytes(int n, int first, int step) {
  std::string s;
  for (int i = 0; i < n; ++i) s.push_back(static_cast<char>(first + i * step));
  return s;
}

// Known answers: the CRC catalogue's check value and the RFC 3720 (iSCSI) B.4 vectors.
TEST(Crc32cTest, KnownVectors) {
  EXPECT_EQ(Crc32c(""), 0u);
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(Crc32c(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(Crc32c(std::string(32, '\xff')), 0x62A8AB43u);
  EXPECT_EQ(Crc32c(Bytes(32, 0, 1)), 0x46DD794Eu);
  EXPECT_EQ(Crc32c(Bytes(32, 31, -1)), 0x113FDB5Cu);
}

TEST(Crc32cTest, PortableTableMatchesKnownVectors) {
  const std::string check = "123456789";
  EXPECT_EQ(internal::Crc32cExtendPortable(0, check.data(), check.size()), 0xE3069283u);
  const std::string zeros(32, '\0');
  EXPECT_EQ(internal::Crc32cExtendPortable(0, zeros.data(), zeros.size()), 0x8A9136AAu);
}

TEST(Crc32cTest, ExtendEqualsWholeAndPathsAgree) {
  std::mt19937 rng(7);
  std::string data(300, '\0');
  for (char& c : data) c = static_cast<char>(rng());
  RecordProperty("hardware", internal::Crc32cUsesHardware() ? "sse4.2" : "table");
  for (size_t size : {0u, 1u, 7u, 8u, 9u, 63u, 300u}) {
    for (size_t start : {0u, 1u, 3u}) {
      if (start + size > data.size()) continue;
      const char* p = data.data() + start;
      const uint32_t whole = Crc32cExtend(0, p, size);
      EXPECT_EQ(whole, internal::Crc32cExtendPortable(0, p, size)) << size << " at " << start;
      for (size_t cut = 0; cut <= size; cut += 5) {
        EXPECT_EQ(Crc32cExtend(Crc32cExtend(0, p, cut), p + cut, size - cut), whole)
            << size << " cut " << cut;
      }
    }
  }
}

// Expected masks by hand: mask(0) is the additive constant; for 0xE3069283, rotate right 15
// gives 0x2507C60D, plus 0xa282ead8 is 0xC78AB0E5.
TEST(Crc32cTest, MaskAndUnmask) {
  EXPECT_EQ(MaskCrc(0), 0xa282ead8u);
  EXPECT_EQ(MaskCrc(0xE3069283u), 0xC78AB0E5u);
  for (uint32_t crc : {0u, 1u, 0x80000000u, 0xE3069283u, 0xFFFFFFFFu}) {
    EXPECT_EQ(UnmaskCrc(MaskCrc(crc)), crc);
    EXPECT_NE(MaskCrc(crc), crc);
  }
}

}  // namespace
}  // namespace rgmt::metrics_log
