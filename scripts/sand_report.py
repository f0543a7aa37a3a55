#!/usr/bin/python3
"""Sand-production report of one run: produced sand, broken bonds, the cavity, pictures.

    /usr/bin/python3 scripts/sand_report.py out/sand_production [--center X Y] [--no-plots]
                                            [--animation]

Reads <run>/dem.h5 (and <run>/coupling.h5 for the pressure, when the run was coupled). Prints
a summary, writes <run>/summary.json and, unless --no-plots, <run>/production.png (produced
sand and cavity radius against time) and <run>/final_state.png (grains coloured by the share
of their bonds still intact, the pressure underneath, produced grains marked where they
started); --animation adds <run>/cavity.gif. A DEM-only run (dem_solver --standalone) works
too. Units: SI (kg per unit thickness t of the 2-D model, m, s).

The cavity radius at a time is measured in 36 sectors about the centre: in each, the smallest
r - radius over the formation's grains that still hold a bond (loose grains in the cavity do
not count), or the boundary ring's inner face when the sector has none; the report gives the
mean over the sectors and the largest.
"""
import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from grain_patches import grain_patches, snapshot_shapes  # noqa: E402

SECTORS = 36


def snapshot_names(f):
    return sorted(f["snapshots"])


def read_run(run: Path):
    dem = run / "dem.h5"
    if not dem.exists():
        sys.exit(f"sand_report: no {dem}")
    out = {}
    with h5py.File(dem, "r") as f:
        names = snapshot_names(f)
        snaps = []
        for n in names:
            g = f["snapshots"][n]
            xy, r, theta, outlines = snapshot_shapes(g)
            snaps.append({
                "time": float(g.attrs["time"]),
                "id": g["id"][:],
                "xy": xy,
                "r": r,
                "theta": theta,
                "outlines": outlines,
                "bonds": g["bonds"][:] if "bonds" in g else None,
            })
        out["snapshots"] = snaps
        ring = set()
        out["ring_travel"] = []
        if "groups" in f:
            for name in f["groups"]:
                ring.update(int(i) for i in f["groups"][name]["ids"][:])
                out["ring_travel"].append(float(f["groups"][name].attrs["travelled"]))
        out["ring"] = ring
        if "removed" in f:
            rm = f["removed"]
            out["removed"] = {k: rm[k][:] for k in ("time", "id", "mass", "radius", "reason")}
        else:
            out["removed"] = {k: np.zeros(0) for k in ("time", "id", "mass", "radius", "reason")}
        if "breaks" in f:
            b = f["breaks"]
            out["breaks"] = {k: b[k][:] for k in ("time", "id_i", "id_j", "mode")}
            out["n_intact"] = int(b.attrs["n_intact"])
        else:
            out["breaks"] = None
            out["n_intact"] = 0
    cp = run / "coupling.h5"
    out["fluid"] = None
    if cp.exists():
        with h5py.File(cp, "r", swmr=True) as f:
            n_done = f["windows/index"].shape[0]
            solved = [j for j in range(n_done) if np.isfinite(f["windows/pressure"][j]).all()]
            if solved:
                k = solved[-1]
                out["fluid"] = {
                    "xy": f["mesh/xy"][:].reshape(-1, 2),
                    "tri": f["mesh/triangles"][:].reshape(-1, 3),
                    "pressure": f["windows/pressure"][k],
                }
            if "summary/seconds" in f:
                out["wall_seconds"] = float(f["summary/seconds"][0])
    return out


def cavity(snap, ring, center):
    """(mean, largest) cavity radius of one snapshot, m, and the ring's inner face, m."""
    xy = snap["xy"] - center
    rho = np.hypot(xy[:, 0], xy[:, 1]) - snap["r"]
    sector = ((np.arctan2(xy[:, 1], xy[:, 0]) + np.pi) / (2 * np.pi) * SECTORS).astype(int)
    sector = np.clip(sector, 0, SECTORS - 1)
    in_ring = np.array([int(i) in ring for i in snap["id"]], dtype=bool)
    bonded = snap["bonds"] > 0 if snap["bonds"] is not None else np.ones(len(rho), bool)
    formation = ~in_ring & bonded
    radii = np.empty(SECTORS)
    for s in range(SECTORS):
        here = formation & (sector == s)
        if here.any():
            radii[s] = rho[here].min()
        elif (in_ring & (sector == s)).any():
            radii[s] = rho[in_ring & (sector == s)].min()
        else:
            radii[s] = np.nan
    return float(np.nanmean(radii)), float(np.nanmax(radii))


