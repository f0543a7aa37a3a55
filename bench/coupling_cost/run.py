#!/usr/bin/python3
"""Cost of coupling (issue 7): where the wall time of a coupled run goes, for 1e4 particles.

    bench/coupling_cost/run.py [--steps 3000] [--every 1,10,100] [--map exact,bounding_circle,centroid]
                               [--threads 1,2] [--scene unbonded,bonded] [--repeat 1]
                               [--scheme staggered,pipelined]
                               [--ab OTHER_BIN_DIR] [--map-bench] [--out DIR]

1. The packing (packing.toml: 1e4 discs compressed around a well) is made once with
   `dem_solver --standalone packing.toml --steps 0` and cached in OUT/packing.h5 (delete it to
   make a new one).
2. For each n in --every: case.toml.in is filled (the cached packing, the 2 x 128 annulus walls
   it was compressed in, exchange_every = n, windows = steps / n) and run by cosim with
   dem_solver + flow_solver. The same DEM steps each time; dem.h5 output every 100 steps.
3. cosim's /summary/seconds in coupling.h5 gives wall, DEM, fluid, mapping and transport
   (the remainder) over the windows, and /timing the median per window; one row per
   (map method, n), each the best of --repeat runs (least map + transport) with the spread
   (min-max of map + transport %) and the CPU seconds of cosim and its children (getrusage).
   The table is printed and written to OUT/results.csv.
4. --scheme pipelined (coupling.scheme, docs/COUPLING.md "Coupling schemes"): the map, the
   transport and the fluid run beside the DEM's steps; what they cost the run is then the DEM's
   hand-over and its wait for a force (/timing/handoff, /timing/wait), and that is the
   "map+tr." column; the map, fluid and transport columns are their own seconds beside the DEM.
   "not DEM %" (wall less the DEM's steps and output) bounds what coupling costs in either
   scheme: it holds the fluid, the first window's wait and the run's ends too.

BUILD_DIR (default build) names the build with bin/cosim.
"""

import argparse
import csv
import itertools
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parents[1]
BUILD = Path(os.environ.get("BUILD_DIR", "build"))
if not BUILD.is_absolute():
    BUILD = SOURCE / BUILD
BIN = BUILD / "bin"
R_IN, R_OUT, SEGMENTS = 0.01, 0.061, 128  # m, as packing.toml (dem::annulus_walls)


def walls_toml():
    lines = []
    for k in range(SEGMENTS):
        a0, a1 = 2 * math.pi * k / SEGMENTS, 2 * math.pi * (k + 1) / SEGMENTS
        for r in (R_OUT, R_IN):
            lines += ["[[dem.walls]]", 'kind = "segment"',
                      f"p0 = [{r * math.cos(a0)!r}, {r * math.sin(a0)!r}]",
                      f"p1 = [{r * math.cos(a1)!r}, {r * math.sin(a1)!r}]", ""]
    return "\n".join(lines)


def packing(out):
    file = out / "packing.h5"
    if file.exists():
        return file
    print(f"making the packing once (about a minute): {file}", flush=True)
    r = subprocess.run([str(BIN / "dem_solver"), "--standalone", str(HERE / "packing.toml"),
                        "--out", str(out), "--steps", "0"], capture_output=True, text=True)
    if r.returncode != 0 or not file.exists():
        sys.exit("dem_solver could not make the packing:\n" + r.stderr[-2000:])
    return file


# --scene bonded: bonds between the touching grains of the same packing (the weak sandstone of
# cases/dem_bonded_perforation: its bond springs and strengths), everything else equal.
BONDS = """[dem.bonds]
kn = 1.0e8                # N/m
kt = 1.0e8                # N/m
kr = 25.0                 # N m/rad = kn r^2
tensile_strength = 1000.0 # N
shear_strength = 1000.0   # N
gap_tolerance = 1.0e-5    # m: as cases/dem_bonded_perforation (2 % of a radius)
"""

# The split of transport in /timing (coupler/PROTOCOL.md Appendix A).
SPLIT = ("dem_io", "cosim_before", "fluid_outside", "hop_to_dem", "hop_from_dem", "rest",
         "cosim_after")


