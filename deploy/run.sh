#!/usr/bin/env bash
# The main job on embedded defaults: installs what is missing, builds, and runs a small local
# Stage I training on the shipped motions (deploy/configs/small.textproto: a coordinator, a
# learner and 2 actor processes over Fast DDS shared memory; about 5 minutes on 2 cores),
# then evaluates the result from frame 0 with the paper's metrics, without and with domain
# randomisation. Extra arguments go to `rgmt train`.
#   RGMT_DEMO_ITERATIONS  updates to run now (default 1500, about 5 minutes on 2 cores)
#   RGMT_RUN_DIR          run folder (default runs/demo; an existing run is resumed, so a
#                         second call trains RGMT_DEMO_ITERATIONS more updates)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install-deps.sh
build="${RGMT_BUILD_DIR:-build}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"${RGMT_JOBS:-2}" --target rgmt
rgmt="$build/bin/rgmt"
run_dir="${RGMT_RUN_DIR:-runs/demo}"
mkdir -p "$run_dir"
echo "== shipped motions -> $run_dir/shipped.motionlib"
"$rgmt" motion import common/assets/motions --source synthetic -o "$run_dir/shipped.motionlib"
"$rgmt" motion inspect "$run_dir/shipped.motionlib"
echo "== Stage I training -> $run_dir (progress every update; Ctrl-C checkpoints and stops)"
"$rgmt" train --config deploy/configs/small.textproto --run-dir "$run_dir" --resume \
  --iterations "${RGMT_DEMO_ITERATIONS:-1500}" "$@"
echo "== evaluation of $run_dir/checkpoints/latest.rgmtw from frame 0 (shipped motions, 2 seeds, no randomisation)"
"$rgmt" eval --checkpoint "$run_dir/checkpoints/latest.rgmtw" --config "$run_dir/config.textproto" --seeds 2
echo "== the same with domain randomisation (pushes, dynamics, noise, reset perturbation; 5 seeds)"
"$rgmt" eval --checkpoint "$run_dir/checkpoints/latest.rgmtw" --config "$run_dir/config.textproto" --seeds 5 --randomize
echo "== train longer: RGMT_DEMO_ITERATIONS=3000 deploy/run.sh (resumes this run: 3000 more updates)"
echo "== done: metrics in $run_dir/metrics.csv, TensorBoard: tensorboard --logdir $run_dir"
