// rgmt-coordinator: the run's coordinator process (coordinator/coordinator.h).
#include "common/protocol/process.h"
#include "coordinator/coordinator.h"

int main(int argc, char** argv) {
  std::string run_dir;
  rgmt::FlagParser flags(
      "rgmt-coordinator --config FILE --run-dir RUN [--set path=value]...",
      "The run's coordinator: owns RUN/run.db (SQLite, WAL), folds episode reports into the\n"
      "per-bin failure EMAs, publishes sampling tables, tracks actor liveness.\n"
      "Exits when the learner ends the run, or on SIGINT / SIGTERM.");
  flags.AddString("run-dir", &run_dir, "run folder (default runs/<run_id>)");
  return rgmt::protocol::ProcessMain(
      "rgmt-coordinator", argc, argv, flags,
      [&](const rgmt::config::RunConfig& cfg, rgmt::bus::Bus* bus,
          const std::atomic<bool>* stop) -> rgmt::Status {
        rgmt::coordinator::CoordinatorOptions o;
        o.config = cfg;
        o.run_dir = run_dir.empty() ? "runs/" + cfg.run_id() : run_dir;
        o.stop = stop;
        RGMT_ASSIGN_OR_RETURN(auto c, rgmt::coordinator::CoordinatorService::Create(o, bus));
        return c->Run();
      });
}
