#!/usr/bin/python3
"""Speed against error of the coupled run: every coupling choice of a scene against a reference
run, on what a user wants to know (bench/speed_vs_error/README.md).

    bench/speed_vs_error/run.py [--scene B,radial_well] [--out DIR] [--only NAME,...]
                                [--quick] [--fresh]

For each scene a reference run (exchange_every = 1, the exact map, staggered, every window
solved, the direct solver, the case's dt and mesh), the same on a finer mesh (h x 0.8, the
finest at which h/d stays >= 2), and two copies of the reference with the reservoir pressure
changed by +-1e-6 (far below any physical uncertainty: how far the chaotic quantities drift by
themselves), then one run per knob setting, each changing one choice of the case:

    exchange interval n, "auto" (three tolerances), coupling.scheme, porosity map, fluid mesh
    size, flow.update (once, on_change), DEM dt safety factor, fluid solver tolerance.

Quantities of interest, each as an error against the reference:
    sand_L1     produced grains against time, mean over time of |N(t) - N_ref(t)| (grains)
    sand_end    produced grains at the end, |N - N_ref| (grains)
    bonds_end   bonds broken at the end, |B - B_ref|
    pressure_L2 the pressure field over space and time, relative L2 on the reference's mesh
                (each run's P1 field interpolated onto its nodes; the field of window k held
                over the window, sampled at 200 times)
    force_L2    the fluid force on the grains (sum over the grains of |F_i|, per exchange, held
                over the window), relative L2 over time
and the wall time of the coupled windows (cosim's /summary/seconds), split into DEM, fluid,
mapping and transport. The mesh runs are compared with the fine-mesh reference, the rest with
the reference on the case's mesh (so each error is its knob's alone). A difference within the
reference's own spread (the largest error of the two perturbed copies) cannot be told from
chaos and is marked so.

Output in OUT/<scene>/: runs/<name>/ (each run's case and results, reused unless --fresh),
results.json, table.md, pareto_<quantity>.png (error against wall time, the Pareto front
joined, the reference spread shaded) and recommended.md (the cheapest setting within the
spread and 1 % on the fields). --quick: radial_well, 400 steps, four knob runs (the test).
BUILD_DIR (default build) names the build with bin/cosim.
"""

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parents[1]
sys.path.insert(0, str(SOURCE / "coupler" / "python"))
from sandcosim.case_variant import write_variant  # noqa: E402

BUILD = Path(os.environ.get("BUILD_DIR", "build"))
if not BUILD.is_absolute():
    BUILD = SOURCE / BUILD
COSIM = BUILD / "bin" / "cosim"

SAMPLES = 200  # times at which the held fields are compared
FINEST = 0.8  # the reference's mesh sizes x this: h/d stays >= 2 (docs/STABILITY.md)
FIELD_TOLERANCE = 0.01  # relative L2 a study reads its pressure and force curves to
QUANTITIES = ("sand_L1", "sand_end", "bonds_end", "pressure_L2", "force_L2")
CHAOTIC = ("sand_L1", "sand_end", "bonds_end")  # judged against the reference's spread
COUNT_RESOLUTION = 1.0  # a grain or a bond: a count's spread of 0 from two copies is no bound


def scene_settings(name, quick):
    """(case file, base overrides, total DEM steps, base n, mesh keys)."""
    if name == "B":
        return (SOURCE / "cases" / "sand_production" / "case.toml", {}, 20000, 100)
    if name == "radial_well":
        steps = 400 if quick else 5000
        return (SOURCE / "cases" / "radial_well" / "case.toml",
                {"participants.shadow": None}, steps, 20)
    raise SystemExit(f"speed_vs_error: unknown scene {name!r} (B, radial_well)")


