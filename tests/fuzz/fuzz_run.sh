#!/usr/bin/env bash
# Runs one libFuzzer target: fuzz_run.sh TARGET WORK_DIR [libFuzzer flags] CORPUS_DIRS...
# New inputs go to WORK_DIR/corpus (never into the source tree), crashes to WORK_DIR/crash-*.
# Prints "fuzz <name>: <execs> execs in <s> s, <n> crashes" and exits 1 on a finding.
set -uo pipefail
target="$1"
work="$2"
shift 2
flags=()
dirs=()
for a in "$@"; do
  if [[ "$a" == -* ]]; then flags+=("$a"); else dirs+=("$a"); fi
done
mkdir -p "$work/corpus"
name="$(basename "$target")"
log="$work/fuzz.log"
# Limits: 2 GiB RSS, no single allocation above 512 MiB, 10 s per input; leaks are findings.
"$target" "$work/corpus" "${dirs[@]}" -artifact_prefix="$work/" -rss_limit_mb=2048 -malloc_limit_mb=512 \
  -timeout=10 -print_final_stats=1 "${flags[@]}" >"$log" 2>&1
rc=$?
execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)"
secs="$(sed -n 's/^stat::.*//;s/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\2/p' "$log" | tail -n 1)"
crashes="$(find "$work" -maxdepth 1 -name 'crash-*' -o -maxdepth 1 -name 'leak-*' -o -maxdepth 1 -name 'timeout-*' -o -maxdepth 1 -name 'oom-*' | wc -l)"
echo "fuzz $name: ${execs:-0} execs in ${secs:-?} s, $crashes findings (log $log)"
if (( rc != 0 )); then
  tail -n 40 "$log"
  exit 1
fi
