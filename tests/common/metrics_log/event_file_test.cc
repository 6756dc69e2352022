#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <regex>
#include <string>

#include "common/metrics_log/event_reader.h"
#include "common/metrics_log/event_writer.h"
#include "common/metrics_log/tfrecord.h"
#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::metrics_log {
namespace {

// Writes a file holding one scalar ("loss" = 0.25 at step 7, wall_time 1.5); returns its path.
std::string WriteTinyFile(const std::string& run_dir) {
  auto writer = EventFileWriter::Create(run_dir);
  EXPECT_TRUE(writer.ok()) << writer.status().ToString();
  EXPECT_TRUE((*writer)->WriteScalar("loss", 7, 0.25f, 1.5).ok());
  EXPECT_TRUE((*writer)->Close(/*sync=*/true).ok());
  return (*writer)->path();
}

TEST(EventFileTest, NameFollowsTensorFlow) {
  testing::TempDir dir;
  const std::string path = WriteTinyFile(dir.File("run"));
  char host[256] = {};
  ASSERT_EQ(::gethostname(host, sizeof(host) - 1), 0);
  const std::string name = std::filesystem::path(path).filename().string();
  EXPECT_TRUE(std::regex_match(name, std::regex(R"(events\.out\.tfevents\.\d{10}\..+\.\d+)")))
      << name;
  const std::string pid_suffix = std::string(".").append(std::to_string(::getpid()));
  EXPECT_EQ(name.substr(name.size() - pid_suffix.size()), pid_suffix);
  EXPECT_NE(name.find(std::string(".") + host + "."), std::string::npos) << name;
}

TEST(EventFileTest, WrittenRecordsReadBack) {
  testing::TempDir dir;
  auto writer = EventFileWriter::Create(dir.path());
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  for (int step = 0; step < 3; ++step) {
    ASSERT_TRUE((*writer)->WriteScalar("loss/policy", step, 1.0f / (step + 1), 100.0 + step).ok());
    ASSERT_TRUE((*writer)->WriteScalar("reward", step, -2.5f * step, 100.0 + step).ok());
    ASSERT_TRUE((*writer)->Flush().ok());
  }
  const auto mid = ReadEventFile((*writer)->path());  // flushed data is visible before Close
  ASSERT_TRUE(mid.ok()) << mid.status().ToString();
  EXPECT_EQ(mid->scalars.size(), 6u);
  ASSERT_TRUE((*writer)->Close().ok());
  EXPECT_EQ((*writer)->WriteScalar("late", 3, 0.0f, 0.0).code(), StatusCode::kFailedPrecondition);

  const auto files = ListEventFiles(dir.path());
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 1u);
  EXPECT_EQ((*files)[0], (*writer)->path());
  const auto got = ReadEventFile((*files)[0]);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->file_version, "brain.Event:2");
  EXPECT_EQ(got->num_events, 7);
  EXPECT_TRUE(got->truncation.ok());
  ASSERT_EQ(got->scalars.size(), 6u);
  for (int step = 0; step < 3; ++step) {
    const ScalarEvent& loss = got->scalars[2 * step];
    const ScalarEvent& reward = got->scalars[2 * step + 1];
    EXPECT_EQ(loss.tag, "loss/policy");
    EXPECT_EQ(loss.step, step);
    EXPECT_EQ(loss.value, 1.0f / (step + 1));
    EXPECT_EQ(loss.wall_time, 100.0 + step);
    EXPECT_EQ(reward.tag, "reward");
    EXPECT_EQ(reward.value, -2.5f * step);
  }
}

TEST(EventFileTest, TwoWritersInOneSecondGetDistinctFiles) {
  testing::TempDir dir;
  auto a = EventFileWriter::Create(dir.path());
  auto b = EventFileWriter::Create(dir.path());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE((*a)->path(), (*b)->path());
  const auto files = ListEventFiles(dir.path());
  ASSERT_TRUE(files.ok());
  EXPECT_EQ(files->size(), 2u);
}

