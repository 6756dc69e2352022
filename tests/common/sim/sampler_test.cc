#include "common/sim/sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rgmt::sim {
namespace {

TEST(BinLayoutTest, CutsClipsIntoBins) {
  // 50 Hz, 1 s bins: a 120-frame clip -> bins [0,50) [50,100) [100,120); startable frames
  // are 0..118, so all three bins exist. A 51-frame clip -> one bin (frame 50 only ends).
  const BinLayout l({120, 51}, 50, 1.0);
  ASSERT_EQ(l.num_bins(), 4);
  EXPECT_EQ(l.bin_start(2), 100);
  EXPECT_EQ(l.bin_frames(2), 20);
  EXPECT_EQ(l.bin_clip(3), 1);
  EXPECT_EQ(l.first_bin(1), 3);
  EXPECT_EQ(l.BinOf(0, 49), 0);
  EXPECT_EQ(l.BinOf(0, 50), 1);
  EXPECT_EQ(l.BinOf(0, 119), 2);
  EXPECT_EQ(l.BinOf(1, 50), 3);
}

TEST(BinSamplerTest, StartsUniformAndFollowsThePapersEquations) {
  SamplingOptions o;
  o.ema_alpha = 0.5;
  o.c_max = 0.4;
  o.uniform_ratio = 0.1;
  BinSampler s(BinLayout({200}, 50, 1.0), o);  // 4 bins
  for (double p : s.probabilities()) EXPECT_DOUBLE_EQ(p, 0.25);
  // Episode from bin 0 failing in bin 2: c = [0, 0, 0.5, 0] -> clipped [0, 0, 0.4, 0]
  // -> s = [0, 0, 1, 0] -> p ∝ s + 0.1 / 4 = [0.025, 0.025, 1.025, 0.025] / 1.1.
  s.RecordEpisode(0, 2, true);
  EXPECT_DOUBLE_EQ(s.ema()[2], 0.5);
  EXPECT_NEAR(s.probabilities()[2], 1.025 / 1.1, 1e-12);
  EXPECT_NEAR(s.probabilities()[0], 0.025 / 1.1, 1e-12);
  // A time-out over bins 1..3 decays them: c = [0, 0, 0.25, 0] -> s = [0, 0, 1, 0] again.
  s.RecordEpisode(1, 3, false);
  EXPECT_DOUBLE_EQ(s.ema()[2], 0.25);
  EXPECT_NEAR(s.probabilities()[2], 1.025 / 1.1, 1e-12);
  // Failures in bins 2 and 3: c = [0, 0, 0.625, 0.5] -> clip [0, 0, 0.4, 0.4] -> s halves.
  s.RecordEpisode(2, 2, true);
  s.RecordEpisode(3, 3, true);
  EXPECT_NEAR(s.probabilities()[2], 0.525 / 1.1, 1e-12);
  EXPECT_NEAR(s.probabilities()[3], 0.525 / 1.1, 1e-12);
}

TEST(BinSamplerTest, StartBinAttributionChargesWhereTheEpisodeBegan) {
  // failure_attribution START_BIN: a start in bin 0 that fails in bin 2 raises bin 0, and a
  // time-out lowers only its own start bin.
  config::SamplingConfig c;
  c.set_ema_alpha(0.5);
  c.set_failure_attribution(config::START_BIN);
  const SamplingOptions o = SamplingOptions::FromConfig(c);
  EXPECT_TRUE(o.charge_start_bin);
  BinSampler s(BinLayout({200}, 50, 1.0), o);  // 4 bins
  s.RecordEpisode(0, 2, true);
  EXPECT_DOUBLE_EQ(s.ema()[0], 0.5);
  EXPECT_DOUBLE_EQ(s.ema()[2], 0.0);
  s.RecordEpisode(1, 3, false);
  EXPECT_DOUBLE_EQ(s.ema()[0], 0.5);
  EXPECT_DOUBLE_EQ(s.ema()[1], 0.0);
  EXPECT_GT(s.probabilities()[0], 0.9);
  // The default stays BeyondMimic's.
  EXPECT_FALSE(SamplingOptions::FromConfig(config::SamplingConfig()).charge_start_bin);
}

TEST(BinSamplerTest, HalfLifeAgesCountsBySamplesThenAddsTheBatch) {
  // H = 100 samples. A batch of 100 steps halves every count, then adds its episodes; c_i =
  // F_i / (V_i + 1).
  config::SamplingConfig c;
  c.set_half_life_samples(100);
  const SamplingOptions o = SamplingOptions::FromConfig(c);
  EXPECT_EQ(o.half_life_samples, 100);
  BinSampler s(BinLayout({200}, 50, 1.0), o);  // 4 bins
  // From bin 0 failing in bin 2 (FAILURE_BIN): bins 0..2 visited, bin 2 charged.
  const std::vector<EpisodeOutcome> first = {{0, 2, true, 60}, {1, 1, true, 40}};
  s.RecordEpisodes(first);  // ages zeros, then adds: V = [1, 2, 1, 0], F = [0, 1, 1, 0]
  EXPECT_DOUBLE_EQ(s.decayed_visits()[1], 2.0);
  EXPECT_DOUBLE_EQ(s.ema()[0], 0.0);
  EXPECT_DOUBLE_EQ(s.ema()[1], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.ema()[2], 0.5);
  // A time-out over bins 2..3 after 100 steps: V = [0.5, 1, 1.5, 1], F = [0, 0.5, 0.5, 0].
  s.RecordEpisode(2, 3, false, 100);
  EXPECT_DOUBLE_EQ(s.decayed_visits()[0], 0.5);
  EXPECT_DOUBLE_EQ(s.ema()[1], 0.5 / 2.0);
  EXPECT_DOUBLE_EQ(s.ema()[2], 0.5 / 2.5);
  EXPECT_DOUBLE_EQ(s.ema()[3], 0.0);
}

TEST(BinSamplerTest, AMasteredBinLosesItsProbabilityWithinTwoHalfLives) {
  // Bins 0 and 2 of 4 fail for 4000 samples; then the policy masters bin 2 (its episodes
  // reach the clip's end) while bin 0 keeps failing, for 2000 samples. With a half-life of
  // 1000 samples bin 2's rate falls to a quarter and its probability to less than half; the
  // per-episode EMA (alpha 0.001) keeps 90 % of bin 2's statistic: its memory is 1000
  // episodes of the bin, whatever the training time.
  struct Trace {
    double c_before, c_after, p_before, p_after;
  };
  auto run = [](SamplingOptions o) {
    BinSampler s(BinLayout({200}, 50, 1.0), o);
    for (int i = 0; i < 200; ++i) {
      s.RecordEpisode(2, 2, true, 10);
      s.RecordEpisode(0, 0, true, 10);
    }
    Trace t{s.ema()[2], 0, s.probabilities()[2], 0};
    for (int i = 0; i < 100; ++i) {
      s.RecordEpisode(2, 3, false, 10);
      s.RecordEpisode(0, 0, true, 10);
    }
    t.c_after = s.ema()[2];
    t.p_after = s.probabilities()[2];
    return t;
  };
  SamplingOptions ema;
  SamplingOptions half = ema;
  half.half_life_samples = 1000;
  const Trace e = run(ema), h = run(half);
  EXPECT_NEAR(h.p_before, 0.525 / 1.1, 0.01);  // bins 0 and 2 alike
  EXPECT_LT(h.c_after, 0.3 * h.c_before);
  EXPECT_LT(h.p_after, 0.5 * h.p_before);
  EXPECT_GT(e.c_after, 0.85 * e.c_before);
}

TEST(BinSamplerTest, FailureKernelScoresTheBinsBeforeAFailureWithinItsClip) {
  // kernel_bins 1, decay 0.5: s_i = (c_i + 0.5 c_{i+1}) / 1.5, the clip's last bin c_i / 1.
  SamplingOptions o;
  o.ema_alpha = 1.0;
  o.uniform_ratio = 0;
  o.kernel_bins = 1;
  o.kernel_decay = 0.5;
  BinSampler s(BinLayout({200, 100}, 50, 1.0), o);  // clip 0: bins 0..3, clip 1: bins 4, 5
  s.RecordEpisode(2, 2, true);  // c = [0, 0, 1, 0, 0, 0] -> s = [0, 1/3, 2/3, 0, 0, 0] / 1
  EXPECT_NEAR(s.probabilities()[1], 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.probabilities()[2], 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(s.probabilities()[3], 0.0);
  // A failure at clip 1's first bin does not raise clip 0's last bin.
  s.RecordEpisode(4, 4, true);  // c_4 = 1: s_4 = 1 / 1.5, s_3 stays 0
  EXPECT_DOUBLE_EQ(s.probabilities()[3], 0.0);
  EXPECT_GT(s.probabilities()[4], 0.0);
}

TEST(BinSamplerTest, SetEmaWithAHalfLifeRestartsEachBinFromItsRate) {
  SamplingOptions o;
  o.half_life_samples = 50;
  BinSampler s(BinLayout({200}, 50, 1.0), o);
  s.SetEma({0.0, 0.5, 0.25, 0.0});
  EXPECT_DOUBLE_EQ(s.ema()[1], 0.5);
  // The restored rate has the weight of one visit: one success of bin 1 (no ageing) gives
  // F / (V + 1) = 1 / 3.
  s.RecordEpisode(1, 1, false, 0);
  EXPECT_DOUBLE_EQ(s.ema()[1], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.ema()[2], 0.25);
}

TEST(BinSamplerTest, SamplesFollowTheTable) {
  BinSampler s(BinLayout({200, 100}, 50, 1.0), SamplingOptions{});
  std::vector<double> p = {0.1, 0.0, 0.6, 0.1, 0.1, 0.1};
  s.SetProbabilities(p);
  std::mt19937_64 rng(7);
  std::vector<int> counts(6, 0);
  const int n = 60000;
  for (int i = 0; i < n; ++i) {
    const StartFrame f = s.Sample(rng);
    ++counts[f.bin];
    ASSERT_EQ(s.layout().bin_clip(f.bin), f.clip);
    ASSERT_EQ(s.layout().BinOf(f.clip, f.frame), f.bin);
    ASSERT_LT(f.frame, s.layout().clip_frames(f.clip) - 1);
  }
  EXPECT_EQ(counts[1], 0);
  for (int b = 0; b < 6; ++b) EXPECT_NEAR(counts[b] / double(n), p[b], 0.01) << b;
}

TEST(BinSamplerTest, SameSeedSameStarts) {
  BinSampler s(BinLayout({300}, 50, 1.0), SamplingOptions{});
  std::mt19937_64 a(3), b(3);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(s.Sample(a).frame, s.Sample(b).frame);
}

TEST(UniformSamplerTest, EveryStartableFrameEquallyLikely) {
  UniformSampler s(BinLayout({11, 21}, 50, 1.0));  // 10 + 20 startable frames
  std::mt19937_64 rng(1);
  int clip1 = 0;
  const int n = 30000;
  for (int i = 0; i < n; ++i) {
    const StartFrame f = s.Sample(rng);
    clip1 += f.clip;
    ASSERT_LT(f.frame, s.layout().clip_frames(f.clip) - 1);
  }
  EXPECT_NEAR(clip1 / double(n), 20.0 / 30.0, 0.01);
}

}  // namespace
}  // namespace rgmt::sim
