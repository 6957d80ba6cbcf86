#!/usr/bin/env bash
# Installs the Debian 12 packages Penumbra needs, and only those that are missing.
# Idempotent: when everything is present it prints one line and touches nothing.
# `apt-get update` runs only if a package is missing and its candidate is unknown.
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config git python3
  libembree-dev libglm-dev libopenimageio-dev libtbb-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libassimp-dev libboost-dev zlib1g-dev
  fonts-dejavu-core
  python3-matplotlib   # study reports: plots, run with /usr/bin/python3
  chromium             # the report's test in a real (headless) browser
  slurm-wlm munge      # the Slurm executor's end-to-end test (a one-node cluster in /tmp)
  # The asan and fuzz presets: clang 14 with its sanitizer and libFuzzer runtimes.
  clang-14 libclang-rt-14-dev
)
# --with-peer adds Mesa's llvmpipe and EGL, for bench/bench_llvmpipe (optional).
for arg in "$@"; do
  case "$arg" in
    --with-peer) PKGS+=(libegl-dev libgl-dev libgl1-mesa-dri libegl-mesa0) ;;
    *) echo "install-deps: unknown option $arg (known: --with-peer)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

# Only refresh the package lists when apt does not know a candidate for a missing package.
need_update=0
for p in "${missing[@]}"; do
  cand=$(apt-cache policy "$p" 2>/dev/null | awk '/Candidate:/ {print $2}')
  if [ -z "$cand" ] || [ "$cand" = "(none)" ]; then need_update=1; break; fi
done
if [ $need_update -eq 1 ]; then
  $SUDO apt-get update -q
fi
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
