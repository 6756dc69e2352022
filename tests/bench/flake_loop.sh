#!/usr/bin/env bash
# Flaky-test loop (docs/reliability.md, "The two flaky tests"): runs one gtest of a test
# binary N times, each on the DDS domain --domain, while `dds_bus_test` loops beside it on
# --domain + 1 (about the load of ctest -j2), with Fast DDS's warnings in every process's log
# (RGMT_FASTDDS_LOG=warning). Keeps the output of each failed run in OUT/run_<i>.log and
# prints one line per run, then
#   flake_loop: <passed> passed, <failed> failed of <n> (<filter>)
# Not a test: it takes minutes. Never beside a ctest run (its SERIAL tests sweep /dev/shm).
#
#   tests/bench/flake_loop.sh --filter 'RuntimeTest.KilledActor*' [--runs 40]
#       [--binary runtime_test] [--domain 198] [--no-neighbour] [--out runs/flake]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
tests="${RGMT_TEST_BIN_DIR:-$root/build/tests}"
runs=40 binary=runtime_test filter="" domain=198 neighbour=1 out="$root/runs/flake"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --binary) binary="$2"; shift 2 ;;
    --filter) filter="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --no-neighbour) neighbour=0; shift ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "flake_loop: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ -n "$filter" ]] || { echo "flake_loop: --filter is required (see --help)" >&2; exit 2; }
[[ -x "$tests/$binary" ]] || { echo "flake_loop: $tests/$binary is missing (build first)" >&2; exit 2; }
[[ "$domain" =~ ^[0-9]+$ && "$domain" -le 231 ]] || { echo "flake_loop: --domain must be 0..231" >&2; exit 2; }
mkdir -p "$out"
export RGMT_FASTDDS_LOG=warning
neighbour_pid=""
if [[ "$neighbour" == 1 ]]; then
  # its own session and process group, so that it and only it is stopped at the end
  RGMT_TEST_DDS_DOMAIN=$((domain + 1)) setsid bash -c 'while true; do "$1" > /dev/null 2>&1 || true; done' _ \
    "$tests/dds_bus_test" &
  neighbour_pid=$!
fi
stop_neighbour() {  # the neighbour loop's process group, nothing else
  [[ -n "$neighbour_pid" ]] && kill -KILL -- "-$neighbour_pid" 2>/dev/null || true
}
trap stop_neighbour EXIT
passed=0 failed=0
for ((i = 1; i <= runs; i++)); do
  start=$(date +%s)
  if RGMT_TEST_DDS_DOMAIN=$domain timeout 600 "$tests/$binary" --gtest_filter="$filter" > "$out/current.log" 2>&1; then
    passed=$((passed + 1)); result=ok
  else
    failed=$((failed + 1)); result=FAILED; mv "$out/current.log" "$out/run_$i.log"
  fi
  echo "run $i: $result, $(( $(date +%s) - start )) s"
done
rm -f "$out/current.log"
echo "flake_loop: $passed passed, $failed failed of $runs ($filter)"
