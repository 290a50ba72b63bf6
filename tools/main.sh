#!/usr/bin/env bash
# The main job: install what is missing, build, and run the Kalthoff-Winkler case at
# Dp = 0.25 mm (about a minute on 2 cores; HDF5 output, XDMF sidecar and damage pictures in
# ./out). It ends with lpm's values beside the paper's reference bands and the line
# 'kalthoff_winkler: N of M reference quantities in band'.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
bash tools/build.sh
mkdir -p out
./build/lpm run cases/kalthoff_winkler.lua dp=0.25e-3 out=out/kalthoff_winkler.h5 "$@"
