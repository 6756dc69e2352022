#!/usr/bin/env bash
# A multi-node rgmt training under Slurm (README, "Cluster"). Node 0 runs the Fast DDS
# Discovery Server, rgmt-coordinator and rgmt-learner; every other node runs one rgmt-actor
# per core. A one-node allocation runs actors on node 0 too, on the cores the learner side
# leaves free. The same binaries and config on every node (a shared filesystem); UDP between
# nodes, no multicast needed.
#
# --learner-nodes K (first, before CONFIG): the first K nodes run the learner as K MPI ranks
# (learner/learner_ranks.h; srun --mpi=pmix, one rank per node, rank 0 on node 0 with the
# coordinator and the discovery server); actors run on the other nodes (on node 0 when there
# are none).
#
#   sbatch --nodes=1 deploy/cluster/rgmt.sbatch deploy/configs/small.textproto runs/s1
#   sbatch --nodes=9 deploy/cluster/rgmt.sbatch deploy/configs/stage1_paper.textproto runs/s1
#   sbatch --nodes=10 deploy/cluster/rgmt.sbatch --learner-nodes 2 deploy/configs/stage1_paper.textproto runs/s1
#   sbatch --nodes=9 deploy/cluster/rgmt.sbatch deploy/configs/stage2_paper.textproto runs/s2 \
#          --from runs/s1/checkpoints/latest.rgmtw
# Extra arguments go to rgmt-learner (--from, --resume, --iterations N).
#
# Environment: RGMT_BIN (default: build/bin of this checkout), RGMT_ACTORS_PER_NODE
# (default: the node's cores), RGMT_HEAD_ACTORS (actors on node 0; default: with one node
# the node's cores less RGMT_LEARNER_CORES (2), at least 1; with more nodes 0),
# RGMT_DISCOVERY_PORT (11811), RGMT_HEAD_ADDRESS (node 0's address as the others reach it;
# default: its first IPv4 address), RGMT_DDS_DOMAIN (the config's), RGMT_RUN_NONCE (the
# run's identity on the bus, runtime.run_nonce; default: drawn here, so two jobs of one
# config on one DDS domain never meet), RGMT_SECURITY_DIR (a folder of `rgmt security init` on
# the shared filesystem: a secured bus; then RGMT_INITIAL_PEERS, default the nodes' addresses).
#SBATCH --job-name=rgmt
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --exclusive
#SBATCH --time=48:00:00
#SBATCH --output=rgmt-%j.out
set -euo pipefail
usage="usage: sbatch rgmt.sbatch [--learner-nodes K] CONFIG RUN_DIR [rgmt-learner flags]"
learner_nodes="${RGMT_LEARNER_NODES:-1}"
if [[ "${1:-}" == --learner-nodes ]]; then learner_nodes="${2:?$usage}"; shift 2; fi
config="${1:?$usage}"
run_dir="${2:?$usage}"
shift 2
# sbatch runs a spooled copy of this script (<spool>/jobN/slurm_script), so BASH_SOURCE does
# not lead back to the checkout: ask Slurm for the submitted script's path.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [[ ! -x "$here/node.sh" ]]; then
  submitted="$(scontrol show job "$SLURM_JOB_ID" 2>/dev/null | sed -n 's/^ *Command=\([^ ]*\).*/\1/p' | head -n 1)"
  if [[ -n "$submitted" && -x "$(dirname "$submitted")/node.sh" ]]; then
    here="$(cd "$(dirname "$submitted")" && pwd)"
  else
    here="$SLURM_SUBMIT_DIR/deploy/cluster"
  fi
