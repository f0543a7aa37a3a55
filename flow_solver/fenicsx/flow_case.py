"""The [flow] section of a case (coupler/case/schema/flow.toml), read for the FEniCSx model with the
keys, defaults and meanings of the C++ flow_solver (flow_solver/src/flow_config.cpp):
the mesh (build_mesh), the standalone porosity (initial_porosity) and the solver settings.
sandcosim.case_file validates the file and fills the defaults, so a case the C++ side rejects
is rejected here with the same message.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from coupling_mesh import CouplingMesh, read_msh
from darcy_problem import FlowSettings, SolverOptions
from perforation_mesh import PerforationSpec, generate_perforation_mesh
from permeability import PermeabilityLaw
from structured_mesh import make_rectangle_mesh, make_ring_mesh


class FlowCaseError(ValueError):
    """A case value this program cannot use; the message names the file, the key and the
    value."""


@dataclasses.dataclass
class FlowCase:
    path: str  # the case file, absolute
    settings: FlowSettings
    section: dict  # the [flow] table with defaults
    solver_type: str  # flow.solver.type as written: auto, direct, cg_amg, cg_jacobi
    auto_threshold: int  # unknowns from which "auto" means cg_amg
    standalone_porosity: object = None  # per triangle, when build_mesh was asked for it

    def get(self, dotted, default=None):
        return lookup(self.section, dotted, default)


def load_case_dict(path: str) -> dict:
    """The validated case with the schema's defaults filled in (sandcosim.case_file: the same
    reader, schema and verdict as cosim and the C++ solvers)."""
    from sandcosim.case_file import load_case
    return load_case(path)


def lookup(d: dict, dotted: str, default=None):
    node = d
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def read_flow_case(path: str, solver_override: str | None = None) -> FlowCase:
    """solver_override: "direct" or "cg" (CG + BoomerAMG), from the command line."""
    path = os.path.abspath(path)
    case = load_case_dict(path)
    flow = case.get("flow", {}) or {}

    def get(key, default=None):
        return lookup(flow, key, default)

    def fail(key, value, why):
        raise FlowCaseError(f"{path}: key 'flow.{key}' = {value!r}: {why}")

    try:
        law = PermeabilityLaw(law=str(get("permeability.law")),
                              coefficient=float(get("permeability.coefficient")),
                              value=float(get("permeability.value")),
                              floor=float(get("permeability.floor")),
                              cap=float(get("permeability.cap")))
    except ValueError as e:
        fail("permeability", get("permeability", {}), str(e))

    # std::map order in the C++ (FlowConfig::boundary_pressure): sorted by tag name. The order
    # decides which tag a node shared by two Dirichlet boundaries belongs to.
    boundary = get("boundary", {}) or {}
    dirichlet = {}
    for tag in sorted(boundary):
        spec = boundary[tag]
        if not isinstance(spec, dict) or "pressure" not in spec:
            fail(f"boundary.{tag}.pressure", None, "missing: every named boundary holds a pressure")
        dirichlet[tag] = float(spec["pressure"])
    if not dirichlet:
        fail("boundary", boundary, "no boundary holds a pressure (flow.boundary.<tag>.pressure)")

    solver_type = str(get("solver.type"))
    if solver_type not in ("auto", "direct", "cg_amg", "cg_gmg", "cg_sa", "cg_jacobi"):
        fail("solver.type", solver_type, "expected auto, direct, cg_amg, cg_gmg, cg_sa or cg_jacobi")
    # cg_gmg and cg_sa are the C++ solver's own multigrids; this variant runs CG with its AMG.
    kind = {"direct": "direct", "cg_amg": "cg", "cg_gmg": "cg", "cg_sa": "cg",
            "cg_jacobi": "cg_jacobi"}.get(solver_type, "auto")
    if solver_override:
        kind = solver_override
    solver = SolverOptions(kind=kind, rtol=float(get("solver.rtol")),
                           max_iterations=int(get("solver.max_iterations")),
                           auto_threshold=int(get("solver.auto_threshold")),
                           amg_rebuild_tolerance=float(get("solver.amg_rebuild_tolerance")))
    settings = FlowSettings(viscosity=float(get("viscosity")),
                            thickness=float(get("thickness")),
                            dirichlet=dirichlet, permeability=law, solver=solver)
    return FlowCase(path=path, settings=settings, section=flow, solver_type=solver_type,
                    auto_threshold=int(get("solver.auto_threshold")))


def perforation_spec(fc: FlowCase) -> PerforationSpec:
    return PerforationSpec(
        outer_shape=str(fc.get("mesh.outer_shape")),
        outer_radius=float(fc.get("mesh.outer_radius")),
        half_width=float(fc.get("mesh.half_width")),
        well_radius=float(fc.get("mesh.well_radius")),
        size_well=float(fc.get("mesh.size_well")),
        size_outer=float(fc.get("mesh.size_outer")),
        algorithm=int(fc.get("mesh.algorithm")))


def read_mesher_output(path: str):
    """(CouplingMesh, porosity or None) from flow_fenicsx_mesh's raw file (see mesh_export.cpp)."""
    data = open(path, "rb").read()
    if data[:8] != b"SCMESH1\n":
        raise ValueError(f"{path}: not a flow_fenicsx_mesh file")
    n_nodes, n_tri, n_edges, n_tag_bytes, n_phi = np.frombuffer(data, "<i8", 5, 8)
    pos = 48

    def take(dtype, count):
        nonlocal pos
        a = np.frombuffer(data, dtype, int(count), pos).copy()
        pos += a.nbytes
        return a

    xy = take("<f8", 2 * n_nodes).reshape(-1, 2)
    tri = take("<i4", 3 * n_tri).reshape(-1, 3)
    edges = take("<i4", 2 * n_edges).reshape(-1, 2)
    tags = take("<i4", n_edges)
    names = data[pos:pos + int(n_tag_bytes)].decode("utf-8")
    pos += int(n_tag_bytes)
    phi = take("<f8", n_phi) if n_phi else None
    mesh = CouplingMesh(xy, tri, edges, tags, names.split(",") if names else [])
    return mesh, phi


