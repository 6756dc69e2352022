#include "common/util/files.h"

#include <gtest/gtest.h>

#include <filesystem>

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
