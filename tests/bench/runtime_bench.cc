// End-to-end runtime figures (issue 6, benchmark b), all on this machine:
//  1. samples/s of `rgmt train` (coordinator + learner + N actor processes over Fast DDS
//     shared memory) against `rgmt train --in-process` (the same parts as threads over the
//     in-memory bus) with the same config, for N = 1 and 2: the ratio is the cost of
//     processes and DDS. Median over the updates after the first two (start-up).
//  2. the learner's ingest rate with the update switched off (rgmt-learner
//     --ingest-seconds): this process plays N actors publishing prebuilt paper-size chunks
//     (24 steps x 64 envs, 17.5 MB) as fast as the bus takes them; chunks/s, MB/s, samples/s.
//  3. one paper-config actor's production rate (RolloutWorker::Collect, 64 envs, paper
//     network), so (2) / (3) says how many actors one learner can absorb before it is the
//     bottleneck, and the learner's update rate (tests/bench/learner_bench) what it can train.
//  4. the learner's paper-config update rate for 1 and 2 threads and 2 MPI ranks, and the
//     "actors absorbed" figure: update samples/s over (3).
//   runtime_bench [--iterations=12] [--actors=1,2] [--ingest_actors=1,2,4] [--ingest_s=8]
//                 [--learner_envs=128] [--skip=e2e,ingest,actor,learner] [--gemm_backend=GEMM_EIGEN]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>

#include "actor/actor_service.h"
#include "actor/rollout_worker.h"
#include "common/bus/make_bus.h"
#include "common/bus/shm_cleanup.h"
#include "common/config/config.h"
#include "common/env/layout.h"
#include "common/motion/library.h"
#include "common/nn/gemm.h"
#include "common/protocol/protocol.h"
#include "common/store/run_db.h"
#include "learner/learner_ranks.h"
#include "tests/bench/bench_util.h"
#include "tests/common/bus/bus_test_util.h"
#include "tests/testing/testing.h"

namespace {

using namespace rgmt;
const std::string kSmall = std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto";
const std::string kPaper = std::string(RGMT_SOURCE_DIR) + "/deploy/configs/stage1_paper.textproto";

using rgmt::bench::ParseFlags;
using rgmt::bench::Say;

std::vector<int> Ints(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, ',');) out.push_back(std::stoi(x));
  return out;
}

std::string F(const char* fmt, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}
double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Median samples/s of a finished run's iterations after the first two.
double RunSamplesPerSecond(const std::string& dir) {
  auto db = store::RunDb::Open(dir + "/run.db", store::Mode::kReadOnly);
  if (!db.ok()) return 0;
  std::vector<double> sps;
  const std::vector<store::IterationRow> rows = (*db)->ListIterations().value();
  for (const store::IterationRow& r : rows) {
    if (r.iteration > 2) sps.push_back(r.samples_per_s);
  }
  return Median(sps);
}

double Train(const std::vector<std::string>& extra, const std::string& dir, int iterations,
             int actors) {
  bus::testing::ChildProcess p;
  std::vector<std::string> argv = {
      testing::BinPath("rgmt"),
      "train",
      "--config",
      kSmall,
      "--run-dir",
      dir,
      "--iterations",
      std::to_string(iterations),
      "--actors",
      std::to_string(actors),
      "--quiet",
      "--set",
      "runtime.bus.dds_domain_id=" + std::to_string(bus::testing::TestDomainId()),
      "--set",
      "run_id=" + bus::testing::UniqueRunId("bench")};
  argv.insert(argv.end(), extra.begin(), extra.end());
  if (!p.Start(argv) || p.Wait(1800) != 0) {
    Say("  run failed: " + dir);
    return 0;
  }
  return RunSamplesPerSecond(dir);
}

void EndToEnd(const std::vector<int>& actor_counts, int iterations) {
  Say("== 1. end to end, small config (16 envs per actor, horizon 24): samples/s, median of "
      "updates 3.." +
      std::to_string(iterations));
  for (int n : actor_counts) {
    testing::TempDir a, b;
    const double dds = Train({}, a.path(), iterations, n);
    const double local = Train({"--in-process"}, b.path(), iterations, n);
    Say("  actors " + std::to_string(n) + ": processes + DDS " + F("%.0f", dds) +
        " samples/s, in-process " + F("%.0f", local) + " samples/s, ratio " +
        F("%.2f", local > 0 ? dds / local : 0));
  }
}

