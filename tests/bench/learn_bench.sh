#!/usr/bin/env bash
# The learning benchmark: does rgmt train a G1 that tracks? Imports the shipped motions (or
# takes --motions), then for each of K training seeds runs `rgmt train` (coordinator, learner
# and actor processes over Fast DDS) for a budget of wall time or of updates, and `rgmt eval`
# of its last checkpoint from frame 0 of every clip with domain randomisation on, under the
# paper's rule (root height deviation > 0.2 m). Prints per seed the per-clip table, then per
# group (all, source, clip) the success over training seeds as mean, spread (sample std) and
# each seed's value, and one closing line
#   learn: <K> seeds, <budget>, <samples> samples, <updates> updates, success <mean> +- <sd> %
#          (<seed values>), mpjpe <mm> mm, survived <pct> %, <samples/s> samples/s
# (samples, updates, mpjpe, survived and samples/s are means over the seeds). --holdout LIB
# also evaluates every seed's policy on LIB, motions kept out of its training, as the
# "held-out" rows. The learning curves go to OUT/seed<i>/run/{metrics.csv,run.db} as in any run.
# Not a test: on 2 cores a 30-minute budget is 30 minutes per seed.
#
#   tests/bench/learn_bench.sh [--minutes 30 | --updates N] [--seeds 1] [--eval-seeds 5]
#       [--config deploy/configs/small.textproto] [--out runs/learn] [--actors 2]
#       [--motions LIB] [--holdout LIB] [--resume] [--set k=v]...
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
minutes=""
updates=""
config="$root/deploy/configs/small.textproto"
out="$root/runs/learn"
actors=2
seeds=1
eval_seeds=5
motions=""
holdout=""
resume=""
sets=()
usage() { sed -n '2,18p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --updates) updates="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --actors) actors="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --eval-seeds) eval_seeds="$2"; shift 2 ;;
    --motions) motions="$2"; shift 2 ;;
    --holdout) holdout="$2"; shift 2 ;;
    --resume) resume="--resume"; shift ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "learn_bench: unknown argument '$1' (--help lists them)" >&2; exit 2 ;;
  esac
done
[ -z "$minutes" ] && [ -z "$updates" ] && minutes=30
for v in "$seeds" "$eval_seeds" ${minutes:+"$minutes"} ${updates:+"$updates"}; do
  [[ "$v" =~ ^[1-9][0-9]*$ ]] || { echo "learn_bench: '$v' is not a positive integer" >&2; exit 2; }
