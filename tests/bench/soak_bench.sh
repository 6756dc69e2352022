#!/usr/bin/env bash
# Soak benchmark (docs/reliability.md): runs `rgmt train` (2 actors) for a wall time and,
# every --every seconds, samples each process of the run (the launcher, coordinator,
# learner and actors): RSS, open file descriptors, threads, and the run's /dev/shm files
# (Fast DDS ports and segments mapped by that process). Writes every sample to
# OUT/soak.csv and prints, per process, the value after warm-up, at the end and the growth
# per hour, then one closing line
#   soak: <minutes> min, <updates> updates, rss +<pct> %/h (worst), fds +<n>/h, threads +<n>/h, shm +<n>/h
# Goal: flat (< 5 % RSS growth per hour after warm-up, no fd, thread or shm growth).
# Not a test: it takes --minutes of wall time.
#
#   tests/bench/soak_bench.sh [--minutes 60] [--every 60] [--warmup 5] [--actors 2]
#       [--config deploy/configs/small.textproto] [--out runs/soak] [--set k=v]...
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${RGMT_BIN_DIR:-$root/build/bin}"
minutes=60
every=60
warmup=5
actors=2
config="$root/deploy/configs/small.textproto"
out="$root/runs/soak"
sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --every) every="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --actors) actors="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n 2,13p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "soak_bench: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -x "$bin/rgmt" ] || { echo "soak_bench: $bin/rgmt not built" >&2; exit 2; }
command -v sqlite3 >/dev/null || { echo "soak_bench: needs the sqlite3 CLI" >&2; exit 2; }
rm -rf "$out"
mkdir -p "$out"
run="$out/run"
"$bin/rgmt" train --config "$config" --run-dir "$run" --actors "$actors" --quiet \
  --set "run_id=soak$$" --set ppo.max_iterations=100000000 ${sets[@]+"${sets[@]}"} \
  >"$out/train.out" 2>"$out/train.err" &
launcher=$!
csv="$out/soak.csv"
echo "t_s,pid,process,rss_kb,fds,threads,shm_files" > "$csv"
# One row per process of the run: the launcher and its children (mpirun's too).
sample() {
  local t="$1" p name rss fds thr shm
  for p in "$launcher" $(pgrep -P "$launcher" || true); do
    [ -r "/proc/$p/status" ] || continue
    name="$(basename "$(tr '\0' '\n' < "/proc/$p/cmdline" 2>/dev/null | head -n 1)")"
    case "$name" in rgmt|rgmt-actor|rgmt-learner|rgmt-coordinator) ;; *) continue ;; esac
    [ "$name" = rgmt-actor ] && name="rgmt-actor[$(tr '\0' '\n' < "/proc/$p/cmdline" | grep -A1 -- '--actor-id' | tail -n 1)]"
    rss="$(awk '/^VmRSS:/ {print $2}' "/proc/$p/status")"
    thr="$(awk '/^Threads:/ {print $2}' "/proc/$p/status")"
    fds="$(ls "/proc/$p/fd" 2>/dev/null | wc -l)"
    shm="$(awk '$6 ~ /^\/dev\/shm\// {print $6}' "/proc/$p/maps" 2>/dev/null | sort -u | wc -l)"
    echo "$t,$p,$name,${rss:-0},$fds,${thr:-0},$shm" >> "$csv"
  done
}
start=$(date +%s)
end=$(( start + minutes * 60 ))
echo "soak_bench: $minutes min of rgmt train ($actors actors) -> $run, a sample every $every s"
while kill -0 "$launcher" 2>/dev/null && [ "$(date +%s)" -lt "$end" ]; do
  sample "$(( $(date +%s) - start ))"
  sleep "$every"
done
alive=0
kill -0 "$launcher" 2>/dev/null && alive=1
[ $alive -eq 1 ] && kill -INT "$launcher"
set +e
wait "$launcher"
rc=$?
set -e
updates="$(sqlite3 -readonly "$run/run.db" "SELECT COALESCE(MAX(iteration), 0) FROM iterations" 2>/dev/null || echo 0)"
if [ $alive -eq 0 ]; then
  echo "soak_bench: rgmt train ended before the time (exit $rc; see $out/train.err)" >&2
fi
# Growth per hour from the first sample after the warm-up to the last, per process (by
# name: a restarted process starts over, which the pid column shows).
awk -F, -v w="$(( warmup * 60 ))" -v m="$minutes" -v u="$updates" '
  NR == 1 { next }
  $1 >= w {
    k = $3
    if (!(k in t0)) { t0[k] = $1; r0[k] = $4; f0[k] = $5; h0[k] = $6; s0[k] = $7; order[++n] = k }
    t1[k] = $1; r1[k] = $4; f1[k] = $5; h1[k] = $6; s1[k] = $7
  }
  END {
    printf "%-20s %10s %10s %9s %5s %5s %5s %5s %5s %5s\n", "process", "rss0 MB", "rss1 MB", "rss %/h", "fd0", "fd1", "thr0", "thr1", "shm0", "shm1"
    wr = -1e9; wf = -1e9; wt = -1e9; ws = -1e9
    for (i = 1; i <= n; ++i) {
      k = order[i]; h = (t1[k] - t0[k]) / 3600
      rg = (h > 0 && r0[k] > 0) ? 100 * (r1[k] - r0[k]) / r0[k] / h : 0
      fg = h > 0 ? (f1[k] - f0[k]) / h : 0; tg = h > 0 ? (h1[k] - h0[k]) / h : 0; sg = h > 0 ? (s1[k] - s0[k]) / h : 0
      if (rg > wr) wr = rg; if (fg > wf) wf = fg; if (tg > wt) wt = tg; if (sg > ws) ws = sg
      printf "%-20s %10.1f %10.1f %9.2f %5d %5d %5d %5d %5d %5d\n", k, r0[k] / 1024, r1[k] / 1024, rg, f0[k], f1[k], h0[k], h1[k], s0[k], s1[k]
    }
    printf "soak: %s min, %d updates, rss %+.2f %%/h (worst), fds %+.1f/h, threads %+.1f/h, shm %+.1f/h\n", m, u, wr, wf, wt, ws
  }' "$csv"
[ $alive -eq 1 ]
