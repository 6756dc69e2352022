#!/usr/bin/env bash
# SHM discovery after SIGKILLs (docs/bus.md, traps): starts N idle bus participants
# (bus_test_peer, hold mode) on one DDS domain, SIGKILLs K of them one by one, 5 s apart,
# and says for each kill whether any survivor saw it on the domain's discovery port (Fast DDS
# "port marked as not ok" warnings). Then, after W s (the time the port's ring needs to fill
# behind a dead listener that went unseen), it starts a newcomer that must be discovered by a
# survivor (it publishes one latest-state message to their subscribers):
#   kill 1 of 3: seen | NOT SEEN
#   newcomer after W s: discovered | NOT DISCOVERED
# Not a test: it takes minutes. Run it on a domain nothing else uses.
#
#   tests/bench/shm_discovery_bench.sh [--domain 230] [--peers 5] [--kills 3] [--wait 150]
#                                      [--out runs/shm_discovery]
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
peer="${RGMT_TEST_BIN_DIR:-$root/build/tests}/bus_test_peer"
domain=230 peers=5 kills=3 wait_s=150 out="$root/runs/shm_discovery"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --domain) domain="$2"; shift 2 ;;
    --peers) peers="$2"; shift 2 ;;
    --kills) kills="$2"; shift 2 ;;
    --wait) wait_s="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "shm_discovery_bench: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ -x "$peer" ]] || { echo "shm_discovery_bench: $peer is missing (build first)" >&2; exit 2; }
[[ "$domain" =~ ^[0-9]+$ && "$domain" -le 231 ]] || { echo "shm_discovery_bench: --domain must be 0..231" >&2; exit 2; }
(( kills >= 1 && kills < peers )) || { echo "shm_discovery_bench: need 1 <= --kills < --peers" >&2; exit 2; }
rm -rf "$out" && mkdir -p "$out"
export RGMT_FASTDDS_LOG=warning
disc=$((7400 + 250 * domain))
run="shmdisc-$$"
pids=()
cleanup() { kill -9 "${pids[@]}" 2>/dev/null; wait 2>/dev/null; }
trap cleanup EXIT
for ((i = 0; i < peers; i++)); do
  "$peer" --mode=hold --domain="$domain" --run="$run" --topic=news --qos=latest --lease=2 \
    > "$out/peer$i.out" 2> "$out/peer$i.err" &
  pids+=($!)
done
sleep 4
failures() { cat "$out"/peer*.err | grep -c "ort $disc failure"; }
for ((k = 1; k <= kills; k++)); do
  victim=$((peers - k))
  before=$(failures)
  kill -9 "${pids[$victim]}" 2>/dev/null
  wait "${pids[$victim]}" 2>/dev/null
  sleep 5
  after=$(failures)
  echo "kill $k of $kills: $([[ $after -gt $before ]] && echo seen || echo 'NOT SEEN')"
done
sleep "$wait_s"
"$peer" --mode=pub --domain="$domain" --run="$run" --topic=news --qos=latest --count=1 \
  > "$out/newcomer.out" 2> "$out/newcomer.err"
rc=$?
echo "newcomer after $wait_s s: $([[ $rc == 0 ]] && echo discovered || echo 'NOT DISCOVERED')"
