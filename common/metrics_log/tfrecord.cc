#include "common/metrics_log/tfrecord.h"

#include <cinttypes>
#include <cstdio>

#include "common/metrics_log/crc32c.h"

namespace rgmt::metrics_log {
namespace {

void PutLittleEndian(uint64_t value, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xFFu));
}

uint64_t GetLittleEndian(std::string_view bytes, size_t at, int n) {
  uint64_t value = 0;
  for (int i = 0; i < n; ++i) {
    value |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
  }
  return value;
}

std::string Describe(size_t offset, const char* format, uint64_t a, uint64_t b) {
  char what[160];
  std::snprintf(what, sizeof(what), format, a, b);
  return "byte offset " + std::to_string(offset) + ": " + what;
}

}  // namespace

void AppendRecord(std::string_view data, std::string* out) {
  std::string length;
  PutLittleEndian(data.size(), 8, &length);
  out->append(length);
  PutLittleEndian(MaskCrc(Crc32c(length)), 4, out);
  out->append(data);
  PutLittleEndian(MaskCrc(Crc32c(data)), 4, out);
}

std::string EncodeRecord(std::string_view data) {
  std::string out;
  out.reserve(kRecordHeaderBytes + data.size() + kRecordFooterBytes);
  AppendRecord(data, &out);
  return out;
}

RecordStatus ReadRecord(std::string_view bytes, size_t* offset, std::string_view* data,
                        std::string* error) {
  const size_t at = *offset;
  if (at >= bytes.size()) return RecordStatus::kEnd;
  const size_t left = bytes.size() - at;
  if (left < kRecordHeaderBytes) {
    *error = Describe(at, "truncated record header (%" PRIu64 " of %" PRIu64 " bytes)", left,
                      kRecordHeaderBytes);
    return RecordStatus::kTruncated;
  }
  const uint64_t length = GetLittleEndian(bytes, at, 8);
  const uint32_t length_crc = static_cast<uint32_t>(GetLittleEndian(bytes, at + 8, 4));
  const uint32_t want_length_crc = MaskCrc(Crc32c(bytes.substr(at, 8)));
  if (length_crc != want_length_crc) {
    *error = Describe(at, "length CRC mismatch (stored 0x%08" PRIx64 ", computed 0x%08" PRIx64 ")",
                      length_crc, want_length_crc);
    return RecordStatus::kCorrupt;
  }
  const uint64_t payload_left = left - kRecordHeaderBytes;
  if (payload_left < kRecordFooterBytes || length > payload_left - kRecordFooterBytes) {
    *error = Describe(at, "truncated record (%" PRIu64 " data bytes, %" PRIu64 " left in file)",
                      length, payload_left);
    return RecordStatus::kTruncated;
  }
  const std::string_view payload = bytes.substr(at + kRecordHeaderBytes, length);
  const uint32_t data_crc =
      static_cast<uint32_t>(GetLittleEndian(bytes, at + kRecordHeaderBytes + length, 4));
  const uint32_t want_data_crc = MaskCrc(Crc32c(payload));
  if (data_crc != want_data_crc) {
    *error = Describe(at, "data CRC mismatch (stored 0x%08" PRIx64 ", computed 0x%08" PRIx64 ")",
                      data_crc, want_data_crc);
    return RecordStatus::kCorrupt;
  }
  *data = payload;
  *offset = at + kRecordHeaderBytes + length + kRecordFooterBytes;
  return RecordStatus::kOk;
}

}  // namespace rgmt::metrics_log
