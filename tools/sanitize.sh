#!/usr/bin/env bash
# Builds lpm with AddressSanitizer and UndefinedBehaviorSanitizer in ./build-sanitize and
# runs tests under them (docs/stability.md: the stress tests). Any report fails the run:
# UBSan is made fatal, ASan also checks for leaks (tools/sanitize.supp names the libraries
# whose own allocations are not lpm's to free). -O1 (RelWithDebInfo's own -O2 replaced, as
# it would otherwise come last and win) keeps it to roughly 3-5x the Release run time; -g1
# (line tables: the reports' stacks still name file and line) compiles in ~40% less time
# than -g.
# Usage:
#   bash tools/sanitize.sh [ctest -L regex]   everything built; default the unit and stress suites
#   bash tools/sanitize.sh --ci               CI's pass (tools/test.sh): lpm, test_engine and
#                                             test_scripting built, their "unit" tests run
set -euo pipefail
cd "$(dirname "$0")/.."
labels="${1:-^(unit|stress)$}"
targets=(all)
tests=()
if [[ "${1:-}" == --ci ]]; then
  # The unit label without "cases" (the four benchmark cases run through lpm: the same engine
  # code the engine and scripting tests cover, as minutes of time steps) and "downstream"
  # (builds an installed tree with find_package: packaging, no code of lpm's runs).
  labels="^unit$"
  targets=(lpm test_engine test_scripting)
  tests=(-R "^(engine|scripting)$")
fi
flags="-O1 -g1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined"
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build build-sanitize -j"$(nproc)" --target "${targets[@]}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:${ASAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=$PWD/tools/sanitize.supp:${LSAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
ctest --test-dir build-sanitize -L "$labels" "${tests[@]}" --output-on-failure -j1
