#!/usr/bin/env bash
# What in domain randomisation makes a policy fail: evaluates one checkpoint from frame 0
# (`rgmt eval`, the paper's rule) clean, with full DR, with each DR group alone and with
# full DR less each group. Groups: dynamics (friction, base mass and CoM, motor strength,
# PD gains, zero offsets, armature), push (base velocity kicks every 1-3 s), noise
# (observation noise) and kick (the reset-state command perturbation: each episode starts
# off the reference). Prints one line per condition: success %, MPJPE mm, survived %.
#
#   tests/bench/dr_breakdown.sh --checkpoint CKPT --config RUN/config.textproto
#       --motions LIB [--seeds 5] [--threads 0] [--set k=v]...
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
ckpt=""
config=""
motions=""
seeds=5
threads=0
sets=()
usage() { sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --checkpoint) ckpt="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --motions) motions="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "dr_breakdown: unknown argument '$1' (--help lists them)" >&2; exit 2 ;;
  esac
done
[ -n "$ckpt" ] && [ -n "$config" ] && [ -n "$motions" ] || {
  echo "dr_breakdown: --checkpoint, --config and --motions are required (--help)" >&2; exit 2; }
declare -A rows=(
  [dynamics]="friction added_base_mass base_com_offset motor_strength pd_gain_scale motor_zero_offset armature_scale"
  [push]="push"
  [noise]="observation_noise"
  [kick]="command_perturbation"
)
groups=(dynamics push noise kick)
# Flags that switch off every DR row of the named groups.
off() {
  local g r
  for g in "$@"; do for r in ${rows[$g]}; do printf -- '--set\nenv.randomization.%s=false\n' "$r"; done; done
}
evaluate() {
  "$bin/rgmt" eval --checkpoint "$ckpt" --config "$config" --motions "$motions" --seeds "$seeds" \
    --threads "$threads" --format csv ${sets[@]+"${sets[@]}"} "$@" | awk -F, '
      NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
      $col["group"] == "all" { printf "%5.1f %7.1f %6.1f", $col["success_pct"], $col["mpjpe_mm"], $col["survived_pct"] }'
}
printf '%-22s %7s %7s %7s\n' condition succ% mpjpe surv%
printf '%-22s %s\n' "clean" "$(evaluate)"
printf '%-22s %s\n' "full DR" "$(evaluate --randomize)"
for g in "${groups[@]}"; do
  others=()
  for h in "${groups[@]}"; do [ "$h" != "$g" ] && others+=("$h"); done
  mapfile -t alone < <(off "${others[@]}")
  mapfile -t less < <(off "$g")
  printf '%-22s %s\n' "$g alone" "$(evaluate --randomize "${alone[@]}")"
  printf '%-22s %s\n' "full DR less $g" "$(evaluate --randomize "${less[@]}")"
done