def summarise(run_data, center):
    snaps = run_data["snapshots"]
    ring = run_data["ring"]
    first = snaps[0]
    n0 = len(first["id"])
    formation0 = n0 - sum(1 for i in first["id"] if int(i) in ring)
    rm = run_data["removed"]
    sink = rm["reason"] == 0
    times = np.array([s["time"] for s in snaps])
    t_end = float(times[-1])
    produced_t = np.sort(rm["time"][sink])
    cav = [cavity(s, ring, center) for s in snaps]
    def ring_face(snap):  # m, the ring's inner face (it moves in as the arcs travel)
        if not ring:
            return float("nan")
        xy = snap["xy"] - center
        in_ring = np.array([int(i) in ring for i in snap["id"]], dtype=bool)
        rho = np.hypot(xy[in_ring, 0], xy[in_ring, 1]) - snap["r"][in_ring]
        return float(np.median(rho[rho < np.percentile(rho, 25)]))  # the innermost row

    face0, face_end = ring_face(first), ring_face(snaps[-1])
    d_mean = 2.0 * float(np.mean(first["r"]))
    # Production rate over the last fifth of the run against the peak rate (per fifth).
    edges = np.linspace(0.0, t_end, 6)
    per_fifth = np.histogram(produced_t, bins=edges)[0] if t_end > 0 else np.zeros(5)
    s = {
        "time_end": t_end,
        "grains_initial": int(n0),
        "formation_grains": int(formation0),
        "produced_grains": int(sink.sum()),
        "produced_mass": float(rm["mass"][sink].sum()),
        "produced_fraction": float(sink.sum() / max(formation0, 1)),
        "left_domain_grains": int((~sink).sum()),
        "produced_per_fifth": [int(v) for v in per_fifth],
        "cavity_radius_initial": cav[0][0],
        "cavity_radius_end": cav[-1][0],
        "cavity_radius_end_max": cav[-1][1],
        "ring_inner_face": face0,
        "ring_inner_face_end": face_end,
        # Reached: the mean cavity radius within a grain diameter of the ring's inner face.
        "cavity_reached_ring": bool(np.isfinite(face_end) and cav[-1][0] >= face_end - d_mean),
        "ring_travel_max": max(run_data["ring_travel"]) if run_data["ring_travel"] else 0.0,
        "times": times.tolist(),
        "cavity_radius": [c[0] for c in cav],
    }
    if run_data["breaks"] is not None:
        mode = run_data["breaks"]["mode"]
        s["bonds_broken_tensile"] = int((mode == 0).sum())
        s["bonds_broken_shear"] = int((mode == 1).sum())
        s["bonds_intact"] = run_data["n_intact"]
    if "wall_seconds" in run_data:
        s["wall_seconds"] = run_data["wall_seconds"]
    return s


def print_summary(run, s):
    print(f"sand_report: {run}")
    print(f"  produced sand     {s['produced_grains']} grains, {s['produced_mass']:.4g} kg (for the "
          f"case's thickness t) ({100 * s['produced_fraction']:.1f} % of the "
          f"{s['formation_grains']} formation grains) by t = {s['time_end']:.4g} s")
    print(f"  production        per fifth of the run: {s['produced_per_fifth']}")
    if "bonds_intact" in s:
        print(f"  bonds broken      {s['bonds_broken_tensile']} tensile, "
              f"{s['bonds_broken_shear']} shear; {s['bonds_intact']} intact")
    ring = s["ring_inner_face"] == s["ring_inner_face"]  # NaN: a scene without a loading ring
    print(f"  cavity radius     {1e3 * s['cavity_radius_initial']:.2f} mm at the start, "
          f"{1e3 * s['cavity_radius_end']:.2f} mm at the end (largest sector "
          f"{1e3 * s['cavity_radius_end_max']:.2f} mm)"
          + (f"; the ring's inner face at {1e3 * s['ring_inner_face']:.2f} mm, "
             f"{1e3 * s['ring_inner_face_end']:.2f} mm at the end" if ring else "")
          + (" - the cavity reached the ring (collapse)" if s["cavity_reached_ring"] else ""))
    if s["left_domain_grains"]:
        print(f"  left the domain   {s['left_domain_grains']} grains")
    if "wall_seconds" in s:
        print(f"  time taken        {s['wall_seconds']:.1f} s (coupled run, wall clock)")


