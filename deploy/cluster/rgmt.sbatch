#!/usr/bin/env bash
# A multi-node rgmt training under Slurm (README, "Cluster"). Node 0 runs the Fast DDS
# Discovery Server, rgmt-coordinator and rgmt-learner; every other node runs one rgmt-actor
# per core. The same binaries and config on every node (a shared filesystem); UDP between
# nodes, no multicast needed.
#
#   sbatch --nodes=9 deploy/cluster/rgmt.sbatch deploy/configs/stage1_paper.textproto runs/s1
#   sbatch --nodes=9 deploy/cluster/rgmt.sbatch deploy/configs/stage2_paper.textproto runs/s2 \
#          --from runs/s1/checkpoints/latest.rgmtw
# Extra arguments go to rgmt-learner (--from, --resume, --iterations N).
#
# Environment: RGMT_BIN (default: build/bin of the submit dir), RGMT_ACTORS_PER_NODE
# (default: the node's cores), RGMT_DISCOVERY_PORT (11811), RGMT_DDS_DOMAIN (the config's).
#SBATCH --job-name=rgmt
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --exclusive
#SBATCH --time=48:00:00
#SBATCH --output=rgmt-%j.out
set -euo pipefail
config="${1:?usage: sbatch rgmt.sbatch CONFIG RUN_DIR [rgmt-learner flags]}"
run_dir="${2:?usage: sbatch rgmt.sbatch CONFIG RUN_DIR [rgmt-learner flags]}"
shift 2
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
export RGMT_BIN="${RGMT_BIN:-$SLURM_SUBMIT_DIR/build/bin}"
mapfile -t nodes < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
head_ip="$(getent ahostsv4 "${nodes[0]}" | awk 'NR==1 {print $1}')"
export RGMT_TRANSPORT=UDP
export RGMT_DISCOVERY_SERVER="$head_ip:${RGMT_DISCOVERY_PORT:-11811}"
export RGMT_ACTORS_PER_NODE="${RGMT_ACTORS_PER_NODE:-${SLURM_CPUS_ON_NODE:-$(nproc)}}"
export RGMT_NUM_ACTORS=$(( (${#nodes[@]} - 1) * RGMT_ACTORS_PER_NODE ))
mkdir -p "$run_dir/logs"
echo "rgmt: head ${nodes[0]} ($RGMT_DISCOVERY_SERVER), $RGMT_NUM_ACTORS actors on $(( ${#nodes[@]} - 1 )) nodes"
srun --kill-on-bad-exit=0 "$here/node.sh" "$config" "$run_dir" "$@"
