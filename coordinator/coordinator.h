// The coordinator process's loop (`rgmt-coordinator`, DESIGN.md section 2). It owns the run's
// SQLite database (WAL): records the run, the library's motions and clips, and picks each
// role's clip set from the variant and the stored stratification. It folds the actors'
// episode reports into the acquisition bins' failure EMAs (Sec. "Adaptive Motion Sampling"),
// publishes SamplingTables, writes bins (EMA, probability, visits, failures) and actors
// (liveness) to the database, and marks an actor silent for runtime.timing.actor_timeout_s lost.
//
// Sync mode: the reports of one policy version are folded in together, in actor order, once
// every live actor that was running at that version has reported it; the table then says
// through_version = that version, and actors of the next version start from it. So one
// actor gives the same tables as the in-process trainer's sampler. Async mode folds reports
// as they come. Tables are also republished every runtime.timing.sampling_publish_period_s.
//
// A restarted coordinator takes the EMAs back from the database's bins.
#ifndef RGMT_COORDINATOR_COORDINATOR_H_
#define RGMT_COORDINATOR_COORDINATOR_H_

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "common/bus/bus.h"
#include "common/motion/motion_view.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::coordinator {

struct CoordinatorOptions {
  config::RunConfig config;                 // the run (validated)
  std::string run_dir;                      // RUN: RUN/run.db is created if missing
  const std::atomic<bool>* stop = nullptr;  // checked every poll
};

struct CoordinatorCounters {
  int64_t reports = 0;   // episode reports folded in
  int64_t episodes = 0;  // acquisition episodes folded in
  int64_t tables = 0;    // tables published
  int64_t through_version = -1;
  int64_t lost = 0;     // actors marked lost
  int64_t refused = 0;  // messages refused
};

class CoordinatorService {
 public:
  // Opens the database, records the library, chooses the clip sets. kFailedPrecondition for a
  // Stage II variant without a stratification ("run `rgmt stratify` first").
  static StatusOr<std::unique_ptr<CoordinatorService>> Create(const CoordinatorOptions& options,
                                                              bus::Bus* bus);
  ~CoordinatorService();

  // Polls until the learner says STOP or *stop (OkStatus; bins and actors written), or an
  // error (database).
  Status Run();

  CoordinatorCounters counters() const;

 private:
  struct Impl;
  struct Loop;  // Run's steps
  explicit CoordinatorService(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgmt::coordinator

#endif  // RGMT_COORDINATOR_COORDINATOR_H_
