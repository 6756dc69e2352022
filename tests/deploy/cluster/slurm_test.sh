#!/usr/bin/env bash
# A real Slurm run: starts a Slurm 22.05 cluster on this machine (munged, slurmctld and three
# slurmd as root, their config, state, spool and logs in a temp dir, ports picked free):
# partition "one" is a single node with every core, partition "two" two nodes of one core
# each (two slurmd on this host, `slurmd -N`). `sbatch --wait`s deploy/cluster/rgmt.sbatch
# for 2 updates of the small config on each, on "two" again with --learner-nodes 2 (the
# learner as 2 MPI ranks, srun --mpi=pmix, one per node) and secured (RGMT_SECURITY_DIR: unicast discovery), and checks the job's output, the logs, run.db
# (2 iterations, every actor seen) and the checkpoint (loaded by `rgmt export`). Faults inside
# a job on "one": a SIGKILL of the learner and of an actor (both restarted by rgmt node, the
# job completes), and of the learner with runtime.supervision.max_restarts=0 (the job ends non-zero
# within 60 s, its output naming the learner and its log). DDS stays on 127.0.0.1 with its
# own domain. Stops the daemons at the end; no process outlives the test. Needs root and Debian's slurm-wlm + munge
# (deploy/install-deps.sh installs them).
#   slurm_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src="$1"; bin="$2"
for tool in munged slurmctld slurmd sbatch sinfo scontrol; do
  command -v "$tool" > /dev/null || { echo "slurm_test: $tool not installed (deploy/install-deps.sh: slurm-wlm, munge)"; exit 1; }
