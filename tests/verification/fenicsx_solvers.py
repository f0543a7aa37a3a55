#!/usr/bin/python3
"""The FEniCSx model's linear solvers agree, and the AMG hierarchy is reused only while k stays
near the k it was built for (flow.solver.amg_rebuild_tolerance, as the C++ solver):
  * direct (MUMPS), cg (CG + BoomerAMG) and cg_jacobi give the same pressure on a
    heterogeneous field, to 1e-7 of the pressure span at rtol 1e-12;
  * every CG solve meets ||b - A x|| <= rtol ||b_free|| (the reported residual);
  * a porosity change that moves ln k by less than the tolerance reuses the preconditioner
    (and still converges to the same answer as a direct solve); a larger one rebuilds it.
Skipped (77) when dolfinx cannot be imported.
"""

import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cross_check"))
import fenicsx_common as fc  # noqa: E402

RTOL = 1e-12


def make_problem(kind, mesh):
    from mpi4py import MPI

    from darcy_problem import DarcyProblem, FlowSettings, SolverOptions
    from permeability import PermeabilityLaw

    settings = FlowSettings(dirichlet={"outer": 2.0e6, "well": 1.0e5},
                            permeability=PermeabilityLaw(coefficient=1e-10, floor=1e-15,
                                                         cap=1e-9),
                            solver=SolverOptions(kind=kind, rtol=RTOL,
                                                 amg_rebuild_tolerance=0.5))
    problem = DarcyProblem(MPI.COMM_WORLD, mesh, settings)
    problem.make_grid()
    return problem


class Solvers(fc.Case):
    @classmethod
    def setUpClass(cls):
        from perforation_mesh import PerforationSpec, generate_perforation_mesh

        cls.mesh = generate_perforation_mesh(PerforationSpec(size_well=0.0015, size_outer=0.01))
        cls.phi = fc.heterogeneous_porosity(cls.mesh.centroids())

    def test_direct_cg_jacobi_agree(self):
        import numpy as np

        p_direct, q_direct = make_problem("direct", self.mesh).run(self.phi)
        span = p_direct.max() - p_direct.min()
        for kind in ("cg", "cg_jacobi"):
            problem = make_problem(kind, self.mesh)
            p, q = problem.run(self.phi)
            dp = np.abs(p - p_direct).max() / span
            print(f"  {kind}: {int(problem.stats['iterations'])} iterations, residual "
                  f"{problem.stats['residual']:.2e}, max|dp|/span {dp:.2e}")
            self.assertLessEqual(problem.stats["residual"], RTOL)
            # rtol 1e-12 on a system with a 1e6 permeability contrast: the pressure error is
            # bounded by cond(A) * rtol, observed ~1e-10
            self.assertLessEqual(dp, 1e-7)
            self.assertLessEqual(np.abs(q - q_direct).max() / np.abs(q_direct).max(), 1e-6)

    def test_amg_reuse(self):
        import numpy as np

        problem = make_problem("cg", self.mesh)
        problem.run(self.phi)
        self.assertEqual(problem.stats["setup_reused"], 0.0)
        # a small change (ln k moves by < 0.5): reused, and still the right answer
        phi2 = np.clip(self.phi * 1.02, 0.0, 1.0)
        p2, _ = problem.run(phi2)
        self.assertEqual(problem.stats["setup_reused"], 1.0)
        self.assertLessEqual(problem.stats["residual"], RTOL)
        p_ref, _ = make_problem("direct", self.mesh).run(phi2)
        self.assertLessEqual(np.abs(p2 - p_ref).max() / (p_ref.max() - p_ref.min()), 1e-7)
        # a large change: rebuilt
        problem.run(np.clip(self.phi * 0.5, 0.0, 1.0))
        self.assertEqual(problem.stats["setup_reused"], 0.0)


if __name__ == "__main__":
    fc.skip_unless()
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
