"""Steady Darcy flow, -div( k/mu grad p ) = 0, on DOLFINx 0.5.2: the FEniCSx reference model.

P1 pressure, DG0 permeability, Dirichlet pressure on tagged boundaries, zero flux elsewhere.
The phases of a solve are the methods, called in this order:
    make_grid -> set_porosity -> assemble_system -> solve -> compute_fluxes
Fields cross the program boundary in original (.msh) order only; the maps to and from DOLFINx's
numbering are built in make_grid. Rank 0 holds the CouplingMesh and the original-order arrays;
the other ranks hold None there.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

import dolfinx
import dolfinx.fem
import dolfinx.fem.petsc
import dolfinx.mesh

from coupling_mesh import CouplingMesh
from permeability import PermeabilityLaw


SOLVER_KINDS = ("direct", "cg", "cg_jacobi", "auto")


@dataclasses.dataclass
class SolverOptions:
    # "direct": LU (MUMPS); "cg": CG + hypre BoomerAMG; "cg_jacobi": CG + Jacobi;
    # "auto": direct below auto_threshold unknowns, cg above (as the C++ solver)
    kind: str = "direct"
    rtol: float = 1.0e-10  # CG: required ||b - A x|| / ||b|| over the free rows
    max_iterations: int = 5000
    auto_threshold: int = 50000
    amg_rebuild_tolerance: float = 0.5  # cg: rebuild the AMG when max |ln(k/k_setup)| exceeds it
    warm_start: bool = True  # cg: start from the last solution (False: from zero, the bench's cold mode)

    def __post_init__(self):
        if self.kind not in SOLVER_KINDS:
            raise ValueError(f"solver '{self.kind}' is not one of {', '.join(SOLVER_KINDS)}")


@dataclasses.dataclass
class FlowSettings:
    viscosity: float = 1.0e-3  # Pa s
    thickness: float = 1.0  # m, out-of-plane
    dirichlet: dict = dataclasses.field(default_factory=dict)  # tag name -> Pa
    permeability: PermeabilityLaw = dataclasses.field(default_factory=PermeabilityLaw)
    solver: SolverOptions = dataclasses.field(default_factory=SolverOptions)


class DarcyProblem:
    def __init__(self, comm: MPI.Comm, mesh: CouplingMesh | None, settings: FlowSettings):
        self.comm = comm
        self.rank = comm.rank
        self.coupling_mesh = mesh if self.rank == 0 else None
        self.settings = settings
        self.stats = {}
        self._A = None
        self._A0 = None
        self.a = None
        self._ksp = None
        self._k_setup = None  # k/mu the preconditioner was built for

    # -- make_grid ----------------------------------------------------------------------------
    def make_grid(self):
        """Distributes the mesh and builds the original <-> DOLFINx index maps."""
        comm = self.comm
        cm = self.coupling_mesh
        if self.rank == 0:
            cells = cm.triangles.astype(np.int64)
            x = cm.xy
            sizes = (cm.n_nodes, cm.n_triangles, cm.n_tags)
        else:
            cells = np.zeros((0, 3), dtype=np.int64)
            x = np.zeros((0, 2), dtype=np.float64)
            sizes = None
        self.n_nodes, self.n_triangles, self.n_tags = comm.bcast(sizes, root=0)
        domain = ufl.Mesh(ufl.VectorElement("Lagrange", ufl.triangle, 1))
        self.mesh = dolfinx.mesh.create_mesh(comm, cells, x, domain)
        msh = self.mesh
        tdim = msh.topology.dim

        self.V = dolfinx.fem.FunctionSpace(msh, ("CG", 1))
        self.Q = dolfinx.fem.FunctionSpace(msh, ("DG", 0))

        # Cells: every local cell (owned and ghost) knows its original triangle index.
        n_local_cells = (msh.topology.index_map(tdim).size_local
                         + msh.topology.index_map(tdim).num_ghosts)
        self.cell_original = np.asarray(msh.topology.original_cell_index, dtype=np.int64)
        assert len(self.cell_original) == n_local_cells
        q_dofs = self.Q.dofmap.list.array.reshape(-1, 1)[:, 0]
        # DG0 dof of local cell c is q_dofs[c]; so dof -> original triangle:
        self.kdof_original = np.empty(len(q_dofs), dtype=np.int64)
        self.kdof_original[q_dofs] = self.cell_original

        # Nodes: P1 dofs and geometry nodes list a cell's vertices in the same order, and the
        # geometry node knows its input (original) index.
        geo = msh.geometry.dofmap.array.reshape(-1, 3)[:n_local_cells]
        dofs = self.V.dofmap.list.array.reshape(-1, 3)[:n_local_cells]
        input_index = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)
        imap = self.V.dofmap.index_map
        n_dofs_local = imap.size_local + imap.num_ghosts
        self.dof_original = np.full(n_dofs_local, -1, dtype=np.int64)
        self.dof_original[dofs.ravel()] = input_index[geo.ravel()]
        assert np.all(self.dof_original >= 0), "a P1 dof is not a vertex of any local cell"
        self.n_owned_dofs = imap.size_local

        self.p = dolfinx.fem.Function(self.V, name="pressure")  # Pa
        self.k_over_mu = dolfinx.fem.Function(self.Q, name="k_over_mu")  # m^2/(Pa s)
        self._make_dirichlet()

    def _make_dirichlet(self):
        """Constrained nodes are chosen on rank 0 from the original boundary edges, with the C++
        rule (flow::DarcySystem): a node on two Dirichlet tags belongs to the first one listed,
        takes its pressure and reports its reaction to it. Each rank then constrains the local
        dofs of those nodes, so the choice does not depend on the partition."""
        s = self.settings
        if self.rank == 0:
            cm = self.coupling_mesh
            node_value = np.full(cm.n_nodes, np.nan)
            node_tag = np.full(cm.n_nodes, -1, dtype=np.int32)
            for name, value in s.dirichlet.items():  # dicts keep the case's order
                t = cm.tag_index(name)
                nodes = cm.tag_nodes(t)
                nodes = nodes[node_tag[nodes] < 0]
                node_value[nodes] = float(value)
                node_tag[nodes] = t
            payload = (node_value, node_tag)
        else:
            payload = None
        node_value, node_tag = self.comm.bcast(payload, root=0)
        self.node_tag = node_tag  # original node -> Dirichlet tag index, -1 if free
        self.dirichlet_tags = sorted(set(int(t) for t in node_tag[node_tag >= 0]))
        if not self.dirichlet_tags:
            raise ValueError("no Dirichlet boundary: the pressure is defined only up to a "
                             "constant (name at least one tag with a pressure)")
        local_values = node_value[self.dof_original]
        constrained = np.flatnonzero(~np.isnan(local_values)).astype(np.int32)
        self.p_bc = dolfinx.fem.Function(self.V)
        self.p_bc.x.array[:] = 0.0
        self.p_bc.x.array[constrained] = local_values[constrained]
        self.bcs = [dolfinx.fem.dirichletbc(self.p_bc, constrained)]
        # owned constrained dofs in PETSc's global numbering (owned dofs are contiguous)
        imap = self.V.dofmap.index_map
        owned = constrained[constrained < imap.size_local]
        self._bc_rows = (imap.local_range[0] + owned).astype(PETSc.IntType)
        self.n_free = self.n_nodes - int(np.count_nonzero(node_tag >= 0))
        self.solver_kind = s.solver.kind
        if self.solver_kind == "auto":
            self.solver_kind = "direct" if self.n_free < s.solver.auto_threshold else "cg"

    # -- set_porosity -------------------------------------------------------------------------
    def set_porosity(self, porosity_original):
        """porosity_original: per triangle in original order, on rank 0 (ignored elsewhere)."""
        if self.rank == 0:
            phi = np.asarray(porosity_original, dtype=np.float64)
            if phi.shape != (self.n_triangles,):
                raise ValueError(f"porosity has {phi.size} values, the mesh has "
                                 f"{self.n_triangles} triangles")
        else:
            phi = np.empty(self.n_triangles, dtype=np.float64)
        # Every rank needs the values of its owned and ghost cells; one broadcast of n_triangles
        # doubles is cheaper than building a scatter pattern for it.
        self.comm.Bcast(phi, root=0)
        k = self.settings.permeability(phi)
        self.k_over_mu.x.array[:] = k[self.kdof_original] / self.settings.viscosity
        self.porosity = phi

    # -- assemble_system ----------------------------------------------------------------------
    def _make_forms(self):
        """Compiled once; k/mu is a coefficient refreshed in place."""
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        zero = dolfinx.fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self.a = dolfinx.fem.form(ufl.inner(self.k_over_mu * ufl.grad(u), ufl.grad(v)) * ufl.dx)
        self.L = dolfinx.fem.form(ufl.inner(zero, v) * ufl.dx)

    def assemble_system(self):
        """One assembly of the unconstrained A0, b0 (kept for the reactions); the constrained
        A, b are a copy with the Dirichlet rows and columns eliminated (PETSc
        MatZeroRowsColumns: b -= A0[:, c] p_c, identity rows), so A stays symmetric."""
        if self.a is None:
            self._make_forms()
        t0 = time.perf_counter()
        if self._A0 is None:
            self._A0 = dolfinx.fem.petsc.assemble_matrix(self.a)
            self.b0 = dolfinx.fem.petsc.create_vector(self.L)
        else:  # the pattern is kept; only values are refreshed
            self._A0.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(self._A0, self.a)
        self._A0.assemble()
        with self.b0.localForm() as b_local:
            b_local.set(0.0)
        dolfinx.fem.petsc.assemble_vector(self.b0, self.L)
        self.b0.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        if self._A is None:
            self._A = self._A0.duplicate(copy=True)
        else:
            self._A0.copy(self._A, structure=PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
        self.b = self.b0.copy()
        self._A.zeroRowsColumns(self._bc_rows, diag=1.0, x=self.p_bc.vector, b=self.b)
        self.stats["assemble_seconds"] = time.perf_counter() - t0

    # -- solve --------------------------------------------------------------------------------
    def _make_ksp(self):
        ksp = PETSc.KSP().create(self.comm)
        ksp.setOperators(self._A)
        pc = ksp.getPC()
        if self.solver_kind == "direct":
            ksp.setType("preonly")
            pc.setType("lu")
            pc.setFactorSolverType("mumps")
        else:
            ksp.setType("cg")
            if self.solver_kind == "cg":
                pc.setType("hypre")
                pc.setHYPREType("boomeramg")
            else:
                pc.setType("jacobi")
            # The C++ criterion, ||b - A x|| <= rtol ||b_free||, as an absolute tolerance on
            # the true residual (PETSc's CG would otherwise test the preconditioned one).
            ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
            # Warm start from the previous window (or from zero: the bench's full re-solve).
            ksp.setInitialGuessNonzero(bool(self.settings.solver.warm_start))
        ksp.setFromOptions()
        return ksp

    def _free_rhs_norm(self):
        """||b|| over the free rows: the norm of the C++ reduced right-hand side."""
        b = self.b.array_r.copy()
        owned_tag = self.node_tag[self.dof_original[: self.n_owned_dofs]]
        b[owned_tag >= 0] = 0.0
        return np.sqrt(self.comm.allreduce(float(b @ b), op=MPI.SUM))

    def solve(self):
        t0 = time.perf_counter()
        opts = self.settings.solver
        if self._ksp is None:
            self._ksp = self._make_ksp()
        else:
            self._ksp.setOperators(self._A)
        bnorm = self._free_rhs_norm()
        if self.solver_kind != "direct":
            self._ksp.setTolerances(rtol=1.0e-300, atol=opts.rtol * bnorm,
                                    max_it=opts.max_iterations)
            # constrained entries of the start vector take their boundary values
            dolfinx.fem.petsc.set_bc(self.p.vector, self.bcs)
            # As the C++ solver: keep the preconditioner while k stays near the k it was built
            # for (a log measure: k spans orders of magnitude).
            k = self.k_over_mu.x.array
            rebuild = self._k_setup is None
            if not rebuild:
                change = float(np.max(np.abs(np.log(k / self._k_setup)))) if len(k) else 0.0
                rebuild = self.comm.allreduce(change, op=MPI.MAX) > opts.amg_rebuild_tolerance
            if rebuild:
                self._k_setup = k.copy()
            self._ksp.getPC().setReusePreconditioner(not rebuild)
            self.stats["setup_reused"] = 0.0 if rebuild else 1.0
        self._ksp.solve(self.b, self.p.vector)
        self.p.x.scatter_forward()
        reason = self._ksp.getConvergedReason()
        r = self.b.duplicate()
        self._A.mult(self.p.vector, r)
        r.axpy(-1.0, self.b)
        residual = r.norm() / bnorm if bnorm > 0 else r.norm()
        if reason < 0:
            raise RuntimeError(f"linear solver {self.solver_kind} did not converge (PETSc "
                               f"reason {reason}, {self._ksp.getIterationNumber()} iterations, "
                               f"relative residual {residual:.3e}, rtol {opts.rtol:.3e})")
        self.stats["iterations"] = float(self._ksp.getIterationNumber())
        self.stats["residual"] = residual
        self.stats["solve_seconds"] = time.perf_counter() - t0

    # -- compute_fluxes -----------------------------------------------------------------------
    def compute_fluxes(self):
        """Reaction r = A0 p - b0 of the unconstrained system, summed per Dirichlet tag over its
        constrained nodes; flux out of the domain = -t * sum r (m^3/s). Exactly conservative:
        the reactions of all nodes sum to zero up to the solver residual. A tag without a
        Dirichlet pressure carries the natural condition, zero flux."""
        r = self.b0.duplicate()
        self._A0.mult(self.p.vector, r)
        r.axpy(-1.0, self.b0)
        r_original = self.gather_nodal(r.array_r)
        flux = None
        if self.rank == 0:
            flux = np.zeros(self.n_tags)
            for t in self.dirichlet_tags:
                flux[t] = -self.settings.thickness * r_original[self.node_tag == t].sum()
        self.flux = self.comm.bcast(flux, root=0)
        return self.flux

    # -- maps out -----------------------------------------------------------------------------
    def gather_nodal(self, owned_values):
        """Owned P1 dof values -> the full nodal array in original order on rank 0."""
        owned_values = np.asarray(owned_values)[: self.n_owned_dofs]
        parts = self.comm.gather((self.dof_original[: self.n_owned_dofs], owned_values), root=0)
        if self.rank != 0:
            return None
        out = np.full(self.n_nodes, np.nan)
        for idx, val in parts:
            out[idx] = val
        assert not np.any(np.isnan(out)), "a node is owned by no rank"
        return out

    def pressure_original(self):
        """Pa, per node in original order, on rank 0 (None elsewhere)."""
        return self.gather_nodal(self.p.x.array)

    def permeability_original(self):
        """m^2, per triangle in original order, on rank 0 (None elsewhere)."""
        n_owned = self.mesh.topology.index_map(self.mesh.topology.dim).size_local
        q_dofs = self.Q.dofmap.list.array[:n_owned]
        parts = self.comm.gather((self.cell_original[:n_owned], self.k_over_mu.x.array[q_dofs]),
                                 root=0)
        if self.rank != 0:
            return None
        out = np.full(self.n_triangles, np.nan)
        for idx, val in parts:
            out[idx] = val * self.settings.viscosity
        return out

    def run(self, porosity_original):
        """One exchange: refresh k, assemble, solve, fluxes. Returns (p, flux) on rank 0."""
        t0 = time.perf_counter()
        self.set_porosity(porosity_original)
        self.assemble_system()
        self.solve()
        self.compute_fluxes()
        self.stats["exchange_seconds"] = time.perf_counter() - t0
        return self.pressure_original(), self.flux
