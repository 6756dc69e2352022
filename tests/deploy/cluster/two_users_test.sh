#!/usr/bin/env bash
# Two users, one host (root; it creates the user rgmt-second when missing): `rgmt train` of
# one config as root and, 2 s later, as rgmt-second, each with its own run folder and the
# default bus settings (SHM, the domain the launcher picks). Both must complete their
# updates, neither may see the other (each run.db holds only its own actor), and no process
# or shared-memory file of either may be left. Then both given one explicit domain
# (runtime.bus.dds_domain_id): the second user's run must refuse at start (exit 2, naming the
# owner of the domain's files and the Fast DDS defect) instead of waiting for peers it
# cannot reach, and root's run must still complete.
#   two_users_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src="$1"; bin="$2"
[[ "$(id -u)" == 0 ]] || { echo "two_users_test: needs root (it runs a second user)"; exit 1; }
user=rgmt-second
id "$user" > /dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin "$user"
tmp="$(mktemp -d)"
chmod 755 "$tmp"
mkdir -p "$tmp/root" "$tmp/second"
chown "$user" "$tmp/second"
trap 'pkill -KILL -f "$tmp/" 2>/dev/null || true; rm -rf "$tmp"' EXIT
# The second user may not read the checkout (CI's may sit in a private folder): both runs use
# copies of the binaries and of the config in the shared temp folder.
mkdir -p "$tmp/bin"
cp "$bin/rgmt" "$bin/rgmt-actor" "$bin/rgmt-coordinator" "$bin/rgmt-learner" "$tmp/bin/"
"$bin/rgmt" config show --config "$src/deploy/configs/small.textproto" > "$tmp/config.textproto"
cp -r "$src/common/assets" "$tmp/assets"
chmod -R a+rX "$tmp/bin" "$tmp/config.textproto" "$tmp/assets"
export RGMT_ASSETS_DIR="$tmp/assets"
bin="$tmp/bin"
updates=40
args=(train --config "$tmp/config.textproto" --actors 1 --iterations "$updates" --quiet
      --set runtime.envs_per_actor=8 --set ppo.horizon=8 --set runtime.threads=1)
t=$(date +%s)
timeout 300 "$bin/rgmt" "${args[@]}" --run-dir "$tmp/root/run" > "$tmp/root.out" 2>&1 &
first=$!
sleep 2
timeout 300 runuser -u "$user" -- env HOME="$tmp/second" "$bin/rgmt" "${args[@]}" --run-dir "$tmp/second/run" \
  > "$tmp/second.out" 2>&1 &
second=$!
s1=0; s2=0
wait "$first" || s1=$?
wait "$second" || s2=$?
fail() { echo "two_users_test: $1"; cat "$tmp"/*.out; tail -n 5 "$tmp"/*/run/logs/*.log; exit 1; }
[[ $s1 == 0 ]] || fail "root's run exited $s1"
[[ $s2 == 0 ]] || fail "$user's run exited $s2"
for who in root second; do
  its=$("$bin/rgmt" stats iterations --db "$tmp/$who/run/run.db" --format csv | tail -n +2 | wc -l)
  actors=$("$bin/rgmt" stats actors --db "$tmp/$who/run/run.db" --format csv | tail -n +2 | wc -l)
  [[ $its == "$updates" ]] || fail "$who's run.db holds $its updates, want $updates"
  [[ $actors == 1 ]] || fail "$who's run.db saw $actors actors, want its own 1"
done
sleep 0.5
if pgrep -f "$tmp/" > /dev/null; then fail "processes outlived the runs: $(pgrep -af "$tmp/")"; fi
left="$(find /dev/shm -maxdepth 1 -user "$user" 2>/dev/null | wc -l)"
[[ $left == 0 ]] || fail "$user left $left files in /dev/shm: $(find /dev/shm -maxdepth 1 -user "$user" | head -3)"
domains="$(grep -ho "DDS domain [0-9]*" "$tmp/root.out" "$tmp/second.out" "$tmp"/*/run/logs/*.log 2>/dev/null | sort -u | xargs || true)"
echo "two_users_test: both runs made $updates updates in $(( $(date +%s) - t )) s ($domains)"

source "$src/tests/testing/test_domain.sh"
claim_test_domain
t=$(date +%s)
timeout 300 "$bin/rgmt" "${args[@]}" --run-dir "$tmp/root/run2" --set "runtime.bus.dds_domain_id=$RGMT_DDS_DOMAIN" \
  > "$tmp/root2.out" 2>&1 &
first=$!
for _ in $(seq 300); do
  [[ -n "$(find /dev/shm -maxdepth 1 -user root -name "fastrtps_port$(( 7400 + 250 * RGMT_DDS_DOMAIN ))*" 2>/dev/null)" ]] && break
  sleep 0.1
done
s2=0
timeout 120 runuser -u "$user" -- env HOME="$tmp/second" "$bin/rgmt" "${args[@]}" --run-dir "$tmp/second/run2" \
  --set "runtime.bus.dds_domain_id=$RGMT_DDS_DOMAIN" > "$tmp/second2.out" 2>&1 || s2=$?
took=$(( $(date +%s) - t ))
s1=0
wait "$first" || s1=$?
[[ $s1 == 0 ]] || fail "root's run on domain $RGMT_DDS_DOMAIN exited $s1"
[[ $s2 == 2 ]] || fail "$user's run on root's domain $RGMT_DDS_DOMAIN exited $s2, want 2 (refused)"
grep -q "belong to root" "$tmp/second2.out" || fail "the refusal does not name the owner"
grep -q "eProsima/Fast-DDS#3557" "$tmp/second2.out" || fail "the refusal does not name the defect"
echo "two_users_test: on one explicit domain the second user's run was refused in $took s: $(grep -m1 -o "its shared-memory files belong to [a-z]*" "$tmp/second2.out")"
