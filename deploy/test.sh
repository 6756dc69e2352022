#!/usr/bin/env bash
# Builds rgmt (Release, -j2) and runs the whole test suite with ctest. Installs the Debian
# packages it needs first (deploy/install-deps.sh). Extra arguments go to ctest (-R regex...).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install-deps.sh
build="${RGMT_BUILD_DIR:-build}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"${RGMT_JOBS:-2}"
cd "$build"
ctest --output-on-failure -j"${RGMT_JOBS:-2}" --timeout 900 "$@"
