#include "common/motion/library.h"

#include <gtest/gtest.h>

#include <cstring>

#include "common/motion/import.h"
#include "common/motion/motion_view.h"
#include "common/util/files.h"
#include "tests/common/motion/motion_testing.h"
#include "tests/testing/testing.h"

namespace rgmt::motion {
namespace {

using motion_testing::G1;
using motion_testing::SampleCsv;

Motion Wave(const std::string& name, int frames = 30) {
  Importer importer(G1());
  ImportOptions o;
  o.source_fps = 30;
  o.source = "test";
  StatusOr<Motion> m = importer.ImportCsv(SampleCsv(frames, 30,
                                                    [](double t, double* q) {
                                                      q[0] = 0.2 * t;
                                                      q[7 + 15] = 0.2 + 0.5 * std::sin(3 * t);
                                                    }),
                                          name, name + ".csv", o);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

MotionLibrary TwoMotions() {
  MotionLibrary lib = NewLibrary(10.0);
  EXPECT_TRUE(AddMotion(Wave("wave"), &lib).ok());
  EXPECT_TRUE(AddMotion(Wave("wave_long", 400), &lib).ok());
  return lib;
}

std::string ParseError(const std::string& bytes) {
  StatusOr<MotionLibrary> lib = ParseLibrary(bytes, "lib.motionlib");
  EXPECT_FALSE(lib.ok());
  return lib.ok() ? "" : lib.status().message();
}

// Frames `lib` with a correct header and checksum even when its contents are inconsistent.
std::string FrameUnchecked(const MotionLibrary& lib) {
  std::string good = SerializeLibrary(NewLibrary(10.0));
  std::string payload = lib.SerializeAsString();
  std::string out = good.substr(0, 12);
  for (int k = 0; k < 8; ++k) out.push_back(static_cast<char>((payload.size() >> (8 * k)) & 0xff));
  const uint32_t crc = Crc32(payload);
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((crc >> (8 * k)) & 0xff));
  return out + payload;
}

TEST(LibraryTest, Crc32MatchesZlib) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
}

TEST(LibraryTest, NewLibraryNamesJointsAndBodies) {
  const MotionLibrary lib = NewLibrary(10.0);
  EXPECT_EQ(lib.schema_version(), kSchemaVersion);
  ASSERT_EQ(lib.joint_names_size(), sim::kNumJoints);
  EXPECT_EQ(lib.joint_names(3), "left_knee_joint");
  ASSERT_EQ(lib.body_names_size(), sim::kNumTracked);
  EXPECT_EQ(lib.body_names(0), "pelvis");
  EXPECT_TRUE(ValidateLibrary(lib, "lib").ok());
}

TEST(LibraryTest, RoundTripThroughAFile) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("lib.motionlib");
  const MotionLibrary lib = TwoMotions();
  ASSERT_TRUE(WriteLibrary(path, lib).ok());
  StatusOr<MotionLibrary> back = ReadLibrary(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->SerializeAsString(), lib.SerializeAsString());
  ASSERT_EQ(back->motions_size(), 2);
  EXPECT_EQ(back->motions(1).name(), "wave_long");
  EXPECT_EQ(back->motions(1).clips_size(), 2);  // 400 frames at 30 Hz -> 666 at 50 Hz
  const std::vector<ClipRef> clips = AllClips(*back);
  ASSERT_EQ(clips.size(), 3u);
  EXPECT_EQ(clips[2].motion, 1);
  EXPECT_EQ(clips[2].start_frame, 500);
  EXPECT_EQ(clips[2].num_frames, 166);
}

TEST(LibraryTest, DuplicateNamesAreRefused) {
  MotionLibrary lib = TwoMotions();
  const Status s = AddMotion(Wave("wave"), &lib);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "library already holds a motion named 'wave'");
}

TEST(LibraryTest, TruncatedFileIsRefused) {
  const std::string bytes = SerializeLibrary(TwoMotions());
  const std::string cut = bytes.substr(0, bytes.size() / 2);
  const std::string msg = ParseError(cut);
  EXPECT_NE(msg.find("lib.motionlib: truncated: header says " + std::to_string(bytes.size() - 24) +
                     " payload bytes, file has " + std::to_string(cut.size() - 24)),
            std::string::npos)
      << msg;
  EXPECT_NE(ParseError(bytes.substr(0, 12))
                .find("lib.motionlib: truncated: 12 bytes, shorter than the 24-byte header"),
            std::string::npos);
  EXPECT_NE(ParseError(bytes + "x").find("trailing bytes"), std::string::npos);
}

TEST(LibraryTest, CorruptedFileIsRefused) {
  std::string bytes = SerializeLibrary(TwoMotions());
  bytes[bytes.size() / 2] ^= 0x40;
  EXPECT_EQ(ParseError(bytes), "lib.motionlib: checksum mismatch (file corrupted)");
}

TEST(LibraryTest, NotALibrary) {
  EXPECT_EQ(ParseError("0,0,0.76,0,0,0,1\n"),
            "lib.motionlib: not a motion library (no RGMTMLIB magic at the start)");
  EXPECT_EQ(ParseError(""), "lib.motionlib: not a motion library (no RGMTMLIB magic at the start)");
}

