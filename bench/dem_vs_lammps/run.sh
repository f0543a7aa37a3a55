#!/usr/bin/env bash
# The 2-D disc benchmark: LAMMPS (gran/hooke/history, Debian's lammps) and dem_solver on the same
# scene (README.md), one thread each, back to back, and the ratio of particle-steps per second.
#
# Usage: run.sh [nx] [ny] [steps] [repeats]     defaults 100 100 2000 3 (9,900 discs)
#        run.sh poly [n] [spread] [steps] [repeats]  the polydisperse bed with side walls
#                                                (poly_scene.py; defaults 20000 0.2 2000 3)
#        DEM_ONLY=1 run.sh ...                   dem_solver only (for the cost-vs-N sweep)
#        THREADS=2 run.sh ...                    also time dem_solver on 2 threads
#        run.sh scaling [repeats]                dem_solver only: ns per particle-step at
#                                                ~1e4, 1e5, 1e6 discs on 1 and 2 threads and
#                                                the 2-thread speed-up (best of `repeats`, 3):
#                                                the 9,900-disc scene widened along its
#                                                periodic x (100, 1,000, 10,000 columns, the
#                                                same height), timed over the same steps, so
#                                                every size does the same work per disc
#        run.sh scaling-square [repeats]         the same for square scenes (100, 316, 1000
#                                                columns and as many rows): deeper packings,
#                                                more contacts per disc at the larger sizes
# dem_solver is taken from $BUILD_DIR/bin (default: build/ at the top of the repository).
set -euo pipefail
mode=compare
scene=hex
if [ "${1:-}" = scaling ] || [ "${1:-}" = scaling-square ]; then
  mode=$1
  shift
  DEM_ONLY=1
fi
if [ "${1:-}" = poly ]; then
  scene=poly
  shift
  n_poly=${1:-20000} spread=${2:-0.2} steps=${3:-2000} repeats=${4:-3}
  nx=0 ny=0
else
  nx=${1:-100} ny=${2:-100} steps=${3:-2000} repeats=${4:-3}
fi
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${BUILD_DIR:-$root/build}
dem="$build/bin/dem_solver"
[ -x "$dem" ] || { echo "no $dem: build the project first (make build)"; exit 1; }
if [ -z "${DEM_ONLY:-}" ]; then
  command -v lmp >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends lammps >/dev/null; }
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The case for a size: the same scene as in.gran2d_hex with -var nx/ny.
a=1.0e-3
make_case() { # nx ny
  awk -v nx="$1" -v ny="$2" -v a="$a" '
    /^xmax = / { printf "xmax = %.17g\n", nx * a; next }
    /^ymax = / { printf "ymax = %.17g\n", ny * a * 0.866 * 1.5; next }
    /^nx = /   { printf "nx = %d\n", nx; next }
    /^ny_max = / { printf "ny_max = %.17g\n", ny * a * 0.866; next }
    { print }' "$here/case.toml" > "$work/case.toml"
}
if [ "$scene" = poly ]; then
  # The polydisperse bed with side walls: one packing, both codes start from its discs.
  width=$(/usr/bin/python3 "$here/poly_scene.py" --n "$n_poly" --spread "$spread" --dem "$dem" \
    --out "$work" --steps $((500 + steps)))
  lammps_args=(-in "$here/in.gran2d_poly" -var data "$work/poly.data" -var W "$width")
else
  make_case "$nx" "$ny"
  lammps_args=(-in "$here/in.gran2d_hex" -var nx "$nx" -var ny "$ny")
fi

run_lammps() {
  OMP_NUM_THREADS=1 /usr/bin/time -f "cpu %U rss %M" -o "$work/lammps.cpu" lmp "${lammps_args[@]}" \
    -var steps "$steps" -log none -echo none > "$work/lammps.log" 2>&1
  # the second 'Loop time' line is the timed run (the first is the 500-step settle), and so
  # are the second 'Neigh' timing row and 'Neighbor list builds' line
  # (and the last thermo row before it: step, atoms, contacts per atom, kinetic energy)
  awk '/^Loop time/ {n++; if (n == 2) {t = $4; s = $9; a = $12; z = last}}
       /^ *[0-9]+ +[0-9]+ +[0-9.eE+-]+ +[0-9.eE+-]+ *$/ {last = $3}
       /^Neigh / {m++; if (m == 2) {nt = $5}}
       /^Neighbor list builds/ {b++; if (b == 2) {nb = $NF}} END {
    if (!t) {print "lammps run failed" > "/dev/stderr"; exit 1}
    printf "%d %d %.6f %.6f %.6f %d %s\n", a, s, t, a * s / t / 1e6, nt, nb, z }' "$work/lammps.log"
}
run_dem() { # threads
  # Passive waiting: on a machine shared with other jobs, spinning OpenMP threads that wait at
  # a barrier for a descheduled partner make a 2-thread run 10x slower than 1 thread.
  OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_NUM_THREADS=$1 \
    /usr/bin/time -f "cpu %U rss %M" -o "$work/dem.cpu" "$dem" --standalone "$work/case.toml" --out "$work/out" --threads "$1" \
    --warmup-steps 500 --steps $((500 + steps)) 2> "$work/dem.err" > "$work/dem.log" ||
    { cat "$work/dem.err"; exit 1; }
  # particles, steps, seconds, M particle-steps/s, coordination number at the end,
  # neighbour-list seconds and builds of the timed steps
  awk '/particle-steps/ {z = $NF; nb = $0; sub(/ list builds.*/, "", nb); sub(/.* /, "", nb)
    ns = $0; sub(/.*\(neighbours /, "", ns); sub(/ s,.*/, "", ns)
    printf "%d %d %.6f %.6f %s %s %s\n", $2, $4, $6, $8, z, ns, nb}' "$work/dem.log"
}

