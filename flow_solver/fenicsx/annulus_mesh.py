"""A gmsh annulus (a well of radius r_w in a circular reservoir of radius r_e) for the tests.

Physical groups: 1-D "outer" (tag 1) and "well" (tag 2), 2-D "fluid" (tag 3). Usable as a
program: annulus_mesh.py OUT.msh [h] [r_w] [r_e].
"""

from __future__ import annotations

import sys


def write_annulus(path: str, h: float, r_w: float = 0.1, r_e: float = 1.0,
                  well_h: float | None = None) -> None:
    """h: m, target element size on the outer circle; well_h: m, on the well (default h)."""
    import gmsh

    gmsh.initialize(["gmsh"], readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        gmsh.model.add("annulus")
        occ = gmsh.model.occ
        outer = occ.addDisk(0, 0, 0, r_e, r_e)
        hole = occ.addDisk(0, 0, 0, r_w, r_w)
        ((_, surface),) = occ.cut([(2, outer)], [(2, hole)])[0]
        occ.synchronize()
        curves = gmsh.model.getBoundary([(2, surface)], oriented=False)
        outer_curves, well_curves = [], []
        for dim, tag in curves:
            x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(dim, tag)
            (outer_curves if max(x1 - x0, y1 - y0) > 2 * r_w * 1.5 else well_curves).append(tag)
        gmsh.model.addPhysicalGroup(1, outer_curves, 1)
        gmsh.model.setPhysicalName(1, 1, "outer")
        gmsh.model.addPhysicalGroup(1, well_curves, 2)
        gmsh.model.setPhysicalName(1, 2, "well")
        gmsh.model.addPhysicalGroup(2, [surface], 3)
        gmsh.model.setPhysicalName(2, 3, "fluid")
        well_h = h if well_h is None else well_h
        # element size grows linearly from the well to the outer circle
        field = gmsh.model.mesh.field
        dist = field.add("Distance")
        field.setNumbers(dist, "CurvesList", well_curves)
        thr = field.add("Threshold")
        field.setNumber(thr, "InField", dist)
        field.setNumber(thr, "SizeMin", well_h)
        field.setNumber(thr, "SizeMax", h)
        field.setNumber(thr, "DistMin", 0.0)
        field.setNumber(thr, "DistMax", r_e - r_w)
        field.setAsBackgroundMesh(thr)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(path)
        gmsh.model.remove()
    finally:
        gmsh.finalize()


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args:
        sys.exit("usage: annulus_mesh.py OUT.msh [h] [r_w] [r_e]")
    write_annulus(args[0], *(float(a) for a in args[1:4]))
