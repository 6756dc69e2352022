// Mean (and median) mj_step time (us) of the shipped G1 standing under the env's PD (with the
// test's balance action, so the robot stays on its feet: 8 foot contacts), at dt 2 ms.
//   build/bench/mj_step_bench [steps]   (default 20000)
#include <mujoco/mujoco.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "common/sim/model.h"
#include "tests/common/sim/stand_controller.h"

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::atoi(argv[1]) : 20000;
  if (steps < 1) {
    std::fprintf(stderr, "usage: mj_step_bench [steps >= 1]\n");
    return 2;
  }
  rgmt::StatusOr<rgmt::sim::ModelPtr> model = rgmt::sim::LoadG1Model();
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", model.status().ToString().c_str());
    return 1;
  }
  const mjModel* m = model->get();
  rgmt::sim::DataPtr d = rgmt::sim::MakeData(m);
  rgmt::sim::SetDefaultPose(m, d.get());
  const rgmt::sim_test::PdGains gains = rgmt::sim_test::BeyondMimicGains();
  rgmt::sim_test::BalanceAction action(m, gains);

  // 1 s to land and settle, untimed
  for (int s = 0; s < 500; ++s) {
    rgmt::sim_test::ApplyPd(gains, action.Targets(m, d.get()), d.get());
    mj_step(m, d.get());
  }
  std::vector<double> step_us(steps);
  long contacts = 0;
  for (int s = 0; s < steps; ++s) {
    rgmt::sim_test::ApplyPd(gains, action.Targets(m, d.get()), d.get());
    const auto t0 = std::chrono::steady_clock::now();
    mj_step(m, d.get());
    const auto t1 = std::chrono::steady_clock::now();
    step_us[s] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    contacts += d->ncon;
  }
  double total_us = 0.0;
  for (const double us : step_us) total_us += us;
  std::nth_element(step_us.begin(), step_us.begin() + steps / 2, step_us.end());
  const double median_us = step_us[steps / 2];
  const double min_us = *std::min_element(step_us.begin(), step_us.begin() + steps / 2 + 1);
  const bool standing = d->qpos[2] > 0.6 && d->warning[mjWARN_BADQACC].number == 0;
  std::printf(
      "mj_step: mean %.2f us, median %.2f us, min %.2f us over %d steps (%.2f contacts/step, "
      "%s)\n",
      total_us / steps, median_us, min_us, steps, static_cast<double>(contacts) / steps,
      standing ? "standing" : "FELL");
  return standing ? 0 : 1;
}
