#!/usr/bin/env bash
# Installs the dependencies (Debian 12 packages) and builds magcal in Release
# into build/ (the program: build/bin/magcal).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
