#!/usr/bin/python3
"""Live cross-check: the C++ flow_solver (name "fluid") and the FEniCSx participant on 2 MPI
ranks (name "shadow") join one scripted cosim (a sandcosim Hub) and get the same dialog:
HELLO/WELCOME, MESH, then POROSITY for two windows with strongly heterogeneous fields, BYE.

Asserts: both publish the same coupling mesh (identical arrays and hash: the FEniCSx side
builds the perforation mesh with the same gmsh calls and read-back), both answer every window,
max|p_cpp - p_fenicsx| / (p_max - p_min) <= 1e-9 and equal boundary fluxes to 1e-9 relative,
a bad porosity is answered with ERROR (not a crash), and both exit 0 after BYE.
"""

import os
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fenicsx_common as fc  # noqa: E402

TIMEOUT = 90.0  # s for any one reply; the first FEniCSx start includes JIT compilation


class LiveCrossCheck(fc.Case):
    def test_cpp_and_fenicsx_answer_alike(self):
        import numpy as np
        from sandcosim.mesh import (make_porosity_message, read_mesh_message,
                                    read_pressure_message)
        from sandcosim.protocol import Message
        from sandcosim.transport import Hub

        # Arrange
        tmp = tempfile.mkdtemp(prefix="fxlive")
        case = os.path.join(tmp, "case.toml")
        fc.write_case(case, 'kind = "perforation"\nwell_radius = 0.01\nouter_radius = 0.1\n'
                      'size_well = 0.002\nsize_outer = 0.012', 'source = "uniform"')
        endpoint = "ipc://" + os.path.join(tmp, "cosim.ipc")
        hub = Hub(endpoint, heartbeat_interval=0.5, peer_timeout=TIMEOUT)
        procs = {
            "fluid": subprocess.Popen([fc.FLOW_SOLVER, "--cosim", endpoint, "--name", "fluid",
                                       "--case", case, "--out", os.path.join(tmp, "cpp")],
                                      env=fc.MPI_ENV),
            "shadow": subprocess.Popen([fc.FLOW_FENICSX, "--np", "2", "--cosim", endpoint,
                                        "--name", "shadow", "--case", case, "--out",
                                        os.path.join(tmp, "fx")], env=fc.MPI_ENV),
        }
        try:
            self._dialog(hub, procs, np, Message, make_porosity_message, read_mesh_message,
                         read_pressure_message)
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.kill()
            hub.close()

    def _next(self, hub, want):
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            got = hub.receive(1.0)
            if got is not None:
                peer, m = got
                self.assertEqual(m.type, want, f"{peer} sent {m.type} {m.fields}")
                return peer, m
        self.fail(f"no {want} within {TIMEOUT} s")

    def _both(self, hub, want):
        out = {}
        while len(out) < 2:
            peer, m = self._next(hub, want)
            out[peer] = m
        return out

    def _dialog(self, hub, procs, np, Message, make_porosity_message, read_mesh_message,
                read_pressure_message):
        for peer, hello in self._both(hub, "HELLO").items():
            self.assertEqual(hello.get("role"), "fluid")
            w = Message("WELCOME", "cosim")
            for k, v in (("run_id", "fxlive"), ("windows", 2), ("exchange_every", 1),
                         ("heartbeat_interval", 0.5), ("peer_timeout", TIMEOUT)):
                w.set(k, v)
            hub.send(peer, w)

        meshes = {peer: read_mesh_message(m) for peer, m in self._both(hub, "MESH").items()}
        cpp, fx = meshes["fluid"], meshes["shadow"]
        self.assertEqual(cpp.hash(), fx.hash())
        self.assertTrue(np.array_equal(cpp.xy, fx.xy))
        self.assertEqual(cpp.tag_names, fx.tag_names)
        n_tri = cpp.n_triangles
        centroids = cpp.xy.reshape(-1, 2)[cpp.triangles.reshape(-1, 3)].mean(axis=1)

        for window in range(2):
            phi = fc.heterogeneous_porosity(centroids, seed=11 + window)
            self.assertTrue(np.any(phi == 0.0) and np.any(phi == 1.0))
            for peer in ("fluid", "shadow"):
                hub.send(peer, make_porosity_message(phi, {"solid_area": 0.0}, window,
                                                     1e-3 * window, "dem"))
            answers = {peer: read_pressure_message(m, cpp.n_nodes, cpp.n_tags)
                       for peer, m in self._both(hub, "PRESSURE").items()}
            (p_c, q_c, _), (p_f, q_f, s_f) = answers["fluid"], answers["shadow"]
            span = p_c.max() - p_c.min()
            diff = np.abs(p_c - p_f).max() / span
            flux_diff = np.abs(q_c - q_f).max() / np.abs(q_c).max()
            print(f"window {window}: max|dp|/span = {diff:.3e}, flux rel diff = "
                  f"{flux_diff:.3e}, fluxes cpp {q_c}, fenicsx {q_f}, "
                  f"fenicsx ranks {s_f.get('n_ranks')}")
            # both solve the same linear system with direct factorisations; 1e-9 leaves many
            # orders of magnitude for round-off at a 1e10 permeability contrast
            self.assertLessEqual(diff, 1e-9)
            self.assertLessEqual(flux_diff, 1e-9)
            self.assertEqual(s_f.get("n_ranks"), 2.0)

        # A porosity outside [0, 1] is refused with ERROR naming the triangle, and the
        # participant keeps going.
        bad = np.full(n_tri, 0.3)
        bad[5] = 1.5
        hub.send("shadow", make_porosity_message(bad, {}, 2, 2e-3, "dem"))
        _, err = self._next(hub, "ERROR")
        self.assertEqual(err.get("code"), "out_of_range")
        self.assertIn("triangle 5", err.get("text"))

        for peer in ("fluid", "shadow"):
            bye = Message("BYE", "cosim")
            bye.set("reason", "done")
            hub.send(peer, bye)
        self._both(hub, "BYE")
        for name, p in procs.items():
            self.assertEqual(p.wait(timeout=TIMEOUT), 0, name)


if __name__ == "__main__":
    fc.skip_unless(fc.FLOW_FENICSX, fc.FLOW_SOLVER)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
