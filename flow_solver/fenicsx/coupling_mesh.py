"""The coupling mesh in its original (.msh) order, as the fluid participant publishes it.

DOLFINx renumbers cells and nodes when it builds (and partitions) a mesh, so the program keeps
the mesh exactly as read from the .msh file on rank 0 and maps fields in and out through it:
porosity arrives per triangle in this order and pressure leaves per node in this order.

Ordering rules, the same as the C++ flow_solver's read_msh (flow_solver/src/msh_reader.cpp),
or the MESH hashes differ:
* triangles: the 3-node triangles of dimension 2 as gmsh lists them for the whole model (any
  other 2-D element type is an error), each turned counter-clockwise if it is clockwise;
* nodes: numbered in order of first use by that triangle list; nodes no triangle uses (the
  centre point of circle arcs) are dropped;
* tags: the 1-D physical groups in the order gmsh lists them, named by their physical name
  ("tag<N>" when unnamed);
* boundary edges: the 2-node lines of each group's entities, group by group, in gmsh order.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import tempfile

import numpy as np

@dataclasses.dataclass
class CouplingMesh:
    """Linear triangles in 2-D, in original order. Arrays are owned by this object."""

    xy: np.ndarray  # m, (n_nodes, 2) float64
    triangles: np.ndarray  # (n_triangles, 3) int32 node indices, counter-clockwise
    boundary_edges: np.ndarray  # (n_edges, 2) int32 node indices
    edge_tags: np.ndarray  # (n_edges,) int32 tag index
    tag_names: list

    @property
    def n_nodes(self) -> int:
        return int(self.xy.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def n_tags(self) -> int:
        return len(self.tag_names)

    def triangle_areas(self) -> np.ndarray:
        """m^2, positive for counter-clockwise triangles."""
        a, b, c = (self.xy[self.triangles[:, i]] for i in range(3))
        return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                      - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))

    def centroids(self) -> np.ndarray:
        """m, (n_triangles, 2)."""
        return self.xy[self.triangles].mean(axis=1)

    def to_protocol(self):
        """The same mesh as the protocol package's sandcosim.CouplingMesh (what MESH carries)."""
        import sandcosim
        return sandcosim.CouplingMesh(self.xy, self.triangles, self.boundary_edges,
                                      self.edge_tags, self.tag_names)

    def hash_hex(self) -> str:
        """16 lowercase hex digits: the MESH hash, computed by the protocol package (one
        implementation of the hash for every Python participant)."""
        import sandcosim
        return sandcosim.mesh_hash_hex(self.to_protocol())

    def tag_index(self, name: str) -> int:
        try:
            return self.tag_names.index(name)
        except ValueError:
            raise KeyError(f"boundary tag '{name}' is not a 1-D physical group of the mesh "
                           f"(it has: {', '.join(self.tag_names) or 'none'})") from None

    def tag_nodes(self, tag: int) -> np.ndarray:
        """Sorted unique node indices on the edges of one tag."""
        return np.unique(self.boundary_edges[self.edge_tags == tag].ravel())


def read_msh(path: str) -> CouplingMesh:
    """Reads a gmsh .msh file (any version gmsh reads) into original order. Rank 0 only.

    gmsh reads it in a child process: gmsh 4.8 crashes on some malformed files (a node count
    larger than the nodes listed), which would take this participant, and its MPI ranks, with
    it. A crash is then a ValueError naming the file. (No fork: forking an MPI process is not
    safe; the child is a fresh interpreter.)"""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: mesh file not found")
    with tempfile.TemporaryDirectory(prefix="sandcosim_msh_") as tmp:
        out = os.path.join(tmp, "mesh.npz")
        r = subprocess.run([sys.executable, os.path.abspath(__file__), path, out],
                           capture_output=True, text=True)
        if r.returncode < 0:
            raise ValueError(f"{path}: gmsh crashed reading it ({signal.Signals(-r.returncode).name}"
                             "): the file is malformed; `flow_solver --check CASE` names the "
                             "line") from None
        if r.returncode != 0:
            said = r.stderr.strip().splitlines()
            raise ValueError(said[-1] if said else f"{path}: gmsh cannot read it")
        with np.load(out) as f:
            return CouplingMesh(xy=f["xy"], triangles=f["triangles"],
                                boundary_edges=f["boundary_edges"], edge_tags=f["edge_tags"],
                                tag_names=[str(n) for n in f["tag_names"]])


