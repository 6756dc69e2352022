// rgmt-learner: the run's learner process (learner/learner_service.h).
#include <cstdio>
#include <memory>

#include "common/protocol/process.h"
#include "common/util/log.h"
#include "learner/learner_ranks.h"
#include "learner/learner_service.h"

int main(int argc, char** argv) {
  // Under mpirun / srun: rank 0 is the learner below, the other ranks follow its updates.
  std::unique_ptr<rgmt::learner::LearnerRanks> ranks;
  if (rgmt::learner::LearnerRanks::Launched()) {
    auto r = rgmt::learner::LearnerRanks::Init(&argc, &argv);
    if (!r.ok()) {
      std::fprintf(stderr, "rgmt-learner: %s\n", r.status().message().c_str());
      return 2;
    }
    ranks = std::move(*r);
    if (ranks->rank() > 0) {
      const rgmt::Status s = ranks->Follow();
      if (!s.ok()) {
        RGMT_LOG(ERROR) << s.message();
        return 1;
      }
      return 0;
    }
  }
  std::string run_dir, from;
  int64_t iterations = -1, until = -1, inspect = -1;
  bool resume = false, quiet = false;
  double ingest_seconds = 0;
  rgmt::FlagParser flags(
      "rgmt-learner --config FILE --run-dir RUN [--from CKPT] [--resume] [--set path=value]...",
      "The run's learner: PPO with PACE and STAR on the actors' trajectory chunks; publishes\n"
      "weights, writes checkpoints, TensorBoard / CSV metrics and the iterations table.\n"
      "SIGINT / SIGTERM: stops after the current update, checkpoints, ends the run.\n"
      "Under mpirun -n K or srun --mpi=pmix: K data-parallel ranks; rank 0 is this learner,\n"
      "the others share every update's gradient slots (same bits as one rank;\n"
      "docs/learner_scaling.md).");
  flags.AddString("run-dir", &run_dir, "run folder (default runs/<run_id>)");
  flags.AddString("from", &from, "Stage II: the Stage I checkpoint pi_base");
  flags.AddInt("iterations", &iterations, "updates to run now (default: up to ppo.max_iterations)");
  flags.AddInt("until", &until,
               "run up to update N (absolute; wins over --iterations): a supervisor's restart");
  flags.AddBool("resume", &resume, "continue from RUN/checkpoints/latest.rgmtw when it exists");
  flags.AddInt("inspect-update", &inspect,
               "write update N's PACE/STAR internals to RUN/inspect_N.json");
  flags.AddBool("quiet", &quiet, "no progress lines");
  flags.AddDouble("ingest-seconds", &ingest_seconds,
                  "benchmark: only receive chunks for S seconds (no updates), print the ingest "
                  "rate, end the run");
  return rgmt::protocol::ProcessMain(
      "rgmt-learner", argc, argv, flags,
      [&](const rgmt::config::RunConfig& cfg, rgmt::bus::Bus* bus,
          const std::atomic<bool>* stop) -> rgmt::Status {
        rgmt::learner::LearnerServiceOptions o;
        o.config = cfg;
        o.run_dir = run_dir.empty() ? "runs/" + cfg.run_id() : run_dir;
        o.iterations = iterations;
        o.until = until;
        o.from_checkpoint = from;
        o.resume = resume;
        o.inspect_update = inspect;
        o.ranks = ranks.get();
        o.stop = stop;
        if (!quiet) o.progress = [](const std::string& line) { RGMT_LOG(INFO) << line; };
        o.ingest_only = ingest_seconds > 0;
        o.ingest_seconds = ingest_seconds;
        RGMT_ASSIGN_OR_RETURN(auto l, rgmt::learner::LearnerService::Create(o, bus));
        RGMT_RETURN_IF_ERROR(l->Run());
        if (o.ingest_only) {
          const rgmt::learner::IngestStats s = l->ingest();
          std::printf("ingest chunks %lld bytes %lld samples %lld seconds %.3f\n",
                      static_cast<long long>(s.chunks), static_cast<long long>(s.bytes),
                      static_cast<long long>(s.samples), s.seconds);
        }
        return rgmt::OkStatus();
      });
}