// The expected bytes were built by hand from the protobuf wire format and the framing:
//   Value   0a 04 "loss" (tag=1, len 4) | 15 0000803e (simple_value=2, fixed32 0.25f)
//   Summary 0a 0b <Value> (value=1, len 11)
//   Event   09 000000000000f83f (wall_time=1, fixed64 1.5) | 10 07 (step=2, varint 7) |
//           2a 0d <Summary> (summary=5, len 13): 26 bytes
//   Record  1a00000000000000 (length 26, LE) | masked CRC32C of those 8 bytes | Event |
//           masked CRC32C of the Event, both LE.
// The two CRCs (0x2dd89b12, 0x8d7bd0c9) were computed with an independent bit-by-bit
// CRC32C in Python (polynomial 0x82F63B78, checked against Crc32c("123456789")) and the mask.
TEST(EventFileTest, TinyFileMatchesHandBuiltBytes) {
  testing::TempDir dir;
  const auto bytes = ReadFile(WriteTinyFile(dir.path()));
  ASSERT_TRUE(bytes.ok());
  // Record 1: Event{wall_time = now, file_version = "brain.Event:2"}: 24 data bytes.
  ASSERT_EQ(bytes->size(), 40u + 42u);
  const std::string header = bytes->substr(0, 40);
  EXPECT_EQ(header.substr(0, 8), std::string("\x18\0\0\0\0\0\0\0", 8));
  EXPECT_EQ(header[12], '\x09');
  double wall_time = 0.0;
  std::memcpy(&wall_time, header.data() + 13, 8);
  EXPECT_NEAR(wall_time, UnixTimeNow(), 60.0);
  EXPECT_EQ(header.substr(21, 15), std::string("\x1a\x0d") + "brain.Event:2");
  EXPECT_EQ(header, EncodeRecord(header.substr(12, 24)));
  const unsigned char kScalarRecord[] = {
      0x1a, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x12, 0x9b, 0xd8, 0x2d, 0x09, 0x00,
      0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f, 0x10, 0x07, 0x2a, 0x0d, 0x0a, 0x0b, 0x0a,
      0x04, 0x6c, 0x6f, 0x73, 0x73, 0x15, 0x00, 0x00, 0x80, 0x3e, 0xc9, 0xd0, 0x7b, 0x8d};
  EXPECT_EQ(bytes->substr(40),
            std::string(reinterpret_cast<const char*>(kScalarRecord), sizeof(kScalarRecord)));
}

TEST(EventFileTest, CorruptionNamesFileAndOffset) {
  testing::TempDir dir;
  const std::string path = WriteTinyFile(dir.path());
  std::string bytes = *ReadFile(path);
  bytes[40 + 30] ^= 0x01;  // a byte of the tag "loss" in the second record
  testing::WriteText(path, bytes);
  const auto got = ReadEventFile(path, {.allow_truncated_tail = true});
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(got.status().message().find(path + ": byte offset 40: data CRC mismatch"),
            std::string::npos)
      << got.status().ToString();
}

TEST(EventFileTest, TruncatedTailFailsOrKeepsEarlierRecords) {
  testing::TempDir dir;
  const std::string path = WriteTinyFile(dir.path());
  const std::string bytes = *ReadFile(path);
  testing::WriteText(path, bytes + bytes.substr(40, 20));  // a crash mid-way through a record
  const auto strict = ReadEventFile(path);
  ASSERT_FALSE(strict.ok());
  EXPECT_EQ(strict.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(strict.status().message().find(path + ": byte offset 82: truncated record"),
            std::string::npos)
      << strict.status().ToString();

  const auto lenient = ReadEventFile(path, {.allow_truncated_tail = true});
  ASSERT_TRUE(lenient.ok()) << lenient.status().ToString();
  EXPECT_EQ(lenient->truncation.code(), StatusCode::kDataLoss);
  EXPECT_NE(lenient->truncation.message().find("byte offset 82"), std::string::npos);
  ASSERT_EQ(lenient->scalars.size(), 1u);
  EXPECT_EQ(lenient->scalars[0].tag, "loss");
  EXPECT_EQ(lenient->scalars[0].step, 7);
  EXPECT_EQ(lenient->scalars[0].value, 0.25f);
  EXPECT_EQ(lenient->scalars[0].wall_time, 1.5);
}

TEST(EventFileTest, RecordThatIsNotAnEventIsDataLoss) {
  testing::TempDir dir;
  const std::string path = dir.File("events.out.tfevents.0.host.1");
  testing::WriteText(path, EncodeRecord("\xff\xff\xff"));
  const auto got = ReadEventFile(path);
  ASSERT_FALSE(got.ok());
  EXPECT_NE(got.status().message().find("byte offset 0: record is not a tensorboard Event"),
            std::string::npos)
      << got.status().ToString();
}

TEST(EventFileTest, MissingFileAndFolder) {
  testing::TempDir dir;
  EXPECT_EQ(ReadEventFile(dir.File("nope")).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(ListEventFiles(dir.File("nope")).status().code(), StatusCode::kNotFound);
  const auto empty = ListEventFiles(dir.path());
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());
}

}  // namespace
}  // namespace rgmt::metrics_log
