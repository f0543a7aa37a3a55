#!/usr/bin/python3
"""Speed against error, C++ flow_solver vs FEniCSx, in one run on the same gmsh meshes.

For each size (about N unknowns, gmsh perforation mesh of cases/radial_well: r_w = 0.01 m,
r_e = 0.1 m, p_e = 1 MPa, p_w = 0) this times the per-exchange cost (value refresh + solve,
mean over exchanges 1..E-1 after the warm-up exchange 0, the porosity changed by a small
moving wave between exchanges; wall clock and, beside it, the process CPU time, which on a
shared machine leaves out the time the scheduler gave to other processes) of
  * the C++ flow_solver: bench/flow's flow_bench (cg_gmg, cg_sa, cg_amg and direct), and
  * FEniCSx (DOLFINx 0.5.2, flow_solver/fenicsx/darcy_problem.py in this process, 1 rank):
    CG + hypre BoomerAMG, and the direct solver (MUMPS LU),
with the relative L2 pressure error against Thiem's solution at exchange 0 (uniform porosity)
beside each, computed with the same edge-midpoint rule as flow_bench. The meshes are the ones
flow_bench writes (--mesh-cache), read by the FEniCSx side, so both solve on identical meshes:
with --refinements (default auto) a coarse gmsh mesh refined L times, the finest of the nested
levels cg_gmg uses, which every solver of both codes then solves (on a mesh without levels
cg_gmg coarsens it at set-up, outside the timed exchanges like the nested levels).

    bench/flow_vs_fenicsx/run.py                       # 1e3, 1e4, 1e5 (a few minutes)
    bench/flow_vs_fenicsx/run.py --sizes 1e3,1e4,1e5,1e6
    bench/flow_vs_fenicsx/run.py --mesh mine_1e4.msh,mine_1e5.msh --mode both   # your meshes
--mode warm is the coupled exchange (the preconditioner kept while k changes little, CG from the
last solution, both codes), cold the like-for-like full re-solve (refill, preconditioner rebuilt,
CG from zero, both codes); both (the default) reports each, labelled.
Writes out/bench/flow_vs_fenicsx/{results.csv,speed_vs_error.png} and prints the table.
"""

import argparse
import csv
import os
import subprocess
import sys
import time
from pathlib import Path

# One core each, as the C++ side (hypre here is built without OpenMP): no BLAS or OpenMP
# threads on the FEniCSx side either. Set before numpy / PETSc load their libraries.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import numpy as np  # noqa: E402

SOURCE = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE / "flow_solver" / "fenicsx"))
sys.path.insert(0, str(SOURCE / "coupler" / "python"))

RW, RE, PE, PW, MU = 0.01, 0.1, 1.0e6, 0.0, 1.0e-3  # as bench/flow/flow_bench.cpp


def thiem(x, y):
    r = np.hypot(x, y)
    return PW + (PE - PW) * np.log(r / RW) / np.log(RE / RW)


def l2_relative(xy, tri, p):
    """||p_h - p|| / (dp sqrt|Omega|), edge-midpoint rule (flow_bench's)."""
    a, b, c = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
    area = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    s = 0.0
    for i, j in ((0, 1), (1, 2), (2, 0)):
        mid = 0.5 * (xy[tri[:, i]] + xy[tri[:, j]])
        d = 0.5 * (p[tri[:, i]] + p[tri[:, j]]) - thiem(mid[:, 0], mid[:, 1])
        s += np.sum(area / 3.0 * d * d)
    return np.sqrt(s / area.sum()) / (PE - PW)


def wave(xy, tri, exchange):
    """flow_bench's porosity: 0.3, then a small moving wave (|dphi| <= 0.003)."""
    if exchange == 0:
        return np.full(len(tri), 0.3)
    c = xy[tri].mean(axis=1)
    return 0.3 + 0.003 * np.sin(60.0 * c[:, 0] + 0.7 * exchange) * np.cos(45.0 * c[:, 1])