done
[[ "$(id -u)" == 0 ]] || { echo "slurm_test: needs root (slurmd and munged run as root here)"; exit 1; }
t0=$(date +%s)
tmp="$(mktemp -d /tmp/rgmt-slurm.XXXXXX)"
chmod 755 "$tmp"
pids=()
cleanup() {
  for p in ${pids[@]+"${pids[@]}"}; do kill -TERM "$p" 2>/dev/null || true; done
  sleep 1
  for p in ${pids[@]+"${pids[@]}"}; do kill -KILL "$p" 2>/dev/null || true; done
  # Anything started with a path in the temp dir (actors name its config, not the run folder).
  pkill -KILL -f "$tmp/" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
host="$(hostname -s)"
cpus="$(nproc)"

# munge, with its own socket (the package's key).
mkdir -p "$tmp/munge"
munged --force --foreground --socket="$tmp/munge/munge.socket" --pid-file="$tmp/munge/munged.pid" \
  --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/munged.seed" > "$tmp/munge/out" 2>&1 &
pids+=($!)

mkdir -p "$tmp/state" "$tmp/spool-solo" "$tmp/spool-n1" "$tmp/spool-n2"
conf="$tmp/slurm.conf"
cat > "$conf" <<EOF
ClusterName=rgmttest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$(free_port)
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool-%n
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd-%n.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd-%n.log
NodeName=solo NodeHostname=$host NodeAddr=127.0.0.1 Port=$(free_port) CPUs=$cpus State=UNKNOWN
NodeName=n1 NodeHostname=$host NodeAddr=127.0.0.1 Port=$(free_port) CPUs=1 State=UNKNOWN
NodeName=n2 NodeHostname=$host NodeAddr=127.0.0.1 Port=$(free_port) CPUs=1 State=UNKNOWN
PartitionName=one Nodes=solo Default=YES MaxTime=INFINITE State=UP
PartitionName=two Nodes=n1,n2 MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$conf"
for _ in $(seq 50); do [[ -S "$tmp/munge/munge.socket" ]] && break; sleep 0.1; done
slurmctld -D -f "$conf" > "$tmp/slurmctld.out" 2>&1 &
pids+=($!)
# Each slurmd reads its own copy of slurm.conf, beside an mpi.conf of its own: the nodes
# share one host, and PMIx's per-step client directory must differ between them.
for n in solo n1 n2; do
  mkdir -p "$tmp/conf-$n" "$tmp/pmix-$n"
  cp "$conf" "$tmp/conf-$n/slurm.conf"
  echo "PMIxCliTmpDirBase=$tmp/pmix-$n" > "$tmp/conf-$n/mpi.conf"
  slurmd -D -N "$n" -f "$tmp/conf-$n/slurm.conf" > "$tmp/slurmd-$n.out" 2>&1 &
  pids+=($!)
done
states=""
for _ in $(seq 120); do
  states="$(sinfo -h -N -o %T 2>/dev/null | sort | uniq -c | xargs || true)"
  [[ "$states" == "3 idle" ]] && break
  sleep 0.5
done
if [[ "$states" != "3 idle" ]]; then
  echo "slurm_test: the nodes did not come up (states '$states')"
  tail -n 20 "$tmp"/slurmctld.log "$tmp"/slurmd-*.log "$tmp"/*.out "$tmp/munge/munged.log" 2>/dev/null
  exit 1
fi
t_up=$(date +%s)

# The jobs: the small config, shortened, 2 updates; DDS on loopback only.
config="$tmp/config.textproto"
"$bin/rgmt" config show --config "$src/deploy/configs/small.textproto" --set ppo.horizon=8 \
  --set runtime.envs_per_actor=4 --set runtime.timing.actor_timeout_s=5 --set runtime.timing.heartbeat_period_s=0.25 \
  --set runtime.threads=1 > "$config"
export RGMT_BIN="$bin"
export RGMT_HEAD_ADDRESS=127.0.0.1
export RGMT_DISCOVERY_LISTEN=127.0.0.1
export RGMT_DDS_LOCALHOST_ONLY=1
# job PARTITION NODES HEAD_NAME PLAN [LEARNER_NODES [secure]]: one sbatch --wait and its checks.
# secure: RGMT_SECURITY_DIR (rgmt security init) and unicast discovery (RGMT_INITIAL_PEERS).
job() {
  local partition="$1" nodes="$2" head="$3" plan="$4" learner_nodes="${5:-1}" secure="${6:-}"
  local run="$tmp/run-$partition-$learner_nodes$secure" out="$tmp/job-$partition-$learner_nodes$secure.out" rc=0 t=$(date +%s)
  local where="127\.0\.0\.1:[0-9]+" logs=(learner coordinator discovery "actor_0_$(hostname -s)")
  export RGMT_RUN_ID="slurm-$$-$partition-$learner_nodes"
  if [[ "$secure" == secure ]]; then
    # A folder for this run only: the job takes its nonce from it.
    [[ -d "$tmp/security" ]] || "$bin/rgmt" security init "$tmp/security" --run-id "$RGMT_RUN_ID" > /dev/null
    export RGMT_SECURITY_DIR="$tmp/security" RGMT_INITIAL_PEERS=127.0.0.1
    where="secured, unicast discovery to 127\.0\.0\.1"
    logs=(learner coordinator "actor_0_$(hostname -s)")
  else
    unset RGMT_SECURITY_DIR RGMT_INITIAL_PEERS
  fi
  export RGMT_DISCOVERY_PORT="$(free_port)"
  export RGMT_DDS_DOMAIN=$(( 200 + ($$ + nodes) % 30 ))
  (cd "$tmp" && timeout 420 sbatch --wait --partition="$partition" --nodes="$nodes" --time=10 --output="$out" \
    "$src/deploy/cluster/rgmt.sbatch" --learner-nodes "$learner_nodes" "$config" "$run" --iterations 2 --quiet) \
    > "$tmp/sbatch.out" 2>&1 || rc=$?
  fail() {
    echo "slurm_test ($partition): $1"
    cat "$tmp/sbatch.out" "$out" 2>/dev/null
    tail -n 20 "$run"/logs/*.log "$tmp"/slurmd-*.log "$tmp/slurmctld.log" 2>/dev/null
    exit 1
  }
  [[ $rc == 0 ]] || fail "sbatch --wait exited $rc"
  grep -q "Submitted batch job" "$tmp/sbatch.out" || fail "no job submitted"
  # Each job draws its run's nonce (its identity on the bus), passed to every node.
  grep -qE "rgmt: head $head \($where, run nonce [0-9a-f]{12}\), $plan" "$out" ||
    fail "not the plan '$plan' (with a drawn run nonce)"
  if [[ "$secure" == secure ]]; then
    local bound; bound="$(cat "$tmp/security/run.txt")"
    grep -q "run nonce ${bound##*.})" "$out" || fail "the job did not take the nonce of its security folder ($bound)"
  fi
  # sbatch ran a spooled copy of rgmt.sbatch: it must still have found the checkout's node.sh.
  grep -q "scripts $src/deploy/cluster," "$out" || fail "rgmt.sbatch did not find deploy/cluster of the checkout"
  local its actors_seen
  its=$("$bin/rgmt" stats iterations --db "$run/run.db" --format csv | tail -n +2 | wc -l)
  actors_seen=$("$bin/rgmt" stats actors --db "$run/run.db" --format csv | tail -n +2 | wc -l)
  [[ $its == 2 ]] || fail "run.db has $its iterations, want 2"
  [[ $actors_seen == 1 ]] || fail "run.db saw $actors_seen actors, want 1"
  for log in "${logs[@]}"; do
    [[ -s "$run/logs/$log.log" ]] || fail "no $log log"
  done
  [[ -f "$run/checkpoints/latest.rgmtw" ]] || fail "no checkpoint"
  if (( learner_nodes > 1 )); then
    grep -q "learner rank 1 of $learner_nodes: following rank 0" "$run/logs/learner.log" || fail "no learner rank 1 in the log"
    grep -q "learner rank 1: stopped at update 2" "$run/logs/learner.log" || fail "learner rank 1 did not follow to update 2"
  fi
  "$bin/rgmt" export --checkpoint "$run/checkpoints/latest.rgmtw" --config "$config" --onnx "$tmp/policy.onnx" > /dev/null ||
    fail "the checkpoint does not load"
  sleep 1
  if pgrep -f "$run" > /dev/null; then fail "rgmt processes outlived the job: $(pgrep -af "$run")"; fi
  echo "slurm_test: partition $partition, $nodes node(s): 2 updates, $actors_seen actor, checkpoint loads, $(( $(date +%s) - t )) s"
}
# fault_job NAME PARTITION NODES UPDATES KILLS FLAGS...: an sbatch in the background,
# SIGKILLs during it (KILLS: "learner@3 actor@6" = the learner once run.db holds 3 updates,
# then actor 0 at 6), then its result in $job_rc, $run and $out.
fault_job() {
  local name="$1" partition="$2" nodes="$3" updates="$4" kills="$5"; shift 5
  run="$tmp/run-faults-$name"; out="$tmp/job-faults-$name.out"
  unset RGMT_SECURITY_DIR RGMT_INITIAL_PEERS
  export RGMT_DISCOVERY_PORT="$(free_port)" RGMT_DDS_DOMAIN=$(( 200 + ($$ + 7) % 30 ))
  export RGMT_RUN_ID="slurm-$$-faults-$name"
  (cd "$tmp" && timeout 420 sbatch --wait --partition="$partition" --nodes="$nodes" --time=10 --output="$out" \
    "$src/deploy/cluster/rgmt.sbatch" "$faults_config" "$run" --iterations "$updates" --quiet "$@") \
    > "$tmp/sbatch-faults.out" 2>&1 &
  local sbatch=$! what at pid
  for kill in $kills; do
    what="${kill%@*}"; at="${kill#*@}"
    for _ in $(seq 600); do
      (( $("$bin/rgmt" stats iterations --db "$run/run.db" --format csv 2>/dev/null | tail -n +2 | wc -l) >= at )) && break
      sleep 0.2
    done
    if [[ "$what" == learner ]]; then pid="$(pgrep -o -f "rgmt-learner .*--run-dir $run" || true)"
    else pid="$(pgrep -o -f "rgmt-actor .*$run.*--actor-id 0" || true)"; fi
    [[ -n "$pid" ]] || { echo "slurm_test (faults $name): no $what to kill at update $at"; cat "$out"; exit 1; }
    kill -KILL "$pid"
    killed_at=$(date +%s)
  done
  job_rc=0
  wait "$sbatch" || job_rc=$?
}
faults_config="$tmp/config-faults.textproto"
"$bin/rgmt" config show --config "$config" --set runtime.checkpoint_every=2 --set runtime.supervision.restart_backoff_s=0.5 \
  --set runtime.timing.peer_lost_s=3 > "$faults_config"
faults_fail() { echo "slurm_test (faults): $1"; cat "$out"; tail -n 20 "$run"/logs/*.log; exit 1; }
# The learner and then actor 0 killed in a job: both restarted, the job completes every update.
t=$(date +%s)
fault_job recover one 1 40 "learner@3 actor@8"
[[ $job_rc == 0 ]] || faults_fail "the job exited $job_rc, want 0"
its=$("$bin/rgmt" stats iterations --db "$run/run.db" --format csv | tail -n +2 | wc -l)
[[ $its == 40 ]] || faults_fail "run.db has $its iterations, want 40"
grep -qE "learner: resumed from .* at update ([2-9]|1[0-9])" "$run/logs/learner.log" || faults_fail "the learner did not resume"
grep -q "recovered from 2 restart(s)" "$out" || faults_fail "the node does not count 2 restarts"
echo "slurm_test: faults: learner and actor killed in a job, both restarted, 40 updates, $(( $(date +%s) - t )) s"
# No restarts left: the job ends non-zero within a minute, naming the learner and its log.
# On one node, and on two (the actor node would wait for a learner that is gone: the head's
# exit ends the job).
for where in "one 1" "two 2"; do
  fault_job "giveup-${where% *}" $where 400 "learner@2" --set runtime.supervision.max_restarts=0
  took=$(( $(date +%s) - killed_at ))
  [[ $job_rc != 0 ]] || faults_fail "the job exited 0 after its learner was killed"
  grep -qE "rgmt: node 0 \([^)]*\): rgmt-learner killed by Killed; $run/logs/learner.log" "$out" ||
    faults_fail "the job's output does not name the learner, its signal and its log"
  (( took <= 60 )) || faults_fail "the job took $took s to end after the kill, want <= 60"
  sleep 1
  if pgrep -f "$run" > /dev/null; then faults_fail "rgmt processes outlived the job: $(pgrep -af "$run")"; fi
  echo "slurm_test: faults: learner killed with no restarts left on ${where#* } node(s), the job ended (exit $job_rc) in $took s"
done
job one 1 solo "1 actors: 1 on the head"
job two 2 n1 "1 actors: 0 on the head, 1 on each of 1 other nodes"
job two 2 n1 "1 actors: 1 on the head, 1 on each of 0 other nodes, learner ranks on n1,n2" 2
job two 2 n1 "1 actors: 0 on the head, 1 on each of 1 other nodes" 1 secure
echo "slurm_test: Slurm $(sinfo -V | awk '{print $2}') up in $(( t_up - t0 )) s; $(( $(date +%s) - t0 )) s in all"
