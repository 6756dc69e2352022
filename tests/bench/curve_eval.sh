#!/usr/bin/env bash
# The learning curve of a learn_bench.sh run: evaluates each seed's checkpoints at the given
# updates as learn_bench does (from frame 0, DR on, the paper's rule) and prints one line per
# update: the mean success over the seeds, each seed's, and the mean MPJPE and survival.
#   tests/bench/curve_eval.sh OUT UPDATE... [--eval-seeds 5]
# OUT is learn_bench.sh's --out (OUT/seed<i>/run/checkpoints/ckpt_<update>.rgmtw).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
[ $# -ge 2 ] || { sed -n '2,6p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 2; }
out="$1"; shift
eval_seeds=5
updates=()
while [ $# -gt 0 ]; do
  case "$1" in
    --eval-seeds) eval_seeds="$2"; shift 2 ;;
    -h|--help) sed -n '2,6p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) [[ "$1" =~ ^[0-9]+$ ]] || { echo "curve_eval: '$1' is not an update number" >&2; exit 2; }
       updates+=("$1"); shift ;;
  esac
done
[ -f "$out/shipped.motionlib" ] || { echo "curve_eval: no $out/shipped.motionlib (a learn_bench.sh --out?)" >&2; exit 2; }
echo "update success_mean by_seed mpjpe_mm survived_pct"
for u in "${updates[@]}"; do
  rows=""
  for d in "$out"/seed*/; do
    ck="$(printf '%s/run/checkpoints/ckpt_%06d.rgmtw' "${d%/}" "$u")"
    [ -f "$ck" ] || { echo "curve_eval: no $ck" >&2; exit 1; }
    rows="$rows$("$bin/rgmt" eval --checkpoint "$ck" --config "${d%/}/run/config.textproto" \
      --motions "$out/shipped.motionlib" --seeds "$eval_seeds" --randomize --format csv | awk -F, '$1 == "all"')
"
  done
  printf '%s' "$rows" | awk -F, -v u="$u" '
    NF { s += $3; m += $5; v += $11; vals = vals (n++ ? "/" : "") $3 }
    END { printf "%s %.1f %s %.1f %.1f\n", u, s / n, vals, m / n, v / n }'
done
