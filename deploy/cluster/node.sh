#!/usr/bin/env bash
# One node's share of rgmt.sbatch (run by srun, one task per node): `rgmt node`, which reads
# the layout rgmt.sbatch exports (SLURM_NODEID, RGMT_HEAD_ACTORS, RGMT_ACTORS_PER_NODE,
# RGMT_LEARNER_NODES, ...; `rgmt node --help`) and supervises this node's processes as
# `rgmt train` does: node 0 the discovery server, coordinator, learner (or its MPI ranks as a
# step of their own) and RGMT_HEAD_ACTORS actors; later nodes their actors. A dead process is
# restarted (runtime.supervision.max_restarts); when it cannot be, the node exits non-zero with one line
# naming the process, its exit and its log.
#   node.sh CONFIG RUN_DIR [--iterations N] [--from CKPT] [--resume] [--quiet]
set -euo pipefail
config="$1"; run_dir="$2"; shift 2
exec "$RGMT_BIN/rgmt" node --config "$config" --run-dir "$run_dir" "$@"
