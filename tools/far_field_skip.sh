#!/bin/bash
# The far-field skip on the benchmarks (docs/performance.md, "The far-field skip"; docs/theory.md
# §9): each run with skip_far_field=1 and without, its phase profile and the share of the
# damage evaluations skipped, then the outputs compared dataset by dataset (they must be the
# same bits but for the command line). Whole-run wall times: each pair in turn, /usr/bin/time.
#
#   bash tools/far_field_skip.sh [build/lpm] [out_dir]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
lpm=${1:-$here/build/lpm}
out=${2:-/tmp/lpm_far_field}
mkdir -p "$out"
runs=(
  "kw  $here/cases/kalthoff_winkler.lua dp=0.25e-3"
  "js  $here/cases/john_shah.lua dp=1e-3 gamma=0.5"
  "ct3 $here/cases/compact_tension.lua dp=2e-3 model=3d t_end=100e-6"
)
for r in "${runs[@]}"; do
  read -r name args <<<"$r"
  for skip in 1 0; do
    echo "== $name skip_far_field=$skip"
    # shellcheck disable=SC2086
    /usr/bin/time -f "wall %e s" "$lpm" --quiet --profile run $args out="$out/${name}_$skip.h5" \
      skip_far_field=$skip 2>&1 | grep -E "^  (forces|damage) |skipped|^wall"
  done
  diffs=$(/usr/bin/python3 "$here/tools/same_outputs.py" "$out/${name}_1.h5" "$out/${name}_0.h5" |
    grep '^  ' | grep -v '^  /@parameters' || true)
  if [ -z "$diffs" ]; then echo "$name: the same bits with and without (the command line aside)"; else echo "$diffs"; fi
done
