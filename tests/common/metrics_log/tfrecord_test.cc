#include "common/metrics_log/tfrecord.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace rgmt::metrics_log {
namespace {

std::string Hex(const std::string& bytes) {
  static const char kDigits[] = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    out += kDigits[c >> 4];
    out += kDigits[c & 15];
  }
  return out;
}

// An empty record: length 0 as 8 zero bytes, MaskCrc(Crc32c(8 zero bytes) = 0x8C28B28A) =
// 0x07980329, no data, MaskCrc(Crc32c("") = 0) = 0xA282EAD8; CRCs little-endian.
TEST(TfRecordTest, EmptyRecordBytes) {
  EXPECT_EQ(Hex(EncodeRecord("")),
            "0000000000000000"
            "29039807"
            "d8ea82a2");
}

TEST(TfRecordTest, ReadsBackRecordsInOrder) {
  const std::vector<std::string> payloads = {"", "a", std::string(1000, 'x'), "\0\1\2"};
  std::string file;
  for (const std::string& p : payloads) AppendRecord(p, &file);
  size_t offset = 0;
  std::string_view data;
  std::string error;
  for (const std::string& p : payloads) {
    ASSERT_EQ(ReadRecord(file, &offset, &data, &error), RecordStatus::kOk) << error;
    EXPECT_EQ(data, p);
  }
  EXPECT_EQ(offset, file.size());
  EXPECT_EQ(ReadRecord(file, &offset, &data, &error), RecordStatus::kEnd);
}

TEST(TfRecordTest, EveryCutIsATruncationAtTheRecordStart) {
  std::string file;
  AppendRecord("first", &file);
  const size_t second = file.size();
  AppendRecord("second record", &file);
  for (size_t cut = second + 1; cut < file.size(); ++cut) {
    const std::string bytes = file.substr(0, cut);
    size_t offset = second;
    std::string_view data;
    std::string error;
    ASSERT_EQ(ReadRecord(bytes, &offset, &data, &error), RecordStatus::kTruncated) << cut;
    EXPECT_EQ(offset, second);
    EXPECT_NE(error.find("byte offset " + std::to_string(second) + ": truncated"),
              std::string::npos)
        << error;
  }
}

TEST(TfRecordTest, EveryFlippedByteIsCorruption) {
  const std::string good = EncodeRecord("payload");
  for (size_t i = 0; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] = static_cast<char>(bad[i] ^ 0x20);
    size_t offset = 0;
    std::string_view data;
    std::string error;
    ASSERT_EQ(ReadRecord(bad, &offset, &data, &error), RecordStatus::kCorrupt) << "byte " << i;
    EXPECT_EQ(offset, 0u);
    const char* what = i < kRecordHeaderBytes ? "length CRC mismatch" : "data CRC mismatch";
    EXPECT_NE(error.find(std::string("byte offset 0: ") + what), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace rgmt::metrics_log
