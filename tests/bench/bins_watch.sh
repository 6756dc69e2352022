#!/usr/bin/env bash
# Watches a live run's adaptive sampler with `rgmt stats bins` (read-only, live-safe): every
# --period seconds it appends each acquisition bin's statistic and probability, with the
# run's latest update, to OUT (CSV: iteration, global_bin, motion, clip, bin, ema,
# probability, visits, failures). Stops when the run's database has not changed for
# --idle seconds or after --max seconds. Then prints, per bin that ever held more than twice
# the uniform share, its peak probability and the update of the peak, and its probability
# and the update --after updates after the peak (empty when the run ended before): how fast
# the sampler lets go of a bin the policy has mastered.
#
#   tests/bench/bins_watch.sh --db RUN/run.db --out bins.csv [--period 10] [--idle 60]
#       [--max 7200] [--after 200]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
db=""
out=""
period=10
idle=60
max=7200
after=200
usage() { sed -n '2,12p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --db) db="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --period) period="$2"; shift 2 ;;
    --idle) idle="$2"; shift 2 ;;
    --max) max="$2"; shift 2 ;;
    --after) after="$2"; shift 2 ;;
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
awk -F, -v after="$after" '
  NR == 1 { next }
  {
    b = $2; it = $1 + 0; p = $7 + 0; n = ++count[b]; its[b, n] = it; ps[b, n] = p; name[b] = $3 "#" $4 " bin " $5
    if (!(b in bins)) { bins[b] = 1; order[++nb] = b }
  }
  END {
    print "bin,name,peak_probability,peak_update,later_probability,later_update"
    for (i = 1; i <= nb; ++i) {
      b = order[i]; best = 1
      for (k = 1; k <= count[b]; ++k) if (ps[b, k] > ps[b, best]) best = k
      if (ps[b, best] <= 2.0 / nb) continue
      later = ""; later_it = ""
      for (k = best; k <= count[b]; ++k) if (its[b, k] >= its[b, best] + after) { later = ps[b, k]; later_it = its[b, k]; break }
      printf "%s,%s,%.4f,%d,%s,%s\n", b, name[b], ps[b, best], its[b, best], later, later_it
    }
  }' "$out"
