// CRC32C (Castagnoli) and the masked form that TFRecord framing stores.
#ifndef RGMT_COMMON_METRICS_LOG_CRC32C_H_
#define RGMT_COMMON_METRICS_LOG_CRC32C_H_

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace rgmt::metrics_log {

// Returns the CRC32C (reflected polynomial 0x82F63B78, initial and final xor 0xFFFFFFFF) of
// the bytes whose CRC32C is `crc` followed by `data[0, size)`; `crc` is 0 for no preceding
// bytes. Uses SSE4.2 when the build targets it, else a 256-entry table. Thread-safe.
uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size);

// Returns the CRC32C of `data`: Crc32c("123456789") == 0xE3069283.
inline uint32_t Crc32c(std::string_view data) { return Crc32cExtend(0, data.data(), data.size()); }

// Returns TFRecord's masked form of `crc`: ((crc >> 15) | (crc << 17)) + 0xa282ead8.
// Masking keeps a CRC of bytes that themselves hold CRCs from being degenerate.
inline uint32_t MaskCrc(uint32_t crc) { return ((crc >> 15) | (crc << 17)) + 0xa282ead8u; }

// Inverse of MaskCrc.
inline uint32_t UnmaskCrc(uint32_t masked) {
  const uint32_t rot = masked - 0xa282ead8u;
  return (rot >> 17) | (rot << 15);
}

namespace internal {
// The table-based implementation, whatever the build targets (tests compare both paths).
uint32_t Crc32cExtendPortable(uint32_t crc, const void* data, size_t size);
// True when Crc32cExtend uses the SSE4.2 crc32 instruction.
bool Crc32cUsesHardware();
}  // namespace internal

}  // namespace rgmt::metrics_log

#endif  // RGMT_COMMON_METRICS_LOG_CRC32C_H_