def run_one(out, pack, method, every, steps, threads, scene="unbonded", bin_dir=None,
            scheme="staggered"):
    import h5py
    import numpy as np
    text = (HERE / "case.toml.in").read_text()
    windows = max(1, steps // every)
    for key, value in {"EVERY": every, "WINDOWS": windows, "THREADS": threads,
                       "PACKING": pack, "OUTPUT_EVERY": 100 if every <= 100 else every,
                       "MAP": method, "SCHEME": scheme, "SOLID_ACTION": "fail" if method == "exact" else "warn",
                       "WALLS": walls_toml(),
                       "BONDS": BONDS if scene == "bonded" else ""}.items():
        text = text.replace(f"@{key}@", str(value))
    run_dir = out / f"{scene}_{method}_n{every}_t{threads}_{scheme}"
    run_dir.mkdir(parents=True, exist_ok=True)
    case = run_dir / "case.toml"
    case.write_text(text)
    t0 = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    bin_dir = Path(bin_dir) if bin_dir else BIN
    env = dict(os.environ, PATH=f"{bin_dir}:{os.environ.get('PATH', '')}")
    r = subprocess.run([str(bin_dir / "cosim"), "run", str(case), "--quiet", "--no-progress",
                        "--out", str(run_dir / "out")], capture_output=True, text=True, env=env)
    total = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    if r.returncode != 0:
        sys.exit(f"cosim failed for n = {every}:\n" + r.stdout[-2000:] + r.stderr[-2000:])
    with h5py.File(run_dir / "out" / "coupling.h5", "r") as f:
        wall, dem, fluid, mapping, transport = (float(x) for x in f["summary/seconds"][...])
        windows_timed = int(f["summary/counts"][2])
        median = {k: 1e3 * float(np.median(f["timing/" + k][...]))
                  for k in ("wall", "dem", "fluid", "map", "transport", "handoff", "wait") + SPLIT
                  if "timing/" + k in f}
        handoff = wait = float("nan")
        if scheme == "pipelined":
            _, handoff, wait = (float(x) for x in f["summary/dem_path"][...])
    # What map + transport cost the wall: staggered, their own seconds (on the DEM's path);
    # pipelined, the DEM's hand-over and wait (they run beside it).
    on_path = mapping + transport if scheme == "staggered" else handoff + wait
    return {"scene": scene, "map": method, "n": every, "threads": threads, "scheme": scheme,
            "windows": windows_timed, "wall_s": wall,
            "dem_pct": 100 * dem / wall, "fluid_pct": 100 * fluid / wall,
            "mapping_pct": 100 * mapping / wall, "transport_pct": 100 * transport / wall,
            "handoff_pct": 100 * handoff / wall, "wait_pct": 100 * wait / wall,
            "map_plus_transport_pct": 100 * on_path / wall,
            # Everything of the wall that is not the DEM's own steps: an upper bound of what
            # the coupling costs the run whatever the scheme (fluid and end effects included).
            "not_dem_pct": 100 * (wall - dem) / wall,
            "per_window_ms": 1e3 * wall / windows_timed, "process_s": total, "cpu_s": cpu,
            **{f"median_{k}_ms": v for k, v in median.items()}}


def map_scene(out, run_dir):
    """The mesh and the last snapshot's particles of a run, as map_bench reads them."""
    import h5py
    with h5py.File(run_dir / "out" / "coupling.h5", "r") as f:
        xy, tri = f["mesh/xy"][...], f["mesh/triangles"][...]
    with h5py.File(run_dir / "out" / "dem.h5", "r") as f:
        last = sorted(f["snapshots"])[-1]
        pos, rad = f[f"snapshots/{last}/position"][...], f[f"snapshots/{last}/radius"][...]
    scene = out / "map_scene.txt"
    with open(scene, "w") as g:
        g.write(f"{len(xy)} {len(tri)} {len(rad)}\n")
        g.writelines(f"{x!r} {y!r}\n" for x, y in xy)
        g.writelines(f"{a} {b} {c}\n" for a, b, c in tri)
        g.writelines(f"{x!r} {y!r} {r!r}\n" for (x, y), r in zip(pos, rad))
    return scene


def print_rows(rows, title):
    print(title)
    print("scene    map             scheme     n  thr  DEM %  fluid %  map %  transp. %  "
          "hand-over %  wait %  map+tr. % (spread)  not DEM %   wall s  cpu s  median ms/window: DEM fluid "
          "map transport | transport split: " + " ".join(SPLIT) + "   build")
    for w in rows:
        split = " ".join(f"{w.get(f'median_{k}_ms', float('nan')):.3f}" for k in SPLIT)
        print(f"{w['scene']:8s} {w['map']:15s} {w['scheme']:9s} {w['n']:3d}  {w['threads']:3d}  "
              f"{w['dem_pct']:5.1f}  {w['fluid_pct']:7.1f}  {w['mapping_pct']:5.1f}  "
              f"{w['transport_pct']:9.1f}  {w['handoff_pct']:11.2f}  {w['wait_pct']:6.2f}  "
              f"{w['map_plus_transport_pct']:9.1f} "
              f"({w['spread_lo_pct']:.1f}-{w['spread_hi_pct']:.1f})  {w['not_dem_pct']:9.1f}  "
              f"{w['wall_s']:6.2f}  "
              f"{w['cpu_s']:5.2f}  {w['median_dem_ms']:.2f} {w['median_fluid_ms']:.2f} "
              f"{w['median_map_ms']:.2f} {w['median_transport_ms']:.2f} | {split}   {w['build']}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--steps", type=int, default=3000,
                    help="DEM steps per run (3000: the first exchange, a one-off, is ~1 %%)")
    ap.add_argument("--every", default="1,10,100", help="exchange_every values")
    ap.add_argument("--map", default="exact", help="porosity maps: exact,bounding_circle,centroid")
    ap.add_argument("--threads", default="1", help="DEM threads, e.g. 1,2")
    ap.add_argument("--scene", default="unbonded", help="unbonded,bonded")
    ap.add_argument("--repeat", type=int, default=1, help="runs per row: the best is shown")
    ap.add_argument("--scheme", default="staggered",
                    help="coupling.scheme values: staggered,pipelined")
    ap.add_argument("--ab", default="",
                    help="another bin/ folder to run interleaved with BUILD_DIR's (A/B): each "
                         "repeat runs A then B, one row per build")
    ap.add_argument("--map-bench", action="store_true",
                    help="also time the mapping alone (bin/map_bench) on the last run's scene")
    ap.add_argument("--out", default=str(SOURCE / "out" / "bench" / "coupling_cost"))
    a = ap.parse_args()
    for tool in ("cosim", "dem_solver", "flow_solver"):
        if not (BIN / tool).exists():
            sys.exit(f"{BIN / tool} is not built (BUILD_DIR={BUILD})")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    pack = packing(out)
    builds = [("A", BIN)] + ([("B", Path(a.ab))] if a.ab else [])
    rows = []
    grid = itertools.product(a.scene.split(","), a.map.split(","), a.scheme.split(","),
                             (int(t) for t in a.threads.split(",")),
                             (int(n) for n in a.every.split(",")))
    for scene, method, scheme, threads, n in grid:
        runs = {b: [] for b, _ in builds}
        for _ in range(max(1, a.repeat)):
            for b, bin_dir in builds:  # interleaved: the load drifts alike
                runs[b].append(run_one(out, pack, method, n, a.steps, threads, scene, bin_dir,
                                       scheme))
        for b, bin_dir in builds:
            rs = runs[b]
            best = dict(min(rs, key=lambda w: w["map_plus_transport_pct"]))
            best["spread_lo_pct"] = min(w["map_plus_transport_pct"] for w in rs)
            best["spread_hi_pct"] = max(w["map_plus_transport_pct"] for w in rs)
            best["repeats"] = len(rs)
            best["build"] = f"{b}:{bin_dir}"
            rows.append(best)
    print_rows(rows, f"cost of coupling, 1e4 discs, {a.steps} DEM steps, best of "
                     f"{max(1, a.repeat)}; load {os.getloadavg()[0]:.2f}")
    keys = []
    for w in rows:
        keys += [k for k in w if k not in keys]
    with open(out / "results.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    print(f"written {out / 'results.csv'}")
    if a.map_bench:
        last = rows[-1]
        scene = map_scene(out, out / f"{last['scene']}_{last['map']}_n{last['n']}_t{last['threads']}_{last['scheme']}")
        subprocess.run([str(BIN / "map_bench"), str(scene)], check=True)


if __name__ == "__main__":
    main()
