"""The structured meshes of the C++ flow_solver (flow::make_ring_mesh, flow::make_rectangle_mesh
in flow_solver/src/mesh_builder.cpp), node for node and bit for bit: the same loops and the same
floating-point expressions, so the MESH hash agrees. Keep in step with the C++.
"""

from __future__ import annotations

import math

import numpy as np

from coupling_mesh import CouplingMesh


def make_ring_mesh(well_radius: float, outer_radius: float, n_rings: int,
                   n_sectors: int) -> CouplingMesh:
    """r_w <= r <= r_e, n_rings geometric layers, n_sectors nodes per ring; tags well, outer."""
    if not (well_radius > 0.0 and outer_radius > well_radius and n_rings >= 1
            and n_sectors >= 3):
        raise ValueError(f"ring mesh: need 0 < r_w < r_e, n_rings >= 1, n_sectors >= 3; got "
                         f"r_w = {well_radius}, r_e = {outer_radius}, n_rings = {n_rings}, "
                         f"n_sectors = {n_sectors}")
    ratio = math.log(outer_radius / well_radius)
    xy = []
    for i in range(n_rings + 1):
        # exact end radii, so the boundary values sit exactly on r_w and r_e
        if i == 0:
            r = well_radius
        elif i == n_rings:
            r = outer_radius
        else:
            r = well_radius * math.exp(ratio * i / n_rings)
        for j in range(n_sectors):
            th = 2.0 * math.pi * j / n_sectors
            xy.append((r * math.cos(th), r * math.sin(th)))

    def node(i, j):
        return i * n_sectors + j % n_sectors

    tris = []
    for i in range(n_rings):
        for j in range(n_sectors):
            a, b, c, d = node(i, j), node(i, j + 1), node(i + 1, j + 1), node(i + 1, j)
            # (a, b) runs counter-clockwise along the inner ring, so (a, c, b) is CCW
            tris += [(a, c, b), (a, d, c)]
    edges, tags = [], []
    for j in range(n_sectors):
        edges.append((node(0, j + 1), node(0, j)))
        tags.append(0)
        edges.append((node(n_rings, j), node(n_rings, j + 1)))
        tags.append(1)
    return CouplingMesh(np.array(xy, dtype=np.float64), np.array(tris, dtype=np.int32),
                        np.array(edges, dtype=np.int32), np.array(tags, dtype=np.int32),
                        ["well", "outer"])


def make_rectangle_mesh(width: float, height: float, nx: int, ny: int) -> CouplingMesh:
    """[0, width] x [0, height], nx x ny squares cut along one diagonal; tags left, right,
    bottom, top."""
    if not (width > 0.0 and height > 0.0 and nx >= 1 and ny >= 1):
        raise ValueError(f"rectangle mesh: need width, height > 0 and nx, ny >= 1; got "
                         f"{width} x {height}, {nx} x {ny}")
    xy = [(width * i / nx, height * j / ny) for j in range(ny + 1) for i in range(nx + 1)]

    def node(i, j):
        return j * (nx + 1) + i

    tris = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)
            tris += [(a, b, c), (a, c, d)]
    edges, tags = [], []
    for j in range(ny):
        edges.append((node(0, j + 1), node(0, j)))
        tags.append(0)
        edges.append((node(nx, j), node(nx, j + 1)))
        tags.append(1)
    for i in range(nx):
        edges.append((node(i, 0), node(i + 1, 0)))
        tags.append(2)
        edges.append((node(i + 1, ny), node(i, ny)))
        tags.append(3)
    return CouplingMesh(np.array(xy, dtype=np.float64), np.array(tris, dtype=np.int32),
                        np.array(edges, dtype=np.int32), np.array(tags, dtype=np.int32),
                        ["left", "right", "bottom", "top"])