void Ingest(const std::vector<int>& actor_counts, double seconds) {
  Say("== 2. learner ingest, update off: paper-size chunks (24 x 64 envs) from N publishers");
  for (int n : actor_counts) {
    const std::string run = bus::testing::UniqueRunId("ingest");
    const std::vector<std::string> sets = {
        "run_id=" + run,
        "runtime.bus.dds_domain_id=" + std::to_string(bus::testing::TestDomainId()),
        "runtime.sync=false",
        "runtime.max_policy_lag=1000000",
        "runtime.envs_per_actor=64",
        "ppo.horizon=24",
        "runtime.num_actors=" + std::to_string(n)};
    config::RunConfig cfg = config::LoadRunConfig(kSmall, sets).value();
    testing::TempDir dir;
    bus::testing::ChildProcess learner;
    std::vector<std::string> argv = {testing::BinPath("rgmt-learner"),
                                     "--config",
                                     kSmall,
                                     "--run-dir",
                                     dir.path(),
                                     "--ingest-seconds",
                                     F("%.1f", seconds),
                                     "--quiet"};
    for (const std::string& s : sets) argv.insert(argv.end(), {"--set", s});
    if (!learner.Start(argv)) return;
    auto bus = bus::MakeBus(cfg.runtime(), run).value();
    // The table the learner waits for: this library, one bin.
    const motion::MotionLibrary lib = motion::LoadConfiguredLibrary(cfg.motions()).value();
    const std::vector<motion::ClipRef> all = motion::AllClips(lib);
    auto tables = protocol::MakePublisher(*bus, protocol::kSampling).value();
    protocol::HeaderStamper stamper(run, "bench");
    wire::SamplingTable t;
    stamper.Stamp(protocol::kSampling, t.mutable_header());
    t.set_through_version(-1);
    t.set_library_crc(protocol::LibraryCrc(all));
    t.set_library_clips(static_cast<int>(all.size()));
    t.add_acquisition_clips(0);
    t.add_probabilities(1.0);
    (void)tables->Publish(t, bus::Duration(1));
    // One prebuilt chunk: the size and layout of a paper-config actor's.
    const env::ObsLayout layout{10, 10};
    actor::Trajectory traj;
    traj.Resize(64, 24, layout.actor_dim(), layout.critic_dim(), 29);
    traj.actor_obs.setConstant(0.1f);
    traj.critic_obs.setConstant(0.1f);
    traj.actions.setZero();
    traj.mean.setZero();
    traj.std.setOnes();
    traj.log_prob.setZero();
    traj.reward.setConstant(0.01f);
    traj.last_critic_obs.setZero();
    std::atomic<bool> done{false};
    std::vector<std::thread> pubs;
    for (int a = 0; a < n; ++a) {
      pubs.emplace_back([&, a] {
        auto chunks = protocol::MakePublisher(*bus, protocol::kTrajectories).value();
        auto beats = protocol::MakePublisher(*bus, protocol::kHeartbeats).value();
        wire::TrajectoryChunk c;
        actor::PackTrajectory(traj, a, a * 64, -1, &c);
        while (!done.load()) {
          wire::Heartbeat h;
          stamper.Stamp(protocol::kHeartbeats, h.mutable_header());
          h.set_actor_id(a);
          h.set_num_envs(64);
          h.set_num_acquisition(64);
          (void)beats->Publish(h, bus::Duration(0));
          stamper.Stamp(protocol::kTrajectories, c.mutable_header());
          (void)chunks->Publish(c, bus::Duration(0.5));
        }
      });
    }
    std::optional<std::string> line = learner.WaitForLine("ingest ", seconds + 120);
    done.store(true);
    for (std::thread& p : pubs) p.join();
    learner.Wait(30);
    if (!line) {
      Say("  publishers " + std::to_string(n) + ": no result from the learner");
      continue;
    }
    long long chunks = 0, bytes = 0, samples = 0;
    double secs = 1;
    std::sscanf(line->c_str(), "ingest chunks %lld bytes %lld samples %lld seconds %lf", &chunks,
                &bytes, &samples, &secs);
    Say("  publishers " + std::to_string(n) + ": " + F("%.1f", chunks / secs) + " chunks/s, " +
        F("%.0f", bytes / secs / 1e6) + " MB/s, " + F("%.0f", samples / secs) + " samples/s");
  }
}

