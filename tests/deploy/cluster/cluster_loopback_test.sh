#!/usr/bin/env bash
# deploy/cluster/node.sh as Slurm would run it, on loopback: "node 0" (discovery server,
# coordinator, learner) and "node 1" (2 actors) over UDP with the Fast DDS Discovery Server,
# everything pinned to 127.0.0.1. Passes when the learner ends the run after 3 updates, both
# nodes exit 0 and the run database holds the 3 iterations and both actors.
# With --secure, the run is secured (rgmt security init; RGMT_SECURITY_DIR for every process)
# and discovers by unicast to 127.0.0.1 (RGMT_INITIAL_PEERS, as rgmt.sbatch sets it) without
# a discovery server, which Fast DDS 2.9.1 cannot secure.
#   cluster_loopback_test.sh SOURCE_DIR BIN_DIR [--secure]
set -euo pipefail
src="$1"; bin="$2"; secure="${3:-}"
tmp="$(mktemp -d)"
port=$(python3 -c 'import socket; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
trap 'jobs -p | xargs -r kill -KILL 2>/dev/null || true; pkill -KILL -f "fast-discovery-server.*-p $port" || true; rm -rf "$tmp"' EXIT
export RGMT_BIN="$bin"
export RGMT_TRANSPORT=UDP
export RGMT_DISCOVERY_SERVER="127.0.0.1:$port"
export RGMT_DISCOVERY_LISTEN=127.0.0.1
export RGMT_DDS_LOCALHOST_ONLY=1
source "$src/tests/testing/test_domain.sh"
claim_test_domain
export RGMT_RUN_ID="cluster-$$"
export RGMT_ACTORS_PER_NODE=2
export RGMT_NUM_ACTORS=2
config="$tmp/config.textproto"
"$bin/rgmt" config show --config "$src/deploy/configs/small.textproto" --set ppo.horizon=8 \
  --set runtime.envs_per_actor=4 --set runtime.timing.actor_timeout_s=3 --set runtime.timing.heartbeat_period_s=0.25 \
  --set runtime.threads=1 > "$config"
run="$tmp/run"
mkdir -p "$run/logs"
if [[ "$secure" == --secure ]]; then
  "$bin/rgmt" security init "$tmp/security" --run-id "$RGMT_RUN_ID" > /dev/null
  export RGMT_SECURITY_DIR="$tmp/security"
  export RGMT_INITIAL_PEERS=127.0.0.1
  unset RGMT_DISCOVERY_SERVER
fi
SLURM_NODEID=0 timeout 240 "$src/deploy/cluster/node.sh" "$config" "$run" --iterations 3 --quiet > "$tmp/node0.out" 2>&1 &
head=$!
SLURM_NODEID=1 timeout 240 "$src/deploy/cluster/node.sh" "$config" "$run" > "$tmp/node1.out" 2>&1 &
actors=$!
status=0
wait "$head" || status=$?
wait "$actors" || status=$?
if [[ $status != 0 ]]; then
  echo "a node failed ($status)"; cat "$tmp"/node*.out; tail -n 20 "$run"/logs/*.log; exit 1
fi
its=$("$bin/rgmt" stats iterations --db "$run/run.db" --format csv | tail -n +2 | wc -l)
actors_seen=$("$bin/rgmt" stats actors --db "$run/run.db" --format csv | tail -n +2 | wc -l)
echo "iterations $its, actors $actors_seen"
grep -q "2 actors done, 0 died, 0 restarted" "$tmp/node1.out" || { cat "$tmp/node1.out"; exit 1; }
if pgrep -f "fast-discovery-server.*-p $port" > /dev/null; then echo "the discovery server outlived the run"; exit 1; fi
if [[ "$secure" == --secure ]]; then
  [[ ! -e "$run/logs/discovery.log" ]] || { echo "a secured run started a discovery server"; exit 1; }
  grep -q "refused participant" "$run"/logs/*.log && { echo "a process of the run refused its own peer"; exit 1; }
  # The actor node was handed the actor's folder alone.
  grep -q " dir: \"$tmp/security/actor\"" "$run/logs/config.node1.textproto" ||
    { echo "node 1 was not given the actor's folder alone"; grep -A1 "security {" "$run/logs/config.node1.textproto"; exit 1; }
fi
[[ $its == 3 && $actors_seen == 2 ]]
