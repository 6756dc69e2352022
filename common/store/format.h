// A small generic table printer for `rgmt stats`: column names and rows of string cells,
// printed as an aligned text table, CSV (RFC 4180 quoting) or JSON (an array of objects).
// No SQLite here: any tool can print a Table.
#ifndef RGMT_COMMON_STORE_FORMAT_H_
#define RGMT_COMMON_STORE_FORMAT_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/status.h"

namespace rgmt::store {

// How a column's cells are shown: numbers are right-aligned in a text table and written
// unquoted in JSON (an empty cell as null, a cell that is not a JSON number as a string).
enum class ColumnKind { kText, kNumber };

// Rows of string cells under named columns.
struct Table {
  std::vector<std::string> columns;            // names, in order
  std::vector<ColumnKind> kinds;               // one per column, or empty for all kText
  std::vector<std::vector<std::string>> rows;  // each has columns.size() cells
};

enum class OutputFormat { kTable, kCsv, kJson };

// Parses "table", "csv" or "json"; kInvalidArgument naming the value otherwise.
StatusOr<OutputFormat> ParseOutputFormat(std::string_view name);

// Renders `table` in `format`; every line ends in '\n'. CHECKs that every row has one cell
// per column and that `kinds` is empty or one per column.
//   kTable: a header, a rule of dashes and the rows, columns two spaces apart and padded to
//           their widest cell (in UTF-8 code points); control characters in cells are
//           shown escaped ("\n") so each row stays on one line.
//   kCsv:   a header line and one record per row; a field holding a comma, a double quote,
//           CR or LF is quoted, with its quotes doubled (RFC 4180).
//   kJson:  [{"column": cell, ...}, ...] with strings escaped per RFC 8259; invalid UTF-8
//           is replaced by U+FFFD.
std::string FormatTable(const Table& table, OutputFormat format);

// Cell text for numbers: integers in full, doubles with up to `digits` significant digits
// (%.*g); an empty optional is the empty cell.
std::string NumberCell(int64_t value);
std::string NumberCell(int value);
std::string NumberCell(double value, int digits = 6);
std::string NumberCell(const std::optional<int64_t>& value);
std::string NumberCell(const std::optional<double>& value, int digits = 6);

}  // namespace rgmt::store

#endif  // RGMT_COMMON_STORE_FORMAT_H_
