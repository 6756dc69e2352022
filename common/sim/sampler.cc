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
  return {c.ema_alpha(), c.c_max(), c.uniform_ratio(), c.failure_attribution() == config::START_BIN};
}

BinSampler::BinSampler(BinLayout layout, SamplingOptions options)
    : layout_(std::move(layout)), options_(options), ema_(layout_.num_bins(), 0.0) {
  RGMT_CHECK(layout_.num_bins() > 0) << "no bins";
  Recompute();
}

void BinSampler::RecordEpisode(int start_bin, int end_bin, bool failed) {
  RGMT_CHECK(start_bin >= 0 && end_bin < layout_.num_bins() && start_bin <= end_bin)
      << "bins " << start_bin << ".." << end_bin;
  RGMT_CHECK(layout_.bin_clip(start_bin) == layout_.bin_clip(end_bin))
      << "bins " << start_bin << ", " << end_bin << " of different clips";
  const double a = options_.ema_alpha;
  if (options_.charge_start_bin) {
    ema_[start_bin] = (1 - a) * ema_[start_bin] + a * (failed ? 1.0 : 0.0);
    Recompute();
    return;
  }
  for (int b = start_bin; b < end_bin; ++b) ema_[b] = (1 - a) * ema_[b];
  ema_[end_bin] = (1 - a) * ema_[end_bin] + a * (failed ? 1.0 : 0.0);
  Recompute();
}

void BinSampler::Update(std::span<const double> f) {
  RGMT_CHECK(static_cast<int>(f.size()) == layout_.num_bins()) << "size " << f.size();
  const double a = options_.ema_alpha;
  for (size_t i = 0; i < f.size(); ++i) ema_[i] = (1 - a) * ema_[i] + a * f[i];
  Recompute();
}

void BinSampler::SetEma(std::vector<double> ema) {
  RGMT_CHECK(static_cast<int>(ema.size()) == layout_.num_bins()) << "size " << ema.size();
  ema_ = std::move(ema);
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
  std::vector<double> s(n);
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    s[i] = std::clamp(ema_[i], 0.0, options_.c_max);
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
  int bin = static_cast<int>(std::upper_bound(cumulative_.begin(), cumulative_.end(), x) - cumulative_.begin());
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
  const int clip = static_cast<int>(std::upper_bound(cumulative_frames_.begin(), cumulative_frames_.end(), x) -
                                    cumulative_frames_.begin());
  const int64_t before = clip == 0 ? 0 : cumulative_frames_[clip - 1];
  const int frame = static_cast<int>(x - before);
  return {clip, frame, layout_.BinOf(clip, frame)};
}

}  // namespace rgmt::sim