done
[ -x "$bin/rgmt" ] || { echo "learn_bench: $bin/rgmt not built (deploy/test.sh or cmake --build build)" >&2; exit 2; }
[ -z "$holdout" ] || [ -f "$holdout" ] || { echo "learn_bench: --holdout $holdout: no such file" >&2; exit 2; }
mkdir -p "$out"
if [ -z "$motions" ]; then
  motions="$out/shipped.motionlib"
  "$bin/rgmt" motion import "$root"/common/assets/motions/*.csv --source synthetic -o "$motions" >/dev/null
fi
budget="${updates:+$updates updates}${updates:+${minutes:+, }}${minutes:+$minutes min}"
iterations="${updates:-100000000}"

# Trains seed $1 into $out/seed$1/run and evaluates it; prints its table and one line
# "<updates> <samples> <wall_s>" to $out/seed$1/train.txt.
train_seed() {
  local s="$1" dir="$out/seed$1" rc=0
  local run="$dir/run"
  mkdir -p "$dir"
  [ -z "$resume" ] && rm -rf "$run"
  echo "learn_bench: seed $s: $budget of rgmt train ($actors actors, $config) -> $run"
  local cmd=("$bin/rgmt" train --config "$config" --run-dir "$run" --actors "$actors"
    --set "run_id=learn$$s$s" --set "seed=$s" --set "motions.library=$motions"
    --set "ppo.max_iterations=$iterations" ${sets[@]+"${sets[@]}"} $resume --quiet)
  set +e
  if [ -n "$minutes" ]; then timeout -s INT -k 60 "$((minutes * 60))" "${cmd[@]}"; else "${cmd[@]}"; fi
  rc=$?
  set -e
  # 124 = the wall time ran out (the run then checkpoints and stops on SIGINT).
  if [ $rc -ne 0 ] && [ $rc -ne 124 ]; then echo "learn_bench: seed $s: rgmt train exited $rc (see $run/logs)" >&2; return 1; fi
  local ckpt="$run/checkpoints/latest.rgmtw"
  [ -f "$ckpt" ] || { echo "learn_bench: seed $s: no checkpoint in $run" >&2; return 1; }
  sqlite3 -separator ' ' "$run/run.db" \
    "SELECT MAX(iteration), SUM(samples), MAX(wall_time) - MIN(wall_time) FROM iterations" > "$dir/train.txt"
  "$bin/rgmt" eval --checkpoint "$ckpt" --config "$run/config.textproto" --motions "$motions" \
    --seeds "$eval_seeds" --randomize --format csv > "$dir/eval.csv"
  if [ -n "$holdout" ]; then
    "$bin/rgmt" eval --checkpoint "$ckpt" --config "$run/config.textproto" --motions "$holdout" \
      --seeds "$eval_seeds" --randomize --format csv | awk -F, -v OFS=, 'NR > 1 { $1 = "held-out:" $1 } 1' \
      | tail -n +2 >> "$dir/eval.csv"
  fi
  echo
  column -s, -t < "$dir/eval.csv"
  echo
}

for s in $(seq 1 "$seeds"); do train_seed "$s"; done

# Across seeds: per group the mean, sample std, min, max and values of success, and the mean
# MPJPE and survived share.
files=()
for s in $(seq 1 "$seeds"); do files+=("$out/seed$s/eval.csv"); done
awk -F, -v OFS=, '
  FNR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; ++k; next }
  {
    g = $col["group"]
    if (!(g in n)) order[++groups] = g
    n[g]++; s[g] += $col["success_pct"]; ss[g] += $col["success_pct"] ^ 2
    m[g] += $col["mpjpe_mm"]; v[g] += $col["survived_pct"]
    vals[g] = vals[g] (n[g] > 1 ? "/" : "") sprintf("%.0f", $col["success_pct"])
    if (!(g in lo) || $col["success_pct"] < lo[g]) lo[g] = $col["success_pct"]
    if (!(g in hi) || $col["success_pct"] > hi[g]) hi[g] = $col["success_pct"]
  }
  END {
    print "group", "seeds", "success_mean", "success_sd", "success_min", "success_max", "success_by_seed", "mpjpe_mm", "survived_pct"
    for (i = 1; i <= groups; ++i) {
      g = order[i]; mean = s[g] / n[g]
      var = n[g] > 1 ? (ss[g] - n[g] * mean ^ 2) / (n[g] - 1) : 0
      printf "%s,%d,%.1f,%.1f,%.0f,%.0f,%s,%.1f,%.1f\n", g, n[g], mean, sqrt(var > 0 ? var : 0), lo[g], hi[g], vals[g], m[g] / n[g], v[g] / n[g]
    }
  }' "${files[@]}" > "$out/seeds.csv"
echo "learn_bench: success over $seeds training seed(s) (each: $eval_seeds eval seeds, DR on, paper rule)"
column -s, -t < "$out/seeds.csv"
echo
cat "${files[@]/%eval.csv/train.txt}" | awk -v k="$seeds" -v b="$budget" -v f="$out/seeds.csv" '
  { u += $1; n += $2; r += ($3 > 0 ? $2 / $3 : 0) }
  END {
    while ((getline line < f) > 0) {
      split(line, c, ",")
      if (c[1] == "all") { mean = c[3]; sd = c[4]; vals = c[7]; mp = c[8]; sv = c[9] }
    }
    printf "learn: %d seeds, %s, %d samples, %d updates, success %.1f +- %.1f %% (%s), mpjpe %.1f mm, survived %.1f %%, %.0f samples/s\n",
           k, b, n / k, u / k, mean, sd, vals, mp, sv, r / k
  }'
