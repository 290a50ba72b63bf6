#!/usr/bin/env bash
# The main job: install what is missing, build, and run the Kalthoff-Winkler case at a
# coarse spacing (HDF5 output, XDMF sidecar and a damage picture in ./out).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
mkdir -p out
./build/lpm run cases/kalthoff_winkler.lua out=out/kalthoff_winkler.h5 "$@"   # Dp = 0.5 mm
