#!/usr/bin/env bash
# Builds lpm with AddressSanitizer and UndefinedBehaviorSanitizer in ./build-sanitize and
# runs the unit and stress suites under them (docs/stability.md: the stress tests). Any
# report fails the run: UBSan is made fatal, ASan also checks for leaks. -O1 keeps it to
# roughly 3-5x the Release run time. Usage: bash tools/sanitize.sh [ctest -L regex]
set -euo pipefail
cd "$(dirname "$0")/.."
labels="${1:-^(unit|stress)$}"
flags="-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined"
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build build-sanitize -j"$(nproc)"
# OpenMP's runtime keeps thread pools alive at exit; those are not leaks of lpm's.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:${ASAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=$PWD/tools/sanitize.supp:${LSAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
ctest --test-dir build-sanitize -L "$labels" --output-on-failure -j1
