#!/usr/bin/env bash
# The main job on embedded defaults: installs what is missing, builds, and runs a small
# local job on the shipped motions (see README). Extra arguments go to the job.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install-deps.sh
build="${RGMT_BUILD_DIR:-build}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"${RGMT_JOBS:-2}" --target rgmt
run_dir="${RGMT_RUN_DIR:-runs/demo}"
mkdir -p "$run_dir"
rgmt="$build/bin/rgmt"
echo "== shipped motions -> $run_dir/shipped.motionlib"
"$rgmt" motion import common/assets/motions --source synthetic -o "$run_dir/shipped.motionlib"
"$rgmt" motion inspect "$run_dir/shipped.motionlib"
echo "== effective small config"
"$rgmt" config check deploy/configs/small.textproto