TEST(LibraryTest, UnsupportedFormatVersion) {
  std::string bytes = SerializeLibrary(TwoMotions());
  bytes[8] = 9;
  StatusOr<MotionLibrary> lib = ParseLibrary(bytes, "lib.motionlib");
  ASSERT_FALSE(lib.ok());
  EXPECT_EQ(lib.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(lib.status().message(),
            "lib.motionlib: format version 9 is not supported (this build reads 1)");
}

TEST(LibraryTest, GarbagePayloadWithAValidChecksum) {
  std::string bytes = FrameUnchecked(NewLibrary(10.0));
  std::string garbage(64, '\xff');
  std::string framed = bytes.substr(0, 12);
  for (int k = 0; k < 8; ++k)
    framed.push_back(static_cast<char>((garbage.size() >> (8 * k)) & 0xff));
  const uint32_t crc = Crc32(garbage);
  for (int k = 0; k < 4; ++k) framed.push_back(static_cast<char>((crc >> (8 * k)) & 0xff));
  EXPECT_EQ(ParseError(framed + garbage),
            "lib.motionlib: payload is not a valid MotionLibrary message");
}

TEST(LibraryTest, InconsistentArraysAreRefused) {
  MotionLibrary lib = TwoMotions();
  lib.mutable_motions(0)->mutable_root_pos()->RemoveLast();
  const int n = lib.motions(0).num_frames();
  EXPECT_EQ(ParseError(FrameUnchecked(lib)), "lib.motionlib: motion 0 'wave': root_pos has " +
                                                 std::to_string(3 * n - 1) + " values, expected " +
                                                 std::to_string(3 * n) + " (" + std::to_string(n) +
                                                 " frames x 3)");
  lib = TwoMotions();
  lib.mutable_motions(1)->mutable_clips(1)->set_start_frame(499);
  EXPECT_NE(ParseError(FrameUnchecked(lib)).find("motion 1 'wave_long': clip 1 (start 499"),
            std::string::npos);
  lib = TwoMotions();
  lib.set_body_names(3, "left_foot");
  EXPECT_EQ(ParseError(FrameUnchecked(lib)),
            "lib.motionlib: tracked body 3 is 'left_foot', this build expects "
            "'left_ankle_roll_link' (re-import the motions)");
}

TEST(LibraryTest, ReadMissingFile) {
  StatusOr<MotionLibrary> lib = ReadLibrary("/nonexistent/lib.motionlib");
  ASSERT_FALSE(lib.ok());
  EXPECT_EQ(lib.status().code(), StatusCode::kNotFound);
  EXPECT_NE(lib.status().message().find("/nonexistent/lib.motionlib"), std::string::npos);
}

TEST(LibraryTest, FailedWriteLeavesTheOldFile) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("lib.motionlib");
  ASSERT_TRUE(WriteLibrary(path, TwoMotions()).ok());
  const std::string before = *ReadFile(path);
  MotionLibrary bad = TwoMotions();
  bad.mutable_motions(1)->set_num_frames(3);
  EXPECT_FALSE(WriteLibrary(path, bad).ok());
  EXPECT_EQ(*ReadFile(path), before);
}

TEST(LibraryTest, ConfiguredLibraryDefaultsToTheShippedMotions) {
  StatusOr<MotionLibrary> lib = LoadConfiguredLibrary(config::MotionConfig());
  ASSERT_TRUE(lib.ok()) << lib.status().ToString();
  std::vector<std::string> names;
  for (const Motion& m : lib->motions()) {
    names.push_back(m.name());
    EXPECT_EQ(m.source(), "synthetic");
    EXPECT_EQ(m.fps(), 50);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"arm_swing", "small_jump", "squat", "stand",
                                             "walk_in_place"}));
}

TEST(LibraryTest, ConfiguredLibraryMergesFiles) {
  rgmt::testing::TempDir dir;
  MotionLibrary a = NewLibrary(10.0);
  ASSERT_TRUE(AddMotion(Wave("a"), &a).ok());
  MotionLibrary b = NewLibrary(10.0);
  ASSERT_TRUE(AddMotion(Wave("b"), &b).ok());
  ASSERT_TRUE(WriteLibrary(dir.File("a.motionlib"), a).ok());
  ASSERT_TRUE(WriteLibrary(dir.File("b.motionlib"), b).ok());
  config::MotionConfig cfg;
  cfg.add_library(dir.File("a.motionlib"));
  cfg.add_library(dir.File("b.motionlib"));
  StatusOr<MotionLibrary> lib = LoadConfiguredLibrary(cfg);
  ASSERT_TRUE(lib.ok()) << lib.status().ToString();
  ASSERT_EQ(lib->motions_size(), 2);
  EXPECT_EQ(lib->motions(1).name(), "b");
  cfg.add_library(dir.File("a.motionlib"));
  StatusOr<MotionLibrary> twice = LoadConfiguredLibrary(cfg);
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.status().message(),
            dir.File("a.motionlib") + ": library already holds a motion named 'a'");
}

}  // namespace
}  // namespace rgmt::motion
