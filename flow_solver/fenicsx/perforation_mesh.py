"""The perforation mesh, generated with the same gmsh calls as the C++ flow_solver
(flow::generate_perforation_mesh in flow_solver/src/mesh_builder.cpp).

The FEniCSx program normally asks the C++ code itself for the mesh (flow_fenicsx_mesh); this
port is the fallback where that helper is not built, and the in-process tests' mesher: the same
geometry, tags, size law and options, so a mesh of the same quality, but not guaranteed to be
the C++ mesh node for node (the C++ and Python size callbacks were observed to yield different
triangulations), so a shadow run needs the helper for the MESH hashes to agree. Keep it in step
with generate_perforation_mesh. The Python size callback makes it slow past ~1e5 nodes.
"""

from __future__ import annotations

import dataclasses
import math
import os

from coupling_mesh import CouplingMesh, extract_current_model


@dataclasses.dataclass
class PerforationSpec:
    outer_shape: str = "circle"  # "circle" (radius outer_radius) or "square"
    outer_radius: float = 0.1  # m, r_e (circle)
    half_width: float = 0.1  # m, half the side of the square
    well_radius: float = 0.01  # m, r_w
    size_well: float = 0.001  # m, element size at the well
    size_outer: float = 0.01  # m, element size far from the well
    algorithm: int = 6  # gmsh Mesh.Algorithm


def generate_perforation_mesh(spec: PerforationSpec, msh_out: str | None = None) -> CouplingMesh:
    import gmsh

    source = "generated perforation mesh"
    s = spec
    if not s.well_radius > 0.0:
        raise ValueError(f"{source}: flow.mesh.well_radius = {s.well_radius} must be > 0")
    if s.outer_shape not in ("circle", "square"):
        raise ValueError(f"{source}: flow.mesh.outer_shape = '{s.outer_shape}' "
                         "(expected circle or square)")
    outer = s.half_width if s.outer_shape == "square" else s.outer_radius
    if not outer > s.well_radius:
        raise ValueError(f"{source}: outer boundary ({outer} m) must lie outside the well "
                         f"radius ({s.well_radius} m)")
    if not (s.size_well > 0.0 and s.size_outer >= s.size_well):
        raise ValueError(f"{source}: need 0 < flow.mesh.size_well <= flow.mesh.size_outer, "
                         f"got {s.size_well}, {s.size_outer}")

    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 1)
        gmsh.clear()
        gmsh.model.add("perforation")
        geo = gmsh.model.geo

        def circle_loop(r):
            c = geo.addPoint(0, 0, 0)
            p0, p1 = geo.addPoint(r, 0, 0), geo.addPoint(0, r, 0)
            p2, p3 = geo.addPoint(-r, 0, 0), geo.addPoint(0, -r, 0)
            return [geo.addCircleArc(p0, c, p1), geo.addCircleArc(p1, c, p2),
                    geo.addCircleArc(p2, c, p3), geo.addCircleArc(p3, c, p0)]

        if s.outer_shape == "circle":
            outer_curves = circle_loop(s.outer_radius)
        else:
            a = s.half_width
            p0, p1 = geo.addPoint(-a, -a, 0), geo.addPoint(a, -a, 0)
            p2, p3 = geo.addPoint(a, a, 0), geo.addPoint(-a, a, 0)
            outer_curves = [geo.addLine(p0, p1), geo.addLine(p1, p2), geo.addLine(p2, p3),
                            geo.addLine(p3, p0)]
        well_curves = circle_loop(s.well_radius)
        outer_loop = geo.addCurveLoop(outer_curves)
        well_loop = geo.addCurveLoop(well_curves)
        surface = geo.addPlaneSurface([outer_loop, well_loop])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, outer_curves, 1)
        gmsh.model.setPhysicalName(1, 1, "outer")
        gmsh.model.addPhysicalGroup(1, well_curves, 2)
        gmsh.model.setPhysicalName(1, 2, "well")
        gmsh.model.addPhysicalGroup(2, [surface], 3)
        gmsh.model.setPhysicalName(2, 3, "domain")

        # the C++ size law, h = min(size_outer, size_well r / r_w)
        slope, cap = s.size_well / s.well_radius, s.size_outer

        def size(dim, tag, x, y, z, *rest):
            return min(cap, slope * math.sqrt(x * x + y * y))

        gmsh.model.mesh.setSizeCallback(size)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", s.algorithm)
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.removeSizeCallback()
        if msh_out:
            parent = os.path.dirname(msh_out)
            if parent:
                os.makedirs(parent, exist_ok=True)
            gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
            gmsh.option.setNumber("Mesh.Binary", 0)
            gmsh.write(msh_out)
        return extract_current_model(source)
    finally:
        gmsh.finalize()
