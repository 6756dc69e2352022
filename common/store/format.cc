#include "common/store/format.h"

#include <algorithm>
#include <cstdio>
#include <string>

namespace rgmt::store {
namespace {

bool IsContinuation(unsigned char c) { return (c & 0xC0) == 0x80; }

// Length of the valid UTF-8 sequence starting at s[i], or 0 if the bytes there are not one.
size_t Utf8Length(std::string_view s, size_t i) {
  const auto at = [&](size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char c = at(0);
  if (c < 0x80) return 1;
  size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;  // no UTF-16 surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (at(1) < lo || at(1) > hi) return 0;
  for (size_t k = 2; k < n; ++k) {
    if (!IsContinuation(at(k))) return 0;
  }
  return n;
}

// Display width in code points; an invalid byte counts as one.
size_t Width(std::string_view s) {
  size_t width = 0;
  for (size_t i = 0; i < s.size(); ++width) i += std::max<size_t>(1, Utf8Length(s, i));
  return width;
}

// The cell with control characters escaped so it stays on one line.
std::string OneLine(std::string_view cell) {
  std::string out;
  for (char c : cell) {
    switch (c) {
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
          char hex[8];
          std::snprintf(hex, sizeof(hex), "\\x%02x", static_cast<unsigned char>(c));
          out += hex;
        } else {
          out += c;
        }
    }
  }
  return out;
}

bool IsNumber(const std::vector<ColumnKind>& kinds, size_t col) {
  return !kinds.empty() && kinds[col] == ColumnKind::kNumber;
}

void Pad(std::string& line, size_t n) { line.append(n, ' '); }

std::string RenderText(const Table& table) {
  const size_t ncols = table.columns.size();
  if (ncols == 0) return "";
  std::vector<std::vector<std::string>> cells;
  std::vector<std::vector<std::string>> source = {table.columns};
  source.insert(source.end(), table.rows.begin(), table.rows.end());
  for (const auto& row : source) {
    std::vector<std::string> shown;
    for (const auto& cell : row) shown.push_back(OneLine(cell));
    cells.push_back(std::move(shown));
  }
  std::vector<size_t> widths(ncols, 0);
  for (const auto& row : cells) {
    for (size_t c = 0; c < ncols; ++c) widths[c] = std::max(widths[c], Width(row[c]));
  }
  std::vector<std::string> rule;
  for (size_t c = 0; c < ncols; ++c) rule.emplace_back(widths[c], '-');
  cells.insert(cells.begin() + 1, rule);
  std::string out;
  for (const auto& row : cells) {
    std::string line;
    for (size_t c = 0; c < ncols; ++c) {
      if (c > 0) line += "  ";
      const size_t fill = widths[c] - Width(row[c]);
      if (IsNumber(table.kinds, c)) Pad(line, fill);
      line += row[c];
      if (!IsNumber(table.kinds, c)) Pad(line, fill);
    }
    line.erase(line.find_last_not_of(' ') + 1);
    out += line + "\n";
  }
  return out;
}

std::string CsvField(std::string_view cell) {
  if (cell.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(cell);
  std::string out = "\"";
  for (char c : cell) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string RenderCsv(const Table& table) {
  std::string out;
  const auto record = [&](const std::vector<std::string>& fields) {
    for (size_t c = 0; c < fields.size(); ++c) {
      if (c > 0) out += ',';
      out += CsvField(fields[c]);
    }
    out += '\n';
  };
  if (table.columns.empty()) return out;
  record(table.columns);
  for (const auto& row : table.rows) record(row);
  return out;
}

std::string JsonString(std::string_view s) {
  std::string out = "\"";
  for (size_t i = 0; i < s.size();) {
    const size_t n = Utf8Length(s, i);
    if (n == 0) {
      out += "\\ufffd";
      ++i;
      continue;
    }
    const char c = s[i];
    if (n > 1) {
      out.append(s.substr(i, n));
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\b') {
      out += "\\b";
    } else if (c == '\f') {
      out += "\\f";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\u%04x", static_cast<unsigned char>(c));
      out += hex;
    } else {
      out += c;
    }
    i += n;
  }
  return out + "\"";
}

// True if `s` matches the JSON number grammar: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
bool IsJsonNumber(std::string_view s) {
  size_t i = 0;
  const auto digit = [&](size_t k) { return k < s.size() && s[k] >= '0' && s[k] <= '9'; };
  const auto digits = [&] {
    const size_t start = i;
    while (digit(i)) ++i;
    return i > start;
  };
  if (i < s.size() && s[i] == '-') ++i;
  if (i < s.size() && s[i] == '0') {
    ++i;
  } else if (!digits()) {
    return false;
  }
  if (i < s.size() && s[i] == '.') {
    ++i;
    if (!digits()) return false;
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (!digits()) return false;
  }
  return i == s.size();
}

std::string JsonValue(std::string_view cell, bool number) {
  if (!number) return JsonString(cell);
  if (cell.empty()) return "null";
  return IsJsonNumber(cell) ? std::string(cell) : JsonString(cell);
}

std::string RenderJson(const Table& table) {
  if (table.rows.empty()) return "[]\n";
  std::string out = "[\n";
  for (size_t r = 0; r < table.rows.size(); ++r) {
    out += "  {";
    for (size_t c = 0; c < table.columns.size(); ++c) {
      if (c > 0) out += ", ";
      out += JsonString(table.columns[c]) + ": " +
             JsonValue(table.rows[r][c], IsNumber(table.kinds, c));
    }
    out += r + 1 < table.rows.size() ? "},\n" : "}\n";
  }
  return out + "]\n";
}

}  // namespace

StatusOr<OutputFormat> ParseOutputFormat(std::string_view name) {
  if (name == "table") return OutputFormat::kTable;
  if (name == "csv") return OutputFormat::kCsv;
  if (name == "json") return OutputFormat::kJson;
  return InvalidArgumentError("output format '" + std::string(name) +
                              "' must be table, csv or json");
}

std::string FormatTable(const Table& table, OutputFormat format) {
  RGMT_CHECK(table.kinds.empty() || table.kinds.size() == table.columns.size())
      << "kinds " << table.kinds.size() << " != columns " << table.columns.size();
  for (size_t r = 0; r < table.rows.size(); ++r) {
    RGMT_CHECK(table.rows[r].size() == table.columns.size())
        << "row " << r << " has " << table.rows[r].size() << " cells, columns "
        << table.columns.size();
  }
  switch (format) {
    case OutputFormat::kTable:
      return RenderText(table);
    case OutputFormat::kCsv:
      return RenderCsv(table);
    case OutputFormat::kJson:
      return RenderJson(table);
  }
  return "";
}

std::string NumberCell(int64_t value) { return std::to_string(value); }

std::string NumberCell(int value) { return std::to_string(value); }

std::string NumberCell(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", digits, value);
  return buffer;
}

std::string NumberCell(const std::optional<int64_t>& value) {
  return value ? NumberCell(*value) : "";
}

std::string NumberCell(const std::optional<double>& value, int digits) {
  return value ? NumberCell(*value, digits) : "";
}

}  // namespace rgmt::store
