#!/usr/bin/python3
"""The maps between the original (.msh) numbering and DOLFINx's, on 1 and 2 MPI ranks.

DOLFINx renumbers (and partitions) cells and nodes, so a porosity that arrives in .msh triangle
order and a pressure that must leave in .msh node order both go through index maps. The mesh is
a gmsh annulus, which DOLFINx reorders non-trivially (checked: a map that is the identity would
make this test meaningless), and the fields vary on the element scale, so any wrong map shows:
  * porosity: phi_e = f(centroid of original triangle e) with a short wavelength, contrasts and
    exact 0 / 1 values; every local DOLFINx cell (owned and ghost) must carry
    k/mu = law(f(its own midpoint))/mu, i.e. the permeability landed on the right geometric
    cell; and the gathered permeability must equal law(phi) in original order;
  * pressure: a P1 field interpolated from g(x, y) must come out, in original node order, as
    g(xy of the original node);
  * Dirichlet: after a solve every node of "outer" / "well" holds its pressure exactly.
Skipped (exit 77) when dolfinx cannot be imported.
"""

import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cross_check"))
import fenicsx_common as fc  # noqa: E402


def porosity_at(xy):
    import numpy as np

    x, y = xy[:, 0], xy[:, 1]
    phi = 0.5 + 0.45 * np.sin(41.0 * x + 3.0 * y) * np.cos(29.0 * y - 2.0 * x)
    phi = np.where(x > 0.6, 1.0, phi)  # exact 1: capped
    return np.where(y > 0.7, 0.0, phi)  # exact 0: floored


def nodal_field(xy):
    return 1.0e5 * (1.0 + 3.0 * xy[:, 0] - 2.0 * xy[:, 1] ** 2 + xy[:, 0] * xy[:, 1])


def worker(msh_path):
    """Runs on every rank; raises AssertionError (exit 1) on the first wrong value."""
    import numpy as np
    from mpi4py import MPI

    import dolfinx.mesh
    from coupling_mesh import read_msh
    from darcy_problem import DarcyProblem, FlowSettings
    from permeability import PermeabilityLaw

    comm = MPI.COMM_WORLD
    cm = read_msh(msh_path) if comm.rank == 0 else None
    law = PermeabilityLaw(law="kozeny_carman", coefficient=1e-10, floor=1e-16, cap=1e-9)
    mu = 2.0e-3
    settings = FlowSettings(viscosity=mu, dirichlet={"outer": 3.0e6, "well": 1.0e5},
                            permeability=law)
    problem = DarcyProblem(comm, cm, settings)
    problem.make_grid()
    msh = problem.mesh
    tdim = msh.topology.dim

    # The renumbering is real (else a wrong map could pass unnoticed).
    n_local = len(problem.cell_original)
    moved = np.count_nonzero(problem.cell_original != np.arange(n_local))
    assert comm.allreduce(moved, op=MPI.SUM) > 0, "DOLFINx did not renumber cells"
    n_owned_dofs = problem.n_owned_dofs
    moved = np.count_nonzero(problem.dof_original[:n_owned_dofs] != np.arange(n_owned_dofs))
    assert comm.allreduce(moved, op=MPI.SUM) > 0, "DOLFINx did not renumber nodes"

    # Porosity in: the value on each DOLFINx cell is the one of its own geometric position.
    phi = porosity_at(cm.centroids()) if comm.rank == 0 else None
    problem.set_porosity(phi)
    cells = np.arange(n_local, dtype=np.int32)
    mid = dolfinx.mesh.compute_midpoints(msh, tdim, cells)[:, :2]
    expected = law(porosity_at(mid)) / mu
    got = problem.k_over_mu.x.array[problem.Q.dofmap.list.array[cells]]
    rel = np.abs(got - expected) / expected
    # midpoint and centroid are the same point computed in another order: 1e-9 covers the
    # round-off through the steep sin/cos and the k law
    assert rel.max() <= 1e-9, f"rank {comm.rank}: k/mu on the wrong cell, rel error {rel.max()}"
    assert np.ptp(np.log10(got)) > 5 or comm.size > 1, "the field has too little contrast"
    k_orig = problem.permeability_original()
    if comm.rank == 0:
        # k/mu * mu: one rounding each way
        err = np.abs(k_orig - law(phi)) / law(phi)
        assert err.max() <= 1e-15, f"permeability_original is not in .msh order ({err.max()})"

    # Pressure out: nodal values of g come back as g at the original nodes.
    problem.p.interpolate(lambda pts: nodal_field(pts[:2].T))
    p_orig = problem.pressure_original()
    if comm.rank == 0:
        want = nodal_field(cm.xy)
        err = np.abs(p_orig - want).max() / np.abs(want).max()
        assert err <= 1e-13, f"pressure_original is not in .msh node order (error {err})"

    # Dirichlet values on the original boundary nodes after a real solve.
    problem.assemble_system()
    problem.solve()
    p_orig = problem.pressure_original()
    if comm.rank == 0:
        for name, value in settings.dirichlet.items():
            nodes = cm.tag_nodes(cm.tag_index(name))
            assert np.all(p_orig[nodes] == value), f"boundary '{name}' does not hold {value}"
        print(f"index maps OK on {comm.size} rank(s): {cm.n_nodes} nodes, "
              f"{cm.n_triangles} triangles")


class IndexMaps(fc.Case):
    @classmethod
    def setUpClass(cls):
        from annulus_mesh import write_annulus

        cls.msh = os.path.join(tempfile.mkdtemp(prefix="fxmaps"), "annulus.msh")
        write_annulus(cls.msh, 0.05, r_w=0.1, r_e=1.0, well_h=0.02)

    def _run(self, n):
        r = fc.mpirun(n, [sys.executable, os.path.abspath(__file__), "--worker", self.msh],
                      timeout=240)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn(f"index maps OK on {n} rank(s)", r.stdout)

    def test_one_rank(self):
        self._run(1)

    def test_two_ranks(self):
        self._run(2)


if __name__ == "__main__":
    if "--worker" in sys.argv:
        try:
            worker(sys.argv[sys.argv.index("--worker") + 1])
        except BaseException:
            import traceback
            from mpi4py import MPI
            traceback.print_exc()
            sys.stderr.flush()
            MPI.COMM_WORLD.Abort(1)  # the other ranks may wait in a collective: end them too
        sys.exit(0)
    fc.skip_unless()
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
