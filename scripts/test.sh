#!/usr/bin/env bash
# Builds magcal (installing what is missing) and runs the whole test suite
# with ctest: unit tests, CLI tests, examples and the find_package consumer.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
