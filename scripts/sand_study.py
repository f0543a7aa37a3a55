#!/usr/bin/python3
"""Runs a sand-production study: a case run for every bond strength x packing seed x fluid
setting, in parallel up to the cores, resumable, with one summary table and the plots.

    /usr/bin/python3 scripts/sand_study.py cases/sand_production/study.toml [--out DIR]
                                           [--jobs N] [--only LABEL,...]

The study file (TOML) names the base case and the lists to cross:

    base = "case.toml"                  # relative to the study file
    strengths = [1000.0, 1700.0, 3000.0]  # N: bonds.tensile_strength = shear_strength
    seeds = [1, 2, 3]                   # dem.packing.seed
    fluid = ["off", "once", "every_window"]
    [set]                               # optional: keys set in every run ("dem.time.safety" = 0.2)
    [shapes.discs]                      # optional: grain shapes to cross too, each a table of
    [shapes.polygons]                   #   the keys that make it ("dem.packing.polygon_fraction")

Any other key, a strength that is not positive or a seed that is not an integer is refused
before a run starts, naming the file, the key and the value.

fluid: "off" runs the DEM alone for the same number of steps (dem_solver --standalone);
"once" solves the flow once (the paper's setting, flow.update = "once"); "every_window"
re-solves it at every exchange (the paper's future work). Each run lives in
DIR/<label>/ (label like S1700_seed2_every_window, with the shape in front when the study
has shapes: polygons_S1700_seed2_every_window) with its case.toml, logs and
summary.json (scripts/sand_report.py); a run whose summary.json exists is kept, so a study
that was stopped goes on where it was. Writes DIR/study.csv (one row per run), DIR/study.png
(produced sand against strength per fluid setting, the spread over seeds, and with --lab the
virtual laboratory's predicted thresholds), DIR/production.png (produced grains and cavity
radius against time per strength) and DIR/abc.png (the final states of A, B and C side by
side, like the paper's Fig. 3). The runs of one seed and shape start from one packing and
loading, built by the first of them and kept in DIR/scene_cache (dem_solver's scene cache,
SANDCOSIM_SCENE_CACHE; remove the folder to build them again).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent
sys.path.insert(0, str(SOURCE / "coupler" / "python"))
from sandcosim.case_variant import write_variant  # noqa: E402

sys.path.insert(0, str(HERE))
import sand_report  # noqa: E402

FLUIDS = ("off", "once", "every_window")


def bin_dir() -> Path:
    return Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build")) / "bin"


def load_study(path: Path) -> dict:
    with open(path, "rb") as f:
        s = tomllib.load(f)
    known = ("base", "strengths", "seeds", "fluid", "shapes", "set")
    for key in s:
        if key not in known:
            sys.exit(f"sand_study: {path}: unknown key '{key}': expected one of {known}")
    for key in ("base", "strengths", "seeds", "fluid"):
        if key not in s:
            sys.exit(f"sand_study: {path}: missing key '{key}'")
    for key, kind, ok, want in (("strengths", (int, float), lambda v: v > 0, "> 0 N"),
                                ("seeds", int, lambda v: v >= 0, "an integer >= 0")):
        values = s[key]
        if not isinstance(values, list) or not values:
            sys.exit(f"sand_study: {path}: key '{key}' must be a non-empty list")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, kind) or not ok(v):
                sys.exit(f"sand_study: {path}: key '{key}' = {v!r}: expected {want}")
    if not isinstance(s["fluid"], list) or not s["fluid"]:
        sys.exit(f"sand_study: {path}: key 'fluid' must be a non-empty list")
    for fl in s["fluid"]:
        if fl not in FLUIDS:
            sys.exit(f"sand_study: {path}: key 'fluid' = {fl!r}: expected one of {FLUIDS}")
    shapes = s.get("shapes", {"": {}})
    if not isinstance(shapes, dict) or not shapes or \
            not all(isinstance(v, dict) for v in shapes.values()):
        sys.exit(f"sand_study: {path}: key 'shapes' must be a table of tables "
                 "([shapes.discs], [shapes.polygons], ...)")
    s["shapes"] = shapes
    s["base"] = (path.parent / s["base"]).resolve()
    if not s["base"].exists():
        sys.exit(f"sand_study: {path}: key 'base' = {s['base']}: no such file")
    return s


def plan(study: dict) -> list[dict]:
    runs = []
    for shape in study["shapes"]:
        for strength in study["strengths"]:
            for seed in study["seeds"]:
                for fluid in study["fluid"]:
                    prefix = f"{shape}_" if shape else ""
                    runs.append({"label": f"{prefix}S{strength:g}_seed{seed}_{fluid}",
                                 "shape": shape, "strength": float(strength), "seed": int(seed),
                                 "fluid": fluid})
    return runs


def run_one(study: dict, run: dict, out: Path, threads: int) -> dict:
    d = out / run["label"]
    summary = d / "summary.json"
    overrides = dict(study.get("set", {}))
    overrides.update(study["shapes"][run["shape"]])
    overrides.update({"dem.bonds.tensile_strength": run["strength"],
                      "dem.bonds.shear_strength": run["strength"],
                      "dem.packing.seed": run["seed"]})
    if run["fluid"] != "off":
        overrides["flow.update"] = run["fluid"]
    fresh = write_variant(study["base"], overrides, d / "case.next.toml")
    # Kept when it finished before with this very case (a changed base case runs again).
    if summary.exists() and (d / "case.toml").exists() and \
            (d / "case.toml").read_text() == fresh.read_text():
        fresh.unlink()
        return {**run, **json.loads(summary.read_text()), "kept": True}
    summary.unlink(missing_ok=True)
    case = fresh.replace(d / "case.toml")
    t0 = time.monotonic()
    with open(d / "run.log", "w") as log:
        if run["fluid"] == "off":
            with open(case, "rb") as f:
                c = tomllib.load(f)
            steps = c["coupling"]["windows"] * c["coupling"].get("exchange_every", 10)
            cmd = [bin_dir() / "dem_solver", "--standalone", case, "--out", d,
                   "--steps", str(steps), "--threads", str(threads)]
        else:
            cmd = [bin_dir() / "cosim", "run", case, "--out", d, "--quiet", "--no-progress"]
        # The DEM's automatic thread count follows OpenMP's: the runs share the cores.
        env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
        # The runs of one seed and shape share their packing and its loading (dem_solver's
        # scene cache: its key is the [dem] table without [dem.bonds], so the bond strengths
        # and fluid couplings of a seed start from one scene, built by the first of them).
        env.setdefault("SANDCOSIM_SCENE_CACHE", str(out / "scene_cache"))
        r = subprocess.run([str(x) for x in cmd], stdout=log, stderr=subprocess.STDOUT, env=env)
    seconds = time.monotonic() - t0
    if r.returncode != 0:
        tail = (d / "run.log").read_text()[-1500:]
        raise RuntimeError(f"{run['label']}: exit {r.returncode}\n{tail}")
    rep = subprocess.run([sys.executable, str(HERE / "sand_report.py"), str(d), "--no-plots"],
                         capture_output=True, text=True)
    if rep.returncode != 0:
        raise RuntimeError(f"{run['label']}: sand_report failed\n{rep.stderr[-1500:]}")
    s = json.loads(summary.read_text())
    s["run_seconds"] = seconds
    summary.write_text(json.dumps(s, indent=1))
    return {**run, **s, "kept": False}


def progress(done: int, total: int, t0: float, label: str):
    el = time.monotonic() - t0
    eta = el / done * (total - done) if done else float("nan")
    bar = "#" * int(30 * done / total) + "-" * (30 - int(30 * done / total))
    line = f"\r[{bar}] {done}/{total}  {el:6.0f} s  ETA {eta:6.0f} s  {label:<32}"
    print(line, end="" if sys.stderr.isatty() else "\n", file=sys.stderr, flush=True)


COLUMNS = ["label", "shape", "strength", "seed", "fluid", "produced_grains", "produced_mass",
           "produced_fraction", "formation_grains", "bonds_broken_tensile",
           "bonds_broken_shear", "bonds_intact", "cavity_radius_end", "cavity_reached_ring",
           "run_seconds"]


def write_table(out: Path, rows: list[dict]):
    with open(out / "study.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["shape"], r["fluid"], r["strength"], r["seed"])):
            w.writerow(r)


def plot(out: Path, rows: list[dict], lab: dict | None):
    """study.png (produced sand against strength, the seeds' spread, the lab's prediction),
    production.png (produced grains and cavity radius against time per strength, seed by seed)
    and abc.png (the final states of the paper's three strengths side by side, its Fig. 3)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    shapes = sorted({r["shape"] for r in rows}, key=lambda x: (x != "discs", x))
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    styles = ["o-", "s--", "^:", "d-."]
    for k, shape in enumerate(shapes):
        for fluid in FLUIDS:
            sel = [r for r in rows if r["fluid"] == fluid and r["shape"] == shape]
            if not sel:
                continue
            strengths = sorted({r["strength"] for r in sel})
            mean, lo, hi = [], [], []
            for s in strengths:
                v = np.array([r["produced_fraction"] for r in sel if r["strength"] == s])
                mean.append(100 * v.mean())
                lo.append(100 * v.min())
                hi.append(100 * v.max())
            name = f"{shape}, fluid {fluid}" if shape else f"fluid {fluid}"
            ax.plot(strengths, mean, styles[k % len(styles)], label=name)
            ax.fill_between(strengths, lo, hi, alpha=0.2)
    if lab:
        ax.axvline(lab["collapse_below"], color="k", ls="--",
                   label=f"lab: collapse below {lab['collapse_below']:.0f} N")
        ax.axvline(lab["first_breaks_below"], color="0.5", ls=":",
                   label=f"lab: first breaks below {lab['first_breaks_below']:.0f} N")
    ax.set_xlabel("bond strength (N)")
    ax.set_ylabel("produced sand (% of the formation's grains)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.legend(fontsize=8)
    ax.set_title("mean and range over packing seeds")
    fig.tight_layout()
    fig.savefig(out / "study.png", dpi=110)
    plt.close(fig)

    fluid = next((f for f in ("every_window", "once", "off") if any(r["fluid"] == f for r in rows)))
    fig, ax = plt.subplots(len(shapes), 2, figsize=(12, 4.5 * len(shapes)), squeeze=False)
    for row, shape in zip(ax, shapes):
        sel = sorted((r for r in rows if r["fluid"] == fluid and r["shape"] == shape),
                     key=lambda r: (r["strength"], r["seed"]))
        strengths = sorted({r["strength"] for r in sel})
        colors = plt.cm.viridis(np.linspace(0, 0.9, len(strengths)))
        for c, s in zip(colors, strengths):
            for k, r in enumerate(x for x in sel if x["strength"] == s):
                d = out / r["label"]
                with h5py_file(d / "dem.h5") as f:
                    t = np.sort(f["removed/time"][:][f["removed/reason"][:] == 0]) \
                        if "removed" in f else np.zeros(0)
                label = f"{s:g} N" if k == 0 else None
                row[0].step(np.concatenate([[0.0], 1e3 * t, [1e3 * r["time_end"]]]),
                            np.concatenate([[0], np.arange(1, len(t) + 1), [len(t)]]),
                            where="post", color=c, alpha=1.0 if k == 0 else 0.4, label=label)
                row[1].plot(1e3 * np.array(r["times"]), 1e3 * np.array(r["cavity_radius"]),
                            color=c, alpha=1.0 if k == 0 else 0.4, label=label)
        row[0].set_yscale("symlog", linthresh=10)
        row[0].set_xlabel("time (ms)")
        row[0].set_ylabel("produced grains")
        row[0].set_title(f"{shape + ', ' if shape else ''}fluid {fluid}, every seed")
        row[0].legend(fontsize=8)
        row[1].set_xlabel("time (ms)")
        row[1].set_ylabel("cavity radius (mm, mean of 36 sectors)")
    fig.tight_layout()
    fig.savefig(out / "production.png", dpi=110)
    plt.close(fig)

    everything = {r["strength"] for r in rows if r["fluid"] == fluid}
    picks = [s for s in (1000.0, 1700.0, 3000.0) if s in everything] or sorted(everything)[:3]
    fig, ax = plt.subplots(len(shapes), len(picks), figsize=(5 * len(picks), 5 * len(shapes)),
                           squeeze=False)
    for row, shape in zip(ax, shapes):
        sel = [r for r in rows if r["fluid"] == fluid and r["shape"] == shape]
        seed = min(r["seed"] for r in sel)
        for axis, s in zip(row, picks):
            r = next((x for x in sel if x["strength"] == s and x["seed"] == seed), None)
            if r is None:
                axis.set_axis_off()
                continue
            data = sand_report.read_run(out / r["label"])
            sand_report.draw_state(axis, data, data["snapshots"][-1], np.zeros(2))
            axis.set_title(f"{shape + ': ' if shape else ''}S = {s:g} N, seed {seed}: "
                           f"{r['produced_grains']} grains produced", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "abc.png", dpi=90)
    plt.close(fig)


def h5py_file(path):
    import h5py
    return h5py.File(path, "r")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", type=Path, help="study file (TOML)")
    ap.add_argument("--out", type=Path, default=Path("out/study"), help="study folder")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="runs at once (default: the cores)")
    ap.add_argument("--only", help="comma-separated labels to run (default: all)")
    ap.add_argument("--lab", type=Path,
                    help="a scripts/lab_test.py output folder: its predicted thresholds on the plot")
    a = ap.parse_args()
    study = load_study(a.study)
    runs = plan(study)
    if a.only:
        keep = set(a.only.split(","))
        runs = [r for r in runs if r["label"] in keep]
    a.out.mkdir(parents=True, exist_ok=True)
    jobs = max(1, min(a.jobs, len(runs)))
    threads = max(1, (os.cpu_count() or 1) // jobs)
    shapes = f"{len(study['shapes'])} shapes x " if len(study["shapes"]) > 1 else ""
    print(f"sand_study: {len(runs)} runs ({shapes}{len(study['strengths'])} strengths x "
          f"{len(study['seeds'])} seeds x {len(study['fluid'])} fluid settings), {jobs} at once, "
          f"into {a.out}", file=sys.stderr)
    rows, failed = [], []
    t0 = time.monotonic()
    with cf.ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_one, study, r, a.out, threads): r for r in runs}
        for k, fut in enumerate(cf.as_completed(futures), 1):
            try:
                rows.append(fut.result())
            except RuntimeError as e:
                failed.append(str(e))
            progress(k, len(runs), t0, futures[fut]["label"])
    print(file=sys.stderr)
    if rows:
        write_table(a.out, rows)
        lab = None
        if a.lab and (a.lab / "lab_summary.json").exists():
            lab = json.loads((a.lab / "lab_summary.json").read_text())
        plot(a.out, rows, lab)
        print(f"sand_study: wrote {a.out / 'study.csv'}, study.png, production.png, abc.png")
    for e in failed:
        print(f"sand_study: run failed: {e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