def _read_msh_here(path: str) -> CouplingMesh:
    """read_msh in this process (the child's side)."""
    import gmsh

    gmsh.initialize(["gmsh"], readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        try:
            gmsh.open(path)
        except Exception as e:
            raise ValueError(f"{path}: gmsh cannot read it: {e}") from None
        return extract_current_model(path)
    finally:
        gmsh.finalize()


def extract_current_model(source: str) -> CouplingMesh:
    """The CouplingMesh of gmsh's current model (gmsh initialised by the caller); `source`
    names the file or generator in messages."""
    import gmsh

    path = source
    all_tags, coords, _ = gmsh.model.mesh.getNodes(-1, -1, True, False)
    all_tags = np.asarray(all_tags, dtype=np.int64)
    coords = np.asarray(coords, dtype=np.float64).reshape(-1, 3)

    types, _, elem_nodes = gmsh.model.mesh.getElements(2, -1)
    tri_nodes = []
    for etype, nodes in zip(types, elem_nodes):
        if etype != 2:
            raise ValueError(f"{path}: only 3-node triangles are supported, found gmsh "
                             f"element type {etype} in dimension 2")
        tri_nodes.append(np.asarray(nodes, dtype=np.int64))
    if not tri_nodes:
        raise ValueError(f"{path}: the mesh has no triangles")
    tri_nodes = np.concatenate(tri_nodes)

    # node tags in order of first use -> 0, 1, 2, ...
    used, first = np.unique(tri_nodes, return_index=True)
    used_in_order = used[np.argsort(first, kind="stable")]
    sorter = np.argsort(all_tags, kind="stable")
    pos = np.searchsorted(all_tags, used_in_order, sorter=sorter)
    pos = np.minimum(pos, len(all_tags) - 1)
    if np.any(all_tags[sorter[pos]] != used_in_order):
        missing = used_in_order[all_tags[sorter[pos]] != used_in_order][0]
        raise ValueError(f"{path}: element refers to unknown node {missing}")
    xy = np.ascontiguousarray(coords[sorter[pos], :2])
    order = np.argsort(used_in_order, kind="stable")
    sorted_used = used_in_order[order]

    def to_index(tags, what):
        tags = np.asarray(tags, dtype=np.int64)
        i = np.minimum(np.searchsorted(sorted_used, tags), len(sorted_used) - 1)
        bad = sorted_used[i] != tags
        if np.any(bad):
            raise ValueError(f"{path}: {what} has an edge on node {tags[bad][0]} that no "
                             "triangle uses")
        return order[i].astype(np.int32)

    triangles = to_index(tri_nodes, "the triangle list").reshape(-1, 3)
    tag_names, edges, edge_tags = [], [], []
    for dim, ptag in gmsh.model.getPhysicalGroups(1):
        name = gmsh.model.getPhysicalName(dim, ptag) or f"tag{ptag}"
        index = len(tag_names)
        tag_names.append(name)
        for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
            etypes, _, enodes = gmsh.model.mesh.getElements(1, entity)
            for etype, nodes in zip(etypes, enodes):
                if etype != 1:
                    raise ValueError(f"{path}: boundary '{name}' holds non-linear line "
                                     f"elements (gmsh type {etype})")
                e = to_index(nodes, f"boundary '{name}'").reshape(-1, 2)
                edges.append(e)
                edge_tags.append(np.full(len(e), index, dtype=np.int32))

    mesh = CouplingMesh(
        xy=xy,
        triangles=np.ascontiguousarray(triangles),
        boundary_edges=(np.concatenate(edges) if edges else np.zeros((0, 2), np.int32)),
        edge_tags=(np.concatenate(edge_tags) if edge_tags else np.zeros(0, np.int32)),
        tag_names=tag_names)
    clockwise = mesh.triangle_areas() < 0.0
    mesh.triangles[clockwise] = mesh.triangles[clockwise][:, [0, 2, 1]]
    if np.any(mesh.triangle_areas() <= 0.0):
        bad = int(np.argmax(mesh.triangle_areas() <= 0.0))
        raise ValueError(f"{path}: triangle {bad} is degenerate")
    return mesh


if __name__ == "__main__":  # read_msh's child: python3 coupling_mesh.py MESH.msh OUT.npz
    try:
        m = _read_msh_here(sys.argv[1])
    except ValueError as e:
        print(e, file=sys.stderr)
        sys.exit(1)
    np.savez(sys.argv[2], xy=m.xy, triangles=m.triangles, boundary_edges=m.boundary_edges,
             edge_tags=m.edge_tags, tag_names=np.array(m.tag_names, dtype=str))
