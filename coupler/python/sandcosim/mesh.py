"""The coupling mesh (MESH) and the typed payloads of POROSITY and PRESSURE, with the checks a
receiver runs against the mesh: twins of coupler/protocol/src/coupling_mesh.cpp (same codes)."""

import re

import numpy as np

from .protocol import Message, ProtocolError, fnv1a64, format_f64

_TAG_NAME = re.compile(r"[A-Za-z0-9_.\-]+", re.ASCII)


class CouplingMesh:
    """Linear triangles in 2-D: xy (m, 2 per node), triangles (3 per triangle, CCW),
    boundary_edges (2 per edge), edge_tags (tag index per edge), tag_names."""

    def __init__(self, xy, triangles, boundary_edges, edge_tags, tag_names):
        self.xy = np.ascontiguousarray(np.asarray(xy, dtype="<f8").reshape(-1))
        self.triangles = np.ascontiguousarray(np.asarray(triangles, dtype="<i4").reshape(-1))
        self.boundary_edges = np.ascontiguousarray(
            np.asarray(boundary_edges, dtype="<i4").reshape(-1))
        self.edge_tags = np.ascontiguousarray(np.asarray(edge_tags, dtype="<i4").reshape(-1))
        self.tag_names = list(tag_names)

    @property
    def n_nodes(self):
        return self.xy.size // 2

    @property
    def n_triangles(self):
        return self.triangles.size // 3

    @property
    def n_tags(self):
        return len(self.tag_names)

    def triangle_areas(self):
        """Signed areas, m^2 (positive for counter-clockwise triangles)."""
        p = self.xy.reshape(-1, 2)
        t = self.triangles.reshape(-1, 3)
        a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
        ab, ac = b - a, c - a
        return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])

    def hash(self):
        h = fnv1a64(self.xy.tobytes())
        h = fnv1a64(self.triangles.tobytes(), h)
        h = fnv1a64(self.boundary_edges.tobytes(), h)
        h = fnv1a64(self.edge_tags.tobytes(), h)
        return fnv1a64(",".join(self.tag_names).encode("utf-8"), h)

    def validate(self):
        """Raises ProtocolError(bad_mesh) naming the first bad entry, in the C++ order."""
        def fail(what):
            raise ProtocolError("bad_mesh", "mesh: " + what)

        if self.xy.size % 2:
            fail("xy has %d values, not 2 per node" % self.xy.size)
        if self.triangles.size % 3:
            fail("triangles has %d values, not 3 per triangle" % self.triangles.size)
        if self.boundary_edges.size % 2:
            fail("boundary_edges has %d values, not 2 per edge" % self.boundary_edges.size)
        if self.edge_tags.size != self.boundary_edges.size // 2:
            fail("edge_tags has %d values for %d boundary edges"
                 % (self.edge_tags.size, self.boundary_edges.size // 2))
        if self.n_nodes < 3 or self.n_triangles < 1:
            fail("needs at least 3 nodes and 1 triangle, has %d and %d"
                 % (self.n_nodes, self.n_triangles))
        bad = np.flatnonzero(~np.isfinite(self.xy))
        if bad.size:
            fail("node %d has a non-finite coordinate" % (bad[0] // 2))
        n = self.n_nodes
        bad = np.flatnonzero((self.triangles < 0) | (self.triangles >= n))
        if bad.size:
            fail("triangle %d refers to node %d (there are %d)"
                 % (bad[0] // 3, self.triangles[bad[0]], n))
        areas = self.triangle_areas()
        bad = np.flatnonzero(~(areas > 0.0))
        if bad.size:
            fail("triangle %d has area %s (clockwise or degenerate)"
                 % (bad[0], format_f64(areas[bad[0]])))
        bad = np.flatnonzero((self.boundary_edges < 0) | (self.boundary_edges >= n))
        if bad.size:
            fail("boundary edge %d refers to node %d (there are %d)"
                 % (bad[0] // 2, self.boundary_edges[bad[0]], n))
        bad = np.flatnonzero((self.edge_tags < 0) | (self.edge_tags >= self.n_tags))
        if bad.size:
            fail("boundary edge %d has tag %d (there are %d tags)"
                 % (bad[0], self.edge_tags[bad[0]], self.n_tags))
        seen = set()
        for name in self.tag_names:
            if not _TAG_NAME.fullmatch(name):
                fail("tag name '%s' is not [A-Za-z0-9_.-]+" % name)
            if name in seen:
                fail("tag name '%s' appears twice" % name)
            seen.add(name)


def mesh_hash_hex(mesh):
    return "%016x" % mesh.hash()


def _origin(m):
    return "%s from '%s' (window %d)" % (m.type, m.sender, m.window)


def _expect_type(m, want):
    if m.type != want:
        raise ProtocolError("unexpected", "%s from '%s' where %s was expected"
                            % (m.type, m.sender, want))


def _check_length(m, array, got, want, what):
    if got != want:
        raise ProtocolError("length_mismatch", "%s: array '%s' has %d values, the mesh has %d %s"
                            % (_origin(m), array, got, want, what))


def _check_finite(m, array, v, entity):
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise ProtocolError("non_finite", "%s: %s of %s %d is %s"
                            % (_origin(m), array, entity, bad[0], format_f64(v[bad[0]])))


def _prefixed(m, prefix):
    out = {}
    for key in sorted(m.fields):
        if key.startswith(prefix):
            v = m.get_f64(key)
            if not np.isfinite(v):
                raise ProtocolError("non_finite", "%s: field '%s' is %s"
                                    % (_origin(m), key, m.fields[key]))
            out[key[len(prefix):]] = v
    return out


def make_mesh_message(mesh, sender):
    mesh.validate()
    m = Message("MESH", sender)
    m.add("xy", mesh.xy, "f64")
    m.add("triangles", mesh.triangles, "i32")
    m.add("boundary_edges", mesh.boundary_edges, "i32")
    m.add("edge_tags", mesh.edge_tags, "i32")
    m.set("tags", ",".join(mesh.tag_names))
    m.set("hash", mesh_hash_hex(mesh))
    m.set("n_nodes", mesh.n_nodes)
    m.set("n_triangles", mesh.n_triangles)
    return m


def read_mesh_message(m):
    _expect_type(m, "MESH")
    # Arrays first, then fields: the C++ reader's order, so both report the same first error.
    arrays = (m.array("xy", "f64"), m.array("triangles", "i32"),
              m.array("boundary_edges", "i32"), m.array("edge_tags", "i32"))
    tags = m.get("tags")
    mesh = CouplingMesh(*arrays, tags.split(",") if tags else [])
    n_nodes = m.get_i64("n_nodes")
    n_triangles = m.get_i64("n_triangles")
    if n_nodes < 0 or 2 * n_nodes != mesh.xy.size:
        raise ProtocolError("length_mismatch", "%s: n_nodes=%d but xy has %d values"
                            % (_origin(m), n_nodes, mesh.xy.size))
    if n_triangles < 0 or 3 * n_triangles != mesh.triangles.size:
        raise ProtocolError("length_mismatch", "%s: n_triangles=%d but triangles has %d values"
                            % (_origin(m), n_triangles, mesh.triangles.size))
    mesh.validate()
    computed = mesh_hash_hex(mesh)
    if m.get("hash") != computed:
        raise ProtocolError("bad_mesh", "%s: hash field '%s' but the arrays hash to '%s'"
                            % (_origin(m), m.get("hash"), computed))
    return mesh


def make_porosity_message(porosity, totals, window, time, sender, steps=0, final=False):
    """Checks nothing about the values (the receiver does), so a test double can lie. `steps`
    (> 0): the DEM steps of the window this state ends; `final`: the run's last state."""
    m = Message("POROSITY", sender, window, time)
    m.add("porosity", porosity, "f64")
    for name in sorted(totals):
        m.set("totals." + name, float(totals[name]))
    if steps > 0:
        m.set("steps", int(steps))
    if final:
        m.set("final", 1)
    return m


def porosity_window(m):
    """(steps, final) of a POROSITY: the DEM steps of the window it ends (0 when absent) and
    whether it is the run's last state; ProtocolError for a bad value."""
    steps = 0
    if "steps" in m.fields:
        steps = m.get_i64("steps")
        if steps < 1:
            raise ProtocolError("out_of_range", "%s: steps = %d, a window covers at least 1 DEM "
                                "step" % (_origin(m), steps))
    final = False
    if "final" in m.fields:
        f = m.get_i64("final")
        if f not in (0, 1):
            raise ProtocolError("out_of_range", "%s: final = %d, expected 0 or 1" % (_origin(m), f))
        final = f == 1
    return steps, final


def read_porosity_message(m, n_triangles):
    """(porosity array, totals dict); ProtocolError naming the triangle."""
    _expect_type(m, "POROSITY")
    phi = m.array("porosity", "f64")
    _check_length(m, "porosity", phi.size, n_triangles, "triangles")
    _check_finite(m, "porosity", phi, "triangle")
    bad = np.flatnonzero((phi < 0.0) | (phi > 1.0))
    if bad.size:
        raise ProtocolError("out_of_range", "%s: porosity of triangle %d is %s, outside [0, 1]"
                            % (_origin(m), bad[0], format_f64(phi[bad[0]])))
    totals = _prefixed(m, "totals.")
    porosity_window(m)  # steps, final: checked as the C++ reader does
    return phi, totals


def make_pressure_message(pressure, flux, stats, window, time, sender):
    m = Message("PRESSURE", sender, window, time)
    m.add("pressure", pressure, "f64")
    m.add("flux", flux, "f64")
    for name in sorted(stats):
        m.set("stats." + name, float(stats[name]))
    return m


def read_pressure_message(m, n_nodes, n_tags):
    """(pressure, flux, stats dict); ProtocolError naming the node or tag."""
    _expect_type(m, "PRESSURE")
    p = m.array("pressure", "f64")
    q = m.array("flux", "f64")
    _check_length(m, "pressure", p.size, n_nodes, "nodes")
    _check_length(m, "flux", q.size, n_tags, "boundary tags")
    _check_finite(m, "pressure", p, "node")
    _check_finite(m, "flux", q, "tag")
    return p, q, _prefixed(m, "stats.")
