#!/usr/bin/env bash
# Compiles the given sources for errors only (no object, no link), one at a
# time under a lock so that parallel callers do not load the machine:
#   scripts/check-syntax.sh src/estimators/norm_fit/fit.cc ...
set -euo pipefail
cd "$(dirname "$0")/.."
status=0
for f in "$@"; do
  flock "${TMPDIR:-/tmp}/magcal-build.lock" g++ -std=c++17 -fsyntax-only -Wall -Wextra \
    -Iinclude -Isrc -Itests -I/usr/include/eigen3 "$f" || status=1
done
exit $status
