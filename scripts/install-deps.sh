#!/usr/bin/env bash
# Installs magcal's build and test dependencies from Debian 12 packages.
# Idempotent: when every package is already installed it only checks and returns.
set -euo pipefail

packages=(
  build-essential cmake
  clang-14 libclang-rt-14-dev time
  libeigen3-dev libceres-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libgeographiclib-dev
  gnuplot-nox zlib1g-dev
  pybind11-dev python3-dev python3-numpy python3-pytest
)

# The report's rendering test opens the page in headless Chromium; it skips
# where Chromium is absent. MAGCAL_WITH_CHROMIUM=1 installs it (CI does).
if [ "${MAGCAL_WITH_CHROMIUM:-0}" = 1 ]; then
  packages+=(chromium)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
