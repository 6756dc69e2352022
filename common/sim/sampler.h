// Start-frame samplers (Sec. "Adaptive Motion Sampling"). Every clip is cut into bins of
// bin_duration_s; a BinSampler keeps a failure statistic c_i per bin and draws starts from
//   s = Normalize(K * clip(c, 0, c_max)),   p_i = (s_i + eps_u / N) / sum_j (s_j + eps_u / N),
// where K is BeyondMimic's failure kernel over the next bins of a clip (identity by default).
// Episodes are charged to bins as failure_attribution says: FAILURE_BIN (BeyondMimic) visits
// every bin an episode covered and charges its failure to the bin it ended in (c_i: the chance
// an episode that reaches bin i fails there; time-outs are not failures); START_BIN visits and
// charges only the bin it started in (c_i: the chance a start in bin i fails before the clip
// ends). What c_i remembers is the SamplingConfig's choice:
//  - per-episode EMA (half_life_samples 0, the paper's equation): c_i <- (1 - alpha) c_i +
//    alpha f_i once for each visit of bin i, f_i = 1 for a charged failure, else 0;
//  - a failure rate with a half-life in training time (half_life_samples H > 0):
//    c_i = F_i / (V_i + 1), the decayed failures and visits of bin i, every count multiplied
//    by 2^(-n / H) as n acquisition samples (the policy steps of the episodes recorded) pass.
// The UniformSampler draws start frames uniformly (consolidation environments on D_m). Plain
// library types: the coordinator owns the BinSampler; actors read its probability table
// (ProbabilityTable / SetProbabilities).
#ifndef RGMT_COMMON_SIM_SAMPLER_H_
#define RGMT_COMMON_SIM_SAMPLER_H_

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::sim {

// Bins of a set of clips, concatenated clip by clip (global bin index).
class BinLayout {
 public:
  BinLayout() = default;
  // `clip_frames[c]` frames per clip (each >= 2), bins of round(bin_s * fps) frames (>= 1);
  // a clip's last bin takes the remainder.
  BinLayout(const std::vector<int>& clip_frames, double fps, double bin_s);

  int num_bins() const { return static_cast<int>(bin_clip_.size()); }
  int num_clips() const { return static_cast<int>(clip_frames_.size()); }
  int clip_frames(int clip) const { return clip_frames_[clip]; }
  int bin_clip(int bin) const { return bin_clip_[bin]; }
  int bin_start(int bin) const { return bin_start_[bin]; }  // frame within the clip
  int bin_frames(int bin) const { return bin_frames_[bin]; }
  int first_bin(int clip) const { return clip_first_bin_[clip]; }
  // Global bin of `frame` (clamped into the clip) of `clip`.
  int BinOf(int clip, int frame) const;

 private:
  std::vector<int> clip_frames_;
  std::vector<int> clip_first_bin_;
  std::vector<int> bin_clip_, bin_start_, bin_frames_;
  int frames_per_bin_ = 1;
};

// A start state: clip and frame within the clip.
struct StartFrame {
  int clip = 0;
  int frame = 0;
  int bin = 0;
};

struct SamplingOptions {
  double ema_alpha = 0.001;       // alpha, in (0, 1]
  double c_max = 1.0;             // clip bound of the statistic, > 0
  double uniform_ratio = 0.1;     // epsilon_u, >= 0
  bool charge_start_bin = false;  // failure_attribution START_BIN
  double half_life_samples = 0;   // H; 0 = the per-episode EMA
  int kernel_bins = 0;            // failure kernel: the next bins of the clip that count
  double kernel_decay = 0.8;      // their weight decay^k
  static SamplingOptions FromConfig(const config::SamplingConfig& c);
};

// One finished acquisition episode: it covered global bins [start_bin, end_bin] of one clip
// in `steps` policy steps and failed in end_bin or not (time-out).
struct EpisodeOutcome {
  int start_bin = 0;
  int end_bin = 0;
  bool failed = false;
  int64_t steps = 0;
};

// The adaptive sampler. Not thread-safe; Sample is const and may run concurrently with
// other Sample calls.
class BinSampler {
 public:
  BinSampler(BinLayout layout, SamplingOptions options);

  // Folds a batch of episodes into the statistic (in order; with a half-life, the batch's
  // steps first age every count, then its episodes are added) and recomputes p once.
  // CHECKs that each episode's bins are of one clip, in order.
  void RecordEpisodes(std::span<const EpisodeOutcome> episodes);
  void RecordEpisode(int start_bin, int end_bin, bool failed, int64_t steps = 0);

  // p over global bins (size num_bins, sums to 1).
  const std::vector<double>& probabilities() const { return probabilities_; }
  // c, the per-bin statistic (the EMA, or the decayed failure rate).
  const std::vector<double>& ema() const { return ema_; }
  // With a half-life: the decayed visit weight V_i of each bin (empty otherwise).
  const std::vector<double>& decayed_visits() const { return visits_; }
  // Replaces c (e.g. from the database) and recomputes p. With a half-life each bin restarts
  // from its rate with the weight of one visit (V_i = 1, F_i = 2 c_i). CHECKs the size.
  void SetEma(std::vector<double> ema);
  // Replaces p directly (an actor applying a published table); normalises. CHECKs the size.
  void SetProbabilities(std::span<const double> p);

  // Draws a bin from p and a frame uniformly inside it (never the clip's last frame, so an
  // episode has at least one step).
  StartFrame Sample(std::mt19937_64& rng) const;

  const BinLayout& layout() const { return layout_; }

 private:
  void Recompute();
  void FoldEma(const EpisodeOutcome& e);
  void FoldRate(const EpisodeOutcome& e);

  BinLayout layout_;
  SamplingOptions options_;
  std::vector<double> ema_;
  std::vector<double> failures_, visits_;  // half-life mode: F_i, V_i
  std::vector<double> probabilities_;
  std::vector<double> cumulative_;
};

// Uniform start frames over every clip (frames weighted equally).
class UniformSampler {
 public:
  explicit UniformSampler(BinLayout layout);
  StartFrame Sample(std::mt19937_64& rng) const;
  const BinLayout& layout() const { return layout_; }

 private:
  BinLayout layout_;
  std::vector<int64_t> cumulative_frames_;  // startable frames (all but the last) per clip
};

}  // namespace rgmt::sim

#endif  // RGMT_COMMON_SIM_SAMPLER_H_
