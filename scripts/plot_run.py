#!/usr/bin/python3
"""Plots a run from its records. A coupled run: pressure and porosity of the last window with
the grains on top, and every conservation check's relative error per window. A DEM-only run
(dem_solver --standalone): the grains of the last snapshot coloured by speed, and the energy
ledger against time. Polygons are drawn as polygons.

    /usr/bin/python3 scripts/plot_run.py out/radial_well [--window K] [--png FILE]

Reads <run>/coupling.h5 (SWMR, so a killed run's record works too) and <run>/dem.h5 if present.
Writes <run>/run.png unless --png says otherwise.
"""
import argparse
import sys
from pathlib import Path

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.tri import Triangulation  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from grain_patches import grain_patches, snapshot_shapes  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="run folder (holds coupling.h5)")
    ap.add_argument("--window", type=int, default=-1,
                    help="window to draw (default: the last with a pressure)")
    ap.add_argument("--png", type=Path, help="output file (default: RUN/run.png)")
    a = ap.parse_args()
    rec = a.run / "coupling.h5"
    if not rec.exists():
        if (a.run / "dem.h5").exists():
            return plot_dem_only(a.run, a.png or a.run / "run.png")
        sys.exit(f"plot_run: no {rec} (nor dem.h5)")
    with h5py.File(rec, "r", swmr=True) as f:
        xy = f["mesh/xy"][:].reshape(-1, 2)
        tri = f["mesh/triangles"][:].reshape(-1, 3)
        n_done = f["windows/index"].shape[0]
        if n_done == 0:
            sys.exit(f"plot_run: {rec} holds no completed window")
        # The final window N carries the DEM's end state only: no pressure was solved for it.
        solved = [j for j in range(n_done) if np.isfinite(f["windows/pressure"][j]).all()]
        k = a.window if a.window >= 0 else (solved[-1] if solved else n_done - 1)
        if k >= n_done:
            sys.exit(f"plot_run: window {k} not in {rec} ({n_done} completed)")
        p = f["windows/pressure"][k]
        phi = f["windows/porosity"][k]
        t = f["windows/time"][k]
        checks = {name: (f[f"checks/{name}/rel_error"][:], f[f"checks/{name}/status"][:])
                  for name in f["checks"]}
    discs = None
    dem = a.run / "dem.h5"
    if dem.exists():
        with h5py.File(dem, "r") as g:
            last = sorted(g["snapshots"])[-1]
            discs = snapshot_shapes(g["snapshots"][last])

    fig, ax = plt.subplots(1, 3, figsize=(16, 5))
    mesh = Triangulation(xy[:, 0], xy[:, 1], tri)
    pc = ax[0].tripcolor(mesh, p, shading="gouraud", cmap="viridis")
    fig.colorbar(pc, ax=ax[0], label="pressure (Pa)")
    pc = ax[1].tripcolor(mesh, facecolors=phi, cmap="magma", vmin=0, vmax=1)
    fig.colorbar(pc, ax=ax[1], label="porosity (-)")
    for axis, title in ((ax[0], "pressure"), (ax[1], "porosity")):
        axis.set_aspect("equal")
        axis.set_title(f"{title}, window {k}, t = {t:.4g} s")
        axis.set_xlabel("x (m)")
        axis.set_ylabel("y (m)")
        if discs is not None:
            axis.add_collection(PatchCollection(grain_patches(*discs)[0], facecolor="none",
                                                edgecolor="w", lw=0.3))
    for name, (err, status) in checks.items():
        ok = np.isfinite(err) & (err > 0)
        if ok.any():
            ax[2].semilogy(np.nonzero(ok)[0], err[ok], ".-", label=name)
    ax[2].set_xlabel("window")
    ax[2].set_ylabel("relative error")
    ax[2].set_title("conservation checks")
    ax[2].legend()
    out = a.png or a.run / "run.png"
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"plot_run: wrote {out}")


def plot_dem_only(run, out):
    """The grains of the last snapshot coloured by speed, and the energy ledger."""
    with h5py.File(run / "dem.h5", "r") as g:
        names = sorted(g["snapshots"])
        if not names:
            sys.exit(f"plot_run: {run / 'dem.h5'} holds no snapshot")
        snap = g["snapshots"][names[-1]]
        shapes = snapshot_shapes(snap)
        speed = np.hypot(*snap["velocity"][:].reshape(-1, 2).T)
        t = float(snap.attrs["time"])
        energy = {k: g["energy"][k][:] for k in g["energy"]} if "energy" in g else None
    fig, ax = plt.subplots(1, 2, figsize=(12, 5))
    patches, n_poly = grain_patches(*shapes)
    col = PatchCollection(patches, cmap="viridis", edgecolor="k", lw=0.2)
    col.set_array(speed)
    ax[0].add_collection(col)
    xy, r = shapes[0], shapes[1]
    ax[0].set_xlim((xy[:, 0] - r).min(), (xy[:, 0] + r).max())
    ax[0].set_ylim((xy[:, 1] - r).min(), (xy[:, 1] + r).max())
    ax[0].set_aspect("equal")
    ax[0].set_title(f"grains at t = {t:.4g} s")
    ax[0].set_xlabel("x (m)")
    ax[0].set_ylabel("y (m)")
    fig.colorbar(col, ax=ax[0], label="speed (m/s)")
    if energy is not None:
        for k in ("kinetic", "external_work", "balance"):
            if k in energy:
                ax[1].plot(energy["time"], energy[k], ".-", label=k)
        el = sum(energy[k] for k in ("elastic_normal", "elastic_tangential", "elastic_bond")
                 if k in energy)
        ax[1].plot(energy["time"], el, ".-", label="elastic")
        ax[1].set_xlabel("time (s)")
        ax[1].set_ylabel("energy (J)")
        ax[1].set_title("energy ledger")
        ax[1].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"plot_run: drew {len(patches) - n_poly} discs and {n_poly} polygons; wrote {out}")


if __name__ == "__main__":
    main()
