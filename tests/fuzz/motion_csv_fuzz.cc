// The CSV motion reader and importer: any bytes are parsed or refused with a Status; what
// parses prints and re-parses to the same text; what imports is a motion the library reader
// accepts (the importer never writes a library the reader refuses).
#include <memory>

#include "common/motion/csv_reader.h"
#include "common/motion/import.h"
#include "common/motion/library.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static motion::Importer* importer = motion::Importer::Create().value().release();
  const StatusOr<motion::CsvMotion> csv =
      motion::ParseMotionCsv(fuzz::Bytes(data, size), "fuzz.csv");
  if (!csv.ok()) return 0;
  fuzz::Require(csv->num_frames >= 1 && csv->values.size() == static_cast<size_t>(csv->num_frames) *
                                                                  motion::kCsvColumns,
                "a parsed CSV has num_frames x 36 values");
  const std::string text = motion::FormatMotionCsv(*csv);
  const StatusOr<motion::CsvMotion> again = motion::ParseMotionCsv(text, "again.csv");
  fuzz::Require(again.ok(), "FormatMotionCsv output parses");
  fuzz::Require(motion::FormatMotionCsv(*again) == text, "CSV print / parse is stable");

  motion::ImportOptions o;
  o.source = "fuzz";
  o.source_fps = 20.0 + 10.0 * (size % 7);  // 20 .. 80 Hz: resampling up and down
  StatusOr<motion::Motion> m = importer->ImportCsv(*csv, "fuzz", "fuzz.csv", o);
  if (!m.ok()) return 0;
  motion::MotionLibrary library = motion::NewLibrary(o.max_clip_s);
  fuzz::Require(motion::AddMotion(std::move(*m), &library).ok(),
                "an imported motion joins a library");
  fuzz::Require(motion::ValidateLibrary(library, "fuzz").ok(),
                "an imported motion passes the library checks");
  fuzz::Require(motion::ParseLibrary(motion::SerializeLibrary(library), "fuzz").ok(),
                "a library of an imported motion reads back");
  return 0;
}