double PaperActor() {
  Say("== 3. one paper-config actor (64 envs, paper network): RolloutWorker::Collect");
  config::RunConfig cfg = config::LoadRunConfig(kPaper, {}).value();
  auto lib = std::make_shared<const motion::MotionLibrary>(
      motion::LoadConfiguredLibrary(cfg.motions()).value());
  std::vector<motion::ClipRef> clips;
  for (const motion::ClipRef& c : motion::AllClips(*lib)) {
    if (c.num_frames >= 2) clips.push_back(c);
  }
  nn::PolicyIo io;
  auto policy = nn::Policy::Create(cfg.policy(), io, 1).value();
  actor::WorkerOptions wo;
  wo.env.env = cfg.env();
  wo.env.sampling = cfg.sampling();
  wo.env.num_envs = cfg.runtime().envs_per_actor();
  wo.horizon = cfg.ppo().horizon();
  auto worker = actor::RolloutWorker::Create(wo, lib, clips, {}, *policy).value();
  actor::Trajectory t;
  worker->Collect(&t);  // warm-up
  std::vector<double> rates;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    worker->Collect(&t);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rates.push_back(t.num_envs * t.horizon / s);
  }
  const env::StepTimes& e = worker->env().step_times();
  const double busy = e.total() + worker->inference_s() + worker->record_s();
  Say("  " + F("%.0f", Median(rates)) +
      " samples/s per actor (median of 3 horizons, one thread, products on " +
      nn::GemmDescription() + "); of its time: physics " + F("%.0f", 100 * e.physics_s / busy) +
      " %, inference " + F("%.0f", 100 * worker->inference_s() / busy) +
      " %, the rest of the env " + F("%.0f", 100 * (e.total() - e.physics_s) / busy) + " %");
  return Median(rates);
}

// 4. The learner's update rate at the paper config (tests/bench/learner_bench, 128 envs x 24
// steps: the paper's network and mini-batch shape, a smaller batch) for 1 and 2 threads and
// 2 MPI ranks x 1 thread, and how many paper actors each absorbs (its samples/s over one
// actor's from 3).
void Absorbed(double actor_sps, const std::string& envs) {
  Say("== 4. the learner's paper-config update (learner_bench --envs " + envs +
      ") and the actors it absorbs");
  const std::string bench = std::string(RGMT_BENCH_DIR) + "/learner_bench";
  std::string mpirun;
  for (const std::string& a : learner::LocalMpirunCommand(2)) mpirun += "'" + a + "' ";
  struct Case {
    const char* what;
    std::string command;
  };
  const std::string args = " --envs " + envs + " --updates 1";
  const std::vector<Case> cases = {{"1 rank x 1 thread ", bench + args + " --threads 1"},
                                   {"1 rank x 2 threads", bench + args + " --threads 2"},
                                   {"2 ranks x 1 thread", mpirun + bench + args + " --threads 1"}};
  double base = 0;
  for (const Case& c : cases) {
    const auto [rc, out] = testing::RunCommand(c.command);
    const size_t at = out.find("update: ");
    if (rc != 0 || at == std::string::npos) {
      Say(std::string("  ") + c.what + ": failed (" + std::to_string(rc) + ")\n" + out);
      continue;
    }
    const double sps = std::stod(out.substr(at + 8));
    const size_t roof = out.find("network math at ");
    if (base == 0) base = sps;
    Say(std::string("  ") + c.what + ": " + F("%.0f", sps) + " rollout samples/s (x" +
        F("%.2f", sps / base) + " of 1 x 1), " +
        (roof != std::string::npos ? out.substr(roof, out.find('\n', roof) - roof) : "") +
        "; absorbs " + F("%.2f", actor_sps > 0 ? sps / actor_sps : 0) + " paper actors");
  }
}

}  // namespace

int main(int argc, char** argv) {
  auto flags = ParseFlags(argc, argv);
  auto get = [&](const std::string& k, const std::string& d) {
    return flags.count(k) ? flags[k] : d;
  };
  const std::string skip = get("skip", "");
  // The products of this process (section 3): runtime.gemm_backend's values.
  nn::SetGemmBackend(get("gemm_backend", "GEMM_ONEDNN") == "GEMM_EIGEN" ? nn::GemmBackend::kEigen
                                                                        : nn::GemmBackend::kOneDnn);
  if (skip.find("e2e") == std::string::npos)
    EndToEnd(Ints(get("actors", "1,2")), std::stoi(get("iterations", "12")));
  if (skip.find("ingest") == std::string::npos)
    Ingest(Ints(get("ingest_actors", "1,2,4")), std::stod(get("ingest_s", "8")));
  double actor_sps = 0;
  if (skip.find("actor") == std::string::npos) actor_sps = PaperActor();
  if (skip.find("learner") == std::string::npos) Absorbed(actor_sps, get("learner_envs", "128"));
  bus::ShmCleanupOptions o;
  o.name_prefix = "fastrtps_";
  (void)bus::RemoveLeftoverShmFiles(o);
  return 0;
}
