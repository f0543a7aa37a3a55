#!/usr/bin/python3
"""Case B of the sand-production study at larger sizes: wall time, memory and the cost split.

    /usr/bin/python3 bench/sand_scale/run.py [--sizes 1750,20000,100000] [--out out/sand_scale]
                                             [--threads 2] [--keep]

Each size is case B (cases/sand_production/case.toml, dem_solver + flow_solver, bonded,
staggered, 200 windows of 100 steps) with the annulus grown so that the grains fill it as
densely as at 1,750: R^2 = a^2 + (R_0^2 - a^2) n / n_0 (a = 5 mm the hole, R_0 = 25 mm), the
same grains, hole, bonds, stress and drawdown. What grows with R (s = R / R_0): the boundary
ring's arcs (13 s, at least the case's 16: with 16 s at 1e5 grains a grain wedged between two
arc ends was squeezed past half its radius), the load ramp (the case's 1 ms x s, and 1.6 ms x s
from 2e4 grains up, where friction in the packing otherwise holds the inner grains' load back:
a 6 ms ramp at 1e5 left the ring next to the hole at 0.75 sigma_0, 12 ms at 0.88), the arcs'
travel stop (2 mm x s, at most 8 mm), the fluid mesh's outer element size (3.5 mm x sqrt(s),
at most 10 mm) and the domain.

Per size it runs `cosim run` once and prints a row of the table: grains, fluid triangles, the
wall time of each stage (packing, loading, the coupled windows, the total), the coupled run's
cost split (DEM, fluid, mapping, transport, from coupling.h5 /summary/shares), peak resident
memory of each process (/summary/peak_memory) and per grain, and the outcome (produced grains,
broken bonds, the in-situ stress check of the load stage). results.json holds every figure.
A run whose results are in --out already is kept unless its case changed.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parents[1]
sys.path.insert(0, str(SOURCE / "coupler" / "python"))
from sandcosim.case_variant import write_variant  # noqa: E402

sys.path.insert(0, str(SOURCE / "scripts"))
import sand_report  # noqa: E402

BASE = SOURCE / "cases" / "sand_production" / "case.toml"
N0, R0, HOLE = 1750, 0.025, 0.005  # the case's grains, outer radius (m) and hole radius (m)


def bin_dir() -> Path:
    return Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build")) / "bin"


def scaled_keys(n: int) -> dict:
    """The case keys for n grains (module docstring)."""
    R = math.sqrt(HOLE ** 2 + (R0 ** 2 - HOLE ** 2) * n / N0)
    s = R / R0
    ramp_per_r0 = 1.0e-3 if n < 20000 else 1.6e-3  # s
    box = R + 0.005
    return {
        "dem.packing.n": n,
        "dem.packing.outer_radius": R,
        "dem.domain.xmin": -box, "dem.domain.xmax": box,
        "dem.domain.ymin": -box, "dem.domain.ymax": box,
        "dem.confinement.segments": max(16, round(13 * s)),
        "dem.confinement.ramp": ramp_per_r0 * max(1.0, s),
        "dem.confinement.travel": min(8.0e-3, 2.0e-3 * max(1.0, s)),
        "dem.confinement.settle_steps": 20000 if n < 20000 else 40000,
        "dem.limit.radius": R + 0.005,
        "dem.output.every": 500 if n < 20000 else 5000,
        "flow.mesh.outer_radius": R,
        "flow.mesh.size_outer": min(0.010, 0.0035 * max(1.0, s ** 0.5)),
    }


def stage_seconds(dem_log: str) -> dict:
    out = {}
    m = re.search(r"packing of \d+ grains .* settled in (\d+) steps \(([\d.]+) s\)", dem_log)
    if m:
        out["packing_steps"], out["packing_s"] = int(m.group(1)), float(m.group(2))
    m = re.search(r"loaded by (\d+) arcs .* in (\d+) steps \(([\d.]+) s\)", dem_log)
    if m:
        out["arcs"], out["loading_steps"], out["loading_s"] = (int(m.group(1)), int(m.group(2)),
                                                               float(m.group(3)))
    # The in-situ stress check: the mean radial stress of each ring against sigma_0.
    out["radial_stress"] = [float(v) for v in
                            re.findall(r"stress in .*: radial \S+ Pa \(([\d.]+) sigma_0\)", dem_log)]
    return out


def run_size(n: int, out: Path, threads: int) -> dict:
    d = out / f"n{n}"
    d.mkdir(parents=True, exist_ok=True)
    result = d / "result.json"
    fresh = write_variant(BASE, scaled_keys(n), d / "case.next.toml")
    if result.exists() and (d / "case.toml").exists() and \
            (d / "case.toml").read_text() == fresh.read_text():
        fresh.unlink()
        return {**json.loads(result.read_text()), "kept": True}
    case = fresh.replace(d / "case.toml")
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    t0 = time.monotonic()
    print(f"sand_scale: {n} grains ...", flush=True)
    with open(d / "cosim.log", "w") as log:
        r = subprocess.run([str(bin_dir() / "cosim"), "run", str(case), "--out", str(d / "run"),
                            "--quiet", "--no-progress"], stdout=log, stderr=subprocess.STDOUT,
                           env=env)
    total = time.monotonic() - t0
    if r.returncode != 0:
        sys.exit(f"sand_scale: {n} grains: cosim exit {r.returncode}; see {d / 'cosim.log'}")
    import h5py
    with h5py.File(d / "run" / "coupling.h5", "r") as f:
        shares = [float(v) for v in f["summary/shares"][...]]
        seconds = [float(v) for v in f["summary/seconds"][...]]
        mem = f["summary/peak_memory"]
        cols = mem.attrs["columns"]
        cols = cols.decode() if isinstance(cols, bytes) else cols
        memory = dict(zip([c.strip() for c in cols.split(",")], [float(v) for v in mem[...]]))
        triangles = int(f["mesh/triangles"].shape[0] // 3) if f["mesh/triangles"].ndim == 1 \
            else int(f["mesh/triangles"].shape[0])
    import numpy as np
    summary = sand_report.summarise(sand_report.read_run(d / "run"), np.zeros(2))
    res = {
        "grains": n,
        "outer_radius": scaled_keys(n)["dem.packing.outer_radius"],
        "triangles": triangles,
        "threads": threads,
        "total_s": total,
        "coupled_s": seconds[0],
        "shares": dict(zip(["dem", "fluid", "map", "transport"], shares[1:])),
        "peak_memory_mib": memory,
        **stage_seconds((d / "run" / "dem.log").read_text()),
        "produced_grains": summary["produced_grains"],
        "formation_grains": summary["formation_grains"],
        "bonds_broken": summary.get("bonds_broken_tensile", 0) + summary.get("bonds_broken_shear", 0),
        "cavity_reached_ring": summary["cavity_reached_ring"],
    }
    result.write_text(json.dumps(res, indent=1))
    return {**res, "kept": False}


def table(rows: list[dict]) -> str:
    lines = [
        "| grains | R (mm) | triangles | packing s | loading s | coupled s (200 windows) | total s "
        "| DEM / fluid / map / transport % | peak memory MiB: DEM, fluid | DEM bytes per grain "
        "| radial stress / sigma_0 (rings, in to out) | produced grains | bonds broken |",
        "|---:|---:|---:|---:|---:|---:|---:|---|---|---:|---|---:|---:|",
    ]
    for r in rows:
        sh = r["shares"]
        mem = r["peak_memory_mib"]
        dem_mib, fluid_mib = mem.get("dem", float("nan")), mem.get("fluid", float("nan"))
        lines.append(
            f"| {r['grains']:,} | {1e3 * r['outer_radius']:.0f} | {r['triangles']:,} "
            f"| {r.get('packing_s', float('nan')):.1f} | {r.get('loading_s', float('nan')):.1f} "
            f"| {r['coupled_s']:.1f} | {r['total_s']:.0f} "
            f"| {100 * sh['dem']:.1f} / {100 * sh['fluid']:.1f} / {100 * sh['map']:.1f} / "
            f"{100 * sh['transport']:.1f} | {dem_mib:.0f}, {fluid_mib:.0f} "
            f"| {dem_mib * 2 ** 20 / r['grains']:.0f} "
            f"| {', '.join(f'{v:.2f}' for v in r['radial_stress'])} "
            f"| {r['produced_grains']} of {r['formation_grains']:,} | {r['bonds_broken']} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1750,20000,100000",
                    help="grain counts, comma-separated (default 1750,20000,100000)")
    ap.add_argument("--out", type=Path, default=SOURCE / "out" / "sand_scale")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                    help="DEM threads (default: every core)")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",") if s.strip()]
    if not sizes or min(sizes) < 100:
        sys.exit(f"sand_scale: --sizes {a.sizes!r}: give grain counts of at least 100")
    print(f"machine: {os.cpu_count()} cores; load {open('/proc/loadavg').read().split()[:3]}")
    rows = [run_size(n, a.out, a.threads) for n in sizes]
    (a.out / "results.json").write_text(json.dumps(rows, indent=1))
    print(table(rows))
    print(f"sand_scale: results in {a.out / 'results.json'}")


if __name__ == "__main__":
    main()
