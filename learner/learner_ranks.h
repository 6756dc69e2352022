// The learner's data-parallel ranks over MPI (Open MPI; `mpirun -n K rgmt-learner ...` or
// srun). Rank 0 is the learner process of DESIGN.md: it alone talks to the bus, the database
// and the checkpoint files. Before every update it broadcasts the rollout (the storage's
// buffers, raw) to the other ranks; every rank then runs the same UpdateEngine::Update, each
// on its share of the gradient slots (nn/parallel.h), and the slot gradients are summed in
// slot order across ranks, so every rank applies the same Adam step and an update gives the
// same bits for 1 and K ranks (and any thread count).
//
// Why the whole rollout and not a slice: PPO draws every epoch's mini-batches from the whole
// batch (and STAR's pool and GAE need all of it), so each rank needs every sample sooner or
// later; one broadcast per update costs a few per cent of the update at the paper's scale.
//
// The slot sum is an ordered chain: rank r receives out + slots[0 .. first) from rank r - 1 in
// blocks, adds its own slots in order and passes it on; the last rank broadcasts the result.
// That is the order DrainSlots uses in one process, which an MPI_Allreduce does not promise.
#ifndef RGMT_LEARNER_LEARNER_RANKS_H_
#define RGMT_LEARNER_LEARNER_RANKS_H_

#include <Eigen/Core>

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/nn/parallel.h"
#include "common/util/status.h"
#include "learner/update_engine.h"

namespace rgmt::learner {

class LearnerRanks final : public nn::SlotGroup {
 public:
  // True when this build has MPI (CMake found it).
  static bool Available();
  // True when the environment says an MPI launcher started this process (mpirun / srun set
  // OMPI_COMM_WORLD_SIZE, PMIX_RANK or PMI_SIZE).
  static bool Launched();
  // MPI_Init_thread (funneled). kFailedPrecondition when the build has no MPI.
  static StatusOr<std::unique_ptr<LearnerRanks>> Init(int* argc, char*** argv);
  // Rank 0: tells the others to stop (if nobody did); then MPI_Finalize.
  ~LearnerRanks() override;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void ReduceSlots(std::vector<nn::VecX<float>>* slots, int first, int end,
                   nn::VecOut<float> out) override;
  void ReduceSlots(std::vector<nn::VecX<double>>* slots, int first, int end,
                   nn::VecOut<double> out) override;
  void SumDisjoint(double* values, size_t count) override;

  // Rank 0's bytes on every rank (collective).
  void Broadcast(std::string* bytes);
  void Broadcast(std::span<std::byte> buffer);

  // Rank 0, collective with Follow() on the others. Init: the learner's options and state
  // (call after Restore / InitFromBase). Update: the rollout in the learner's storage, before
  // Update. Stop: the end (idempotent; the destructor calls it).
  void SendInit(const LearnerOptions& options, const UpdateEngine& learner);
  void SendUpdate(UpdateEngine& learner, const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs,
                  std::span<const double> acq_bin_probs);
  void SendStop();

  // Ranks > 0: replays rank 0's updates until it stops. Errors: a state that differs from
  // rank 0's (the parameters' CRC before an update), a bad init.
  Status Follow();

 private:
  LearnerRanks(int rank, int size) : rank_(rank), size_(size) {}
  template <typename S>
  void ChainReduce(std::vector<nn::VecX<S>>* slots, int first, int end, nn::VecOut<S> out);

  int rank_ = 0, size_ = 1;
  bool stopped_ = false;
  int threads_ = 1;
};

// The command that starts `ranks` learner ranks on this machine ahead of the learner's own
// argv: mpirun -n K with Open MPI's shared-memory transport only (--mca btl self,vader, the
// runtime on loopback), --oversubscribe (more ranks than cores is allowed: the bits do not
// depend on it) and, as root, --allow-run-as-root. `mpirun` is $RGMT_MPIRUN when set.
std::vector<std::string> LocalMpirunCommand(int ranks);

// CRC-32 of the actor's and the critic's parameters (the ranks' agreement check).
uint32_t ParamsCrc(const UpdateEngine& learner);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_LEARNER_RANKS_H_
