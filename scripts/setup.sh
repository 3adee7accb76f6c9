#!/usr/bin/env bash
# Installs every Debian 12 package subsoil-dem needs. Idempotent: packages already present are skipped.
set -euo pipefail
packages=(
  build-essential cmake g++ pkg-config
  libopenmpi-dev openmpi-bin
  libhdf5-openmpi-dev
  libmetis-dev
  libeigen3-dev
  catch2
  libfmt-dev
  libtomlplusplus-dev
  libcli11-dev
  python3 python3-h5py python3-numpy python3-matplotlib
)
# --bench also installs the peers the benchmarks compare against.
if [ "${1:-}" = "--bench" ]; then packages+=(liggghts); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