def run_mesher(mesher: str, fc: FlowCase, out_dir: str, with_porosity: bool):
    """The C++ flow_solver's own build_mesh (flow_fenicsx_mesh), so the mesh is the C++ one to
    the last bit; its perforation .msh goes to <out>/fenicsx_mesh/, not <out>/mesh.msh, so a C++
    primary and this shadow never race on one file."""
    import subprocess

    work = os.path.join(out_dir, "fenicsx_mesh")
    output = os.path.join(work, "mesh.bin")
    argv = [mesher, "--case", fc.path, "--work", work, "--output", output]
    if with_porosity:
        argv.append("--porosity")
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        why = (r.stderr or r.stdout).strip() or f"{mesher} failed ({r.returncode})"
        raise FlowCaseError(why if why.startswith(fc.path) else f"{fc.path}: {why}")
    return read_mesher_output(output)


def build_mesh(fc: FlowCase, out_dir: str | None, mesh_override: str | None = None,
               with_porosity: bool = False):
    """Rank 0: (CouplingMesh, source text, standalone porosity or None). With the C++ mesher
    (SANDCOSIM_FENICSX_MESHER, set by the flow_fenicsx wrapper) the mesh is built by the C++
    code itself; without it, by the Python ports of the C++ meshers, which follow
    flow::build_mesh (a perforation mesh is generated, written and read back; the structured
    meshes are bit-identical, the gmsh one is equivalent but may differ node for node)."""
    mesher = os.environ.get("SANDCOSIM_FENICSX_MESHER", "")
    if not mesh_override and out_dir and mesher and os.access(mesher, os.X_OK):
        mesh, phi = run_mesher(mesher, fc, out_dir, with_porosity)
        check_mesh(mesh, fc, "flow_fenicsx_mesh")
        return mesh, f"C++ build_mesh ({fc.get('mesh.kind')})", phi
    mesh, source = build_mesh_python(fc, out_dir, mesh_override)
    return mesh, source, (initial_porosity(fc, mesh) if with_porosity else None)


