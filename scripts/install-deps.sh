#!/usr/bin/env bash
# Installs the Debian packages ppcm builds with, where they are missing.
set -euo pipefail
packages=(cmake g++ make pkg-config libeigen3-dev libceres-dev coinor-libipopt-dev libnlopt-cxx-dev
          nlohmann-json3-dev libcli11-dev libbenchmark-dev libgtest-dev python3 python3-matplotlib
          pybind11-dev python3-dev python3-numpy python3-pytest python3-jsonschema)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "installing: ${missing[*]}"
$sudo apt-get update -q
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