def draw_state(ax, run_data, snap, center, first_ids=None):
    from matplotlib.collections import PatchCollection
    from matplotlib.tri import Triangulation

    fl = run_data["fluid"]
    if fl is not None:
        tri = Triangulation(fl["xy"][:, 0], fl["xy"][:, 1], fl["tri"])
        pc = ax.tripcolor(tri, fl["pressure"] / 1e6, shading="gouraud", cmap="Blues", alpha=0.6)
        plt_colorbar(ax, pc, "pressure (MPa)")
    first = run_data["snapshots"][0]
    b0 = dict(zip(first["id"].tolist(), first["bonds"].tolist())) if first["bonds"] is not None \
        else {}
    ring = run_data["ring"]
    share = []
    for i, nb in zip(snap["id"].tolist(),
                     snap["bonds"].tolist() if snap["bonds"] is not None else [0] * len(snap["id"])):
        initial = b0.get(i, 0)
        share.append(nb / initial if initial > 0 else np.nan)  # nan: never bonded
    share = np.array(share)
    patches, _ = grain_patches(snap["xy"], snap["r"], snap["theta"], snap["outlines"])
    ringm = np.array([int(i) in ring for i in snap["id"]], dtype=bool)
    bonded = ~np.isnan(share) & ~ringm
    col = PatchCollection([p for p, m in zip(patches, bonded) if m], cmap="RdYlGn",
                          edgecolor="none")
    col.set_array(share[bonded])
    col.set_clim(0.0, 1.0)
    ax.add_collection(col)
    loose = np.isnan(share) & ~ringm  # grains that held no bond at the start
    if loose.any():
        ax.add_collection(PatchCollection(
            [p for p, m in zip(patches, loose) if m], facecolor="0.8", edgecolor="0.5", lw=0.3))
    if ringm.any():
        ax.add_collection(PatchCollection(
            [p for p, m in zip(patches, ringm) if m], facecolor="0.45", edgecolor="none"))
    rm = run_data["removed"]
    gone = set(int(i) for i, why in zip(rm["id"], rm["reason"]) if why == 0 and
               rm["time"][list(rm["id"]).index(i)] <= snap["time"])
    if gone:
        start = {int(i): xy for i, xy in zip(first["id"], first["xy"])}
        pts = np.array([start[i] for i in gone if i in start])
        if len(pts):
            ax.plot(pts[:, 0], pts[:, 1], "x", color="k", ms=3, mew=0.6,
                    label=f"produced ({len(pts)}), where they started")
            ax.legend(loc="upper right", fontsize=7)
    lim = np.abs(first["xy"]).max() + first["r"].max()
    ax.set_xlim(center[0] - lim, center[0] + lim)
    ax.set_ylim(center[1] - lim, center[1] + lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return col


def plt_colorbar(ax, mappable, label):
    import matplotlib.pyplot as plt
    plt.colorbar(mappable, ax=ax, shrink=0.8, label=label)


def plots(run, run_data, s, center, animation):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rm = run_data["removed"]
    sink = rm["reason"] == 0
    order = np.argsort(rm["time"][sink])
    t = rm["time"][sink][order]
    m = np.cumsum(rm["mass"][sink][order])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].step(np.concatenate([[0.0], 1e3 * t, [1e3 * s["time_end"]]]),
               np.concatenate([[0.0], m, [m[-1] if len(m) else 0.0]]), where="post")
    ax[0].set_xlabel("time (ms)")
    ax[0].set_ylabel("produced sand (kg, for the case's thickness t)")
    ax[0].set_title(f"{s['produced_grains']} grains produced")
    ax[1].plot(1e3 * np.array(s["times"]), 1e3 * np.array(s["cavity_radius"]), "o-", ms=3)
    if np.isfinite(s["ring_inner_face"]):
        ax[1].axhline(1e3 * s["ring_inner_face"], color="0.5", ls="--", label="boundary ring")
        ax[1].legend()
    ax[1].set_xlabel("time (ms)")
    ax[1].set_ylabel("cavity radius (mm, mean of 36 sectors)")
    fig.tight_layout()
    fig.savefig(run / "production.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 6))
    col = draw_state(ax, run_data, run_data["snapshots"][-1], center)
    plt.colorbar(col, ax=ax, shrink=0.8, label="share of the grain's bonds intact")
    ax.set_title(f"t = {1e3 * s['time_end']:.2f} ms")
    fig.tight_layout()
    fig.savefig(run / "final_state.png", dpi=110)
    plt.close(fig)
    written = [run / "production.png", run / "final_state.png"]

    if animation:
        from matplotlib.animation import FuncAnimation, PillowWriter
        fig, ax = plt.subplots(figsize=(5, 5))

        def frame(k):
            ax.clear()
            snap = run_data["snapshots"][k]
            draw_state(ax, {**run_data, "fluid": None}, snap, center)
            ax.set_title(f"t = {1e3 * snap['time']:.2f} ms")

        anim = FuncAnimation(fig, frame, frames=len(run_data["snapshots"]))
        anim.save(run / "cavity.gif", writer=PillowWriter(fps=6), dpi=70)
        plt.close(fig)
        written.append(run / "cavity.gif")
    return written


def json_safe(v):
    """v with every NaN or infinity as None (JSON's null: NaN is no JSON, strict readers refuse
    it), e.g. the ring's face of a scene without a loading ring."""
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="run folder (holds dem.h5)")
    ap.add_argument("--center", type=float, nargs=2, default=[0.0, 0.0], metavar=("X", "Y"),
                    help="centre of the hole, m (default 0 0)")
    ap.add_argument("--no-plots", action="store_true", help="summary only")
    ap.add_argument("--animation", action="store_true", help="also write cavity.gif")
    a = ap.parse_args()
    center = np.array(a.center)
    data = read_run(a.run)
    s = summarise(data, center)
    (a.run / "summary.json").write_text(json.dumps(json_safe(s), indent=1, allow_nan=False))
    print_summary(a.run, s)
    if not a.no_plots:
        for p in plots(a.run, data, s, center, a.animation):
            print(f"  wrote             {p}")
    print(f"  wrote             {a.run / 'summary.json'}")


if __name__ == "__main__":
    main()
