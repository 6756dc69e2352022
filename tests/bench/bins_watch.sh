#!/usr/bin/env bash
# Watches a live run's adaptive sampler with `rgmt stats bins` (read-only, live-safe): every
# --period seconds it appends each acquisition bin's statistic and probability, with the
# run's latest update, to OUT (CSV: iteration, global_bin, motion, clip, bin, ema,
# probability, visits, failures). Stops when the run's database has not changed for
# --idle seconds or after --max seconds. Then prints one row per bin with its statistic c
# and probability p ("c/p") at five snapshots spread evenly over the run: whether the
# sampler follows the policy (c falls where the policy now finishes) or keeps counting.
# --summarize OUT prints that table of an earlier recording without watching.
#
#   tests/bench/bins_watch.sh --db RUN/run.db --out bins.csv [--period 10] [--idle 60]
#       [--max 7200]
#   tests/bench/bins_watch.sh --summarize bins.csv
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
db=""
out=""
period=10
idle=60
max=7200
usage() { sed -n '2,14p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
# The table of a recording: one row per bin, "c/p" at five snapshots spread over the run.
summarize() {
  awk -F, '
    NR == 1 { next }
    {
      it = $1 + 0
      if (!(it in seen)) { seen[it] = 1; snaps[++ns] = it }
      if (!($2 in named)) { named[$2] = $3 "#" $4 " bin " $5; order[++nb] = $2 }
      cell[$2, it] = sprintf("%.2f/%.3f", $6, $7)
    }
    END {
      if (ns == 0) { print "bins_watch: no snapshots"; exit }
      for (k = 0; k < 5; ++k) pick[k] = snaps[1 + int(k * (ns - 1) / 4 + 0.5)]
      printf "%-24s", "bin  (c/p at update)"
      for (k = 0; k < 5; ++k) printf " %12d", pick[k]
      print ""
      for (i = 1; i <= nb; ++i) {
        b = order[i]; printf "%-24s", named[b]
        for (k = 0; k < 5; ++k) printf " %12s", cell[b, pick[k]]
        print ""
      }
    }' "$1"
}
while [ $# -gt 0 ]; do
  case "$1" in
    --db) db="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --period) period="$2"; shift 2 ;;
    --idle) idle="$2"; shift 2 ;;
    --max) max="$2"; shift 2 ;;
    --summarize) summarize "$2"; exit 0 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "bins_watch: unknown argument '$1' (--help lists them)" >&2; exit 2 ;;
  esac
done
[ -n "$db" ] && [ -n "$out" ] || { echo "bins_watch: --db and --out are required (--help)" >&2; exit 2; }
for i in $(seq 1 60); do [ -f "$db" ] && break; sleep 1; done
[ -f "$db" ] || { echo "bins_watch: no database $db" >&2; exit 2; }
echo "iteration,global_bin,motion,clip,bin,ema,probability,visits,failures" > "$out"
start=$(date +%s)
last_change=$start
last_iter=-1
while [ $(($(date +%s) - start)) -lt "$max" ]; do
  iter=$(sqlite3 "file:$db?mode=ro" "SELECT COALESCE(MAX(iteration), 0) FROM iterations" 2>/dev/null || echo "$last_iter")
  if [ "$iter" != "$last_iter" ]; then
    last_change=$(date +%s)
    last_iter=$iter
    "$bin/rgmt" stats bins --db "$db" --role acquisition --format csv 2>/dev/null | tail -n +2 \
      | awk -F, -v OFS=, -v it="$iter" '{ print it, $2, $3, $4, $5, $6, $7, $8, $9 }' >> "$out" || true
  elif [ $(($(date +%s) - last_change)) -ge "$idle" ]; then
    break
  fi
  sleep "$period"
done
summarize "$out"
