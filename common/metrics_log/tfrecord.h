// TFRecord framing, the container of TensorBoard event files. Each record is
//   uint64 length (little-endian) | uint32 MaskCrc(Crc32c(length bytes)) |
//   data[length] | uint32 MaskCrc(Crc32c(data))
// with both CRCs little-endian (common/metrics_log/crc32c.h).
#ifndef RGMT_COMMON_METRICS_LOG_TFRECORD_H_
#define RGMT_COMMON_METRICS_LOG_TFRECORD_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "common/util/status.h"

namespace rgmt::metrics_log {

inline constexpr size_t kRecordHeaderBytes = 12;  // length + its masked CRC
inline constexpr size_t kRecordFooterBytes = 4;   // masked CRC of the data

// Appends the framed record holding `data` to `*out`.
void AppendRecord(std::string_view data, std::string* out);

// Returns the framed record holding `data`.
std::string EncodeRecord(std::string_view data);

// What ReadRecord found at an offset.
enum class RecordStatus {
  kOk,         // a whole record with both CRCs valid
  kEnd,        // the offset is the end of the bytes: no more records
  kTruncated,  // the bytes end inside the record (a writer stopped mid-record)
  kCorrupt,    // a CRC does not match
};

// Reads the record starting at `*offset` of `bytes`. On kOk sets `*data` to a view of its
// payload inside `bytes` and advances `*offset` past it; otherwise leaves both as they were
// and, for kTruncated / kCorrupt, sets `*error` to "byte offset N: what" (callers prefix
// the file name). Thread-safe.
RecordStatus ReadRecord(std::string_view bytes, size_t* offset, std::string_view* data,
                        std::string* error);

}  // namespace rgmt::metrics_log

#endif  // RGMT_COMMON_METRICS_LOG_TFRECORD_H_
