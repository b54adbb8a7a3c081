#!/usr/bin/env bash
# Installs the Debian packages superl needs. Idempotent: when everything is present it only
# checks (a fraction of a second); `apt-get update` runs only when something is missing.
set -euo pipefail

packages=(
  build-essential pkg-config
  libmujoco-dev            # physics (MuJoCo 2.2)
  libeigen3-dev            # MLP kernels
  liblcm-dev liblcm-bin    # metrics streaming, lcm-gen, lcm-logger
  liblcm-java libjchart2d-java  # lcm-spy and its charts
  default-jdk-headless     # javac/jar to build the LCM type jar
  libosmesa6-dev           # headless rendering
  ffmpeg                   # MP4 encoding, ffprobe
  catch2                   # tests
  libcli11-dev             # flags
  libtomlplusplus-dev      # configs
  libglpk-dev              # the LP solver of the verifier's branch-and-bound leaves (GPL-3+)
  libopenmpi-dev openmpi-bin  # mpirun -np K ./superl train (optional at build time)
  python3-matplotlib python3-numpy python3-scipy  # scripts/: plots and statistics only
  clang libclang-rt-14-dev libomp-14-dev  # fuzzing (libFuzzer, OpenMP for clang)
  xvfb x11-apps imagemagick  # screenshots of lcm-spy
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
