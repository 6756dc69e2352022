#!/usr/bin/env bash
# One node's share of rgmt.sbatch (run by srun, one task per node). Node 0: discovery
# server, coordinator, learner (the learner ends the run; then this node stops the others)
# and RGMT_HEAD_ACTORS (default 0) actors with ids 0 .. RGMT_HEAD_ACTORS - 1. With
# RGMT_LEARNER_NODES = K > 1, node 0 starts the learner as K MPI ranks on the first K nodes
# (RGMT_LEARNER_NODELIST) with a step of its own (srun --overlap --mpi=pmix); nodes 1 .. K-1
# have nothing else to run. Nodes K ..: RGMT_ACTORS_PER_NODE actors with ids
# RGMT_HEAD_ACTORS + (node - K) * per_node + k. Actors exit when the learner ends the run.
set -euo pipefail
config="$1"; run_dir="$2"; shift 2
bin="$RGMT_BIN"
node="${SLURM_NODEID:?run under srun}"
host="$(hostname -s)"
common=(--config "$config" --set "runtime.num_actors=$RGMT_NUM_ACTORS")
head_actors="${RGMT_HEAD_ACTORS:-0}"
learner_nodes="${RGMT_LEARNER_NODES:-1}"
pids=()
# start_actors FIRST_ID COUNT
start_actors() {
  for ((k = 0; k < $2; ++k)); do
    id=$(( $1 + k ))
    "$bin/rgmt-actor" "${common[@]}" --actor-id "$id" > "$run_dir/logs/actor_${id}_${host}.log" 2>&1 &
    pids+=($!)
  done
}
if [[ "$node" == 0 ]]; then
  # The discovery server, unless the job discovers by unicast (RGMT_INITIAL_PEERS: a secured
  # run; Fast DDS 2.9.1's Discovery Server cannot be secured).
  discovery=""
  if [[ -n "${RGMT_DISCOVERY_SERVER:-}" ]]; then
    port="${RGMT_DISCOVERY_SERVER##*:}"
    # The server binary itself (`fastdds discovery` is a wrapper that would outlive a kill).
    server="$(command -v fast-discovery-server || true)"
    if [[ -n "$server" ]]; then server=("$server"); else server=(fastdds discovery); fi
    "${server[@]}" -i 0 -l "${RGMT_DISCOVERY_LISTEN:-0.0.0.0}" -p "$port" > "$run_dir/logs/discovery.log" 2>&1 &
    discovery=$!
  fi
  "$bin/rgmt-coordinator" "${common[@]}" --run-dir "$run_dir" > "$run_dir/logs/coordinator.log" 2>&1 &
  coordinator=$!
  start_actors 0 "$head_actors"
  trap 'kill -TERM $coordinator $discovery ${pids[*]} 2>/dev/null || true' EXIT
  status=0
  learner=("$bin/rgmt-learner")
  if (( learner_nodes > 1 )); then
    learner=(srun --overlap --nodes="$learner_nodes" --ntasks="$learner_nodes" --ntasks-per-node=1
             --nodelist="$RGMT_LEARNER_NODELIST" --mpi="${RGMT_SRUN_MPI:-pmix}" --kill-on-bad-exit=1 "$bin/rgmt-learner")
  fi
  "${learner[@]}" "${common[@]}" --run-dir "$run_dir" "$@" 2>&1 | tee -a "$run_dir/logs/learner.log" || status=$?
  for p in ${pids[@]+"${pids[@]}"}; do wait "$p" || true; done
  wait "$coordinator" || true
  if [[ -n "$discovery" ]]; then
    kill -TERM "$discovery" 2>/dev/null || true
    wait "$discovery" 2>/dev/null || true
  fi
  exit "$status"
fi
if (( node < learner_nodes )); then
  echo "rgmt: node $node ($host): a learner rank (node 0's step runs it)"
  exit 0
fi
start_actors $(( head_actors + (node - learner_nodes) * RGMT_ACTORS_PER_NODE )) "$RGMT_ACTORS_PER_NODE"
trap 'kill -TERM "${pids[@]}" 2>/dev/null || true' TERM INT
failed=0
for p in "${pids[@]}"; do wait "$p" || failed=$((failed + 1)); done
echo "rgmt: node $node ($host): ${#pids[@]} actors done, $failed failed"
