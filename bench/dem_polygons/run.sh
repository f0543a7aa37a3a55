#!/usr/bin/env bash
# Polygon contacts beside discs (README.md): the dense periodic hexagon lattice, one thread
# (and the polygons again on `threads`), `repeats` runs, each printing every figure; the best
# run is the one to quote (a shared machine only ever slows a run down).
# Then the polygon collision per pair against Box2D 2.4 (bench_polygon_pairs, 4-, 6-, 8-gons).
# Usage: run.sh [nx] [ny] [steps] [repeats] [threads]   defaults 100 100 200 3 2 (10,000 grains)
# bench_dem_polygons is taken from $BUILD_DIR/bin (default: build/ at the top of the repository).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${BUILD_DIR:-$root/build}
exe="$build/bin/bench_dem_polygons"
[ -x "$exe" ] || { echo "no $exe: build the project first (make build)"; exit 1; }
nx=${1:-100} ny=${2:-100} steps=${3:-200} repeats=${4:-3} threads=${5:-2}
for k in $(seq "$repeats"); do
  echo "== run $k"
  "$exe" "$nx" "$ny" "$steps" "$threads"
done
# The collision per pair against Box2D on the same pairs (built when libbox2d-dev is there).
pairs="$build/bin/bench_polygon_pairs"
if [ -x "$pairs" ]; then
  for v in 4 6 8; do
    echo "== pairs of ${v}-gons"
    "$pairs" 20000 20 "$v"
  done
else
  echo "no $pairs (libbox2d-dev missing at configure time): the Box2D comparison is skipped"
fi
