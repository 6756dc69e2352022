#!/usr/bin/env bash
# Fuzzes every target (tests/fuzz) for a given time or exec count and prints execs and
# findings per target (docs/fuzzing.md). Builds build-fuzz (clang-14, ASan + UBSan,
# libFuzzer) when it is missing or stale.
#
#   tests/bench/fuzz_bench.sh [--seconds S | --runs N] [--targets "wire config"] [--jobs J]
#
# Defaults: 60 s per target, all targets, one at a time. New inputs are kept in
# build-fuzz/fuzz/work/<target>/corpus (later runs start from them); a finding is written
# there as crash-* / leak-* / timeout-* / oom-* and the script exits 1.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
seconds=60
runs=""
targets="motion_csv motion_library config weights wire run_db"
while (( $# )); do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --targets) targets="$2"; shift 2 ;;
    -h|--help) sed -n 2,11p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fuzz_bench: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
build="$root/build-fuzz"
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DRGMT_FUZZ=ON >/dev/null || exit 2
fi
cmake --build "$build" -j2 --target fuzz_targets >/dev/null || { echo "fuzz_bench: the fuzz build failed" >&2; exit 2; }
limit=(-max_total_time="$seconds")
[[ -n "$runs" ]] && limit=(-runs="$runs")
status=0
for t in $targets; do
  inputs=("$root/tests/fuzz/corpus/$t")
  [[ -d "$root/tests/fuzz/regressions/$t" ]] && inputs+=("$root/tests/fuzz/regressions/$t")
  bash "$root/tests/fuzz/fuzz_run.sh" "$build/fuzz/fuzz_$t" "$build/fuzz/work/$t" "${limit[@]}" "${inputs[@]}" || status=1
done
exit $status
