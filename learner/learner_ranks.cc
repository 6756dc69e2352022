#include "learner/learner_ranks.h"

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <string_view>

#include <unistd.h>

#ifdef RGMT_HAVE_MPI
#include <mpi.h>
#endif
#ifdef RGMT_SANITIZE
#include <sanitizer/lsan_interface.h>
#endif

#include "common/nn/weights_io.h"
#include "common/util/log.h"
#include "proto/learner_ranks.pb.h"

namespace rgmt::learner {

uint32_t ParamsCrc(const UpdateEngine& learner) {
  const Eigen::VectorXf& a = learner.policy().params();
  const Eigen::VectorXf& c = learner.critic().params();
  std::string bytes(reinterpret_cast<const char*>(a.data()),
                    static_cast<size_t>(a.size()) * sizeof(float));
  bytes.append(reinterpret_cast<const char*>(c.data()),
               static_cast<size_t>(c.size()) * sizeof(float));
  return nn::Crc32(bytes);
}

std::vector<std::string> LocalMpirunCommand(int ranks) {
  const char* mpirun = std::getenv("RGMT_MPIRUN");
  std::vector<std::string> argv = {mpirun != nullptr && *mpirun != '\0' ? mpirun : "mpirun",
                                   "-n",
                                   std::to_string(ranks),
                                   "--oversubscribe",
                                   "--bind-to",
                                   "none",
                                   "--mca",
                                   "btl",
                                   "self,vader",
                                   "--mca",
                                   "oob_tcp_if_include",
                                   "lo"};
  if (::geteuid() == 0) argv.push_back("--allow-run-as-root");
  return argv;
}

bool LearnerRanks::Launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

#ifdef RGMT_HAVE_MPI

namespace {

// MPI counts are int: big buffers go in pieces.
constexpr size_t kMaxPiece = size_t{1} << 30;

template <typename S>
MPI_Datatype MpiType();
template <>
MPI_Datatype MpiType<float>() {
  return MPI_FLOAT;
}
template <>
MPI_Datatype MpiType<double>() {
  return MPI_DOUBLE;
}

// In a sanitized build (docs/fuzzing.md), LeakSanitizer ignores what this thread allocates
// while one is alive, around every MPI call: Open MPI keeps about 116 KB per rank past
// MPI_Finalize, in components it dlcloses before the leak check, so no suppression can name
// them. 32 to 64 bytes per rank remain, allocated on another of Open MPI's threads: hence
// the leak check before MPI_Finalize (~LearnerRanks).
struct IgnoreLeaks {
#ifdef RGMT_SANITIZE
  IgnoreLeaks() { __lsan_disable(); }
  ~IgnoreLeaks() { __lsan_enable(); }
#else
  IgnoreLeaks() {}  // user-provided: no unused-variable warning
#endif
};

}  // namespace

bool LearnerRanks::Available() { return true; }

StatusOr<std::unique_ptr<LearnerRanks>> LearnerRanks::Init(int* argc, char*** argv) {
  int provided = 0, rc = 0;
  {
    IgnoreLeaks ignore;  // Open MPI's own allocations (sanitized build)
    rc = MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  }
  if (rc != MPI_SUCCESS) {
    return InternalError("MPI_Init_thread failed");
  }
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    return FailedPreconditionError("the MPI library gives no MPI_THREAD_FUNNELED support");
  }
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  return std::unique_ptr<LearnerRanks>(new LearnerRanks(rank, size));
}

LearnerRanks::~LearnerRanks() {
  if (rank_ == 0) SendStop();
#ifdef RGMT_SANITIZE
  // This process's leak check runs here, before MPI_Finalize: what Open MPI keeps past it (in
  // components it dlcloses, and the 32 to 64 bytes of its libevent thread) is still reachable
  // now, and it is not rgmt's. LeakSanitizer checks once: not again at exit.
  __lsan_do_leak_check();
#endif
  IgnoreLeaks ignore;
  MPI_Finalize();
}

void LearnerRanks::Broadcast(std::span<std::byte> buffer) {
  IgnoreLeaks ignore;
  for (size_t off = 0; off < buffer.size(); off += kMaxPiece) {
    const size_t n = std::min(kMaxPiece, buffer.size() - off);
    MPI_Bcast(buffer.data() + off, static_cast<int>(n), MPI_BYTE, 0, MPI_COMM_WORLD);
  }
}

