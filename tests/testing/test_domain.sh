# Sourced by the shell tests. claim_test_domain: exports RGMT_DDS_DOMAIN, a DDS domain
# (100..199) that no other live test process has, as bus::testing::TestDomainId does for the
# C++ tests: the first, from 100 + $$ % 100 on, whose /tmp/rgmt-test-domains/D.lock it can
# lock. The lock is on fd 9, held by this shell (and inherited by its children) until exit.
claim_test_domain() {
  local dir=/tmp/rgmt-test-domains first=$(( $$ % 100 )) i d
  mkdir -p "$dir"
  for ((i = 0; i < 100; i++)); do
    d=$(( 100 + (first + i) % 100 ))
    exec 9>>"$dir/$d.lock" || continue
    if flock -n 9; then
      export RGMT_DDS_DOMAIN="$d"
      return 0
    fi
    exec 9>&-
  done
  echo "claim_test_domain: no free domain in 100..199 under $dir" >&2
  return 1
}
