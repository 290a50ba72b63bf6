#!/usr/bin/env bash
# Install what is missing, build, and run the test suite CI runs: the "unit" tests and the
# reduced "stress" set, the engine and scripting unit tests under the sanitizers
# (build-sanitize/), then the "mpi" tests of the distributed build (build-mpi/). Long
# verification/validation runs: ctest --test-dir build -L verification
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
ctest --test-dir build -L "^(unit|stress)$" --output-on-failure -j1
# The engine and scripting "unit" tests again under AddressSanitizer and UBSan (build-sanitize/,
# tools/sanitize.sh --ci), so that a memory error, an undefined operation or a leak fails CI.
# It adds about 6 minutes on 2 cores (the -O1 build of those targets ~5, the tests ~1.5).
# Left out to keep CI near 20 minutes: the "cases" test (reduced benchmark runs: the same
# engine code, as minutes of time steps under the sanitizers), "downstream" (packaging:
# builds an installed tree) and the stress suite; bash tools/sanitize.sh runs all of them.
# LPM_SKIP_SANITIZE=1 leaves the pass out.
if [[ "${LPM_SKIP_SANITIZE:-0}" != 1 ]]; then
  bash tools/sanitize.sh --ci
fi
# The distributed variant (PETSc, MPI): its own build directory and the "mpi" tests, 1, 2
# and 4 processes, so that it cannot rot. LPM_SKIP_MPI=1 leaves it out.
if [[ "${LPM_SKIP_MPI:-0}" != 1 ]]; then
  bash tools/install-deps.sh --mpi
  bash tools/build_mpi.sh
  # mpirun refuses root unless told (CI and fresh machines run as root).
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    ctest --test-dir build-mpi -L "^mpi$" --output-on-failure -j1
fi
