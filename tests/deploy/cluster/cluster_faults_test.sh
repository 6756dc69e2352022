#!/usr/bin/env bash
# Faults on a cluster node, on loopback: deploy/cluster/node.sh (rgmt node) as Slurm would run
# it, "node 0" (discovery server, coordinator, learner) and "node 1" (2 actors) over UDP.
#  1. recover: SIGKILL the learner after update 3 (checkpoints every 2), then an actor: node 0
#     restarts the learner with --resume (it says "resumed from ... at update N", N >= 2),
#     node 1 restarts the actor with its id; the run ends with every update and both nodes
#     exit 0, each counting its restart.
#  2. give up: with runtime.supervision.max_restarts=0 a SIGKILL of the learner ends node 0 with exit 1
#     and one line naming rgmt-learner, its signal and its log; node 1's actors find their
#     learner gone (runtime.timing.peer_lost_s=3) and node 1 ends, naming an actor. Both within
#     60 s of the kill. (Node 1 exits 0 naming the actor: under Slurm the head's exit ends
#     the job, srun --kill-on-bad-exit=1.)
#  3. rejoin: an actor restarted (--rejoin) into a run that has ended exits 5 after
#     runtime.timing.peer_lost_s instead of waiting runtime.timing.peer_wait_s.
#   cluster_faults_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src="$1"; bin="$2"
tmp="$(mktemp -d)"
port=$(python3 -c 'import socket; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
trap 'jobs -p | xargs -r kill -KILL 2>/dev/null || true; pkill -KILL -f "$tmp/" 2>/dev/null || true; pkill -KILL -f "fast-discovery-server.*-p $port" || true; rm -rf "$tmp"' EXIT
export RGMT_BIN="$bin" RGMT_TRANSPORT=UDP RGMT_DISCOVERY_SERVER="127.0.0.1:$port"
export RGMT_DISCOVERY_LISTEN=127.0.0.1 RGMT_DDS_LOCALHOST_ONLY=1
source "$src/tests/testing/test_domain.sh"
claim_test_domain
export RGMT_ACTORS_PER_NODE=2 RGMT_NUM_ACTORS=2
config="$tmp/config.textproto"
"$bin/rgmt" config show --config "$src/deploy/configs/small.textproto" --set ppo.horizon=8 \
  --set runtime.envs_per_actor=4 --set runtime.timing.actor_timeout_s=3 --set runtime.timing.heartbeat_period_s=0.25 \
  --set runtime.threads=1 --set runtime.checkpoint_every=2 --set runtime.supervision.restart_backoff_s=0.5 \
  --set runtime.timing.peer_lost_s=3 > "$config"

iterations() { "$bin/rgmt" stats iterations --db "$1/run.db" --format csv 2>/dev/null | tail -n +2 | wc -l; }
# wait_for_iteration RUN N: until run.db holds N updates (120 s at most).
wait_for_iteration() {
  for _ in $(seq 600); do
    (( $(iterations "$1") >= $2 )) && return 0
    sleep 0.2
  done
  echo "cluster_faults_test: no update $2 in 120 s"; tail -n 20 "$1"/logs/*.log; return 1
}
# kill_one PATTERN: SIGKILL the oldest process whose command line matches.
kill_one() {
  local pid
  pid="$(pgrep -o -f "$1")" || { echo "cluster_faults_test: nothing matches '$1'"; return 1; }
  kill -KILL "$pid"
}
fail() { echo "cluster_faults_test ($1): $2"; cat "$run"/node*.out; tail -n 20 "$run"/logs/*.log; exit 1; }
# start_nodes RUN LEARNER_FLAGS...: node 0 and node 1 in the background (pids: head, actors).
start_nodes() {
  local r="$1"; shift
  mkdir -p "$r/logs"
  SLURM_NODEID=0 timeout 300 "$src/deploy/cluster/node.sh" "$config" "$r" "$@" > "$r/node0.out" 2>&1 &
  head=$!
  SLURM_NODEID=1 timeout 300 "$src/deploy/cluster/node.sh" "$config" "$r" > "$r/node1.out" 2>&1 &
  actors=$!
}

# 1. recover
run="$tmp/recover"
export RGMT_RUN_ID="faults-$$-recover"
t=$(date +%s)
start_nodes "$run" --iterations 40 --quiet
wait_for_iteration "$run" 3
kill_one "rgmt-learner .*--run-dir $run"
wait_for_iteration "$run" 6
kill_one "rgmt-actor --config $run/.* --actor-id 1( |$)"
s0=0; s1=0
wait "$head" || s0=$?
wait "$actors" || s1=$?
[[ $s0 == 0 && $s1 == 0 ]] || fail recover "node exits $s0, $s1, want 0, 0"
its=$(iterations "$run")
[[ $its == 40 ]] || fail recover "run.db holds $its updates, want 40"
resumed="$(grep -oE "learner: resumed from .* at update [0-9]+" "$run/logs/learner.log" | grep -oE "[0-9]+$" || true)"
[[ -n "$resumed" && "$resumed" -ge 2 ]] || fail recover "the restarted learner did not resume from a checkpoint ('$resumed')"
grep -q "recovered from 1 restart(s)" "$run/node0.out" || fail recover "node 0 does not count its learner's restart"
grep -q "2 actors done, 1 died, 1 restarted" "$run/node1.out" || fail recover "node 1 does not count its actor's restart"
echo "cluster_faults_test: recover: learner resumed at update $resumed, actor 1 restarted, 40 updates, $(( $(date +%s) - t )) s"

# 2. give up
run="$tmp/giveup"
export RGMT_RUN_ID="faults-$$-giveup"
start_nodes "$run" --iterations 200 --quiet --set runtime.supervision.max_restarts=0
wait_for_iteration "$run" 2
t=$(date +%s)
kill_one "rgmt-learner .*--run-dir $run"
s0=0; s1=0
wait "$head" || s0=$?
t0=$(( $(date +%s) - t ))
wait "$actors" || s1=$?
t1=$(( $(date +%s) - t ))
[[ $s0 == 1 ]] || fail giveup "node 0 exited $s0, want 1"
[[ $s1 == 0 ]] || fail giveup "node 1 exited $s1, want 0 (its actors left the run)"
grep -qE "^rgmt: node 0 \([^)]*\): rgmt-learner killed by Killed; $run/logs/learner.log" "$run/node0.out" ||
  fail giveup "node 0 does not name the learner, its signal and its log"
grep -qE "^rgmt: node 1 \([^)]*\): rgmt-actor [01] exit 5; $run/logs/actor_[01]_.*\.log \(the run goes on without this node's actors\)" "$run/node1.out" ||
  fail giveup "node 1 does not name an actor, its exit and its log"
grep -q "(runtime.timing.peer_lost_s)" "$run"/logs/actor_*.log || fail giveup "no actor said its learner was lost"
(( t0 <= 60 && t1 <= 60 )) || fail giveup "the nodes took $t0 s and $t1 s to end, want <= 60"
if pgrep -f "$tmp/" > /dev/null; then fail giveup "processes outlived the nodes: $(pgrep -af "$tmp/")"; fi
echo "cluster_faults_test: give up: node 0 ended $t0 s after the kill, node 1 $t1 s"

# 3. A restart into a run that has ended (what a node does with an actor killed at the end):
# with --rejoin, no learner within runtime.timing.peer_lost_s (3 s) is exit 5, not a 300 s wait.
t=$(date +%s)
rc=0
RGMT_RUN_ID="faults-$$-ended" timeout 120 "$bin/rgmt-actor" --config "$config" --actor-id 0 --rejoin \
  > "$tmp/rejoin.out" 2>&1 || rc=$?
took=$(( $(date +%s) - t ))
[[ $rc == 5 ]] || { echo "cluster_faults_test (rejoin): exit $rc, want 5"; cat "$tmp/rejoin.out"; exit 1; }
grep -q "restarted into the run, but no sampling table and no weights in" "$tmp/rejoin.out" ||
  { echo "cluster_faults_test (rejoin): no reason given"; cat "$tmp/rejoin.out"; exit 1; }
(( took < 60 )) || { echo "cluster_faults_test (rejoin): took $took s"; exit 1; }
echo "cluster_faults_test: rejoin into an ended run: exit 5 in $took s"
