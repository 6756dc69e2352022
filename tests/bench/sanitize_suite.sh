#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer + LeakSanitizer
# (docs/fuzzing.md): builds build-asan (-DRGMT_SANITIZE=ON, RelWithDebInfo: every library,
# binary and test) and runs ctest there through deploy/test.sh. Every sanitized process (tests,
# and the rgmt processes they start, through mpirun and Slurm too) writes its reports to
# build-asan/sanitizer-reports/ instead of stderr; the script lists them at the end.
#
#   tests/bench/sanitize_suite.sh [ctest arguments: -R regex, -LE learning, ...]
#
# Exits 0 only when every test passed and no process wrote a report. RGMT_JOBS (2) sets the
# build and ctest parallelism.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
case "${1:-}" in -h|--help) sed -n 2,11p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
build="$root/build-asan"
reports="$build/sanitizer-reports"
rm -rf "$reports" && mkdir -p "$reports"
# log_path adds to the defaults every sanitized binary carries (common/util/status.cc).
export ASAN_OPTIONS="log_path=$reports/asan${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="log_path=$reports/ubsan:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
start=$(date +%s)
RGMT_BUILD_DIR="$build" RGMT_BUILD_TYPE=RelWithDebInfo RGMT_CMAKE_ARGS="-DRGMT_SANITIZE=ON" \
  RGMT_FUZZ_SMOKE=0 bash "$root/deploy/test.sh" "$@"
status=$?
echo "sanitize_suite: ctest exit $status, $(( $(date +%s) - start )) s (build included)"
# A file with only LeakSanitizer's "Suppressions used" table is no finding.
found=$(grep -l -E "ERROR: |runtime error:" -r "$reports" | sort)
if [[ -n "$found" ]]; then
  echo "sanitize_suite: $(echo "$found" | wc -l) sanitizer report file(s):"
  for f in $found; do echo "== $f"; head -30 "$f"; done
  exit 1
fi
echo "sanitize_suite: no sanitizer report from any process"
exit $status
