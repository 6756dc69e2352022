#!/usr/bin/env bash
# Whether a change kept the learning bits: N sync Stage I updates of the small config with
# two builds (a frozen copy of build/bin from before the change, and build/bin), then their
# metrics.csv compared less wall_time and perf/* columns. Run it on a quiet machine: under
# load the coordinator's table reaches the actors at other times and runs differ anyway.
#   tests/bench/bit_identity.sh OLD_BIN_DIR [--new DIR] [--updates 15] [--out DIR]
# Prints "bit_identity: N rows, identical" (exit 0) or the first differing update (exit 1).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
[ $# -ge 1 ] || { sed -n '2,7p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 2; }
old="$1"; shift
new="$root/build/bin"
updates=15
out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --new) new="$2"; shift 2 ;;
    --updates) updates="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,7p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bit_identity: unknown argument $1" >&2; exit 2 ;;
  esac
done
for b in "$old" "$new"; do [ -x "$b/rgmt" ] || { echo "bit_identity: no $b/rgmt" >&2; exit 2; }; done
[ -n "$out" ] || out="$(mktemp -d "${TMPDIR:-/tmp}/bit_identity.XXXXXX")"
mkdir -p "$out"
for side in old new; do
  bin="$old"; [ "$side" = new ] && bin="$new"
  rm -rf "$out/$side"
  "$bin/rgmt" train --config "$root/deploy/configs/small.textproto" --run-dir "$out/$side" --actors 2 \
    --set "ppo.max_iterations=$updates" --set "run_id=bit$side" --quiet > "$out/$side.log" 2>&1 ||
    { echo "bit_identity: the $side run failed (see $out/$side.log)" >&2; exit 1; }
done
python3 - "$out/old/metrics.csv" "$out/new/metrics.csv" <<'PY'
import csv, sys
def load(p):
    return [{k: v for k, v in r.items() if k != 'wall_time' and not k.startswith('perf/')}
            for r in csv.DictReader(open(p))]
a, b = load(sys.argv[1]), load(sys.argv[2])
if a == b:
    print(f"bit_identity: {len(a)} rows, identical")
    sys.exit(0)
for ra, rb in zip(a, b):
    diff = [k for k in ra if ra[k] != rb.get(k)]
    if diff:
        print(f"bit_identity: update {ra['step']} differs in {', '.join(diff[:6])}")
        break
else:
    print(f"bit_identity: {len(a)} rows against {len(b)}")
sys.exit(1)
PY
