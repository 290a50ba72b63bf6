#!/usr/bin/env bash
# Installs the Debian 12 packages lpm needs that are missing (run as root).
#   tools/install-deps.sh          build, tests, report scripts
#   tools/install-deps.sh --bench  also LAMMPS and MPI, for the peer comparison of the
#                                  benchmarks (cmake --build build --target bench)
#   tools/install-deps.sh --mpi    also PETSc, Open MPI and parallel HDF5, for distributed
#                                  runs (-DLPM_WITH_MPI=ON; tools/build_mpi.sh)
set -euo pipefail
packages=(
  g++ cmake make pkg-config
  libeigen3-dev        # Eigen 3.4: sparse operators
  libsuitesparse-dev   # CHOLMOD: static solves
  liblua5.4-dev        # Lua 5.4: case scripts and console
  libhdf5-dev          # HDF5: output files
  doctest-dev          # tests
  libpng-dev           # the tests decode PNG snapshots
  libcairo2-dev        # Cairo: PNG snapshots (axes, scale bar, colour bar)
  libfftw3-dev         # FFTW: correlated random fields of material parameters
  libreadline-dev      # console history and line editing
  python3-numpy python3-h5py python3-matplotlib   # plotting and report scripts (/usr/bin/python3)
)
if [[ "${1:-}" == "--bench" ]]; then
  packages+=(lammps openmpi-bin)
fi
if [[ "${1:-}" == "--mpi" ]]; then
  packages+=(petsc-dev openmpi-bin libhdf5-openmpi-dev)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
