// The `rgmt` tool's subcommands. Each takes the arguments after its name and returns the
// process exit code: 0 ok, 1 runtime failure, 2 bad input. Errors go to stderr.
#ifndef RGMT_DEPLOY_CLI_COMMANDS_H_
#define RGMT_DEPLOY_CLI_COMMANDS_H_

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "common/util/flags.h"
#include "common/util/status.h"

namespace rgmt::deploy {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

// Parses `args` into `flags`. Returns the exit code to return at once (after printing the
// help: 0; after printing "rgmt NAME: message": 2), or nullopt to go on.
std::optional<int> ParseOrExit(FlagParser& flags, const std::vector<std::string>& args,
                               const char* name);

// kExitBadInput for bad input (kInvalidArgument, kNotFound, kFailedPrecondition, kDataLoss),
// else kExitFailure (protocol::ExitCodeFor, the process mains' rule).
int ExitCodeFor(const Status& status);

// RUN/config.textproto for a checkpoint at RUN/checkpoints/X.rgmtw when that file exists,
// else "" (the embedded defaults): how export and render find the config a policy trained with.
std::string RunConfigBesideCheckpoint(const std::string& checkpoint);

// Makes SIGINT / SIGTERM set the returned flag (the first one: a clean stop; a second one
// kills, the default action). Process-wide; idempotent.
const std::atomic<bool>* InstallStopSignals();

// `rgmt ARGS...`: dispatches on ARGS[0].
int RgmtMain(const std::vector<std::string>& args);

// `rgmt motion import|inspect|generate ...` (deploy/cli/motion_command.cc).
int MotionMain(const std::vector<std::string>& args);

// `rgmt train ...` (deploy/cli/train_command.cc).
int TrainMain(const std::vector<std::string>& args);

// `rgmt node ...`: one cluster node's share of a run (deploy/cli/node_command.cc).
int NodeMain(const std::vector<std::string>& args);

// `rgmt stratify ...` and `rgmt eval ...` (deploy/cli/pipeline_commands.cc).
int StratifyMain(const std::vector<std::string>& args);
int EvalMain(const std::vector<std::string>& args);

// `rgmt deploy ...` and `rgmt stream ...` (deploy/cli/deploy_command.cc).
int DeployMain(const std::vector<std::string>& args);
int StreamMain(const std::vector<std::string>& args);

// `rgmt export --checkpoint CKPT --onnx OUT` (deploy/cli/export_command.cc).
int ExportMain(const std::vector<std::string>& args);

// `rgmt render ... -o OUT.mp4` (deploy/cli/render_command.cc).
int RenderMain(const std::vector<std::string>& args);

// `rgmt report RUN... -o report.html` (deploy/cli/report_command.cc).
int ReportMain(const std::vector<std::string>& args);

// `rgmt stats bins|clips|actors|iterations ...` (deploy/cli/stats_command.cc).
int StatsMain(const std::vector<std::string>& args);

// `rgmt security init|verify DIR` (deploy/cli/security_command.cc).
int SecurityMain(const std::vector<std::string>& args);

// `rgmt config show|check ...` (deploy/cli/config_command.cc).
int ConfigMain(const std::vector<std::string>& args);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_CLI_COMMANDS_H_
