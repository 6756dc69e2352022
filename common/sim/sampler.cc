#include "common/sim/sampler.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace rgmt::sim {

BinLayout::BinLayout(const std::vector<int>& clip_frames, double fps, double bin_s)
    : clip_frames_(clip_frames) {
  frames_per_bin_ = std::max(1, static_cast<int>(std::lround(bin_s * fps)));
  clip_first_bin_.reserve(clip_frames.size() + 1);
  for (int c = 0; c < static_cast<int>(clip_frames.size()); ++c) {
    RGMT_CHECK(clip_frames[c] >= 2) << "clip " << c << " has " << clip_frames[c] << " frames";
    clip_first_bin_.push_back(num_bins());
    for (int start = 0; start < clip_frames[c]; start += frames_per_bin_) {
      // Bins cover the startable frames [0, n - 1): the last frame only ends episodes.
      if (start >= clip_frames[c] - 1) break;
      bin_clip_.push_back(c);
      bin_start_.push_back(start);
      bin_frames_.push_back(std::min(frames_per_bin_, clip_frames[c] - start));
    }
  }
  clip_first_bin_.push_back(num_bins());
}

int BinLayout::BinOf(int clip, int frame) const {
  RGMT_CHECK(clip >= 0 && clip < num_clips()) << "clip " << clip;
  const int last = clip_first_bin_[clip + 1] - 1;
  const int b = clip_first_bin_[clip] + std::max(0, frame) / frames_per_bin_;
  return std::min(b, last);
}

SamplingOptions SamplingOptions::FromConfig(const config::SamplingConfig& c) {
  SamplingOptions o;
  o.ema_alpha = c.ema_alpha();
  o.c_max = c.c_max();
  o.uniform_ratio = c.uniform_ratio();
  o.charge_start_bin = c.failure_attribution() == config::START_BIN;
  o.half_life_samples = c.half_life_samples();
  o.kernel_bins = c.failure_kernel_bins();
  o.kernel_decay = c.failure_kernel_decay();
  return o;
}

BinSampler::BinSampler(BinLayout layout, SamplingOptions options)
    : layout_(std::move(layout)), options_(options), ema_(layout_.num_bins(), 0.0) {
  RGMT_CHECK(layout_.num_bins() > 0) << "no bins";
  if (options_.half_life_samples > 0) {
    failures_.assign(layout_.num_bins(), 0.0);
    visits_.assign(layout_.num_bins(), 0.0);
  }
  Recompute();
}

void BinSampler::RecordEpisodes(std::span<const EpisodeOutcome> episodes) {
  for (const EpisodeOutcome& e : episodes) {
    RGMT_CHECK(e.start_bin >= 0 && e.end_bin < layout_.num_bins() && e.start_bin <= e.end_bin)
        << "bins " << e.start_bin << ".." << e.end_bin;
    RGMT_CHECK(layout_.bin_clip(e.start_bin) == layout_.bin_clip(e.end_bin))
        << "bins " << e.start_bin << ", " << e.end_bin << " of different clips";
  }
  if (options_.half_life_samples > 0) {
    int64_t steps = 0;
    for (const EpisodeOutcome& e : episodes) steps += std::max<int64_t>(0, e.steps);
    const double keep = std::exp2(-static_cast<double>(steps) / options_.half_life_samples);
    for (size_t b = 0; b < ema_.size(); ++b) {
      failures_[b] *= keep;
      visits_[b] *= keep;
    }
    for (const EpisodeOutcome& e : episodes) FoldRate(e);
    for (size_t b = 0; b < ema_.size(); ++b) ema_[b] = failures_[b] / (visits_[b] + 1.0);
  } else {
    for (const EpisodeOutcome& e : episodes) FoldEma(e);
  }
  Recompute();
}

void BinSampler::RecordEpisode(int start_bin, int end_bin, bool failed, int64_t steps) {
  const EpisodeOutcome e{start_bin, end_bin, failed, steps};
  RecordEpisodes({&e, 1});
}

void BinSampler::FoldEma(const EpisodeOutcome& e) {
  const double a = options_.ema_alpha;
  const double f = e.failed ? 1.0 : 0.0;
  if (options_.charge_start_bin) {
    ema_[e.start_bin] = (1 - a) * ema_[e.start_bin] + a * f;
    return;
  }
  for (int b = e.start_bin; b < e.end_bin; ++b) ema_[b] = (1 - a) * ema_[b];
  ema_[e.end_bin] = (1 - a) * ema_[e.end_bin] + a * f;
}

