// STAR (Sec. "STAR"): difficulty-conditioned advantage normalisation, trajectory-fragment
// scoring, and difficulty-weighted mixed mini-batches, over the acquisition transitions D of
// a time-major rollout (transition i = t * E + e; D = {i : role[i] == kAcquisition}).
//
// Interpretations (the paper leaves these open):
//  - H = {w_t > 1 + weight_tolerance}: the tolerance keeps an exactly uniform table, whose
//    w_t = B * (1 / B) may round above 1, out of H.
//  - Group moments use the unbiased std (as torch.std in rsl_rl); a group of one normalises
//    to 0 (its std is taken as 0), an empty group normalises nothing.
//  - A fragment is a maximal run of consecutive steps of one env inside D; it ends at a
//    transition whose episode ended (failure, time-out or divergence), at the rollout's last
//    step, or before a step of the env that is not in D. Fragment ids run env-major, then
//    by first step.
//  - Top-k ties: q descending, then the lower fragment id (lower env, earlier start) wins.
//    k_b = max(ceil(rho_topk * n_b - 1e-9), 1); the 1e-9 keeps 0.07 * 100 (7.000000000000001) at 7.
//  - Mini-batches: K = num_mini_batches batches per epoch with the plain sizes
//    M_k = ChunkSizes(|D|, K)[k] (so every epoch still processes |D| samples). Batch k takes
//    M*_k = min(M_k, max(floor(rho_star * M_k), 1)) draws from P (with replacement, weights
//    omega) and M_k - M*_k from D. The D draws are consecutive slices of an endless stream
//    of fresh shuffled permutations of D shared by the update's epochs, so across the epochs
//    every transition of D is used floor or ceil of (epochs * sum_k (M_k - M*_k)) / |D|
//    times. With an empty pool the epoch is exactly PartitionMiniBatches over D.
#ifndef RGMT_LEARNER_STAR_H_
#define RGMT_LEARNER_STAR_H_

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "common/util/status.h"
#include "learner/gae.h"
#include "learner/minibatch.h"
#include "learner/rollout_storage.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

struct StarOptions {
  double rho_topk = 0.05;          // share of (bin, fragment) pairs kept per bin
  double rho_star = 0.25;          // share of each mini-batch drawn from the pool
  double advantage_eps = 1e-8;     // epsilon of the group normalisation
  double weight_tolerance = 1e-6;  // H = {w > 1 + weight_tolerance}
  // Reads the star section (weight_tolerance keeps its default).
  static StarOptions FromConfig(const config::StarConfig& star);
  // kInvalidArgument unless rho_topk in (0, 1], rho_star in [0, 1], eps > 0, tolerance >= 0.
  Status Validate() const;
};

// Per-transition inputs over the whole buffer, num_envs * horizon entries each.
struct StarInputs {
  int num_envs = 0;
  int horizon = 0;
  std::span<const uint8_t> roles;    // D = the kAcquisition transitions
  std::span<const uint8_t> failure;  // any of the three flags ends a fragment
  std::span<const uint8_t> timeout;
  std::span<const uint8_t> diverged;
  std::span<const int32_t> bins;          // b_t
  std::span<const float> weights;         // w_t = B * p_{b_t} (see DifficultyWeights)
  std::span<const float> raw_advantages;  // A_t^raw = R_t - V_t
};

// A view of `storage` with its (GAE-filled) advantages() as the raw advantages.
StarInputs StarInputsFrom(const RolloutStorage& storage, std::span<const float> weights);

// weights[i] = num_bins * bin_probs[bins[i]]: bin_probs is the current acquisition sampling
// distribution indexed by global bin id (bins outside the acquisition set have p = 0) and
// num_bins is B, the bin count of that set. Aborts on a bin outside bin_probs.
void DifficultyWeights(std::span<const int32_t> bins, std::span<const double> bin_probs,
                       int num_bins, std::span<float> weights);

// q_{b,tau} of one (bin, fragment) pair.
struct BinScore {
  int32_t bin = 0;
  double q = 0.0;     // mean raw advantage of S_{b,tau}
  int32_t count = 0;  // |S_{b,tau}|
  int32_t rank = 0;   // 0 = best within the bin
  bool kept = false;  // among the bin's top k_b
};

struct Fragment {
  int32_t env = 0;
  int32_t first_step = 0;
  int32_t last_step = 0;         // inclusive
  bool ends_episode = false;     // its last transition ended the episode
  double eta = 0.0;              // mean w over its transitions
  bool kept = false;             // in T*
  std::vector<BinScore> scores;  // one per high-difficulty bin it touches, by bin
};

// Top-k selection of one high-difficulty bin.
struct BinSelection {
  int32_t bin = 0;
  int32_t num_pairs = 0;                // n_b
  int32_t k = 0;                        // k_b
  std::vector<int32_t> kept_fragments;  // best first
};

// Everything STAR decided for one update; the explanation "inspect update" serialises.
struct StarPlan {
  int32_t num_envs = 0;
  int32_t horizon = 0;
  StarOptions options;
  // Per transition of D, in ascending buffer index.
  std::vector<int32_t> transitions;          // buffer index
  std::vector<int32_t> bins;                 // b_t
  std::vector<float> weights;                // w_t
  std::vector<float> raw_advantages;         // A_t^raw
  std::vector<uint8_t> high;                 // 1 = in H
  std::vector<float> normalized_advantages;  // A_t
  std::vector<int32_t> fragment_of;          // tau(t)
  MomentStats high_stats;                    // mu_H, sigma_H
  MomentStats easy_stats;                    // mu_E, sigma_E
  std::vector<Fragment> fragments;           // by id
  std::vector<BinSelection> selections;      // one per high-difficulty bin, by bin
  std::vector<int32_t> pool;                 // P: buffer indices, ascending
  std::vector<double> pool_weights;          // omega per pool entry (sums to 1)
};

// Runs STAR's normalisation, fragmenting, scoring and pool construction. Writes A_t to
// normalized_out[i] for i in D when normalized_out is non-empty (other entries untouched).
// Aborts (RGMT_CHECK) on a size mismatch.
StarPlan PlanStar(const StarInputs& in, const StarOptions& options,
                  std::span<float> normalized_out = {});

// Builds each epoch's acquisition mini-batches from a plan (see the header comment). Keeps
// the D stream across epochs, so use one sampler per update. `plan` must outlive it.
class StarMiniBatchSampler {
 public:
  // Aborts unless num_mini_batches >= 1.
  StarMiniBatchSampler(const StarPlan& plan, int num_mini_batches);
  // Appends the num_mini_batches batches of epoch `epoch` to *out.
  void NextEpoch(int epoch, std::mt19937_64& rng, std::vector<MiniBatch>* out);
  // M_k and M*_k of batch k (M*_k = 0 with an empty pool).
  int mini_batch_size(int k) const { return sizes_[static_cast<size_t>(k)]; }
  int pool_draws(int k) const { return pool_draws_[static_cast<size_t>(k)]; }

 private:
  void TakeFromStream(size_t count, std::mt19937_64& rng, std::vector<int32_t>* out);
  int32_t DrawFromPool(std::mt19937_64& rng) const;

  const StarPlan& plan_;
  int num_mini_batches_;
  std::vector<int32_t> sizes_;
  std::vector<int32_t> pool_draws_;
  std::vector<double> cumulative_;  // running sum of pool_weights
  std::vector<int32_t> stream_;     // the current permutation of D
  size_t cursor_;
};

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_STAR_H_
