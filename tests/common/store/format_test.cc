#include "common/store/format.h"

#include <gtest/gtest.h>

#include <string>

namespace rgmt::store {
namespace {

TEST(FormatTest, ParsesOutputFormats) {
  EXPECT_EQ(*ParseOutputFormat("table"), OutputFormat::kTable);
  EXPECT_EQ(*ParseOutputFormat("csv"), OutputFormat::kCsv);
  EXPECT_EQ(*ParseOutputFormat("json"), OutputFormat::kJson);
  const auto bad = ParseOutputFormat("xml");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("'xml' must be table, csv or json"), std::string::npos);
}

TEST(FormatTest, TableAlignsColumnsAndRightAlignsNumbers) {
  Table table;
  table.columns = {"name", "iteration", "role"};
  table.kinds = {ColumnKind::kText, ColumnKind::kNumber, ColumnKind::kText};
  table.rows = {{"walk", "7", "acquisition"}, {"backflip", "12345678901", ""}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kTable),
            "name        iteration  role\n"
            "--------  -----------  -----------\n"
            "walk                7  acquisition\n"
            "backflip  12345678901\n");
}

TEST(FormatTest, TableWithoutKindsIsAllLeftAligned) {
  Table table{{"a", "bb"}, {}, {{"1", "2"}, {"333", ""}}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kTable),
            "a    bb\n"
            "---  --\n"
            "1    2\n"
            "333\n");
}

TEST(FormatTest, TableKeepsEachRowOnOneLineAndCountsCodePoints) {
  Table table{{"motion", "n"}, {}, {{"line1\nline2\tx", "1"}, {"\xC3\xA9t\xC3\xA9", "2"}}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kTable),
            "motion           n\n"
            "---------------  -\n"
            "line1\\nline2\\tx  1\n"
            "\xC3\xA9t\xC3\xA9              2\n");
}

TEST(FormatTest, TableWithNoRowsPrintsHeader) {
  Table table{{"iteration"}, {}, {}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kTable), "iteration\n---------\n");
  EXPECT_EQ(FormatTable(Table{}, OutputFormat::kTable), "");
}

TEST(FormatTest, CsvQuotesCommasQuotesAndNewlines) {
  Table table{{"name", "note"}, {}, {}};
  table.rows = {{"plain", "a,b"}, {"say \"hi\"", "two\nlines"}, {"cr\r", ""}, {" spaced ", "x"}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kCsv),
            "name,note\n"
            "plain,\"a,b\"\n"
            "\"say \"\"hi\"\"\",\"two\nlines\"\n"
            "\"cr\r\",\n"
            " spaced ,x\n");
}

TEST(FormatTest, CsvQuotesHeaderToo) {
  Table table{{"a,b", "c"}, {}, {{"1", "2"}}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kCsv), "\"a,b\",c\n1,2\n");
}

TEST(FormatTest, JsonEscapesStrings) {
  Table table{{"name", "q\"k"}, {}, {}};
  table.rows = {{"a\"b\\c", "line\nnext\ttab\r\x01\x1f"},
                {"\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80", "bad\xFF\xC3"}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kJson),
            "[\n"
            "  {\"name\": \"a\\\"b\\\\c\", \"q\\\"k\": \"line\\nnext\\ttab\\r\\u0001\\u001f\"},\n"
            "  {\"name\": \"\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80\", "
            "\"q\\\"k\": \"bad\\ufffd\\ufffd\"}\n"
            "]\n");
}

TEST(FormatTest, JsonWritesNumbersUnquotedAndEmptyAsNull) {
  Table table;
  table.columns = {"iteration", "kl", "role"};
  table.kinds = {ColumnKind::kNumber, ColumnKind::kNumber, ColumnKind::kText};
  table.rows = {
      {"1", "-1.5e-3", ""}, {"2", "", "acquisition"}, {"3", "nan", "x"}, {"007", "1.", "y"}};
  EXPECT_EQ(FormatTable(table, OutputFormat::kJson),
            "[\n"
            "  {\"iteration\": 1, \"kl\": -1.5e-3, \"role\": \"\"},\n"
            "  {\"iteration\": 2, \"kl\": null, \"role\": \"acquisition\"},\n"
            "  {\"iteration\": 3, \"kl\": \"nan\", \"role\": \"x\"},\n"
            "  {\"iteration\": \"007\", \"kl\": \"1.\", \"role\": \"y\"}\n"
            "]\n");
}

TEST(FormatTest, JsonOfNoRowsIsEmptyArray) {
  EXPECT_EQ(FormatTable(Table{{"a"}, {}, {}}, OutputFormat::kJson), "[]\n");
}

TEST(FormatTest, NumberCells) {
  EXPECT_EQ(NumberCell(int64_t{12345678901}), "12345678901");
  EXPECT_EQ(NumberCell(3), "3");
  EXPECT_EQ(NumberCell(0.125), "0.125");
  EXPECT_EQ(NumberCell(1.0 / 3.0, 3), "0.333");
  EXPECT_EQ(NumberCell(std::optional<double>()), "");
  EXPECT_EQ(NumberCell(std::optional<int64_t>(4)), "4");
}

TEST(FormatDeathTest, RowWithWrongCellCountAborts) {
  Table table{{"a", "b"}, {}, {{"only one"}}};
  EXPECT_DEATH(FormatTable(table, OutputFormat::kCsv), "row 0 has 1 cells");
}

}  // namespace
}  // namespace rgmt::store