echo "machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores; $(date -u +%FT%TZ); load $(cut -d' ' -f1-3 /proc/loadavg)"

if [ "$mode" != compare ]; then
  # Cost per particle-step against N, dem_solver only. On a machine shared with other jobs
  # every figure is the best of the repeats (the least disturbed run), with the spread beside.
  # Z is the coordination number (2 x touching pairs / discs) at the end of the timed steps:
  # a pair that touches costs the whole contact law, one that does not a distance test, so
  # sizes compare like for like only where Z matches.
  repeats=${1:-3}
  if [ "$mode" = scaling ]; then
    # The 9,900-disc scene (100 columns, 0.0866 m high) repeated along its periodic x: each
    # column moves as in the small scene, and all sizes are timed over the same steps 500-1000.
    sizes=("100 100 500" "1000 100 500" "10000 100 500")
  else
    # Square scenes (the earlier series): 10x the height at 1e6, whose timed steps fall early in
    # the packing's relaxation from the initial overlaps, so more of its pairs still touch.
    sizes=("100 100 2000" "316 316 400" "1000 1000 100")
  fi
  printf "%9s %7s  %-22s %-22s %-8s %s\n" discs steps "ns/p-step 1 thread" "ns/p-step 2 threads" "speed-up" "Z"
  # Repeats outermost: the machine's speed drifts over minutes, so every size samples the same
  # stretch of it instead of the small sizes all running in one lucky (or unlucky) minute.
  declare -A c1 c2 zs ns
  for r in $(seq 1 "$repeats"); do
    for k in "${!sizes[@]}"; do
      read -r sx sy st <<< "${sizes[$k]}"
      make_case "$sx" "$sy"
      steps=$st
      read -r n _ _ d z _ _ < <(run_dem 1)
      c1[$k]+="$(echo "1000 / $d" | bc -l) "
      read -r n _ _ d z2 _ _ < <(run_dem 2)
      c2[$k]+="$(echo "1000 / $d" | bc -l) "
      # 1 and 2 threads give bitwise the same trajectory, so the same Z
      [ "$z" = "$z2" ] || { echo "Z differs between 1 and 2 threads: $z vs $z2"; exit 1; }
      zs[$k]=$z ns[$k]=$n
    done
  done
  for k in "${!sizes[@]}"; do
    read -r _ _ st <<< "${sizes[$k]}"
    best1=$(printf "%s\n" ${c1[$k]} | sort -g | head -1) worst1=$(printf "%s\n" ${c1[$k]} | sort -g | tail -1)
    best2=$(printf "%s\n" ${c2[$k]} | sort -g | head -1) worst2=$(printf "%s\n" ${c2[$k]} | sort -g | tail -1)
    printf "%9d %7d  %-22s %-22s %-8.2f %s\n" "${ns[$k]}" "$st" "$(printf "%.1f (%.1f-%.1f)" "$best1" "$best1" "$worst1")" \
      "$(printf "%.1f (%.1f-%.1f)" "$best2" "$best2" "$worst2")" "$(echo "$best1 / $best2" | bc -l)" "${zs[$k]}"
    if [ -z "${first1:-}" ]; then first1=$best1 first2=$best2; fi
    last1=$best1 last2=$best2
  done
  printf "cost per particle-step, largest / smallest size: %.2f (1 thread), %.2f (2 threads)\n" \
    "$(echo "$last1 / $first1" | bc -l)" "$(echo "$last2 / $first2" | bc -l)"
  exit 0
fi