# The C++ solver's BoomerAMG settings (flow_solver/src/linear_solver.cpp) in PETSc's option
# names, for the "cg_amg_tuned" FEniCSx rows; "cg_amg" keeps PETSc's defaults (Falgout
# coarsening, classical interpolation, symmetric-SOR/Jacobi), what a DOLFINx user gets.
TUNED_AMG = {
    "pc_hypre_boomeramg_coarsen_type": "HMIS",
    "pc_hypre_boomeramg_interp_type": "ext+i",
    "pc_hypre_boomeramg_P_max": "4",
    "pc_hypre_boomeramg_strong_threshold": "0.25",
    "pc_hypre_boomeramg_relax_type_down": "SOR/Jacobi",
    "pc_hypre_boomeramg_relax_type_up": "backward-SOR/Jacobi",
    "pc_hypre_boomeramg_relax_type_coarse": "Gaussian-elimination",
}


def fenicsx_run(mesh, kind, exchanges, rtol, tuned=False, cold=False):
    from mpi4py import MPI
    from petsc4py import PETSc
    from darcy_problem import DarcyProblem, FlowSettings, SolverOptions
    from permeability import PermeabilityLaw

    opts = PETSc.Options()
    for key, value in TUNED_AMG.items():
        if tuned:
            opts[key] = value
        else:
            opts.delValue(key)

    settings = FlowSettings(viscosity=MU, thickness=1.0, dirichlet={"outer": PE, "well": PW},
                            permeability=PermeabilityLaw(coefficient=1e-10),
                            solver=SolverOptions(kind=kind, rtol=rtol, max_iterations=200000,
                                                 # cold: the AMG rebuilt, CG from zero
                                                 amg_rebuild_tolerance=0.0 if cold else 0.5,
                                                 warm_start=not cold))
    prob = DarcyProblem(MPI.COMM_WORLD, mesh, settings)
    prob.make_grid()
    xy = np.asarray(mesh.xy).reshape(-1, 2)
    tri = np.asarray(mesh.triangles).reshape(-1, 3)
    times, cpu, its, l2, first = [], [], [], None, None
    for x in range(exchanges):
        phi = wave(xy, tri, x)
        c0 = time.process_time()  # CPU time: see flow_bench's cpu_seconds()
        p, _ = prob.run(phi)
        c1 = time.process_time() - c0
        if x == 0:
            l2 = l2_relative(xy, tri, np.asarray(p))
            first = prob.stats["exchange_seconds"]
        else:
            times.append(prob.stats["exchange_seconds"])
            cpu.append(c1)
            its.append(prob.stats.get("iterations", 0.0))
    return l2, first, float(np.mean(times)), float(np.mean(cpu)), float(np.mean(its))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e3,1e4,1e5", help="target unknowns, comma separated")
    ap.add_argument("--exchanges", type=int, default=4, help="exchanges per solver (first = warm-up)")
    ap.add_argument("--rtol", type=float, default=1e-8, help="CG relative tolerance, both codes")
    ap.add_argument("--build", default=os.environ.get("BUILD", str(SOURCE / "build")))
    ap.add_argument("--out", default=str(SOURCE / "out" / "bench" / "flow_vs_fenicsx"))
    ap.add_argument("--mesh-cache", help="folder of cached .msh files (default OUT/meshes)")
    ap.add_argument("--fenicsx-amg", choices=("default", "tuned", "both"), default="both",
                    help="FEniCSx BoomerAMG options: PETSc's defaults, the C++ ones, or both")
    ap.add_argument("--no-direct", action="store_true", help="skip the direct solvers")
    ap.add_argument("--repeat", type=int, default=3,
                    help="processes per code and size; the table gives the best and the median")
    ap.add_argument("--refinements", default="auto",
                    help="flow_bench --refinements: L or auto (0 = plain gmsh meshes: cg_gmg coarsens them)")
    ap.add_argument("--mesh", default="",
                    help="your own .msh files (comma separated; an annulus about the origin with "
                         "tags 'well' and 'outer') instead of the generated sizes")
    ap.add_argument("--mode", choices=("warm", "cold", "both"), default="both",
                    help="warm: the coupled exchange (preconditioner kept while k changes "
                         "little, CG from the last solution), cold: the full re-solve (rebuilt, "
                         "from zero); both codes the same way")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    bench = Path(a.build) / "bin" / "flow_bench"
    if not bench.exists():
        sys.exit(f"{bench} not built: cmake --build {a.build} --target flow_bench")
    cache = Path(a.mesh_cache) if a.mesh_cache else out / "meshes"
    cache.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    files = [str(Path(m).resolve()) for m in a.mesh.split(",") if m]
    cpp_solvers = "cg_gmg,cg_sa,cg_amg"
    if not a.no_direct:
        cpp_solvers += ",direct"

    from coupling_mesh import read_msh

    # Each repeat runs the C++ side (a fresh flow_bench process) and then the FEniCSx side
    # (a fresh DarcyProblem per solver), so both see the same drift of the machine. A process
    # keeps its page placement: on this kind of VM one process can run every phase 1.4x slower
    # than the next, which is why the table reports the best and the median over processes.
    samples = {}  # (mode, code, solver, unknowns) -> list of per-process dicts
    meshes = {}
    modes = ["warm", "cold"] if a.mode == "both" else [a.mode]
    for rep in range(a.repeat):
        for mode in modes:
            t0 = time.perf_counter()
            # The ratio's C++ side stops at rtol alone, DOLFINx's rule; a second process runs
            # cg_gmg with the flux-balance rule of a coupled run (boundary fluxes balanced to
            # 1e-9), reported beside it as "cg_gmg+balance".
            cpp = []
            for label, extra, solvers in (("", ["--rtol-only"], cpp_solvers),
                                          ("+balance", [], "cg_gmg")):
                cpp_csv = out / f"cpp_{mode}{label.replace('+', '_')}_{rep}.csv"
                cmd = [str(bench), "--solvers", solvers, "--exchanges", str(a.exchanges),
                       "--rtol", str(a.rtol), "--csv", str(cpp_csv), "--mesh-cache", str(cache),
                       "--refinements", a.refinements] + extra
                cmd += ["--mesh", ",".join(files)] if files else ["--sizes", a.sizes]
                if mode == "cold":
                    cmd.append("--cold")
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
                with open(cpp_csv) as f:
                    for r in csv.DictReader(f):
                        r["solver"] += label
                        cpp.append(r)
            print(f"repeat {rep + 1}/{a.repeat} {mode}: C++ side done in "
                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
            for target in dict.fromkeys(r["target_nodes"] for r in cpp):
                levels = int(next(r["refinements"] for r in cpp if r["target_nodes"] == target))
                t = int(float(target))
                path = (files[-t - 1] if t < 0 else
                        str(cache / (f"perforation_{t}" + (f"_L{levels}" if levels else "") +
                                     ".msh")))
                if path not in meshes:
                    meshes[path] = read_msh(path)
                mesh = meshes[path]
                n = None
                for r in (r for r in cpp if r["target_nodes"] == target):
                    n = int(r["n_unknowns"])
                    samples.setdefault((mode, "C++", r["solver"], n), []).append(dict(
                        l2=float(r["l2_error"]), first=float(r["first_total_s"]),
                        per_exchange=float(r["total_s"]), cpu=float(r["cpu_s"]),
                        iterations=float(r["iterations"]), mesh=Path(path).name))
                runs = []
                if a.fenicsx_amg in ("default", "both"):
                    runs.append(("cg", False, "cg_amg"))
                if a.fenicsx_amg in ("tuned", "both"):
                    runs.append(("cg", True, "cg_amg_tuned"))
                if not a.no_direct:
                    runs.append(("direct", False, "direct"))
                for kind, tuned, label in runs:
                    l2, first, per, cpu, its = fenicsx_run(mesh, kind, a.exchanges, a.rtol, tuned,
                                                           cold=mode == "cold")
                    samples.setdefault((mode, "FEniCSx", label, n), []).append(dict(
                        l2=l2, first=first, per_exchange=per, cpu=cpu, iterations=its,
                        mesh=Path(path).name))
                    print(f"repeat {rep + 1}/{a.repeat} {mode}: FEniCSx {label} {n} unknowns: "
                          f"{per:.4f} s per exchange", file=sys.stderr)

    # One row per (code, solver, size): the best process (least wall time per exchange), the
    # median and the spread over the repeats.
    rows = []
    for (mode, code, solver, n), runs in samples.items():
        per = sorted(r["per_exchange"] for r in runs)
        best = min(runs, key=lambda r: r["per_exchange"])
        rows.append(dict(mode=mode, mesh=best["mesh"], code=code, solver=solver, unknowns=n,
                         l2=best["l2"], first=best["first"],
                         per_exchange=best["per_exchange"], median=float(np.median(per)),
                         slowest=per[-1], cpu=best["cpu"], iterations=best["iterations"],
                         repeats=len(runs)))
    rows.sort(key=lambda r: (r["mode"] != "warm", r["unknowns"], r["code"] != "C++"))

    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)

    print(f"per exchange: best / median / slowest of {a.repeat} processes; FEniCSx/C++ = best over "
          f"best (median over median)")
    print(f"{'mode':<5} {'unknowns':>9} {'code':<8} {'solver':<12} {'L2 err':>10} {'first (s)':>10} "
          f"{'best (s)':>9} {'median':>9} {'slowest':>9} {'cpu (s)':>9} {'its':>4} "
          f"{'FEniCSx/C++':>11} {'(median)':>8}")
    for r in rows:
        ratio = ratio_median = ""
        if r["code"] == "FEniCSx":
            cpp_rows = [c for c in rows if c["code"] == "C++" and c["unknowns"] == r["unknowns"]
                        and c["mode"] == r["mode"]]
            # CG rows against the fastest C++ CG solver (cg_gmg when it ran), direct to direct.
            families = ["direct"] if r["solver"] == "direct" else ["cg_gmg", "cg_sa", "cg_amg"]
            ref = next(c for f in families for c in cpp_rows if c["solver"] == f)
            ratio = f"{r['per_exchange'] / ref['per_exchange']:.2f}x"
            ratio_median = f"{r['median'] / ref['median']:.2f}x"
        print(f"{r['mode']:<5} {r['unknowns']:>9} {r['code']:<8} {r['solver']:<12} {r['l2']:>10.3e} "
              f"{r['first']:>10.4f} {r['per_exchange']:>9.4f} {r['median']:>9.4f} "
              f"{r['slowest']:>9.4f} {r['cpu']:>9.4f} {r['iterations']:>4.0f} {ratio:>11} "
              f"{ratio_median:>8}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    style = {("C++", "cg_gmg"): "D-", ("C++", "cg_gmg+balance"): "d:", ("C++", "cg_sa"): "v-", ("C++", "cg_amg"): "o-", ("C++", "direct"): "s-", ("FEniCSx", "cg_amg"): "o--",
             ("FEniCSx", "cg_amg_tuned"): "^--", ("FEniCSx", "direct"): "s--"}
    for mode in modes:
        for key, fmt in style.items():
            sel = [r for r in rows if (r["code"], r["solver"]) == key and r["mode"] == mode]
            if sel:
                ax.loglog([r["l2"] for r in sel], [r["per_exchange"] for r in sel], fmt,
                          label=f"{key[0]} {key[1]} ({mode})", alpha=1.0 if mode == "warm" else 0.5)
    ax.set_xlabel("relative L2 pressure error against Thiem")
    ax.set_ylabel("time per exchange (s), refresh + solve (warm) / full re-solve (cold)")
    ax.invert_xaxis()
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title("Perforation mesh, steady Darcy: C++ vs FEniCSx")
    fig.tight_layout()
    fig.savefig(out / "speed_vs_error.png", dpi=120)
    load_after = os.getloadavg()
    print(f"load average (1, 5, 15 min) before: {load_before[0]:.2f} {load_before[1]:.2f} "
          f"{load_before[2]:.2f}, after: {load_after[0]:.2f} {load_after[1]:.2f} "
          f"{load_after[2]:.2f}")
    print(f"wrote {out / 'results.csv'} and {out / 'speed_vs_error.png'}")


if __name__ == "__main__":
    main()
