// The run config (embedded defaults plus --set overrides) and its motion library, shared by
// the environment benchmarks.
#ifndef RGMT_TESTS_BENCH_ENV_SETUP_H_
#define RGMT_TESTS_BENCH_ENV_SETUP_H_

#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/motion/library.h"

namespace rgmt::bench {

struct EnvSetup {
  config::RunConfig config;
  std::shared_ptr<const motion::MotionLibrary> library;
  int exit_code = 0;  // 2 for a bad override, 1 for a library that does not load; 0 = ok
};

// The run config (`config_path`, "" = the paper's) with `sets` applied, and its motions.
inline EnvSetup LoadEnvSetup(const std::vector<std::string>& sets,
                             const std::string& config_path = "") {
  EnvSetup s;
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << cfg.status().message() << "\n";
    s.exit_code = 2;
    return s;
  }
  s.config = *cfg;
  StatusOr<motion::MotionLibrary> lib = motion::LoadConfiguredLibrary(cfg->motions());
  if (!lib.ok()) {
    std::cerr << lib.status().message() << "\n";
    s.exit_code = 1;
    return s;
  }
  s.library = std::make_shared<const motion::MotionLibrary>(std::move(lib).value());
  return s;
}

}  // namespace rgmt::bench

#endif  // RGMT_TESTS_BENCH_ENV_SETUP_H_