if [ "$scene" = poly ]; then
  echo "scene: polydisperse bed, $n_poly discs, radii 0.5 mm (1 +- $spread), walls at both sides and the floor (width $width m), $steps timed steps after 500, dt 1e-6 s, skin 1e-4 m"
else
  echo "scene: nx=$nx ny=$ny, $steps timed steps after 500 settle steps, dt 1e-6 s, skin 1e-4 m"
fi
ratios=()
for r in $(seq 1 "$repeats"); do
  if [ -z "${DEM_ONLY:-}" ]; then
    read -r n s t l lns lnb lz < <(run_lammps)
    printf "lammps:     %d particles, %d steps, %.3f s, %.2f M particle-steps/s; contacts per disc at the end %s\n" "$n" "$s" "$t" "$l" "$lz"
    lcpu=$(awk '/^cpu/ {print $2}' "$work/lammps.cpu")
  fi
  read -r n s t d z dns dnb < <(run_dem 1)
  dcpu=$(awk '/^cpu/ {print $2}' "$work/dem.cpu")
  printf "dem_solver: %d particles, %d steps, %.3f s, %.2f M particle-steps/s (1 thread)\n" "$n" "$s" "$t" "$d"
  printf "  cost: %.1f ns per particle-step; coordination number at the end %s\n" "$(echo "1000 / $d" | bc -l)" "$z"
  # Peak resident memory of each whole process (wait4's ru_maxrss via /usr/bin/time), and
  # where dem_solver's is (its memory line).
  drss=$(awk '/^cpu/ {print $4}' "$work/dem.cpu")
  if [ -z "${DEM_ONLY:-}" ]; then
    lrss=$(awk '/^cpu/ {print $4}' "$work/lammps.cpu")
    awk -v l="$lrss" -v d="$drss" -v n="$n" 'BEGIN {
      printf "  peak resident memory: lammps %.1f MiB (%.0f B per disc), dem_solver %.1f MiB (%.0f B per disc)\n", l / 1024, 1024 * l / n, d / 1024, 1024 * d / n }'
  else
    awk -v d="$drss" -v n="$n" 'BEGIN { printf "  peak resident memory: dem_solver %.1f MiB (%.0f B per disc)\n", d / 1024, 1024 * d / n }'
  fi
  sed -n 's/^dem_solver: memory: /  dem_solver memory: /p' "$work/dem.log"
  if [ -z "${DEM_ONLY:-}" ] && [ "${lnb:-0}" -gt 0 ] && [ "${dnb:-0}" -gt 0 ]; then
    # The list build alone: seconds per build per disc (LAMMPS' Neigh row of the timed run).
    awk -v ls="$lns" -v lb="$lnb" -v ds="$dns" -v db="$dnb" -v n="$n" 'BEGIN {
      l = 1e9 * ls / lb / n; d = 1e9 * ds / db / n
      printf "  neighbour list: lammps %d builds, %.0f ns per disc per build; dem_solver %d builds, %.0f ns (ratio dem_solver/lammps cost %.2f)\n", lb, l, db, d, d / l }'
  fi
  if [ -n "${THREADS:-}" ]; then
    read -r n s t d2 _ dns2 dnb2 < <(run_dem "$THREADS")
    printf "dem_solver: %d particles, %d steps, %.3f s, %.2f M particle-steps/s (%s threads, speed-up %.2f)\n" \
      "$n" "$s" "$t" "$d2" "$THREADS" "$(echo "$d2 / $d" | bc -l)"
    if [ "${dnb2:-0}" -gt 0 ]; then
      awk -v t="$THREADS" -v s1="$dns" -v b1="$dnb" -v s2="$dns2" -v b2="$dnb2" -v n="$n" 'BEGIN {
        printf "  neighbour list on %s threads: %.0f ns per disc per build (speed-up %.2f)\n", t, 1e9 * s2 / b2 / n, (s1 / b1) / (s2 / b2) }'
    fi
  fi
  if [ -z "${DEM_ONLY:-}" ]; then
    ratios+=("$(echo "$d / $l" | bc -l)")
    # Wall-clock figures above; on a shared machine each process gets a varying share of a
    # core, so also compare the CPU time of the whole runs (set-up + 500 + timed steps each).
    printf "  run %d ratio %.2f (cpu time of the whole runs: lammps %.2f s, dem_solver %.2f s, ratio %.2f)\n" \
      "$r" "${ratios[-1]}" "$lcpu" "$dcpu" "$(echo "$lcpu / $dcpu" | bc -l)"
  fi
done
if [ -z "${DEM_ONLY:-}" ]; then
  # The median of the back-to-back pairs: other jobs on the machine slow either side at random.
  median=$(printf "%s\n" "${ratios[@]}" | sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}')
  printf "ratio dem_solver/lammps particle-steps/s: %.2f\n" "$median"
fi
