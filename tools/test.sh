#!/usr/bin/env bash
# Install what is missing, build, and run the test suite CI runs: the "unit" tests and the
# reduced "stress" set. Long verification/validation runs: ctest --test-dir build -L verification
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
ctest --test-dir build -L "^(unit|stress)$" --output-on-failure -j1
