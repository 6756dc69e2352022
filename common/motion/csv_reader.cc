#include "common/motion/csv_reader.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

#include "common/util/files.h"

namespace rgmt::motion {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

// A field shown in a message: at most 24 characters, quoted.
std::string Quote(std::string_view field) {
  std::string out(1, '\'');
  out.append(field.substr(0, 24));
  out.append(field.size() > 24 ? "...'" : "'");
  return out;
}

std::string Where(const std::string& filename, int line) {
  return filename + ":" + std::to_string(line) + ": ";
}

// Parses one field (already trimmed) as a finite double, or says why not.
Status ParseField(std::string_view field, const std::string& filename, int line, int column,
                  double* value) {
  const std::string col = "column " + std::to_string(column);
  if (field.empty()) return InvalidArgumentError(Where(filename, line) + col + " is empty");
  std::string_view digits = field;
  if (digits.size() > 1 && digits.front() == '+') digits.remove_prefix(1);
  const char* end = digits.data() + digits.size();
  const std::from_chars_result r = std::from_chars(digits.data(), end, *value);
  if (r.ec == std::errc::result_out_of_range) {
    return InvalidArgumentError(Where(filename, line) + col + " is out of the double range (" +
                                Quote(field) + ")");
  }
  if (r.ec != std::errc() || r.ptr != end) {
    return InvalidArgumentError(Where(filename, line) + col + " is not a number (" + Quote(field) +
                                ")");
  }
  if (std::isnan(*value)) return InvalidArgumentError(Where(filename, line) + col + " is NaN");
  if (std::isinf(*value)) {
    return InvalidArgumentError(Where(filename, line) + col + " is " +
                                (*value > 0 ? "Inf" : "-Inf"));
  }
  return OkStatus();
}

// Parses one non-blank line into out[0..kCsvColumns).
Status ParseLine(std::string_view text, const std::string& filename, int line, double* out) {
  int columns = 1;
  for (char c : text) columns += c == ',';
  if (columns != kCsvColumns) {
    return InvalidArgumentError(Where(filename, line) + "expected " + std::to_string(kCsvColumns) +
                                " columns, found " + std::to_string(columns));
  }
  size_t begin = 0;
  for (int c = 0; c < kCsvColumns; ++c) {
    size_t comma = text.find(',', begin);
    if (comma == std::string_view::npos) comma = text.size();
    RGMT_RETURN_IF_ERROR(
        ParseField(Trim(text.substr(begin, comma - begin)), filename, line, c + 1, &out[c]));
    begin = comma + 1;
  }
  return OkStatus();
}

}  // namespace

StatusOr<CsvMotion> ParseMotionCsv(std::string_view text, const std::string& filename) {
  CsvMotion motion;
  motion.values.reserve(text.size() / 8);
  int line = 0;
  int first_blank = 0;  // line of the first blank line of a run, 0 when none
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view row = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line;
    if (!row.empty() && row.back() == '\r') row.remove_suffix(1);
    if (Trim(row).empty()) {
      if (first_blank == 0) first_blank = line;
      continue;
    }
    if (first_blank != 0) {
      return InvalidArgumentError(Where(filename, first_blank) +
                                  "blank line before the last frame");
    }
    motion.values.resize(motion.values.size() + kCsvColumns);
    RGMT_RETURN_IF_ERROR(
        ParseLine(row, filename, line, motion.values.data() + motion.values.size() - kCsvColumns));
    ++motion.num_frames;
  }
  if (motion.num_frames == 0) return InvalidArgumentError(filename + ": file is empty (no frames)");
  return motion;
}

StatusOr<CsvMotion> ReadMotionCsv(const std::string& path) {
  RGMT_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  return ParseMotionCsv(text, path);
}

std::string FormatMotionCsv(const CsvMotion& motion) {
  std::string out;
  out.reserve(static_cast<size_t>(motion.num_frames) * kCsvColumns * 14);
  char buf[32];
  for (int i = 0; i < motion.num_frames; ++i) {
    const double* f = motion.frame(i);
    for (int c = 0; c < kCsvColumns; ++c) {
      // +0.0 for -0.0 keeps the files tidy.
      const double v = f[c] == 0.0 ? 0.0 : f[c];
      const int n = std::snprintf(buf, sizeof(buf), "%.9g", v);
      out.append(buf, static_cast<size_t>(n));
      out.push_back(c + 1 < kCsvColumns ? ',' : '\n');
    }
  }
  return out;
}

}  // namespace rgmt::motion
