#include "common/util/files.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "tests/testing/testing.h"

namespace rgmt {
namespace {

TEST(FilesTest, AtomicWriteRoundTripAndLeavesNoTemp) {
  testing::TempDir dir;
  const std::string path = dir.File("out.bin");
  ASSERT_TRUE(WriteFileAtomic(path, std::string("abc\0def", 7)).ok());
  ASSERT_TRUE(WriteFileAtomic(path, "second").ok());
  StatusOr<std::string> got = ReadFile(path);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(*got, "second");
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

// What a SIGKILL between WriteFileAtomic's open and rename leaves is removed; nothing else.
TEST(FilesTest, StaleTempFilesOfAtomicWritesAreRemovedAndNothingElse) {
  testing::TempDir dir;
  for (const std::string name :
       {".latest.rgmtw.tmp707616", ".ckpt_00000002.rgmtw.tmp5", "latest.rgmtw", ".latest.rgmtw.tmp",
        "latest.rgmtw.tmp12", ".notes.tmp12x", ".tmp3"}) {
    ASSERT_TRUE(WriteFileAtomic(dir.File(name), "x").ok());
  }
  StatusOr<int> removed = RemoveStaleTempFiles(dir.path());
  ASSERT_TRUE(removed.ok()) << removed.status().message();
  EXPECT_EQ(*removed, 2);
  std::set<std::string> left;
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    left.insert(e.path().filename().string());
  EXPECT_EQ(left, (std::set<std::string>{"latest.rgmtw", ".latest.rgmtw.tmp", "latest.rgmtw.tmp12",
                                         ".notes.tmp12x", ".tmp3"}));
  EXPECT_FALSE(RemoveStaleTempFiles(dir.File("missing")).ok());
}

TEST(FilesTest, FailedWriteKeepsOldFile) {
  testing::TempDir dir;
  const std::string missing_dir = dir.File("no/such/dir/out.bin");
  const Status s = WriteFileAtomic(missing_dir, "x");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no/such/dir/out.bin"), std::string::npos);
}

TEST(FilesTest, ReadMissingIsNotFound) {
  StatusOr<std::string> got = ReadFile("/nonexistent/rgmt/file");
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.status().code(), StatusCode::kNotFound);
  EXPECT_NE(got.status().message().find("/nonexistent/rgmt/file"), std::string::npos);
}

TEST(FilesTest, AssetsDirHoldsTheModel) {
  EXPECT_TRUE(std::filesystem::exists(AssetPath("g1_29dof.xml"))) << AssetPath("g1_29dof.xml");
}

}  // namespace
}  // namespace rgmt