void LearnerRanks::Broadcast(std::string* bytes) {
  uint64_t n = bytes->size();
  {
    IgnoreLeaks ignore;
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  }
  bytes->resize(n);
  Broadcast(std::span<std::byte>(reinterpret_cast<std::byte*>(bytes->data()), bytes->size()));
}

template <typename S>
void LearnerRanks::ChainReduce(std::vector<nn::VecX<S>>* slots, int first, int end,
                               nn::VecOut<S> out) {
  // Blocks of 256 Ki values: rank r + 1 adds block b while rank r adds block b + 1.
  constexpr nn::Index kBlock = nn::Index{1} << 18;
  constexpr nn::Index kSub = nn::Index{1} << 14;
  const nn::Index n = out.size();
  const MPI_Datatype type = MpiType<S>();
  IgnoreLeaks ignore;  // this thread's: the MPI calls (OpenMP's threads add the slots)
  for (nn::Index b = 0; b < n; b += kBlock) {
    const nn::Index len = std::min(kBlock, n - b);
    S* seg = out.data() + b;
    if (rank_ > 0)
      MPI_Recv(seg, static_cast<int>(len), type, rank_ - 1, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    const nn::Index subs = (len + kSub - 1) / kSub;
#pragma omp parallel for schedule(static) num_threads(std::max(1, threads_))
    for (nn::Index k = 0; k < subs; ++k) {
      const nn::Index o = b + k * kSub, m = std::min(kSub, n - o);
      for (int s = first; s < end; ++s) {
        out.segment(o, m) += (*slots)[s].segment(o, m);
        (*slots)[s].segment(o, m).setZero();
      }
    }
    if (rank_ + 1 < size_) MPI_Send(seg, static_cast<int>(len), type, rank_ + 1, 7, MPI_COMM_WORLD);
  }
  for (nn::Index off = 0; off < n; off += nn::Index{1} << 28) {
    const nn::Index m = std::min<nn::Index>(nn::Index{1} << 28, n - off);
    MPI_Bcast(out.data() + off, static_cast<int>(m), type, size_ - 1, MPI_COMM_WORLD);
  }
}

void LearnerRanks::ReduceSlots(std::vector<nn::VecX<float>>* slots, int first, int end,
                               nn::VecOut<float> out) {
  ChainReduce<float>(slots, first, end, out);
}
void LearnerRanks::ReduceSlots(std::vector<nn::VecX<double>>* slots, int first, int end,
                               nn::VecOut<double> out) {
  ChainReduce<double>(slots, first, end, out);
}

void LearnerRanks::SumDisjoint(double* values, size_t count) {
  if (count == 0) return;
  IgnoreLeaks ignore;
  MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(count), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
}

#else  // !RGMT_HAVE_MPI

bool LearnerRanks::Available() { return false; }

StatusOr<std::unique_ptr<LearnerRanks>> LearnerRanks::Init(int*, char***) {
  return FailedPreconditionError(
      "this rgmt-learner was built without MPI (install libopenmpi-dev and rebuild; "
      "deploy/install-deps.sh does)");
}

LearnerRanks::~LearnerRanks() = default;
void LearnerRanks::Broadcast(std::span<std::byte>) {}
void LearnerRanks::Broadcast(std::string*) {}
void LearnerRanks::ReduceSlots(std::vector<nn::VecX<float>>*, int, int, nn::VecOut<float>) {}
void LearnerRanks::ReduceSlots(std::vector<nn::VecX<double>>*, int, int, nn::VecOut<double>) {}
void LearnerRanks::SumDisjoint(double*, size_t) {}

#endif  // RGMT_HAVE_MPI

void LearnerRanks::SendInit(const LearnerOptions& options, const UpdateEngine& learner) {
  threads_ = nn::ResolveThreads({.threads = options.config.runtime().threads()});
  wire::LearnerRankMessage m;
  m.set_op(wire::LearnerRankMessage::INIT);
  *m.mutable_config() = options.config;
  m.set_history_length(options.io.history_length);
  m.set_ref_tokens(options.io.ref_tokens);
  m.set_prop_dim(options.io.prop_dim);
  m.set_action_dim(options.io.action_dim);
  m.set_ref_dim(options.io.ref_dim);
  m.set_critic_dim(options.critic_dim);
  m.set_num_envs(options.num_envs);
  m.set_num_acquisition_bins(options.num_acquisition_bins);
  m.set_checkpoint(nn::EncodeWeights(learner.Checkpoint()));
  std::string bytes = m.SerializeAsString();
  Broadcast(&bytes);
}

void LearnerRanks::SendUpdate(UpdateEngine& learner,
                              const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs,
                              std::span<const double> acq_bin_probs) {
  wire::LearnerRankMessage m;
  m.set_op(wire::LearnerRankMessage::UPDATE);
  m.set_update_num_envs(learner.storage().num_envs());
  for (double p : acq_bin_probs) m.add_acq_bin_probs(p);
  m.set_version(learner.version());
  m.set_params_crc(ParamsCrc(learner));
  std::string bytes = m.SerializeAsString();
  Broadcast(&bytes);
  for (std::span<std::byte> b : learner.storage().InputBuffers()) Broadcast(b);
  Eigen::MatrixXf last = last_critic_obs;
  Broadcast(std::span<std::byte>(reinterpret_cast<std::byte*>(last.data()),
                                 static_cast<size_t>(last.size()) * sizeof(float)));
}

void LearnerRanks::SendStop() {
  if (stopped_ || size_ < 2) {
    stopped_ = true;
    return;
  }
  stopped_ = true;
  wire::LearnerRankMessage m;
  m.set_op(wire::LearnerRankMessage::STOP);
  std::string bytes = m.SerializeAsString();
  Broadcast(&bytes);
}

Status LearnerRanks::Follow() {
  // Rank 0 decides when the run ends (it checkpoints first); mpirun forwards SIGINT / SIGTERM
  // to every rank, and a follower that died of it would leave rank 0 in a collective.
  std::signal(SIGINT, SIG_IGN);
  std::signal(SIGTERM, SIG_IGN);
  const std::string me = "learner rank " + std::to_string(rank_);
  std::unique_ptr<UpdateEngine> learner;
  std::unique_ptr<LearnerOptions> options;
  for (;;) {
    std::string bytes;
    Broadcast(&bytes);
    wire::LearnerRankMessage m;
    if (!m.ParseFromString(bytes))
      return DataLossError(me + ": a message from rank 0 does not parse");
    if (m.op() == wire::LearnerRankMessage::STOP) {
      if (learner) {
        RGMT_LOG(INFO) << me << ": stopped at update " << learner->version();
      }
      return OkStatus();
    }
    if (m.op() == wire::LearnerRankMessage::INIT) {
      options = std::make_unique<LearnerOptions>();
      options->config = m.config();
      options->io.history_length = m.history_length();
      options->io.ref_tokens = m.ref_tokens();
      options->io.prop_dim = m.prop_dim();
      options->io.action_dim = m.action_dim();
      options->io.ref_dim = m.ref_dim();
      options->critic_dim = m.critic_dim();
      options->num_envs = m.num_envs();
      options->num_acquisition_bins = m.num_acquisition_bins();
      options->group = this;
      threads_ = nn::ResolveThreads({.threads = options->config.runtime().threads()});
      RGMT_ASSIGN_OR_RETURN(learner, MakeUpdateEngine(*options));
      RGMT_ASSIGN_OR_RETURN(nn::WeightsFile ckpt,
                            nn::DecodeWeights(m.checkpoint(), "rank 0's learner state"));
      RGMT_RETURN_IF_ERROR(learner->Restore(ckpt, "rank 0's learner state"));
      RGMT_LOG(INFO) << me << " of " << size_ << ": following rank 0 from update "
                     << learner->version();
      continue;
    }
    if (!learner) return FailedPreconditionError(me + ": an update from rank 0 before its init");
    if (m.version() != learner->version() || m.params_crc() != ParamsCrc(*learner)) {
      return InternalError(
          me + ": state differs from rank 0's before update " + std::to_string(m.version() + 1) +
          " (version " + std::to_string(learner->version()) + ", parameter CRC " +
          std::to_string(ParamsCrc(*learner)) + " vs " + std::to_string(m.params_crc()) + ")");
    }
    learner->SetNumEnvs(m.update_num_envs());
    RolloutStorage& s = learner->storage();
    s.Clear();
    for (std::span<std::byte> b : s.InputBuffers()) Broadcast(b);
    s.MarkStepsWritten();
    Eigen::MatrixXf last(options->critic_dim, m.update_num_envs());
    Broadcast(std::span<std::byte>(reinterpret_cast<std::byte*>(last.data()),
                                   static_cast<size_t>(last.size()) * sizeof(float)));
    const std::vector<double> probs(m.acq_bin_probs().begin(), m.acq_bin_probs().end());
    learner->Update(last, probs);
  }
}

}  // namespace rgmt::learner
