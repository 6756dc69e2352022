// `rgmt motion import|inspect|generate`: the motion library front end (docs/motions.md).
//   rgmt motion import CSV|DIR... -o LIB [--fps X] [--source TAG] [--append]
//   rgmt motion inspect LIB [--format table|csv|json]
//   rgmt motion generate -o DIR
// MotionMain itself is declared in deploy/cli/commands.h; this header holds the pieces that the
// subcommands share and that tests call directly.
#ifndef RGMT_DEPLOY_CLI_MOTION_COMMAND_H_
#define RGMT_DEPLOY_CLI_MOTION_COMMAND_H_

#include <string>
#include <vector>

#include "common/motion/stats.h"
#include "common/util/status.h"
#include "deploy/cli/commands.h"
#include "proto/motion.pb.h"

namespace rgmt::deploy {

enum class StatsFormat { kTable, kCsv, kJson };

// "table", "csv" or "json"; kInvalidArgument otherwise ("--format (xml) must be table, csv
// or json").
StatusOr<StatsFormat> ParseStatsFormat(const std::string& text);

// The CSV files named by `inputs`: files as given, folders expanded to their *.csv files
// (sorted, not recursive). kNotFound for a missing path, kInvalidArgument for a folder
// without CSV files or a file that is not a regular file.
StatusOr<std::vector<std::string>> ExpandCsvInputs(const std::vector<std::string>& inputs);

// The inspect report of `library` (read from `filename`) with per-clip `stats`: a summary,
// one row per clip, and per source the median of the clips' 99th-percentile statistics.
std::string FormatLibraryReport(const motion::MotionLibrary& library, const std::string& filename,
                                const std::vector<motion::ClipStats>& stats, StatsFormat format);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_CLI_MOTION_COMMAND_H_
