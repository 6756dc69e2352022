#include "common/motion/csv_reader.h"

#include <gtest/gtest.h>

#include <string>

#include "tests/testing/testing.h"

namespace rgmt::motion {
namespace {

// One valid row: root (0.1, 0.2, 0.76), identity quaternion, joints 0.01 * j, with `row`
// added to column 1 so rows differ.
std::string Row(int row = 0) {
  std::string s = std::to_string(0.1 + row);
  s += ",0.2,0.76,0,0,0,1";
  for (int j = 0; j < 29; ++j) {
    s += ',';
    s += std::to_string(0.01 * j);
  }
  return s;
}

// `n` valid rows, '\n'-terminated.
std::string Rows(int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += Row(i) + "\n";
  return s;
}

// Replaces column `column` (1-based) of a row.
std::string WithColumn(const std::string& row, int column, const std::string& value) {
  size_t begin = 0;
  for (int c = 1; c < column; ++c) begin = row.find(',', begin) + 1;
  size_t end = row.find(',', begin);
  if (end == std::string::npos) end = row.size();
  return row.substr(0, begin) + value + row.substr(end);
}

std::string ErrorOf(const std::string& text) {
  StatusOr<CsvMotion> m = ParseMotionCsv(text, "walk.csv");
  EXPECT_FALSE(m.ok()) << "parsed: " << text.substr(0, 80);
  if (m.ok()) return "";
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  return m.status().message();
}

TEST(CsvReaderTest, ParsesGoodRows) {
  StatusOr<CsvMotion> m = ParseMotionCsv(Rows(3), "walk.csv");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->num_frames, 3);
  ASSERT_EQ(m->values.size(), 3u * kCsvColumns);
  EXPECT_DOUBLE_EQ(m->frame(2)[0], 2.1);
  EXPECT_DOUBLE_EQ(m->frame(0)[2], 0.76);
  EXPECT_DOUBLE_EQ(m->frame(0)[6], 1.0);  // qw
  EXPECT_DOUBLE_EQ(m->frame(1)[kCsvJointColumn + 28], 0.28);
}

TEST(CsvReaderTest, AcceptsCrlfSpacesPlusSignAndTrailingBlankLines) {
  std::string row = WithColumn(Row(), 2, " +0.25\t");
  StatusOr<CsvMotion> m = ParseMotionCsv(row + "\r\n" + row + "\r\n\r\n  \n", "walk.csv");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->num_frames, 2);
  EXPECT_DOUBLE_EQ(m->frame(1)[1], 0.25);
  EXPECT_DOUBLE_EQ(m->frame(1)[kCsvColumns - 1], 0.28);
}

TEST(CsvReaderTest, LastLineWithoutNewline) {
  StatusOr<CsvMotion> m = ParseMotionCsv(Row() + "\n" + Row(1), "walk.csv");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->num_frames, 2);
}

TEST(CsvReaderTest, WrongColumnCount) {
  const std::string short_row = Row().substr(0, Row().rfind(','));
  EXPECT_EQ(ErrorOf(Rows(1) + short_row + "\n"), "walk.csv:2: expected 36 columns, found 35");
  EXPECT_EQ(ErrorOf(Row() + ",1\n"), "walk.csv:1: expected 36 columns, found 37");
  EXPECT_EQ(ErrorOf("1 2 3\n"), "walk.csv:1: expected 36 columns, found 1");
}

TEST(CsvReaderTest, NonNumericValue) {
  EXPECT_EQ(ErrorOf(Rows(2) + WithColumn(Row(), 9, "abc") + "\n"),
            "walk.csv:3: column 9 is not a number ('abc')");
  EXPECT_EQ(ErrorOf(WithColumn(Row(), 4, "0.5x") + "\n"),
            "walk.csv:1: column 4 is not a number ('0.5x')");
  EXPECT_EQ(ErrorOf(WithColumn(Row(), 36, "") + "\n"), "walk.csv:1: column 36 is empty");
}

TEST(CsvReaderTest, HeaderLineIsRefusedAsLineOne) {
  std::string header = "root_x";
  for (int c = 1; c < kCsvColumns; ++c) {
    header += ",c";
    header += std::to_string(c);
  }
  EXPECT_EQ(ErrorOf(header + "\n" + Rows(2)), "walk.csv:1: column 1 is not a number ('root_x')");
}

TEST(CsvReaderTest, NanAndInf) {
  // The STYLE example, verbatim: line 311, column 9.
  EXPECT_EQ(ErrorOf(Rows(310) + WithColumn(Row(), 9, "NaN") + "\n"),
            "walk.csv:311: column 9 is NaN");
  EXPECT_EQ(ErrorOf(WithColumn(Row(), 12, "nan") + "\n"), "walk.csv:1: column 12 is NaN");
  EXPECT_EQ(ErrorOf(WithColumn(Row(), 3, "inf") + "\n"), "walk.csv:1: column 3 is Inf");
  EXPECT_EQ(ErrorOf(WithColumn(Row(), 3, "-Infinity") + "\n"), "walk.csv:1: column 3 is -Inf");
  EXPECT_EQ(ErrorOf(WithColumn(Row(), 20, "1e999") + "\n"),
            "walk.csv:1: column 20 is out of the double range ('1e999')");
}

TEST(CsvReaderTest, EmptyFile) {
  EXPECT_EQ(ErrorOf(""), "walk.csv: file is empty (no frames)");
  EXPECT_EQ(ErrorOf("\n\r\n  \n"), "walk.csv: file is empty (no frames)");
}

TEST(CsvReaderTest, BlankLineBeforeTheLastFrame) {
  EXPECT_EQ(ErrorOf(Rows(2) + "\n" + Rows(1)), "walk.csv:3: blank line before the last frame");
}

TEST(CsvReaderTest, ReadMissingFileNamesIt) {
  StatusOr<CsvMotion> m = ReadMotionCsv("/nonexistent/walk.csv");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kNotFound);
  EXPECT_NE(m.status().message().find("/nonexistent/walk.csv"), std::string::npos);
}

TEST(CsvReaderTest, ReadNamesThePathInErrors) {
  testing::TempDir dir;
  const std::string path = dir.File("bad.csv");
  testing::WriteText(path, Rows(1) + WithColumn(Row(), 7, "NaN") + "\n");
  StatusOr<CsvMotion> m = ReadMotionCsv(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().message(), path + ":2: column 7 is NaN");
}

TEST(CsvReaderTest, FormatRoundTrip) {
  StatusOr<CsvMotion> m = ParseMotionCsv(Rows(4), "walk.csv");
  ASSERT_TRUE(m.ok());
  m->values[5] = -1.0 / 3.0;
  StatusOr<CsvMotion> again = ParseMotionCsv(FormatMotionCsv(*m), "again.csv");
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  ASSERT_EQ(again->num_frames, 4);
  for (size_t k = 0; k < m->values.size(); ++k) EXPECT_NEAR(again->values[k], m->values[k], 1e-9);
}

}  // namespace
}  // namespace rgmt::motion
