// Strict reader and writer of the G1 motion CSV layout (docs/motions.md): no header, one
// row per frame, 36 comma-separated numbers: root position x y z (m), root quaternion
// x y z w, then the 29 joint angles (rad) in the model's joint order. The frame rate is not
// in the file: the caller supplies it on import.
#ifndef RGMT_COMMON_MOTION_CSV_READER_H_
#define RGMT_COMMON_MOTION_CSV_READER_H_

#include <string>
#include <string_view>
#include <vector>

#include "common/util/status.h"

namespace rgmt::motion {

inline constexpr int kCsvColumns = 36;
inline constexpr int kCsvQuatColumn = 3;   // 0-based: x y z w at 3..6
inline constexpr int kCsvJointColumn = 7;  // 0-based: first joint angle

// The frames of a CSV file in file order: values[i * kCsvColumns + c] is column c (0-based)
// of frame i, which came from line i + 1 of the file.
struct CsvMotion {
  int num_frames = 0;
  std::vector<double> values;
  const double* frame(int i) const { return values.data() + static_cast<size_t>(i) * kCsvColumns; }
};

// Parses CSV text; `filename` names the input in messages. Accepts '\n' or "\r\n" line ends,
// spaces or tabs around values, a leading '+', and blank lines at the end only. Errors
// (kInvalidArgument) name file, line and 1-based column:
//   "walk.csv:311: column 9 is NaN", "walk.csv:2: expected 36 columns, found 35",
//   "walk.csv:1: column 1 is not a number ('root_x')", "walk.csv: file is empty (no frames)".
StatusOr<CsvMotion> ParseMotionCsv(std::string_view text, const std::string& filename);

// ParseMotionCsv of the file at `path` (messages name `path`); kNotFound if it is missing.
StatusOr<CsvMotion> ReadMotionCsv(const std::string& path);

// The CSV text of `motion` (values printed with 9 significant digits, '\n' line ends).
std::string FormatMotionCsv(const CsvMotion& motion);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_CSV_READER_H_
