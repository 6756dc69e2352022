#!/usr/bin/env bash
# The paper's comparison (Stage I, Fine-Tuning, Full) and ablations (Mixed Training, w/o L_con,
# fixed lambda_con, w/o STAR; Unified Enc. and w/o FSQ through both stages), with equal
# Stage II budgets, then one report. The same files at both scales:
#   deploy/configs/experiments/run.sh small OUT   # this machine: small network, few updates
#   deploy/configs/experiments/run.sh paper OUT   # a cluster (wrap the rgmt train calls in
#                                                 # deploy/cluster/rgmt.sbatch there)
# Environment: RGMT_STAGE1_ITERS / RGMT_STAGE2_ITERS (updates; default small 60 / 30, paper:
# the configs' ppo.max_iterations), RGMT_SEEDS (evaluation seeds; default the config's),
# RGMT_EXPERIMENTS (Stage II files to run; default all), RGMT_EVAL_RANDOMIZE (0: evaluate the
# report without domain randomisation; default on), RGMT_ARCH (architecture ablations;
# default "unified_encoder no_fsq"), RGMT_SET (space-separated path=value overrides for every
# step, e.g. "motions.library=a.motionlib,b.motionlib"), RGMT (the rgmt binary),
# RGMT_STAGE1_RUN (an existing Stage I run folder to start from instead of training one; it
# is copied to OUT/stage1). The Stage II name "stage1_continued" goes on training a copy of
# the Stage I run (--resume, same optimizer state) for the Stage II budget: the baseline of
# equal budgets.
set -euo pipefail
scale="${1:?usage: run.sh small|paper OUT_DIR}"
out="${2:?usage: run.sh small|paper OUT_DIR}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
configs="$(dirname "$here")"
rgmt="${RGMT:-$(cd "$here/../../.." && pwd)/build/bin/rgmt}"
case "$scale" in
  small) base1="$configs/small.textproto"; base2="$configs/small.textproto"
         it1=(--iterations "${RGMT_STAGE1_ITERS:-60}"); it2=(--iterations "${RGMT_STAGE2_ITERS:-30}") ;;
  paper) base1="$configs/stage1_paper.textproto"; base2="$configs/stage2_paper.textproto"
         it1=(); it2=()
         [[ -n "${RGMT_STAGE1_ITERS:-}" ]] && it1=(--iterations "$RGMT_STAGE1_ITERS")
         [[ -n "${RGMT_STAGE2_ITERS:-}" ]] && it2=(--iterations "$RGMT_STAGE2_ITERS") ;;
  *) echo "run.sh: scale must be small or paper" >&2; exit 2 ;;
esac
sets=()
for s in ${RGMT_SET:-}; do sets+=(--set "$s"); done
seeds=()
[[ -n "${RGMT_SEEDS:-}" ]] && seeds=(--seeds "$RGMT_SEEDS")
stage2="${RGMT_EXPERIMENTS:-fine_tuning full mixed_training no_lcon fixed_lambda no_star}"
mkdir -p "$out"

# Stage I, then the stratification every Stage II run shares.
stage_one() {  # NAME [overlay...]
  local name="$1"; shift
  local cfg="$base1,$here/stage1.textproto"
  for o in "$@"; do cfg="$cfg,$here/$o.textproto"; done
  echo "== Stage I: $name"
  "$rgmt" train --config "$cfg" "${sets[@]}" --set "run_id=$name" --run-dir "$out/$name" --resume "${it1[@]}"
}
# A Stage II step that finished leaves OUT/NAME/run.sh.done: a rerun of the chain skips it
# (--iterations counts updates to run now, so --resume alone would train it again).
stage_two() {  # NAME BASE_RUN overlay...
  local name="$1" base="$2"; shift 2
  local cfg="$base2"
  for o in "$@"; do cfg="$cfg,$here/$o.textproto"; done
  if [[ -f "$out/$name/run.sh.done" ]]; then echo "== Stage II: $name (done)"; return; fi
  echo "== Stage II: $name (from $base)"
  mkdir -p "$out/$name"
  [[ -f "$out/$name/run.db" ]] || cp "$out/strata/run.db" "$out/$name/run.db"
  "$rgmt" train --config "$cfg" "${sets[@]}" --set "run_id=$name" --from "$out/$base/checkpoints/latest.rgmtw" \
    --run-dir "$out/$name" --resume "${it2[@]}"
  touch "$out/$name/run.sh.done"
}
stage_one_continued() {  # NAME: a copy of OUT/stage1 trained on for the Stage II budget
  local name="$1"
  if [[ -f "$out/$name/run.sh.done" ]]; then echo "== Stage I continued: $name (done)"; return; fi
  echo "== Stage I continued: $name"
  [[ -d "$out/$name" ]] || cp -r "$out/stage1" "$out/$name"
  "$rgmt" train --config "$base1,$here/stage1.textproto" "${sets[@]}" --set "run_id=$name" --run-dir "$out/$name" \
    --resume "${it2[@]}"
  touch "$out/$name/run.sh.done"
}
if [[ -n "${RGMT_STAGE1_RUN:-}" ]]; then
  [[ -f "$RGMT_STAGE1_RUN/checkpoints/latest.rgmtw" ]] || { echo "run.sh: no checkpoint in $RGMT_STAGE1_RUN" >&2; exit 2; }
  [[ -d "$out/stage1" ]] || cp -r "$RGMT_STAGE1_RUN" "$out/stage1"
else
  stage_one stage1
fi
if [[ -f "$out/strata/run.db" ]]; then
  echo "== stratification: $out/strata (already there)"
else
  echo "== stratification of $out/stage1"
  "$rgmt" stratify --checkpoint "$out/stage1/checkpoints/latest.rgmtw" --run-dir "$out/strata" \
    --config "$base1,$here/stage1.textproto" "${sets[@]}"
fi
for e in $stage2; do
  if [[ "$e" == stage1_continued ]]; then stage_one_continued "$e"; else stage_two "$e" stage1 "$e"; fi
done
for arch in unified_encoder no_fsq; do
  if [[ " ${RGMT_ARCH-unified_encoder no_fsq} " == *" $arch "* ]]; then
    stage_one "stage1_$arch" "$arch"
    stage_two "full_$arch" "stage1_$arch" full "$arch"
  fi
done

runs=("$out/stage1")
for e in $stage2; do runs+=("$out/$e"); done
for arch in ${RGMT_ARCH-unified_encoder no_fsq}; do runs+=("$out/full_$arch"); done
# Evaluation with domain randomisation (the seeds then differ), unless RGMT_EVAL_RANDOMIZE=0.
eval_dr=(--set "eval.randomization=$([[ "${RGMT_EVAL_RANDOMIZE:-1}" == 0 ]] && echo false || echo true)")
echo "== report -> $out/report.html"
"$rgmt" report "${runs[@]}" --sets "$out/strata" "${seeds[@]}" "${sets[@]}" "${eval_dr[@]}" -o "$out/report.html"