void BinSampler::FoldRate(const EpisodeOutcome& e) {
  const int charged = options_.charge_start_bin ? e.start_bin : e.end_bin;
  for (int b = e.start_bin; b <= charged; ++b) visits_[b] += 1.0;
  if (e.failed) failures_[charged] += 1.0;
}

void BinSampler::SetEma(std::vector<double> ema) {
  RGMT_CHECK(static_cast<int>(ema.size()) == layout_.num_bins()) << "size " << ema.size();
  ema_ = std::move(ema);
  if (options_.half_life_samples > 0) {
    for (size_t b = 0; b < ema_.size(); ++b) {
      visits_[b] = 1.0;
      failures_[b] = 2.0 * ema_[b];
    }
  }
  Recompute();
}

void BinSampler::SetProbabilities(std::span<const double> p) {
  RGMT_CHECK(static_cast<int>(p.size()) == layout_.num_bins()) << "size " << p.size();
  double sum = 0;
  for (double v : p) sum += std::max(0.0, v);
  probabilities_.assign(p.size(), 1.0 / p.size());
  if (sum > 0) {
    for (size_t i = 0; i < p.size(); ++i) probabilities_[i] = std::max(0.0, p[i]) / sum;
  }
  cumulative_.resize(p.size());
  std::partial_sum(probabilities_.begin(), probabilities_.end(), cumulative_.begin());
}

void BinSampler::Recompute() {
  const int n = layout_.num_bins();
  std::vector<double> clipped(n);
  for (int i = 0; i < n; ++i) clipped[i] = std::clamp(ema_[i], 0.0, options_.c_max);
  // The failure kernel: bin i also scores the next kernel_bins bins of its clip, weighted
  // decay^k and normalised over the bins that exist.
  std::vector<double> s(n);
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const int clip_end = layout_.first_bin(layout_.bin_clip(i) + 1);
    double acc = 0, weight = 0, w = 1;
    for (int k = 0; k <= options_.kernel_bins && i + k < clip_end;
         ++k, w *= options_.kernel_decay) {
      acc += w * clipped[i + k];
      weight += w;
    }
    s[i] = weight > 0 ? acc / weight : 0.0;
    sum += s[i];
  }
  // Normalize(s) then mix with the uniform baseline eps_u / N.
  std::vector<double> p(n);
  for (int i = 0; i < n; ++i) {
    p[i] = (sum > 0 ? s[i] / sum : 0.0) + options_.uniform_ratio / n;
  }
  SetProbabilities(p);
}

StartFrame BinSampler::Sample(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> u(0.0, cumulative_.back());
  const double x = u(rng);
  int bin = static_cast<int>(std::upper_bound(cumulative_.begin(), cumulative_.end(), x) -
                             cumulative_.begin());
  bin = std::min(bin, layout_.num_bins() - 1);
  const int clip = layout_.bin_clip(bin);
  const int last_start = layout_.clip_frames(clip) - 2;
  const int lo = layout_.bin_start(bin);
  const int hi = std::min(lo + layout_.bin_frames(bin) - 1, last_start);
  std::uniform_int_distribution<int> f(lo, std::max(lo, hi));
  return {clip, f(rng), bin};
}

UniformSampler::UniformSampler(BinLayout layout) : layout_(std::move(layout)) {
  int64_t total = 0;
  for (int c = 0; c < layout_.num_clips(); ++c) {
    total += layout_.clip_frames(c) - 1;
    cumulative_frames_.push_back(total);
  }
  RGMT_CHECK(total > 0) << "no startable frames";
}

StartFrame UniformSampler::Sample(std::mt19937_64& rng) const {
  std::uniform_int_distribution<int64_t> u(0, cumulative_frames_.back() - 1);
  const int64_t x = u(rng);
  const int clip =
      static_cast<int>(std::upper_bound(cumulative_frames_.begin(), cumulative_frames_.end(), x) -
                       cumulative_frames_.begin());
  const int64_t before = clip == 0 ? 0 : cumulative_frames_[clip - 1];
  const int frame = static_cast<int>(x - before);
  return {clip, frame, layout_.BinOf(clip, frame)};
}

}  // namespace rgmt::sim
