#!/usr/bin/python3
"""Verification of the FEniCSx Darcy model against the Thiem solution (steady radial flow to a
well): on r_w <= r <= r_e with p(r_w) = p_w and p(r_e) = p_e and constant k,
    p(r) = p_w + (p_e - p_w) ln(r / r_w) / ln(r_e / r_w),
    Q = 2 pi t (k / mu) (p_e - p_w) / ln(r_e / r_w)   (into the well, out of the domain there).

On the graded perforation mesh (the one the C++ solver generates), refined three times by
halving both element sizes, P1 must show:
  * L2 pressure error falling at rate 2 (observed log2 ratios within [1.8, 2.3]);
  * the well flux converging to Q (error falling, at least at rate 1.5) and the two boundary
    fluxes balancing to solver round-off;
  * the same L2 error on 2 MPI ranks as on one (the parallel assembly and the index maps).
Skipped (exit 77) when dolfinx cannot be imported.
"""

import json
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cross_check"))
import fenicsx_common as fc  # noqa: E402

R_W, R_E = 0.01, 0.1  # m
P_W, P_E = 1.0e5, 2.0e6  # Pa
K, MU, T = 1.0e-12, 1.0e-3, 0.5  # m^2, Pa s, m
LEVELS = [(0.002, 0.02), (0.001, 0.01), (0.0005, 0.005)]  # (size_well, size_outer), m


def solve_level(level, solver="direct"):
    """Runs on every rank of COMM_WORLD; returns (n_nodes, L2 error, flux per tag)."""
    import numpy as np
    import ufl
    from mpi4py import MPI

    import dolfinx.fem
    from darcy_problem import DarcyProblem, FlowSettings, SolverOptions
    from perforation_mesh import PerforationSpec, generate_perforation_mesh
    from permeability import PermeabilityLaw

    comm = MPI.COMM_WORLD
    h_w, h_e = LEVELS[level]
    mesh = None
    if comm.rank == 0:
        mesh = generate_perforation_mesh(PerforationSpec(outer_radius=R_E, well_radius=R_W,
                                                         size_well=h_w, size_outer=h_e))
    settings = FlowSettings(viscosity=MU, thickness=T, dirichlet={"outer": P_E, "well": P_W},
                            permeability=PermeabilityLaw(law="constant", value=K),
                            solver=SolverOptions(kind=solver, rtol=1e-12))
    problem = DarcyProblem(comm, mesh, settings)
    problem.make_grid()
    n = problem.n_triangles
    problem.run(np.full(n, 0.3) if comm.rank == 0 else None)

    x = ufl.SpatialCoordinate(problem.mesh)
    r = ufl.sqrt(x[0] ** 2 + x[1] ** 2)
    exact = P_W + (P_E - P_W) * ufl.ln(r / R_W) / np.log(R_E / R_W)
    err2 = dolfinx.fem.form((problem.p - exact) ** 2 * ufl.dx(metadata={"quadrature_degree": 6}))
    e = np.sqrt(comm.allreduce(dolfinx.fem.assemble_scalar(err2), op=MPI.SUM))
    tags = problem.coupling_mesh.tag_names if comm.rank == 0 else None
    tags = comm.bcast(tags, root=0)
    return problem.n_nodes, float(e), dict(zip(tags, map(float, problem.flux)))


class Thiem(fc.Case):
    def test_convergence(self):
        import numpy as np

        q_exact = 2 * np.pi * T * (K / MU) * (P_E - P_W) / np.log(R_E / R_W)
        results = [solve_level(i) for i in range(len(LEVELS))]
        errors = [e for _, e, _ in results]
        flux_err = [abs(q["well"] - q_exact) / q_exact for _, _, q in results]
        for (n, e, q), fe in zip(results, flux_err):
            print(f"  {n:6d} nodes: L2 error {e:.4e} Pa m, well flux {q['well']:.8e} m^3/s "
                  f"(exact {q_exact:.8e}, rel error {fe:.3e}), outer {q['outer']:.8e}")
            # reactions of a converged direct solve sum to zero up to round-off
            self.assertLessEqual(abs(q["well"] + q["outer"]) / q_exact, 1e-10)
        rates = [np.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
        flux_rates = [np.log2(flux_err[i] / flux_err[i + 1]) for i in range(len(errors) - 1)]
        print(f"  L2 rates {rates}, flux rates {flux_rates}")
        for rate in rates:
            # P1 in L2: 2; the band allows for the unstructured mesh's irregular refinement
            self.assertGreaterEqual(rate, 1.8)
            self.assertLessEqual(rate, 2.3)
        for rate in flux_rates:
            # observed 2.0; 1.5 leaves room for the mesh's irregular refinement
            self.assertGreaterEqual(rate, 1.5)
        self.__class__.serial_level1 = errors[1]

    def test_two_ranks_same_error(self):
        import numpy as np

        n, e1, q1 = solve_level(1, solver="cg")
        r = fc.mpirun(2, [sys.executable, os.path.abspath(__file__), "--worker", "1"],
                      timeout=240)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("{")][-1]
        got = json.loads(line)
        print(f"  1 rank: {e1:.10e}, 2 ranks: {got['error']:.10e}")
        self.assertEqual(got["n_nodes"], n)
        # CG to rtol 1e-12 on both; the L2 error (~1e2 Pa m) is unchanged far below 1e-8
        self.assertLessEqual(abs(got["error"] - e1) / e1, 1e-8)
        self.assertLessEqual(abs(got["flux"]["well"] - q1["well"]) / q1["well"], 1e-8)
        self.assertTrue(np.isfinite(got["error"]))


if __name__ == "__main__":
    if "--worker" in sys.argv:
        from mpi4py import MPI
        try:
            n, e, q = solve_level(int(sys.argv[sys.argv.index("--worker") + 1]), solver="cg")
        except BaseException:
            import traceback
            traceback.print_exc()
            sys.stderr.flush()
            MPI.COMM_WORLD.Abort(1)  # the other ranks may wait in a collective: end them too
        if MPI.COMM_WORLD.rank == 0:
            print(json.dumps({"n_nodes": n, "error": e, "flux": q}))
        sys.exit(0)
    fc.skip_unless()
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
