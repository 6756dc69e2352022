// The deployment runner (`rgmt deploy`, Sec. "Real-World Evaluation and Deployment"): the
// trained policy at 50 Hz against a reference (a fixed motion or a live mocap stream, see
// reference_stream.h), with MuJoCo standing in for the robot: the runner sends joint targets,
// the "robot" runs its PD at 500 Hz. The policy sees only deployable observations, built by
// the actor's own code (common/env/observation.h): proprioception and action history, and
// the 21-token reference window; no privileged state, no noise.
//
// Safety: joint targets are clamped to the model's joint ranges (counted); a watchdog stops
// sending new targets (the robot holds the last ones) once obs + inference overran the policy
// period `deploy.watchdog_overruns` steps in a row; a checkpoint whose network does not fit
// the runner's observation config is refused at start.
#ifndef RGMT_DEPLOY_ROBOT_POLICY_RUNNER_H_
#define RGMT_DEPLOY_ROBOT_POLICY_RUNNER_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "common/nn/policy.h"
#include "common/util/status.h"
#include "deploy/robot/reference_stream.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

struct RunnerOptions {
  config::RunConfig config;     // env control / observation / termination, deploy, eval
  bool realtime = true;         // pace steps at the policy period (else as fast as possible)
  double duration_s = 0;        // stop after this much reference time (0: fixed motion to its end)
  double start_timeout_s = 30;  // live: give up if the stream has not started by then
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const std::string&)> progress;  // about once a second
  double added_latency_s = 0;  // testing: busy time added to every inference (watchdog)
};

struct RunnerReport {
  int64_t steps = 0;
  double seconds = 0;  // reference time run
  bool fell = false;   // |z_root - z_ref| > eval.failure_height_threshold_m
  double fell_at_s = -1;
  bool success = false;  // ran to the end without falling
  double mpjpe_mm = 0;   // root-relative, over the tracked bodies, until the fall
  double dvel_mm = 0, dacc_mm = 0;
  double latency_p50_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;  // obs + inference
  int64_t overruns = 0;  // steps whose obs + inference exceeded the period
  bool watchdog_tripped = false;
  int64_t clamped_targets = 0;  // joint targets moved into the joint range
  bool diverged = false;        // the simulation blew up (counts as a fall; the run stops)
  StreamCounters stream;
  double final_fade = 0;  // the reference's fade at the end (1 = standing)
  std::string Table() const;
  std::string Json() const;
};

// Checks that `policy` fits the observation config: history length, reference window, the
// 29-joint G1; kInvalidArgument naming both sides.
Status CheckPolicyFits(const nn::Policy& policy, const config::RunConfig& config,
                       const std::string& source);

// `poll(buffer, now)` moves whatever arrived into the buffer (a no-op for a fixed motion).
using PollFn = std::function<void(ReferenceBuffer* buffer, double now)>;

// Runs the policy against `reference` until it ends, duration_s passes or *stop.
// Errors: the model, a stream that never started.
StatusOr<RunnerReport> RunPolicy(const RunnerOptions& options, const nn::Policy& policy,
                                 ReferenceBuffer* reference, const PollFn& poll);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ROBOT_POLICY_RUNNER_H_
