#!/usr/bin/env bash
# A disk that fills during a run: `rgmt train` with its run folder on a small tmpfs (root:
# mount), filled to the last byte after update 3. The next write of run.db (the learner's
# iteration row or the coordinator's bins, in SQLite's WAL) or of the metrics fails with
# ENOSPC / SQLITE_FULL: the run must end with exit 3, not be retried, name the full disk, and
# leave run.db readable (PRAGMA integrity_check ok, every update it holds). No process of the
# run may outlive it.
#   full_disk_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src="$1"; bin="$2"
[[ "$(id -u)" == 0 ]] || { echo "full_disk_test: needs root (it mounts a tmpfs)"; exit 1; }
tmp="$(mktemp -d)"
disk="$tmp/disk"
mkdir -p "$disk"
mount -t tmpfs -o size=24m tmpfs "$disk"
run="$disk/run"
trap 'pkill -KILL -f "$run" 2>/dev/null || true; sleep 0.5; umount -l "$disk" 2>/dev/null || true; rm -rf "$tmp"' EXIT
source "$src/tests/testing/test_domain.sh"
claim_test_domain
export RGMT_RUN_ID="fulldisk-$$"
timeout 300 "$bin/rgmt" train --actors 1 --iterations 100000 --run-dir "$run" --quiet \
  --set runtime.checkpoint_every=100000 --set runtime.bus.transport=SHM > "$tmp/out" 2> "$tmp/err" &
train=$!
iterations() { "$bin/rgmt" stats iterations --db "$run/run.db" --format csv 2>/dev/null | tail -n +2 | wc -l; }
for _ in $(seq 600); do
  (( $(iterations) >= 3 )) && break
  sleep 0.2
done
(( $(iterations) >= 3 )) || { echo "full_disk_test: no update 3"; cat "$tmp/err"; exit 1; }
before=$(iterations)
dd if=/dev/zero of="$disk/filler" bs=4096 > /dev/null 2>&1 || true
echo "full_disk_test: disk full at update $before ($(df -k --output=avail "$disk" | tail -n 1 | xargs) KiB free)"
rc=0
wait "$train" || rc=$?
rm -f "$disk/filler"
fail() { echo "full_disk_test: $1"; cat "$tmp/err"; tail -n 5 "$run"/logs/*.log; exit 1; }
[[ $rc == 3 ]] || fail "rgmt train exited $rc, want 3 (a full disk)"
grep -qE "No space left on device|database or disk is full" "$tmp/err" || fail "the error does not name the full disk"
grep -q "starting it again" "$tmp/err" && fail "a full disk was retried"
check="$(python3 -c 'import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); print(c.execute("PRAGMA integrity_check").fetchone()[0]); print(c.execute("SELECT COUNT(*) FROM iterations").fetchone()[0])' "$run/run.db")"
[[ "$(sed -n 1p <<< "$check")" == ok ]] || fail "run.db: integrity_check says '$check'"
after="$(sed -n 2p <<< "$check")"
(( after >= before )) || fail "run.db holds $after updates, fewer than the $before it had"
sleep 0.5
if pgrep -f "$run" > /dev/null; then fail "processes outlived the run: $(pgrep -af "$run")"; fi
echo "full_disk_test: exit 3, run.db ok with $after updates; $(grep -m1 -oE "rgmt-[a-z]+ exit 3" "$tmp/err" || true): $(grep -m1 -oE "(No space left on device|database or disk is full)" "$tmp/err")"
