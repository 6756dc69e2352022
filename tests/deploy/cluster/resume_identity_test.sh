#!/usr/bin/env bash
# A run whose learner is SIGKILLed and restarted by `rgmt train` (--resume) gives the same
# checkpoint bytes, update by update, as the same run uninterrupted: one sync actor, a
# checkpoint each update (runtime.checkpoint_every=1), 40 updates. The kill lands while the learner waits
# for a chunk: the actor is frozen (SIGSTOP) after update 3, the learner killed 2 s later, the
# actor thawed once the new learner has resumed. Before the fix in NextInputsSync, the actor
# took the restarted learner's weights of the same version for new ones and collected
# another chunk: 3 of 5 such runs diverged.
#   resume_identity_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src="$1"; bin="$2"
tmp="$(mktemp -d)"
trap 'pkill -CONT -f "$tmp/" 2>/dev/null || true; pkill -KILL -f "$tmp/" 2>/dev/null || true; rm -rf "$tmp"' EXIT
source "$src/tests/testing/test_domain.sh"
claim_test_domain
updates=40
common=(--config "$src/deploy/configs/small.textproto" --actors 1 --iterations "$updates" --quiet
        --set runtime.checkpoint_every=1 --set runtime.envs_per_actor=8 --set ppo.horizon=8
        --set runtime.threads=1 --set runtime.timing.sync_resend_s=2 --set runtime.supervision.restart_backoff_s=0.2
        --set runtime.timing.actor_timeout_s=120)
fail() { echo "resume_identity_test: $1"; cat "$tmp"/*.out; tail -n 8 "$tmp"/b/logs/*.log; exit 1; }
timeout 300 "$bin/rgmt" train "${common[@]}" --run-dir "$tmp/a" > "$tmp/a.out" 2>&1 || fail "the uninterrupted run failed"
timeout 300 "$bin/rgmt" train "${common[@]}" --run-dir "$tmp/b" > "$tmp/b.out" 2>&1 &
train=$!
iterations() { "$bin/rgmt" stats iterations --db "$tmp/b/run.db" --format csv 2>/dev/null | tail -n +2 | wc -l; }
for _ in $(seq 1200); do (( $(iterations) >= 3 )) && break; sleep 0.05; done
(( $(iterations) >= 3 )) || fail "no update 3"
actor="$(pgrep -o -f "rgmt-actor .*$tmp/b/")" || fail "no actor"
kill -STOP "$actor"
sleep 2
frozen=$(iterations)
kill -KILL "$(pgrep -o -f "rgmt-learner .*--run-dir $tmp/b")"
for _ in $(seq 300); do grep -q "learner: resumed from" "$tmp/b/logs/learner.log" && break; sleep 0.1; done
sleep 1
kill -CONT "$actor"
rc=0
wait "$train" || rc=$?
[[ $rc == 0 ]] || fail "the interrupted run exited $rc"
resumed="$(grep -oE "learner: resumed from .* at update [0-9]+" "$tmp/b/logs/learner.log" | grep -oE "[0-9]+$")"
[[ "$resumed" == "$frozen" ]] || fail "resumed at update '$resumed', frozen at $frozen"
# A timed fallback (the actor going on with an older sampling table after
# runtime.timing.actor_timeout_s) is a different run by design; raised to 120 s above, it must not fire.
if grep -h "going on with version" "$tmp"/b/logs/actor_*.log; then fail "an actor waited 120 s for a table"; fi
for ((u = 1; u <= updates; ++u)); do
  f="$(printf "ckpt_%06d.rgmtw" "$u")"
  cmp -s "$tmp/a/checkpoints/$f" "$tmp/b/checkpoints/$f" || fail "update $u's checkpoint differs from the uninterrupted run's"
done
cmp -s "$tmp/a/checkpoints/latest.rgmtw" "$tmp/b/checkpoints/latest.rgmtw" || fail "latest.rgmtw differs"
echo "resume_identity_test: learner killed at update $frozen, resumed there; all $updates checkpoints byte-identical to the uninterrupted run's"
