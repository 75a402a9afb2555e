#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang 14 and
# -fsanitize=fuzzer,address,undefined in build-fuzz/, then runs each for a
# bounded time from the seed corpus tests/fuzz_corpus/. Exits non-zero if a
# target crashes (the input is kept in build-fuzz/artifacts/; turn it into a
# regression test in tests/test_hostile_input.cc).
#
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 60, or $FUZZ_SECONDS)
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-${FUZZ_SECONDS:-60}}"
build=build-fuzz
jobs="$(nproc)"
cc="${FUZZ_CC:-clang-14}"
cxx="${FUZZ_CXX:-clang++-14}"
targets=(fuzz_csv_reader fuzz_calibrate)

sanitize="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS="$sanitize -fsanitize=fuzzer-no-link" \
  -DCMAKE_EXE_LINKER_FLAGS="$sanitize" \
  -DMAGCAL_FUZZ=ON -DMAGCAL_BUILD_TESTS=OFF -DMAGCAL_BUILD_EXAMPLES=OFF \
  -DMAGCAL_BUILD_BENCH=OFF
cmake --build "$build" -j"$jobs" --target "${targets[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
failed=()
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  artifacts="$build/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  echo "fuzz.sh: running $t for ${seconds} s"
  # The first folder receives new inputs; the seeds are only read.
  if ! "$build/bin/$t" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1 \
      -artifact_prefix="$artifacts/" "$corpus" tests/fuzz_corpus; then
    failed+=("$t")
    echo "fuzz.sh: $t FAILED; inputs in $artifacts/" >&2
  fi
done
passed=$((${#targets[@]} - ${#failed[@]}))
echo "fuzz: ${passed} passed, ${#failed[@]} failed"
if ((${#failed[@]} > 0)); then
  echo "fuzz.sh: crashes in ${failed[*]}" >&2
  exit 1
fi
