#!/usr/bin/env bash
# Configures and builds the distributed variant (-DLPM_WITH_MPI=ON: PETSc, MPI) in
# ./build-mpi. The default serial build in ./build is not touched. With no arguments it
# builds what the "mpi" tests need (the engine test, lpm and its mpirun test); pass targets (e.g. all) to build more.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-mpi -DCMAKE_BUILD_TYPE=Release -DLPM_WITH_MPI=ON >/dev/null
if (($#)); then
  for t in "$@"; do cmake --build build-mpi -j"$(nproc)" --target "$t"; done
else
  cmake --build build-mpi -j"$(nproc)" --target test_distributed test_mpirun
fi
