#!/usr/bin/env bash
# Builds rgmt (Release, -j2) and runs the whole test suite with ctest, then the fuzz smoke.
# Installs the Debian packages it needs first (deploy/install-deps.sh) and the npm test tools
# (tests/export). Extra arguments go to ctest (-R regex...). RGMT_BUILD_DIR, RGMT_BUILD_TYPE and
# RGMT_CMAKE_ARGS pick another build (tests/bench/sanitize_suite.sh: the suite under ASan).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash deploy/install-deps.sh
build="${RGMT_BUILD_DIR:-build}"
# shellcheck disable=SC2086  # RGMT_CMAKE_ARGS: several words
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE="${RGMT_BUILD_TYPE:-Release}" ${RGMT_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j"${RGMT_JOBS:-2}"
# Test tools from npm (ONNX Runtime for the export tests), pinned by tests/export's lock file;
# --ignore-scripts: the package's postinstall fetches optional GPU parts from elsewhere, and
# its CPU library ships inside the package.
npm_dir="$build/npm"
if [ ! -d "$npm_dir/node_modules/onnxruntime-node" ] || ! cmp -s tests/export/package-lock.json "$npm_dir/package-lock.json"; then
  mkdir -p "$npm_dir"
  cp tests/export/package.json tests/export/package-lock.json "$npm_dir/"
  (cd "$npm_dir" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error >/dev/null)
fi
(cd "$build" && ctest --output-on-failure -j"${RGMT_JOBS:-2}" --timeout 900 "$@")
# The fuzz smoke (docs/fuzzing.md): the fuzz targets built with clang, libFuzzer, ASan and
# UBSan in their own build folder, each fuzzed for a few seconds from its seeds. Skipped when
# ctest arguments pick tests, or with RGMT_FUZZ_SMOKE=0.
if [ $# -eq 0 ] && [ "${RGMT_FUZZ_SMOKE:-1}" != 0 ]; then
  fuzz_build="${RGMT_FUZZ_BUILD_DIR:-build-fuzz}"
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$fuzz_build" -DCMAKE_BUILD_TYPE=Release -DRGMT_FUZZ=ON >/dev/null
  cmake --build "$fuzz_build" -j"${RGMT_JOBS:-2}" --target fuzz_targets
  (cd "$fuzz_build" && ctest --output-on-failure -L fuzz --timeout 300)
fi