fi
[[ -x "$here/node.sh" ]] || { echo "rgmt.sbatch: cannot find deploy/cluster/node.sh (looked in $here)" >&2; exit 2; }
export RGMT_BIN="${RGMT_BIN:-$(cd "$here/../.." && pwd)/build/bin}"
mapfile -t nodes < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
head_ip="${RGMT_HEAD_ADDRESS:-$(getent ahostsv4 "${nodes[0]}" | awk 'NR==1 {print $1}')}"
export RGMT_TRANSPORT=UDP
# A secured job (RGMT_SECURITY_DIR, or the config's runtime.security.dir): every process on an
# authenticated, encrypted bus. Fast DDS 2.9.1's Discovery Server cannot be secured (2.10 can),
# so such a job discovers by unicast to the allocation's nodes (RGMT_INITIAL_PEERS) instead.
sec="${RGMT_SECURITY_DIR:-$("$RGMT_BIN/rgmt" config show --config "$config" | sed -n 's/^ *dir: "\(.*\)"$/\1/p')}"
if [[ -n "$sec" ]]; then
  "$RGMT_BIN/rgmt" security verify "$sec" > /dev/null || exit 2
  export RGMT_SECURITY_DIR="$(cd "$sec" && pwd)"
  if [[ -z "${RGMT_INITIAL_PEERS:-}" ]]; then
    peers=()
    for n in "${nodes[@]}"; do peers+=("$(getent ahostsv4 "$n" | awk 'NR==1 {print $1}')"); done
    RGMT_INITIAL_PEERS="$(IFS=,; echo "${peers[*]}")"
  fi
  export RGMT_INITIAL_PEERS
  unset RGMT_DISCOVERY_SERVER
  discovery="secured, unicast discovery to $RGMT_INITIAL_PEERS"
else
  export RGMT_DISCOVERY_SERVER="$head_ip:${RGMT_DISCOVERY_PORT:-11811}"
  discovery="$RGMT_DISCOVERY_SERVER"
fi
# A security folder made for one run (rgmt security init --run-id) names its nonce.
if [[ -n "$sec" && -f "$sec/run.txt" ]]; then
  bound="$(cat "$sec/run.txt")"
  export RGMT_RUN_NONCE="${RGMT_RUN_NONCE:-${bound##*.}}"
fi
export RGMT_RUN_NONCE="${RGMT_RUN_NONCE:-$(od -An -N6 -tx1 /dev/urandom | tr -d ' \n')}"
if ! [[ "$learner_nodes" =~ ^[0-9]+$ ]] || (( learner_nodes < 1 || learner_nodes > ${#nodes[@]} )); then
  echo "rgmt.sbatch: --learner-nodes ($learner_nodes) must be 1 .. ${#nodes[@]} (the allocation's nodes)" >&2; exit 2
fi
export RGMT_LEARNER_NODES="$learner_nodes"
RGMT_LEARNER_NODELIST="$(IFS=,; echo "${nodes[*]:0:$learner_nodes}")"
export RGMT_LEARNER_NODELIST
cores="${SLURM_CPUS_ON_NODE:-$(nproc)}"
export RGMT_ACTORS_PER_NODE="${RGMT_ACTORS_PER_NODE:-$cores}"
actor_nodes=$(( ${#nodes[@]} - learner_nodes ))
if [[ -z "${RGMT_HEAD_ACTORS:-}" ]]; then
  if (( actor_nodes == 0 )); then
    RGMT_HEAD_ACTORS=$(( cores - ${RGMT_LEARNER_CORES:-2} ))
    (( RGMT_HEAD_ACTORS >= 1 )) || RGMT_HEAD_ACTORS=1
  else
    RGMT_HEAD_ACTORS=0
  fi
fi
export RGMT_HEAD_ACTORS
export RGMT_NUM_ACTORS=$(( RGMT_HEAD_ACTORS + actor_nodes * RGMT_ACTORS_PER_NODE ))
mkdir -p "$run_dir/logs"
learner_note=""
(( learner_nodes > 1 )) && learner_note=", learner ranks on $RGMT_LEARNER_NODELIST"
echo "rgmt: head ${nodes[0]} ($discovery, run nonce $RGMT_RUN_NONCE), $RGMT_NUM_ACTORS actors: $RGMT_HEAD_ACTORS on the head," \
     "$RGMT_ACTORS_PER_NODE on each of $actor_nodes other nodes$learner_note; scripts $here, binaries $RGMT_BIN"
# A node that exits non-zero ends the job: the head when the run failed (its line names the
# process and its log), any node for bad input. Actor nodes exit 0 when their actors leave.
srun --kill-on-bad-exit=1 "$here/node.sh" "$config" "$run_dir" "$@"
