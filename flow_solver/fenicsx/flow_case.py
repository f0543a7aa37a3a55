"""The [flow] section of a case, read for the FEniCSx model with the same keys and meanings as
the C++ flow_solver (coupler/schema/flow.toml is the reference; sandcosim.case_file fills the
defaults and rejects bad files with the same messages as the C++ reader).
"""

from __future__ import annotations

import dataclasses
import os

from darcy_problem import FlowSettings, SolverOptions
from permeability import PermeabilityLaw
from perforation_mesh import PerforationSpec


class FlowCaseError(ValueError):
    """A case value this program cannot use: names the file, the key and the value."""

    def __init__(self, file, key, value, why):
        super().__init__(f"{file}: key '{key}' = {value!r}: {why}")
        self.file, self.key, self.value = file, key, value


@dataclasses.dataclass
class FlowCase:
    path: str  # the case file
    settings: FlowSettings
    mesh_file: str | None  # absolute .msh path, or None: generate the perforation mesh
    perforation: PerforationSpec
    porosity: float  # the uniform porosity of --standalone, dimensionless
    raw: dict  # the whole validated case


def load_case_dict(path: str) -> dict:
    """The validated case with defaults (sandcosim.case_file), or plain TOML without it."""
    try:
        from sandcosim.case_file import load_case
    except ImportError:
        import tomllib
        with open(path, "rb") as f:
            return tomllib.load(f)
    return load_case(path)


def lookup(d: dict, dotted: str, default=None):
    node = d
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def read_flow_case(path: str, solver_override: str | None = None) -> FlowCase:
    path = os.path.abspath(path)
    case = load_case_dict(path)
    case_dir = os.path.dirname(path)

    def get(key, default=None):
        return lookup(case, key, default)

    def number(key, default):
        v = get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise FlowCaseError(path, key, v, "must be a number")
        return float(v)

    perm = get("flow.permeability", {}) or {}
    try:
        law = PermeabilityLaw(
            law=str(perm.get("law", "kozeny_carman")),
            coefficient=float(perm.get("coefficient", 1.0e-10)),
            value=float(perm.get("value", 1.0e-12)),
            floor=float(perm.get("floor", 1.0e-18)),
            cap=float(perm.get("cap", 1.0e-6)))
    except ValueError as e:
        raise FlowCaseError(path, "flow.permeability", perm, str(e)) from None

    boundary = get("flow.boundary", {}) or {}
    dirichlet = {}
    for tag, spec in boundary.items():  # the case's order decides shared corner nodes
        if isinstance(spec, dict) and "pressure" in spec:
            dirichlet[tag] = number(f"flow.boundary.{tag}.pressure", None)
    if not dirichlet:
        raise FlowCaseError(path, "flow.boundary", boundary,
                            "no boundary holds a pressure (flow.boundary.<tag>.pressure)")

    kind = solver_override or str(get("flow.solver.type", "direct"))
    if kind in ("ldlt", "cholmod", "lu", "mumps"):
        kind = "direct"
    if kind in ("pcg", "amg", "cg_amg"):
        kind = "cg"
    try:
        solver = SolverOptions(kind=kind, rtol=number("flow.solver.rtol", 1.0e-12),
                               max_iterations=int(number("flow.solver.max_iterations", 10000)))
    except ValueError as e:
        raise FlowCaseError(path, "flow.solver.type", kind, str(e)) from None

    settings = FlowSettings(viscosity=number("flow.viscosity", 1.0e-3),
                            thickness=number("flow.thickness", 1.0),
                            dirichlet=dirichlet, permeability=law, solver=solver)
    mesh = get("flow.mesh", {}) or {}
    mesh_file = mesh.get("file") or None
    if mesh_file:
        mesh_file = os.path.normpath(os.path.join(case_dir, mesh_file))
    spec = PerforationSpec(**{f.name: type(getattr(PerforationSpec(), f.name))(mesh[f.name])
                              for f in dataclasses.fields(PerforationSpec) if f.name in mesh})
    porosity = number("flow.standalone.porosity", 0.3)
    return FlowCase(path=path, settings=settings, mesh_file=mesh_file, perforation=spec,
                    porosity=porosity, raw=case)