def build_mesh_python(fc: FlowCase, out_dir: str | None, mesh_override: str | None = None):
    kind = str(fc.get("mesh.kind"))
    refinements = int(fc.get("mesh.refinements"))
    if refinements and not mesh_override:
        # The nested refinement lives in the C++ mesher only (flow::build_mesh_hierarchy).
        raise FlowCaseError(f"{fc.path}: key 'flow.mesh.refinements' = {refinements} needs the "
                            "C++ mesher (run through flow_fenicsx, or pass the C++ mesh.msh)")
    if mesh_override:
        path = os.path.abspath(mesh_override)
        mesh, source = read_msh(path), path
    elif kind == "perforation":
        if out_dir:
            path = os.path.join(out_dir, "mesh_fenicsx.msh")
            generate_perforation_mesh(perforation_spec(fc), path)
            mesh, source = read_msh(path), path
        else:
            mesh, source = generate_perforation_mesh(perforation_spec(fc)), "perforation"
    elif kind == "file":
        rel = fc.get("mesh.file")
        if not rel:
            raise FlowCaseError(f"{fc.path}: key 'flow.mesh.file' is required with "
                                "flow.mesh.kind = file")
        path = os.path.normpath(os.path.join(os.path.dirname(fc.path), rel))
        mesh, source = read_msh(path), path
    elif kind == "rings":
        mesh = make_ring_mesh(float(fc.get("mesh.well_radius")),
                              float(fc.get("mesh.outer_radius")),
                              int(fc.get("mesh.n_rings")), int(fc.get("mesh.n_sectors")))
        source = "ring mesh"
    elif kind == "rectangle":
        mesh = make_rectangle_mesh(float(fc.get("mesh.width")),
                                   float(fc.get("mesh.height")),
                                   int(fc.get("mesh.nx")), int(fc.get("mesh.ny")))
        source = "rectangle mesh"
    else:
        raise FlowCaseError(f"{fc.path}: key 'flow.mesh.kind' = '{kind}': expected "
                            "perforation, file, rings or rectangle")
    check_mesh(mesh, fc, source)
    return mesh, source


def check_mesh(mesh: CouplingMesh, fc: FlowCase, source: str):
    max_nodes = int(fc.get("max_nodes"))
    if mesh.n_nodes > max_nodes:
        raise FlowCaseError(f"{source}: {mesh.n_nodes} nodes exceed flow.max_nodes = "
                            f"{max_nodes} ({fc.path})")
    for tag in fc.settings.dirichlet:
        if tag not in mesh.tag_names:
            raise FlowCaseError(f"{fc.path}: key 'flow.boundary.{tag}': the mesh ({source}) has "
                                f"no boundary '{tag}' (it has: {', '.join(mesh.tag_names)})")
    area = mesh.triangle_areas()
    bad = area <= 1e-12 * area.mean()  # the C++ check_mesh threshold
    if np.any(bad):
        e = int(np.argmax(bad))
        raise FlowCaseError(f"{source}: triangle {e} is inverted or degenerate (area {area[e]})")


def initial_porosity(fc: FlowCase, mesh: CouplingMesh) -> np.ndarray:
    """The standalone porosity of [flow.porosity], per triangle (as flow::initial_porosity)."""
    source = str(fc.get("porosity.source", "uniform"))
    n = mesh.n_triangles
    if source == "uniform":
        return np.full(n, float(fc.get("porosity.value", 0.3)))
    if source == "layers":
        bounds = np.asarray(fc.get("porosity.bounds", []), dtype=np.float64)
        values = np.asarray(fc.get("porosity.values", []), dtype=np.float64)
        if len(values) == 0 or len(bounds) != len(values) + 1:
            raise FlowCaseError(f"{fc.path}: key 'flow.porosity.bounds': layers need n+1 bounds "
                                f"for n values (got {len(bounds)} bounds, {len(values)} values)")
        axis = 0 if fc.get("porosity.direction", "x") == "x" else 1
        c = mesh.xy[:, axis][mesh.triangles]
        x = (c[:, 0] / 3.0 + c[:, 1] / 3.0) + c[:, 2] / 3.0  # the C++ summation order
        it = np.searchsorted(bounds, x, side="right")  # std::upper_bound
        layer = np.minimum(np.where(it == 0, 0, it - 1), len(values) - 1)
        return values[layer]
    if source == "hdf5":
        import h5py
        rel = fc.get("porosity.file", "")
        dataset = fc.get("porosity.dataset", "porosity")
        path = os.path.normpath(os.path.join(os.path.dirname(fc.path), rel))
        where = f"{fc.path}: flow.porosity.file = {rel}"
        try:
            f = h5py.File(path, "r")
        except OSError:
            raise FlowCaseError(f"{where}: cannot open the HDF5 file") from None
        with f:
            if dataset not in f:
                raise FlowCaseError(f"{where}: no dataset '{dataset}' (flow.porosity.dataset)")
            v = np.asarray(f[dataset][...], dtype=np.float64).ravel()
        if v.size != n:
            raise FlowCaseError(f"{where}: dataset '{dataset}' has {v.size} values, the mesh "
                                f"has {n} triangles")
        return v
    raise FlowCaseError(f"{fc.path}: key 'flow.porosity.source' = '{source}': expected uniform, "
                        "hdf5 or layers")
