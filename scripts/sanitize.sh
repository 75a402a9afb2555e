#!/usr/bin/env bash
# Builds the whole test suite with AddressSanitizer and
# UndefinedBehaviorSanitizer (-fno-sanitize-recover=all: the first report
# fails the test) in build-asan/ and runs ctest there. Debug build at -O1:
# Eigen's index assertions stay on. Ceres and the other system libraries are
# not instrumented. Debug information: line tables only (-g1), which is what
# the sanitizers' reports print (file and line of every frame); full -g made
# each test object 3.5 times as large and its compile 25 % slower (measured on
# tests/test_fit.cc: 75 MB and 86 s against 21 MB and 68 s).
#
# Usage: scripts/sanitize.sh   (compiler: $SANITIZE_CXX, default g++)
set -euo pipefail
cd "$(dirname "$0")/.."

build=build-asan
jobs="$(nproc)"
cc="${SANITIZE_CC:-gcc}"
cxx="${SANITIZE_CXX:-g++}"
sanitize="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
# Under ASan Eigen stops trusting malloc's 16-byte alignment and switches to
# its own aligned allocator, while the prebuilt libceres keeps the default:
# Eigen objects that cross into Ceres (GradientChecker, Covariance) are then
# freed by the other allocator. glibc's and ASan's malloc are 16-byte aligned
# on x86-64, so restoring the default is exact, not a workaround.
eigen="-DEIGEN_MALLOC_ALREADY_ALIGNED=1"

# No Python module: instrumented, it cannot be loaded into the uninstrumented
# interpreter (the ASan runtime must come first); its C++ is the library's,
# which the suite here covers, and its tests run in the normal build.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS="$sanitize $eigen" -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
  -DCMAKE_EXE_LINKER_FLAGS="$sanitize" -DCMAKE_SHARED_LINKER_FLAGS="$sanitize" \
  -DMAGCAL_BUILD_BENCH=OFF -DMAGCAL_BUILD_PYTHON=OFF
cmake --build "$build" -j"$jobs"

# abort_on_error: a sanitizer report kills the process with a signal, so a
# program that the tests run (magcal, whose bad-input exit status is 1) cannot
# pass a test by failing.
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-abort_on_error=1:halt_on_error=1:print_stacktrace=1}"
# The find_package consumer tests (and the shared subproject build they use) link the instrumented static library into
# an uninstrumented program, which cannot link; it runs in the normal build.
# The Monte Carlo accuracy tests (hundreds of fits of the same code to check
# a statistic) also run in the normal build only: every code path they take
# is taken by the other tests here, and they are most of the time under the
# sanitizers.
skip='^(consumer_find_package|consumer_find_package_shared|subproject_shared)$'
skip+='|^FitBias\.BootstrapRemovesTheBiasAtSixPercentNoise$'
skip+='|^FitStepWeighting\.PooledNoiseBrings'
skip+='|^PaperNoise/(KnownAngle|Norm)FitAccuracy\.'
skip+='|^TurntableFit\.OffsetRmseReachesTheKnownAngleBound$'
skip+='|^CramerRaoBound\.AgreesWithAMonteCarloOfAnEfficientEstimator$'
skip+='|^FitPartialCoverage\.AutoAtTheBoundOn'
skip+='|^CellFit\.StandardErrorsMatchMonteCarloScatter$'
skip+='|^Fit\.StandardErrorsMatchTheMonteCarloScatter$'
ctest --test-dir "$build" --output-on-failure -j"$jobs" -E "$skip"
