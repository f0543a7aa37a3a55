#!/usr/bin/python3
"""Plots a coupled run from its records: pressure and porosity of the last window with the
particles on top, and every ledger check's relative error per window.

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
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.tri import Triangulation  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="run folder (holds coupling.h5)")
    ap.add_argument("--window", type=int, default=-1,
                    help="window to draw (default: the last with a pressure)")
    ap.add_argument("--png", type=Path, help="output file (default: RUN/run.png)")
    a = ap.parse_args()
    rec = a.run / "coupling.h5"
    if not rec.exists():
        sys.exit(f"plot_run: no {rec}")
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
        checks = {name: (f[f"ledger/{name}/rel_error"][:], f[f"ledger/{name}/status"][:])
                  for name in f["ledger"]}
    discs = None
    dem = a.run / "dem.h5"
    if dem.exists():
        with h5py.File(dem, "r") as g:
            last = sorted(g["snapshots"])[-1]
            discs = (g["snapshots"][last]["position"][:].reshape(-1, 2),
                     g["snapshots"][last]["radius"][:])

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
            axis.add_collection(PatchCollection([Circle(c, r) for c, r in zip(*discs)],
                                                facecolor="none", edgecolor="w", lw=0.3))
    for name, (err, status) in checks.items():
        ok = np.isfinite(err) & (err > 0)
        if ok.any():
            ax[2].semilogy(np.nonzero(ok)[0], err[ok], ".-", label=name)
    ax[2].set_xlabel("window")
    ax[2].set_ylabel("relative error")
    ax[2].set_title("conservation ledger")
    ax[2].legend()
    out = a.png or a.run / "run.png"
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"plot_run: wrote {out}")


if __name__ == "__main__":
    main()