def knob_runs(steps, base_n, quick):
    """name -> (overrides, label, knob). Overrides are relative to the case; windows follow n."""
    def fixed(n, **extra):
        return {"coupling.windows": steps // n, "coupling.exchange_every": n, **extra}

    def auto(tol, **extra):
        return {"coupling.windows": None, "coupling.exchange_every": "auto",
                "coupling.auto.steps": steps, "coupling.auto.max": 2000,
                "coupling.auto.displacement": tol, "coupling.auto.force": tol, **extra}

    ref = fixed(1, **{"flow.solver.type": "direct"})
    runs = {"ref": (ref, "reference", "reference"),
            "ref_fine": ({**ref, **mesh_scale(FINEST)}, f"reference, mesh h x {FINEST}",
                         "reference")}
    for sign, tag in ((1, "p"), (-1, "m")):
        runs[f"ref_{tag}"] = (None, f"reference, p_e x (1 {'+' if sign > 0 else '-'} 1e-6)",
                              "spread")
    if quick:
        for n in (20, 100):
            runs[f"n{n}"] = (fixed(n), f"n = {n}", "n")
        runs["auto05"] = (auto(0.05), "auto, tol 0.05", "auto")
        runs["mesh2"] = (fixed(base_n, **mesh_scale(2.0)), "mesh h x 2", "mesh")
        return runs
    for n in sorted({10, base_n, 100, 200, 400, 1000, 2000, 5000}):  # n = 1 is the reference
        if n <= steps // 2:
            runs[f"n{n}"] = (fixed(n), f"n = {n}" + (" (case)" if n == base_n else ""), "n")
    for tol in (0.02, 0.05, 0.2):
        runs[f"auto{str(tol)[2:]}"] = (auto(tol), f"auto, tol {tol}", "auto")
    for n in (base_n, 1000):
        runs[f"pipe{n}"] = (fixed(n, **{"coupling.scheme": "pipelined"}),
                            f"pipelined, n = {n}", "scheme")
    for m in ("centroid", "bounding_circle"):
        # A cheap map's solid differs from the grains' area by design: the solid_volume check warns.
        runs[f"map_{m}"] = (fixed(base_n, **{"dem.coupling.porosity_map": m,
                                             "checks.solid_volume.action": "warn"}),
                            f"map {m}", "map")
    for s in (2.0, 1.4, 0.8):
        runs[f"mesh{s}"] = (fixed(base_n, **mesh_scale(s)), f"mesh h x {s}", "mesh")
    runs["once"] = (fixed(base_n, **{"flow.update": "once"}), "update once", "update")
    for tol in (1e-3, 1e-2):
        runs[f"onchange{tol:g}"] = (fixed(base_n, **{"flow.update": "on_change",
                                                     "flow.update_tolerance": tol}),
                                    f"update on_change {tol:g}", "update")
    for s in (0.1, 0.4):
        runs[f"safety{s}"] = (fixed(base_n, **{"dem.time.safety": s}), f"dt safety {s}", "dt")
    for rtol in (1e-4, 1e-6, 1e-10):
        runs[f"amg{rtol:g}"] = (fixed(base_n, **{"flow.solver.type": "cg_amg",
                                                 "flow.solver.rtol": rtol}),
                                f"cg_amg rtol {rtol:g}", "solver")
    return runs


def mesh_scale(s):
    return {"__mesh_scale__": s}


def resolve(case, overrides):
    """The overrides as keys: a mesh scale becomes the generated mesh's sizes."""
    out = dict(overrides)
    scale = out.pop("__mesh_scale__", None)
    if scale is not None:
        from sandcosim.case_file import load_case
        mesh = load_case(str(case))["flow"]["mesh"]
        out["flow.mesh.size_well"] = mesh["size_well"] * scale
        out["flow.mesh.size_outer"] = mesh["size_outer"] * scale
    return out


def run_case(case_path: Path, out: Path, fresh: bool):
    """Runs once (reused when the case text is unchanged); returns the measured dict."""
    text = case_path.read_text()
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    result = out / "result.json"
    if result.exists() and not fresh:
        r = json.loads(result.read_text())
        if r.get("case_hash") == key:
            return r
    t0 = time.monotonic()
    p = subprocess.run([str(COSIM), "run", str(case_path), "--out", str(out / "out"), "--quiet",
                        "--no-progress"], capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        raise SystemExit(f"speed_vs_error: {case_path} failed (exit {p.returncode}):\n"
                         f"{p.stderr[-3000:]}")
    r = measure(out / "out")
    r["case_hash"] = key
    r["process_wall"] = wall
    result.write_text(json.dumps(r))
    return r


def measure(out: Path):
    import h5py
    with h5py.File(out / "coupling.h5", "r") as f:
        times = f["windows/time"][:]
        pressure = f["windows/pressure"][:]
        xy = f["mesh/xy"][:].reshape(-1, 2)
        tri = f["mesh/triangles"][:].reshape(-1, 3)
        g = f["participants/dem"]
        names = [n.decode() for n in g["field_names"][:]]
        fields = g["fields"][:]
        seconds = f["summary/seconds"][:]

        def col(name):
            return fields[:, names.index(name)] if name in names else np.full(len(times), np.nan)
        force_abs = col("totals.fluid_force_abs")
        breaks = col("totals.n_bond_breaks")
    with h5py.File(out / "dem.h5", "r") as f:
        rm_time = f["removed/time"][:] if "removed/time" in f else np.zeros(0)
        rm_reason = f["removed/reason"][:] if "removed/reason" in f else np.zeros(0)
    sand_times = np.sort(rm_time[rm_reason == 0])
    np.savez_compressed(out.parent / "fields.npz", times=times, pressure=pressure, xy=xy, tri=tri,
                        force_abs=force_abs)
    return {
        "t_end": float(times[-1]),
        "windows": int(len(times) - 1),
        "seconds": {k: float(v) for k, v in zip(("wall", "dem", "fluid", "map", "transport"),
                                                seconds)},
        "sand_times": sand_times.tolist(),
        "bonds_end": float(breaks[-1]) if np.isfinite(breaks[-1]) else 0.0,
    }


def held(times, values, samples):
    """values[k] held over [times[k], times[k+1]) at the sample times (the last window's value
    after the last start)."""
    k = np.clip(np.searchsorted(times, samples, side="right") - 1, 0, len(values) - 1)
    return values[k]


def node_weights(xy, tri):
    """Lumped P1 mass: a third of each triangle's area to its nodes."""
    a, b, c = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) -
                        (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    w = np.zeros(len(xy))
    for i in range(3):
        np.add.at(w, tri[:, i], area / 3.0)
    return w


def onto(ref_xy, xy, tri, values):
    """Each row of values (P1 on xy, tri) at the reference nodes; a node outside the run's
    mesh (the well's polygon differs by a sliver) takes its nearest node's value."""
    import matplotlib.tri as mtri
    if len(xy) == len(ref_xy) and np.array_equal(xy, ref_xy):
        return values
    t = mtri.Triangulation(xy[:, 0], xy[:, 1], tri)
    finder = t.get_trifinder()
    inside = finder(ref_xy[:, 0], ref_xy[:, 1]) >= 0
    nearest = np.argmin(((ref_xy[~inside, None, :] - xy[None, :, :]) ** 2).sum(-1), axis=1)
    out = np.empty((len(values), len(ref_xy)))
    for i, v in enumerate(values):
        interp = mtri.LinearTriInterpolator(t, v, trifinder=finder)
        out[i, inside] = np.asarray(interp(ref_xy[inside, 0], ref_xy[inside, 1]))
        out[i, ~inside] = v[nearest]
    return out


def errors(run_dir: Path, r, ref_dir: Path, ref):
    t_end = ref["t_end"]
    samples = (np.arange(SAMPLES) + 0.5) / SAMPLES * t_end
    a, b = np.load(run_dir / "fields.npz"), np.load(ref_dir / "fields.npz")

    def sand_count(times):
        return np.searchsorted(np.asarray(times), samples, side="right")
    n, n_ref = sand_count(r["sand_times"]), sand_count(ref["sand_times"])
    e = {"sand_L1": float(np.mean(np.abs(n - n_ref))),
         "sand_end": float(abs(len(r["sand_times"]) - len(ref["sand_times"]))),
         "bonds_end": float(abs(r["bonds_end"] - ref["bonds_end"]))}
    # The pressure the fluid computed for each window, held over it; the final state has none.
    pa, pb = a["pressure"][:-1], b["pressure"][:-1]
    ta, tb = a["times"][:-1], b["times"][:-1]
    ha = held(ta, np.arange(len(pa)), samples)
    hb = held(tb, np.arange(len(pb)), samples)
    used = np.unique(ha)
    mapped = dict(zip(used, onto(b["xy"], a["xy"], a["tri"], pa[used])))
    w = node_weights(b["xy"], b["tri"])
    num = sum(np.sum(w * (mapped[i] - pb[j]) ** 2) for i, j in zip(ha, hb))
    den = sum(np.sum(w * pb[j] ** 2) for j in hb)
    e["pressure_L2"] = float(np.sqrt(num / den)) if den > 0 else 0.0
    # Exchange k's force (reported in POROSITY(k+1)) held over window k.
    fa, fb = a["force_abs"][1:], b["force_abs"][1:]
    ga, gb = held(ta, fa, samples), held(tb, fb, samples)
    e["force_L2"] = float(np.sqrt(np.sum((ga - gb) ** 2) / np.sum(gb ** 2))) if np.any(gb) else 0.0
    return e


def pareto(points):
    """Indices of the non-dominated (time, error) points: none both faster and as accurate."""
    front = []
    for i, (t, e) in enumerate(points):
        if not any((t2 <= t and e2 <= e) and (t2 < t or e2 < e) for j, (t2, e2) in enumerate(points)
                   if j != i):
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def fmt(v, q):
    if q in CHAOTIC:
        return f"{v:.1f}" if q == "sand_L1" else f"{v:.0f}"
    return f"{v:.2e}"


def report(scene, rows, spread, tolerance, out: Path, ref):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    lines = [f"Scene {scene}: reference {ref['windows']} windows, {len(ref['sand_times'])} grains "
             f"produced, {ref['bonds_end']:.0f} bonds broken, t_end = {ref['t_end']:.4g} s. "
             "Errors against the reference: mesh runs against the reference on the finest mesh "
             f"(h x {FINEST}), the rest against the reference on the case's mesh. `~` marks an "
             "error within its tolerance: the reference's own spread (the two copies with p_e x "
             "(1 +- 1e-6)), and at least one grain or bond for the counts and "
             f"{FIELD_TOLERANCE:.0%} for the fields. **within** = every quantity within.", "",
             "| run | windows | wall (s) | DEM | fluid | map | transport | " +
             " | ".join(QUANTITIES) + " | |",
             "|---|---:|---:|---:|---:|---:|---:|" + "---:|" * len(QUANTITIES) + "---|"]
    spread_row = "| reference spread | | | | | | | " + " | ".join(
        fmt(spread[q], q) for q in QUANTITIES) + " | |"
    for name, row in rows.items():
        s = row["seconds"]
        cells = []
        for q in QUANTITIES:
            v = row["errors"][q]
            mark = "~" if v <= tolerance[q] and row["knob"] not in ("reference", "spread") else ""
            cells.append(mark + fmt(v, q))
        verdict = "**within**" if row["within"] and row["knob"] not in ("reference",
                                                                        "spread") else ""
        lines.append(f"| {row['label']} | {row['windows']} | {s['wall']:.2f} | "
                     f"{s['dem']:.2f} | {s['fluid']:.2f} | {s['map']:.2f} | {s['transport']:.2f} | "
                     + " | ".join(cells) + f" | {verdict} |")
    lines.insert(4, spread_row)
    (out / "table.md").write_text("\n".join(lines) + "\n")
    # Pareto plots: error against the coupled wall time, one per quantity.
    knobs = sorted({r["knob"] for r in rows.values()})
    colours = dict(zip(knobs, plt.cm.tab10(np.linspace(0, 1, max(len(knobs), 2)))))
    for q in QUANTITIES:
        fig, ax = plt.subplots(figsize=(7.5, 5))
        names = [n for n in rows if rows[n]["knob"] != "spread"]
        floor = tolerance[q] / 100
        pts = [(rows[n]["seconds"]["wall"], max(rows[n]["errors"][q], floor)) for n in names]
        for n, (t, e) in zip(names, pts):
            ax.scatter(t, e, color=colours[rows[n]["knob"]], s=30, zorder=3)
            ax.annotate(rows[n]["label"], (t, e), fontsize=6, xytext=(3, 2),
                        textcoords="offset points")
        front = pareto(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "k--", lw=0.8,
                label="Pareto front", zorder=2)
        ax.axhspan(floor, tolerance[q], color="0.88", zorder=1,
                   label="within tolerance (the reference's spread, 1 count, 1 %)")
        for k in knobs:
            if k != "spread":
                ax.scatter([], [], color=colours[k], label=k)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time of the coupled windows (s)")
        ax.set_ylabel(f"{q} error" + (" (grains)" if q.startswith("sand") else
                                      " (bonds)" if q == "bonds_end" else " (relative)"))
        ax.set_title(f"{scene}: {q} against wall time (errors of 0 drawn at the floor)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"pareto_{q}.png", dpi=120)
        plt.close(fig)
    # The recommendation: the cheapest run within the spread on the chaotic quantities and
    # within FIELD_TOLERANCE (or the spread) on the fields.
    ok = []
    for name, row in rows.items():
        if row["knob"] in ("reference", "spread"):
            continue
        if row["within"]:
            ok.append((row["seconds"]["wall"], name))
    ok.sort()
    text = [f"Recommended for {scene}: "]
    if ok:
        best = rows[ok[0][1]]
        text[0] += (f"**{best['label']}** ({best['seconds']['wall']:.2f} s of coupled windows "
                    f"against the reference's {rows['ref']['seconds']['wall']:.2f} s): the "
                    "cheapest setting whose produced sand and broken bonds are within the "
                    "reference's own spread (or one grain, one bond) and whose pressure and "
                    f"force are within {FIELD_TOLERANCE:.0%} (or the spread)." + (" Also within, by cost: " + ", ".join(
                        rows[n]["label"] for _, n in ok[1:6]) + "." if len(ok) > 1 else ""))
    else:
        text[0] += "no run other than the reference is within the spread."
    (out / "recommended.md").write_text(text[0] + "\n")
    return text[0]


def run_scene(scene, args):
    case, base, steps, base_n = scene_settings(scene, args.quick)
    out = Path(args.out) / scene
    runs = knob_runs(steps, base_n, args.quick)
    if args.only:
        wanted = set(args.only.split(",")) | {"ref", "ref_fine", "ref_p", "ref_m"}
        runs = {k: v for k, v in runs.items() if k in wanted}
    from sandcosim.case_file import load_case
    p_outer = load_case(str(case))["flow"]["boundary"]["outer"]["pressure"]
    results, dirs = {}, {}
    for i, (name, (over, label, knob)) in enumerate(runs.items()):
        if over is None:  # a perturbed copy of the reference: the drawdown x (1 +- 1e-6)
            sign = 1.0 if name.endswith("_p") else -1.0
            over = {**runs["ref"][0], "flow.boundary.outer.pressure": p_outer * (1 + sign * 1e-6)}
        over = resolve(case, over)
        d = out / "runs" / name
        path = write_variant(case, {**base, **over}, d / "case.toml")
        t0 = time.monotonic()
        r = run_case(path, d, args.fresh)
        print(f"speed_vs_error: {scene} {i + 1}/{len(runs)} {label}: {r['windows']} windows, "
              f"{r['seconds']['wall']:.2f} s coupled ({time.monotonic() - t0:.1f} s here)",
              flush=True)
        r.update(label=label, knob=knob)
        results[name], dirs[name] = r, d
    ref = results["ref"]
    for name, r in results.items():
        # The mesh runs against the finest mesh; every other knob against the reference on the
        # case's mesh, so its error is that knob's alone (the mesh's error is not a coupling
        # error, and below h/d = 2 a finer mesh is not a more accurate one: docs/STABILITY.md).
        against = "ref_fine" if r["knob"] == "mesh" else "ref"
        r["against"] = against
        r["errors"] = errors(dirs[name], r, dirs[against], results[against])
    spread = {q: max(results[n]["errors"][q] for n in ("ref_p", "ref_m")) for q in QUANTITIES}
    tolerance = {q: max(spread[q], COUNT_RESOLUTION if q in CHAOTIC else FIELD_TOLERANCE)
                 for q in QUANTITIES}
    for r in results.values():
        r["within"] = all(r["errors"][q] <= tolerance[q] for q in QUANTITIES)
    (out / "results.json").write_text(json.dumps({"spread": spread, "tolerance": tolerance,
                                                   "runs": results}, indent=1))
    rec = report(scene, results, spread, tolerance, out, ref)
    print((out / "table.md").read_text())
    print(rec)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="B,radial_well")
    ap.add_argument("--out", default=str(SOURCE / "out" / "speed_vs_error"))
    ap.add_argument("--only", default="", help="run names (plus the reference and its spread)")
    ap.add_argument("--quick", action="store_true", help="radial_well, 400 steps, 4 knob runs")
    ap.add_argument("--fresh", action="store_true", help="rerun what is cached")
    args = ap.parse_args()
    if not COSIM.exists():
        raise SystemExit(f"speed_vs_error: {COSIM} not found: build first (make build)")
    scenes = ["radial_well"] if args.quick else args.scene.split(",")
    for s in scenes:
        run_scene(s, args)


if __name__ == "__main__":
    main()
