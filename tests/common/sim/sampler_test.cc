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
