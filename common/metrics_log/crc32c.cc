#include "common/metrics_log/crc32c.h"

#include <array>
#include <cstring>

#if defined(__SSE4_2__)
#include <nmmintrin.h>
#endif

namespace rgmt::metrics_log {
namespace {

constexpr uint32_t kPolynomial = 0x82F63B78u;  // 0x1EDC6F41 bit-reversed

// table[b] is the CRC register after shifting byte b through it (reflected, no xors).
constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t r = b;
    for (int bit = 0; bit < 8; ++bit) r = (r & 1u) ? (r >> 1) ^ kPolynomial : r >> 1;
    table[b] = r;
  }
  return table;
}

constexpr std::array<uint32_t, 256> kTable = MakeTable();

#if defined(__SSE4_2__)
uint32_t ExtendHardware(uint32_t crc, const unsigned char* p, size_t size) {
  uint64_t reg = crc ^ 0xFFFFFFFFu;
  while (size >= 8) {
    uint64_t word;
    std::memcpy(&word, p, 8);
    reg = _mm_crc32_u64(reg, word);
    p += 8;
    size -= 8;
  }
  uint32_t reg32 = static_cast<uint32_t>(reg);
  while (size > 0) {
    reg32 = _mm_crc32_u8(reg32, *p++);
    --size;
  }
  return reg32 ^ 0xFFFFFFFFu;
}
#endif

}  // namespace

namespace internal {

uint32_t Crc32cExtendPortable(uint32_t crc, const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint32_t reg = crc ^ 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) reg = kTable[(reg ^ p[i]) & 0xFFu] ^ (reg >> 8);
  return reg ^ 0xFFFFFFFFu;
}

bool Crc32cUsesHardware() {
#if defined(__SSE4_2__)
  return true;
#else
  return false;
#endif
}

}  // namespace internal

uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size) {
#if defined(__SSE4_2__)
  return ExtendHardware(crc, static_cast<const unsigned char*>(data), size);
#else
  return internal::Crc32cExtendPortable(crc, data, size);
#endif
}

}  // namespace rgmt::metrics_log
