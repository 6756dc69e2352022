#!/usr/bin/env bash
# Chaos benchmark (docs/reliability.md): runs `rgmt train` (2 actors) for N updates while
# SIGKILL hits a random process of the run (actor, learner or coordinator) at random times,
# and reports what the supervision did: kills by kind, whether the run reached N updates,
# updates lost (re-done after a learner restart: the update at the kill less the checkpoint
# it resumed from), time from each kill to the next new update, PRAGMA integrity_check, and
# processes left behind.
#
#   tests/bench/chaos_bench.sh [--updates N] [--interval S] [--seed K] [--out DIR] [--config F]
#                              [-- extra rgmt train args]
#
# Defaults: 300 updates of deploy/configs/small.textproto, a kill every 5..(5 + 2 S) s
# (S = 15), seed 1, DIR runs/chaos_<seed>.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
updates=300
interval=15
seed=1
out=""
config="$root/deploy/configs/small.textproto"
extra=()
while (( $# )); do
  case "$1" in
    --updates) updates="$2"; shift 2 ;;
    --interval) interval="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) sed -n 2,14p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "chaos_bench: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
out="${out:-$root/runs/chaos_$seed}"
rgmt="$root/build/bin/rgmt"
[[ -x "$rgmt" ]] || { echo "chaos_bench: build first ($rgmt missing)" >&2; exit 2; }
command -v sqlite3 >/dev/null || { echo "chaos_bench: needs the sqlite3 CLI" >&2; exit 2; }
rm -rf "$out"
mkdir -p "$out"
RANDOM=$seed
"$rgmt" train --config "$config" --actors 2 --iterations "$updates" --run-dir "$out" --quiet \
  --set "run_id=chaos_$seed" --set runtime.supervision.max_restarts=1000 "${extra[@]}" >"$out/train.out" 2>"$out/train.err" &
launcher=$!
db="$out/run.db"
last_update() { sqlite3 -readonly "$db" "SELECT COALESCE(MAX(iteration), 0) FROM iterations" 2>/dev/null || echo 0; }
last_ckpt() { ls "$out/checkpoints" 2>/dev/null | sed -n 's/^ckpt_0*\([0-9][0-9]*\)\.rgmtw$/\1/p' | sort -n | tail -n 1; }
declare -A kills=([rgmt-actor]=0 [rgmt-learner]=0 [rgmt-coordinator]=0)
lost=0
recover=()
seen_pids=()
start=$(date +%s)
while kill -0 "$launcher" 2>/dev/null; do
  sleep $(( 5 + RANDOM % (2 * interval + 1) ))
  kill -0 "$launcher" 2>/dev/null || break
  mapfile -t kids < <(pgrep -P "$launcher")
  (( ${#kids[@]} )) || continue
  victim="${kids[RANDOM % ${#kids[@]}]}"
  name="$(basename "$(tr '\0' '\n' < /proc/"$victim"/cmdline 2>/dev/null | head -n 1)")"
  [[ -n "${kills[$name]+x}" ]] || continue
  seen_pids+=("${kids[@]}")
  at="$(last_update)"
  ckpt="$(last_ckpt)"
  kill -KILL "$victim" 2>/dev/null || continue
  t0=$(date +%s.%N)
  kills[$name]=$(( kills[$name] + 1 ))
  [[ "$name" == rgmt-learner ]] && lost=$(( lost + at - ${ckpt:-0} ))
  # The next new update (or the run's end).
  while kill -0 "$launcher" 2>/dev/null && (( $(last_update) <= at )); do sleep 0.2; done
  dt="$(awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN {printf "%.1f", a - b}')"
  recover+=("$dt")
  echo "chaos: killed $name (pid $victim) at update $at; next update after ${dt} s"
done
wait "$launcher"
rc=$?
elapsed=$(( $(date +%s) - start ))
final="$(last_update)"
integrity="$(sqlite3 -readonly "$db" "PRAGMA integrity_check" 2>&1)"
left=0
for p in "${seen_pids[@]}"; do kill -0 "$p" 2>/dev/null && left=$(( left + 1 )); done
max_recover="$(printf '%s\n' "${recover[@]:-0}" | sort -g | tail -n 1)"
mean_recover="$(printf '%s\n' "${recover[@]:-0}" | awk '{s += $1} END {printf "%.2f", NR ? s / NR : 0}')"
total=$(( kills[rgmt-actor] + kills[rgmt-learner] + kills[rgmt-coordinator] ))
echo "chaos: ${elapsed} s, rgmt train exit $rc, update $final of $updates," \
     "$total kills (actor ${kills[rgmt-actor]}, learner ${kills[rgmt-learner]}, coordinator ${kills[rgmt-coordinator]})," \
     "updates re-done $lost, recovery mean ${mean_recover} s max ${max_recover} s," \
     "integrity_check $integrity, processes left $left"
tail -n 2 "$out/train.out"
[[ $rc -eq 0 && "$final" -eq "$updates" && "$integrity" == ok && $left -eq 0 ]]
