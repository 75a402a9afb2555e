#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang 14 and
# -fsanitize=fuzzer,address,undefined in build-fuzz/, then runs each from the
# seed corpus tests/fuzz_corpus/. Exits non-zero if a target crashes or
# times out (the input is kept in build-fuzz/artifacts/TARGET/). Line tables
# only (-g1): the reports' file and line, at a quarter of full -g's size.
#
# Two modes:
#   scripts/fuzz.sh [SECONDS_PER_TARGET]
#       Exploratory (developers, before they stop): libFuzzer's random seed,
#       time-bounded (default 60 s, or $FUZZ_SECONDS); the inputs it finds
#       accumulate in build-fuzz/corpus/TARGET/. Every crash or timeout it
#       finds goes into tests/fuzz_corpus/ and becomes a regression test in
#       tests/test_hostile_input.cc (the FuzzCorpus tests read that folder).
#   scripts/fuzz.sh --ci [RUNS_PER_TARGET]
#       Reproducible (.ci/run): a fixed seed ($FUZZ_SEED, default 1), the
#       committed corpus plus a bounded number of new inputs (default 20000,
#       or $FUZZ_RUNS), from a fresh output folder, so that the same commit
#       gives the same result.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=explore
if [ "${1:-}" = --ci ]; then
  mode=ci
  shift
fi
seconds="${1:-${FUZZ_SECONDS:-60}}"
runs="${1:-${FUZZ_RUNS:-20000}}"
seed="${FUZZ_SEED:-1}"
build=build-fuzz
jobs="$(nproc)"
cc="${FUZZ_CC:-clang-14}"
cxx="${FUZZ_CXX:-clang++-14}"
targets=(fuzz_csv_reader fuzz_calibrate fuzz_ulog_reader fuzz_dataflash_reader)

sanitize="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" "${launcher[@]}" \
  -DCMAKE_CXX_FLAGS="$sanitize -fsanitize=fuzzer-no-link" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
  -DCMAKE_EXE_LINKER_FLAGS="$sanitize" \
  -DMAGCAL_FUZZ=ON -DMAGCAL_BUILD_TESTS=OFF -DMAGCAL_BUILD_EXAMPLES=OFF \
  -DMAGCAL_BUILD_BENCH=OFF -DMAGCAL_BUILD_PYTHON=OFF
cmake --build "$build" -j"$jobs" --target "${targets[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
common=(-timeout=10 -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1)
failed=()
for t in "${targets[@]}"; do
  artifacts="$build/artifacts/$t"
  mkdir -p "$artifacts"
  if [ "$mode" = ci ]; then
    corpus="$build/ci-corpus/$t"
    rm -rf "$corpus"
    limits=(-seed="$seed" -runs="$runs")
    echo "fuzz.sh: running $t, seed $seed, $runs runs"
  else
    corpus="$build/corpus/$t"
    limits=(-max_total_time="$seconds")
    echo "fuzz.sh: running $t for ${seconds} s"
  fi
  mkdir -p "$corpus"
  # The first folder receives new inputs; the seeds are only read.
  if ! "$build/bin/$t" "${limits[@]}" "${common[@]}" \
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
