#!/usr/bin/python3
"""darcy_fenicsx.py: the FEniCSx (DOLFINx 0.5.2) reference fluid participant of sandcosim.

Steady Darcy flow -div( k/mu grad p ) = 0 with P1 pressure and DG0 permeability from the
porosity, the same laws, bounds, boundary conditions and mesh as the C++ flow_solver, so the two
can be compared to round-off. Run it through the wrapper build/bin/flow_fenicsx, which sets
PYTHONPATH and, with --np K, starts it under mpirun.

Sample runs:
    flow_fenicsx --standalone cases/radial_well/case.toml --out /tmp/fx
    flow_fenicsx --np 2 --standalone CASE --out DIR --solver cg --porosity phi.npy
    flow_fenicsx --cosim ipc:///abs/out/cosim.ipc --name fluid --case /abs/case.toml --out /abs/out

Modes:
 1. --standalone CASE: solve once for the case's [flow.porosity] (uniform, layers or hdf5, as
    flow_solver --standalone), or --uniform-porosity X, or a given field (--porosity FILE:
    .npy, .txt or .h5 dataset "porosity", per triangle in mesh order), write
    DIR/flow_fenicsx.h5 (and, with --xdmf, DIR/flow_fenicsx_fields.xdmf for ParaView) and
    print a summary.
 2. --cosim ENDPOINT: the coupling dialog of coupler/PROTOCOL.md (HELLO, MESH, then a
    PRESSURE for each POROSITY, BYE). Rank 0 talks; the other ranks follow its commands.
Exit status: 0 done, 2 bad input (the message names the file, key and value), 3 solver or
protocol failure.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from fenicsx_output import write_h5, write_xdmf  # noqa: E402


def parse_args(argv):
    p = argparse.ArgumentParser(prog="flow_fenicsx", description=__doc__.splitlines()[0])
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--standalone", metavar="CASE", help="solve once for a given porosity")
    mode.add_argument("--cosim", metavar="ENDPOINT", help="join a cosim run at ENDPOINT")
    p.add_argument("--case", help="the case file (participant mode)")
    p.add_argument("--name", default="fluid", help="participant name (participant mode)")
    p.add_argument("--keys", help="CURVE key folder: NAME.key and cosim.pub (cosim passes it)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--mesh", help=".msh file to use instead of the case's [flow.mesh]")
    p.add_argument("--solver", choices=("direct", "cg", "cg_jacobi", "auto"),
                   help="override flow.solver.type (cg = CG + BoomerAMG)")
    p.add_argument("--rtol", type=float, help="CG relative tolerance (overrides the case)")
    p.add_argument("--porosity", help="porosity per triangle: .npy, .txt or .h5 (standalone)")
    p.add_argument("--uniform-porosity", type=float, help="uniform porosity (standalone)")
    p.add_argument("--xdmf", action="store_true", 
                   help="also write DIR/flow_fenicsx_fields.xdmf (+ .h5)")
    args = p.parse_args(argv)
    if args.cosim and not args.case:
        p.error("--cosim needs --case")
    return args


class InputError(Exception):
    pass


def read_porosity_file(path, n_triangles):
    if not os.path.isfile(path):
        raise InputError(f"{path}: porosity file not found")
    if path.endswith(".npy"):
        phi = np.load(path)
    elif path.endswith((".h5", ".hdf5")):
        import h5py
        with h5py.File(path, "r") as f:
            if "porosity" not in f:
                raise InputError(f"{path}: no dataset 'porosity'")
            phi = f["porosity"][...]
    else:
        phi = np.loadtxt(path)
    phi = np.asarray(phi, dtype=np.float64).ravel()
    if phi.size != n_triangles:
        raise InputError(f"{path}: {phi.size} porosity values, the mesh has {n_triangles} "
                         "triangles")
    return phi


def setup(comm, args, case_path):
    """Reads the case and builds the mesh on rank 0, shares the settings, builds the problem.
    Returns (problem, FlowCase or None, mesh source or None); FlowCase only on rank 0."""
    from darcy_problem import DarcyProblem
    from flow_case import build_mesh, read_flow_case

    payload = None
    mesh = flow_case = source = None
    if comm.rank == 0:
        try:
            flow_case = read_flow_case(case_path, args.solver)
            if args.rtol is not None:
                flow_case.settings.solver.rtol = args.rtol
            flow_case.settings.solver.auto_threshold = flow_case.auto_threshold
            mesh, source, standalone_phi = build_mesh(
                flow_case, args.out, args.mesh,
                with_porosity=bool(args.standalone) and not args.porosity
                and args.uniform_porosity is None)
            flow_case.standalone_porosity = standalone_phi
            payload = ("ok", flow_case.settings)
        except Exception as e:  # every rank must learn about it, or the others hang
            known = (ValueError, KeyError, FileNotFoundError, InputError)
            try:
                from sandcosim.case_file import CaseError
                known = known + (CaseError,)
            except ImportError:
                pass
            payload = ("error", str(e) if isinstance(e, known) else f"{type(e).__name__}: {e}")
    status, value = comm.bcast(payload, root=0)
    if status == "error":
        raise InputError(value)
    problem = DarcyProblem(comm, mesh, value)
    try:
        problem.make_grid()
        err = None
    except (ValueError, KeyError) as e:
        err = str(e)
    errs = comm.allgather(err)
    if any(errs):
        raise InputError(next(e for e in errs if e))
    return problem, flow_case, source


def run_standalone(comm, args):
    problem, flow_case, source = setup(comm, args, args.standalone)
    phi = None
    payload = None
    if comm.rank == 0:
        try:
            if args.porosity:
                phi = read_porosity_file(args.porosity, problem.n_triangles)
            elif args.uniform_porosity is not None:
                phi = np.full(problem.n_triangles, float(args.uniform_porosity))
            else:
                phi = flow_case.standalone_porosity
        except (InputError, ValueError) as e:
            payload = str(e)
    payload = comm.bcast(payload, root=0)
    if payload:
        raise InputError(payload)
    # The porosity is checked on rank 0 before the broadcast, so a bad field fails everywhere.
    from permeability import PorosityError
    err = None
    if comm.rank == 0:
        try:
            problem.settings.permeability(phi)
        except (PorosityError, ValueError) as e:
            err = f"{args.porosity or 'flow.porosity'}: {e}"
    err = comm.bcast(err, root=0)
    if err:
        raise InputError(err)

    pressure, flux = problem.run(phi)
    stats = dict(problem.stats)
    permeability = problem.permeability_original()  # collective
    if args.xdmf:
        write_xdmf(os.path.join(args.out, "flow_fenicsx_fields.xdmf"), problem)
    if comm.rank == 0:
        write_h5(os.path.join(args.out, "flow_fenicsx.h5"), problem, phi, permeability, pressure,
                 stats, source)
        cm = problem.coupling_mesh
        print(f"flow_fenicsx: mesh {source}: {cm.n_nodes} nodes, {cm.n_triangles} triangles, "
              f"hash {cm.hash_hex()}, {comm.size} rank(s)")
        print(f"  solver {problem.solver_kind}: {int(stats['iterations'])} iterations,"
              f" relative residual {stats['residual']:.3e}, {stats['solve_seconds']:.3f} s")
        print(f"  pressure {pressure.min():.6g} .. {pressure.max():.6g} Pa")
        for name, q in zip(cm.tag_names, flux):
            print(f"  flux {name}: {q:.12g} m^3/s")
        print(f"  mass balance (sum of fluxes): {flux.sum():.3e} m^3/s")
        print(f"  wrote {os.path.join(args.out, 'flow_fenicsx.h5')}")


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        from mpi4py import MPI
        import dolfinx  # noqa: F401
    except ImportError as e:
        print(f"flow_fenicsx: DOLFINx is not available ({e})", file=sys.stderr)
        return 77
    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        os.makedirs(args.out, exist_ok=True)
    comm.barrier()
    try:
        if args.standalone:
            run_standalone(comm, args)
        else:
            from fenicsx_participant import run_participant
            return run_participant(comm, args, setup)
    except InputError as e:
        if comm.rank == 0:
            print(f"flow_fenicsx: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:  # raised on every rank alike (a collective solve failed)
        print(f"flow_fenicsx (rank {comm.rank}): {e}", file=sys.stderr)
        return 3
    except BaseException:
        # Anything else may have hit one rank only, while the others wait in a collective or
        # for a command: end them all rather than hang in MPI_Finalize.
        import traceback
        traceback.print_exc()
        sys.stderr.flush()
        if comm.size > 1:
            comm.Abort(3)
        return 3
    return 0


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    sys.exit(status)
