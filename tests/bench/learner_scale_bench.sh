#!/usr/bin/env bash
# The learner's scaling figures (docs/learner_scaling.md) on this machine, paper config:
#   1. update samples/s for 1 thread, 2 threads and 2 MPI ranks x 1 thread (learner_bench
#      --envs E: the paper's networks and mini-batch count, E x 24 samples), each against the
#      same-run GEMM roofline, and the 1 -> 2 scaling efficiencies;
#   2. the balance of 64 gradient slots of the paper's 24,576-sample mini-batch on one thread;
#   3. the ranks' ordered slot sum at the paper's parameter count (2 ranks, shared memory).
# Run it on a quiet machine.
#   tests/bench/learner_scale_bench.sh [--envs 128] [--slots 64] [--set runtime.gemm_backend=GEMM_EIGEN]
#                                      [--set runtime.learner_precision=BF16] [--config FILE]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bench="${RGMT_BENCH_DIR:-$root/build/bench}/learner_bench"
envs=128
slots=64
config="$root/deploy/configs/stage1_paper.textproto"
sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --envs) envs="$2"; shift 2 ;;
    --slots) slots="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n '2,11p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "learner_scale_bench: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -x "$bench" ] || { echo "learner_scale_bench: $bench not built" >&2; exit 2; }
command -v mpirun > /dev/null || { echo "learner_scale_bench: mpirun not installed (openmpi-bin)" >&2; exit 2; }
# As learner::LocalMpirunCommand: shared memory, runtime on loopback.
mpirun=(mpirun -n 2 --oversubscribe --bind-to none --mca btl self,vader --mca oob_tcp_if_include lo)
[ "$(id -u)" == 0 ] && mpirun+=(--allow-run-as-root)
rate() { sed -n 's/^update: \([0-9]*\) rollout samples\/s.*/\1/p'; }
echo "== 1. paper-config update, --envs $envs"
declare -A sps
for case in "1x1" "1x2" "2x1"; do
  ranks="${case%x*}"; threads="${case#*x}"
  cmd=("$bench" --config "$config" --envs "$envs" --updates 2 --threads "$threads" "${sets[@]}")
  [ "$ranks" == 2 ] && cmd=("${mpirun[@]}" "${cmd[@]}")
  out="$("${cmd[@]}" 2>&1 | grep -v '^I ')"
  echo "-- $ranks rank(s) x $threads thread(s)"
  echo "$out" | sed 's/^/   /'
  sps[$case]="$(echo "$out" | rate)"
done
awk -v a="${sps[1x1]}" -v b="${sps[1x2]}" -v c="${sps[2x1]}" 'BEGIN {
  printf "scaling 1 -> 2: threads x%.2f (efficiency %.0f%%), ranks x%.2f (efficiency %.0f%%)\n", b / a, 50 * b / a, c / a, 50 * c / a }'
echo "== 2. balance: the paper mini-batch as $slots slots, one thread"
"$bench" --config "$config" --envs 4096 --balance "$slots" --threads 1 "${sets[@]}"
echo "== 3. the ranks' slot sum (2 ranks)"
"${mpirun[@]}" "$bench" --config "$config" --reduce --threads 1 "${sets[@]}" 2>&1 | grep -v '^I '
