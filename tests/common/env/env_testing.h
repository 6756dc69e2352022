// Shared set-up of the environment tests: the shipped motions and a small BatchedEnv.
#ifndef RGMT_TESTS_COMMON_ENV_ENV_TESTING_H_
#define RGMT_TESTS_COMMON_ENV_ENV_TESTING_H_

#include <gtest/gtest.h>

#include <memory>

#include "common/config/config.h"
#include "common/env/env.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"

namespace rgmt::env::testing {

// The shipped motion library, loaded once per test binary.
inline std::shared_ptr<const motion::MotionLibrary> ShippedLibrary() {
  static std::shared_ptr<const motion::MotionLibrary> lib = [] {
    config::MotionConfig mc;
    StatusOr<motion::MotionLibrary> l = motion::LoadConfiguredLibrary(mc);
    EXPECT_TRUE(l.ok()) << l.status().message();
    return std::make_shared<const motion::MotionLibrary>(std::move(l).value());
  }();
  return lib;
}

// Index of the shipped motion named `name` (-1 if absent).
inline int MotionIndex(const motion::MotionLibrary& lib, const std::string& name) {
  for (int i = 0; i < lib.motions_size(); ++i) {
    if (lib.motions(i).name() == name) return i;
  }
  return -1;
}

// Options with the run config's defaults; `randomize` toggles every randomization row.
inline EnvOptions DefaultOptions(int num_envs, bool randomize, uint64_t seed = 1) {
  StatusOr<config::RunConfig> cfg = config::ParseRunConfig("", "test");
  EnvOptions o;
  o.env = cfg->env();
  o.env.mutable_randomization()->set_enabled(randomize);
  o.sampling = cfg->sampling();
  o.num_envs = num_envs;
  o.seed = seed;
  return o;
}

inline std::unique_ptr<BatchedEnv> MakeEnv(const EnvOptions& o, int num_consolidation = 0) {
  EnvOptions opts = o;
  opts.num_consolidation = num_consolidation;
  auto lib = ShippedLibrary();
  std::vector<motion::ClipRef> clips = motion::AllClips(*lib);
  StatusOr<std::unique_ptr<BatchedEnv>> env = BatchedEnv::Create(opts, lib, clips, clips);
  EXPECT_TRUE(env.ok()) << env.status().message();
  return env.ok() ? std::move(env).value() : nullptr;
}

// Index in AllClips of the first clip of motion `name`.
inline int ClipOf(const std::string& name) {
  auto lib = ShippedLibrary();
  const std::vector<motion::ClipRef> clips = motion::AllClips(*lib);
  const int m = MotionIndex(*lib, name);
  for (int c = 0; c < static_cast<int>(clips.size()); ++c) {
    if (clips[c].motion == m) return c;
  }
  return -1;
}

}  // namespace rgmt::env::testing

#endif  // RGMT_TESTS_COMMON_ENV_ENV_TESTING_H_
