#!/usr/bin/env bash
# Installs every Debian package rgmt needs to build, test and run. Idempotent: quiet when all
# packages are already present. Needs root (or sudo) for apt-get.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libmujoco-dev libqhull-dev
  libfastrtps-dev libfastcdr-dev fastdds-tools
  libssl-dev openssl
  libprotobuf-dev protobuf-compiler
  libeigen3-dev libdnnl-dev
  libsqlite3-dev sqlite3
  libgtest-dev googletest
  chromium
  libonnx-dev python3-onnx
  slurm-wlm munge
  libosmesa6-dev ffmpeg
  libopenmpi-dev openmpi-bin
  clang-14 libclang-rt-14-dev clang-format-14
)
# Node.js and npm run the test tools from npm (onnxruntime-node; deploy/test.sh installs
# them); Debian's packages only where no node is installed already.
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
