#!/usr/bin/env bash
# The learning benchmark: does rgmt train a G1 that tracks? Imports the shipped motions,
# runs `rgmt train` (coordinator, learner and actor processes over Fast DDS) for a fixed
# wall time, then `rgmt eval` of the last checkpoint from frame 0 of every clip with 5 seeds
# and domain randomisation on. Prints the per-clip table (success, MPJPE, d_vel, d_acc,
# survived share of the clip), the samples and updates done, and one closing line
#   learn: <minutes> min, <samples> samples, <updates> updates, success <overall> %,
#          mpjpe <mm> mm, survived <pct> %, <samples/s> samples/s
# The learning curves go to RUN/metrics.csv, TensorBoard events and RUN/run.db as in any run.
# Not a test: it takes --minutes of wall time on a quiet machine.
#
#   tests/bench/learn_bench.sh [--minutes 30] [--config deploy/configs/small.textproto]
#       [--out runs/learn] [--actors 2] [--seeds 5] [--motions LIB] [--resume] [--set k=v]...
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
minutes=30
config="$root/deploy/configs/small.textproto"
out="$root/runs/learn"
actors=2
seeds=5
motions=""
resume=""
sets=()
usage() { sed -n '2,14p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --actors) actors="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --motions) motions="$2"; shift 2 ;;
    --resume) resume="--resume"; shift ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "learn_bench: unknown argument '$1' (--help lists them)" >&2; exit 2 ;;
  esac
done
[ -x "$bin/rgmt" ] || { echo "learn_bench: $bin/rgmt not built (deploy/test.sh or cmake --build build)" >&2; exit 2; }
mkdir -p "$out"
if [ -z "$motions" ]; then
  motions="$out/shipped.motionlib"
  "$bin/rgmt" motion import "$root"/common/assets/motions/*.csv --source synthetic -o "$motions" >/dev/null
fi
run="$out/run"
[ -z "$resume" ] && rm -rf "$run"
run_id="learn$$"
echo "learn_bench: $minutes min of rgmt train ($actors actors, $config) -> $run"
set +e
timeout -s INT -k 60 "$((minutes * 60))" "$bin/rgmt" train --config "$config" --run-dir "$run" --actors "$actors" \
  --set "run_id=$run_id" --set "motions.library=$motions" --set ppo.max_iterations=100000000 \
  ${sets[@]+"${sets[@]}"} $resume --quiet
rc=$?
set -e
# 124 = the wall time ran out (the run then checkpoints and stops on SIGINT).
if [ $rc -ne 0 ] && [ $rc -ne 124 ]; then echo "learn_bench: rgmt train exited $rc (see $run/logs)" >&2; exit 1; fi
ckpt="$run/checkpoints/latest.rgmtw"
[ -f "$ckpt" ] || { echo "learn_bench: no checkpoint in $run" >&2; exit 1; }
read -r updates samples wall < <(sqlite3 -separator ' ' "$run/run.db" \
  "SELECT MAX(iteration), SUM(samples), MAX(wall_time) - MIN(wall_time) FROM iterations")
"$bin/rgmt" eval --checkpoint "$ckpt" --config "$run/config.textproto" --motions "$motions" --seeds "$seeds" \
  --randomize --format csv > "$out/eval.csv"
echo
column -s, -t < "$out/eval.csv"
echo
awk -F, -v m="$minutes" -v s="$samples" -v u="$updates" -v w="$wall" '
  NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
  $col["group"] == "all" {
    printf "learn: %s min, %d samples, %d updates, success %.1f %%, mpjpe %.1f mm, survived %.1f %%, %.0f samples/s\n",
           m, s, u, $col["success_pct"], $col["mpjpe_mm"], $col["survived_pct"], (w > 0 ? s / w : 0) }' "$out/eval.csv"
