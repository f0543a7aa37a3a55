#!/usr/bin/python3
"""column_fluid.py: a whole fluid participant in Python, twin of column_fluid.cpp. Darcy flow
along the rectangle [0, L] x [0, H] of the case's [flow.mesh] (width, height, nx, ny), from the
`left` boundary's pressure to the `right` one's, no flow through top and bottom, with the
Kozeny-Carman permeability of the bed's mean porosity:
    p(x) = p_left + (p_right - p_left) x / L,   Q = t H k(phi) (p_left - p_right) / (mu L).
The coupling dialog is sandcosim's Participant; this file keeps only the physics. In a case:
    [participants.fluid]
    program = "/usr/bin/python3"
    args = ["examples/participants/column_fluid.py"]   # cosim adds --cosim, --name, --case, --out
(with coupler/python on PYTHONPATH).
"""

import argparse
import sys

import numpy as np

import sandcosim
from sandcosim.case_file import get, load_case
from sandcosim.participant import Participant


def rectangle(L, H, nx, ny):
    """nx x ny cells, two counter-clockwise triangles each; tags left, right, bottom, top."""
    x, y = np.meshgrid(np.linspace(0.0, L, nx + 1), np.linspace(0.0, H, ny + 1))
    xy = np.column_stack([x.ravel(), y.ravel()])
    node = lambda i, j: j * (nx + 1) + i  # noqa: E731
    tri = [t for j in range(ny) for i in range(nx)
           for t in (node(i, j), node(i + 1, j), node(i + 1, j + 1),
                     node(i, j), node(i + 1, j + 1), node(i, j + 1))]
    edges, tags = [], []
    for j in range(ny):
        edges += [node(0, j + 1), node(0, j), node(nx, j), node(nx, j + 1)]
        tags += [0, 1]
    for i in range(nx):
        edges += [node(i, 0), node(i + 1, 0), node(i + 1, ny), node(i, ny)]
        tags += [2, 3]
    return sandcosim.CouplingMesh(xy.ravel(), tri, edges, tags, ["left", "right", "bottom", "top"])


def main():
    ap = argparse.ArgumentParser(description="column_fluid.py: a minimal fluid participant")
    for flag in ("--cosim", "--name", "--case", "--out", "--keys"):
        ap.add_argument(flag, required=flag in ("--cosim", "--name", "--case"))
    a = ap.parse_args()
    case = load_case(a.case)
    L, H = get(case, "flow.mesh.width"), get(case, "flow.mesh.height")  # m
    nx, ny = get(case, "flow.mesh.nx"), get(case, "flow.mesh.ny")
    p_left, p_right = (get(case, f"flow.boundary.{s}.pressure") for s in ("left", "right"))  # Pa
    mu, t = get(case, "flow.viscosity"), get(case, "flow.thickness")
    C = get(case, "flow.permeability.coefficient")  # m^2

    mesh = rectangle(L, H, nx, ny)
    areas = mesh.triangle_areas()
    pressure = p_left + (p_right - p_left) * np.asarray(mesh.xy).reshape(-1, 2)[:, 0] / L
    with Participant(a.cosim, a.name, "fluid", {"steady": "1", "flux": "1"}, keys=a.keys) as p:
        p.publish_mesh(mesh)
        for w in p.windows(mesh.n_triangles):
            phi = float(np.sum(w.porosity * areas) / np.sum(areas))
            e = phi / (1.0 - phi)
            k = C * e ** 3 / (1.0 + e)  # m^2
            q = t * H * k * (p_left - p_right) / (mu * L)  # m^3/s
            # positive out of the domain: in on the left, out on the right
            p.send_pressure(pressure, [-q, q, 0.0, 0.0],
                            {"iterations": 0.0, "residual": 0.0, "permeability": k})
    return 0


if __name__ == "__main__":
    sys.exit(main())
