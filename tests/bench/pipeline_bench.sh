#!/usr/bin/env bash
# Where the small run's wall time goes, against the bare-physics bound of the same run:
#   1. the bound: env_bench's bare loop (mj_step + PD at the config's physics rate, no
#      observations, rewards or policy) on every core at once, summed: policy steps/s;
#   2. `rgmt train` (coordinator, learner and the actor processes over Fast DDS) for N
#      updates: samples/s (median of metrics.csv perf/samples_per_s after the first 10
#      updates) and its ratio to the bound;
#   3. each actor's time split (its log's last "time split" line: physics, task = kinematics,
#      rewards and terminations, observation, reset, inference, record = trajectory copies,
#      pack, bus, waiting) and the learner's (update: forward + backward, gather, optimizer,
#      prepare, the rest; waiting for the actors' chunks).
# Run it on a quiet machine. Extra arguments go to `rgmt train` (e.g. --set runtime.sync=false).
#   tests/bench/pipeline_bench.sh [--iterations 300] [--config deploy/configs/small.textproto]
#                                 [--out DIR] [rgmt train arguments...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
bench="${RGMT_BENCH_DIR:-$root/build/bench}"
iterations=300
config="$root/deploy/configs/small.textproto"
out=""
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --iterations) iterations="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) extra+=("$1"); shift ;;
  esac
done
for b in "$bin/rgmt" "$bench/env_bench"; do
  [ -x "$b" ] || { echo "pipeline_bench: $b not built" >&2; exit 2; }
done
[ -f "$config" ] || { echo "pipeline_bench: no config $config" >&2; exit 2; }
[ -n "$out" ] || out="$(mktemp -d "${TMPDIR:-/tmp}/pipeline_bench.XXXXXX")"
mkdir -p "$out"
cores="$(nproc)"
envs="$(sed -n 's/^ *envs_per_actor: *\([0-9]*\).*/\1/p' "$config" | head -1)"
envs="${envs:-16}"

echo "== 1. bare-physics bound: env_bench bare loop x $cores cores at once ($envs envs each)"
pids=()
for c in $(seq 1 "$cores"); do
  "$bench/env_bench" --config "$config" --envs "$envs" --steps 1500 > "$out/bare$c.txt" 2>&1 &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
bound="$(cat "$out"/bare*.txt | sed -n 's/^bare mj_step + PD *: *\([0-9.]*\) policy steps\/s.*/\1/p' |
  awk '{ s += $1 } END { printf "%.0f", s }')"
pipeline="$(cat "$out"/bare*.txt | sed -n 's/^batched env pipeline *: *\([0-9.]*\) policy steps\/s.*/\1/p' |
  awk '{ s += $1 } END { printf "%.0f", s }')"
echo "bound: $bound policy steps/s (bare mj_step + PD); the batched env alone: $pipeline"

echo "== 2. rgmt train --config $config --iterations $iterations ${extra[*]}"
rm -rf "$out/run"
start=$(date +%s)
"$bin/rgmt" train --config "$config" --run-dir "$out/run" --iterations "$iterations" "${extra[@]}" \
  > "$out/train.txt" 2>&1 || { tail -20 "$out/train.txt" >&2; echo "pipeline_bench: rgmt train failed" >&2; exit 1; }
echo "wall $(( $(date +%s) - start )) s"

echo "== 3. the time split"
python3 - "$out/run" "$bound" <<'EOF'
import csv, glob, re, statistics, sys
run, bound = sys.argv[1], float(sys.argv[2])
rows = {}
with open(run + "/metrics.csv") as f:
    r = csv.reader(f)
    header = next(r)
    for line in r:
        for name, value in zip(header, line):
            rows.setdefault(name, []).append(value)
def series(name, skip=10):
    vals = [float(v) for v in rows.get(name, []) if v not in ("", "nan")]
    return vals[skip:] if len(vals) > skip + 2 else vals
sps = statistics.median(series("perf/samples_per_s"))
print(f"samples/s {sps:.0f} (median after 10 updates); bare-physics bound {bound:.0f}: {sps / bound:.2f} of it")
wait, upd = sum(series("perf/wait_s")), sum(series("perf/update_s"))
parts = {k: sum(series("perf/" + k + "_s")) for k in ("forward_backward", "gather", "optimizer", "prepare")}
wall = max(1e-9, wait + upd)
rest = upd - sum(parts.values())
print("learner: update {:.1f}% (forward+backward {:.1f}%, gather {:.1f}%, optimizer {:.1f}%, prepare {:.1f}%, "
      "unpack + publish {:.1f}%), waiting for chunks {:.1f}%; {:.3f} s + {:.3f} s per update".format(
          100 * upd / wall, *(100 * parts[k] / wall for k in ("forward_backward", "gather", "optimizer", "prepare")),
          100 * rest / wall, 100 * wait / wall, upd / len(series("perf/update_s")), wait / len(series("perf/wait_s"))))
for log in sorted(glob.glob(run + "/logs/actor*.log")):
    lines = [l for l in open(log, errors="replace") if "time split" in l]
    if lines:
        print(re.sub(r"^.*?(actor \d+: )", r"\1", lines[-1].rstrip()))
EOF
echo "files in $out"
