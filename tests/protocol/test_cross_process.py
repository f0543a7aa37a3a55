#!/usr/bin/python3
"""A Python Hub talking to the C++ Link (scp_echo_peer) in another process: arrays bit for
bit, a slow peer kept alive by heartbeats, a SIGSTOPped peer declared dead. Mirror image of
protocol_cross_process_test.cpp."""

import os
import signal
import subprocess
import sys
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from sandcosim.transport import Hub  # noqa: E402

BIN = os.path.join(os.environ.get("SANDCOSIM_BINARY_DIR", os.path.join(HERE, "..", "..",
                                                                        "build")), "bin")
ECHO = os.path.join(BIN, "scp_echo_peer")
HEARTBEAT, TIMEOUT = 0.2, 1.5  # short, so a dead peer is found quickly

_n = 0


def fresh_ipc():
    global _n
    _n += 1
    return "ipc:///tmp/scp-pytest-%d-%d.ipc" % (os.getpid(), _n)


def jittered_mesh(rng):
    xy = np.array([[i, j] for j in range(3) for i in range(3)], dtype=float)
    xy[4] += rng.uniform(-0.1, 0.1, 2)
    tri = []
    for j in range(2):
        for i in range(2):
            a = 3 * j + i
            tri += [a, a + 1, a + 4, a, a + 4, a + 3]
    edges = [0, 1, 1, 2, 2, 5, 5, 8, 8, 7, 7, 6, 6, 3, 3, 0]
    return scp.CouplingMesh(xy, tri, edges, [0, 0, 1, 1, 0, 0, 2, 2], ["wall", "outlet", "inlet"])


class EchoPeer:
    def __init__(self, *extra):
        self.hub = Hub(fresh_ipc(), heartbeat_interval=HEARTBEAT, peer_timeout=TIMEOUT)
        self.proc = subprocess.Popen([ECHO, "--cosim", self.hub.endpoint, "--name", "dem",
                                      "--role", "dem"] + list(extra))
        peer, hello = self.next(10.0)
        assert hello.type == "HELLO" and peer == "dem", (peer, hello)
        w = scp.Message("WELCOME", "cosim")
        w.set("heartbeat_interval", HEARTBEAT)
        w.set("peer_timeout", TIMEOUT)
        self.hub.send("dem", w)

    def next(self, timeout=5.0):
        got = self.hub.receive(timeout)
        if got is None:
            raise AssertionError("no message from scp_echo_peer")
        if got[1].type == "ERROR":
            raise AssertionError("ERROR " + got[1].fields.get("text", ""))
        return got

    def bye(self):
        self.hub.send("dem", scp.Message("BYE", "cosim"))
        assert self.next()[1].type == "BYE"
        assert self.proc.wait(5) == 0

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.hub.close()


@unittest.skipUnless(os.path.exists(ECHO), "scp_echo_peer not built")
class CrossProcess(unittest.TestCase):
    def setUp(self):
        self.peers = []

    def tearDown(self):
        for p in self.peers:
            p.close()

    def peer(self, *extra):
        p = EchoPeer(*extra)
        self.peers.append(p)
        return p

    def test_cpp_peer_agrees_on_the_mesh_hash_and_echoes_bit_for_bit(self):
        rng = np.random.default_rng(2026)
        p = self.peer()
        mesh = jittered_mesh(rng)
        p.hub.send("dem", scp.make_mesh_message(mesh, "cosim"))
        ready = p.next()[1]
        self.assertEqual(ready.type, "READY")
        self.assertEqual(ready.get("hash"), scp.mesh_hash_hex(mesh))

        phi = rng.uniform(0, 1, mesh.n_triangles)
        totals = {"solid_area": float(rng.uniform()), "n_particles": 77.0}
        p.hub.send("dem", scp.make_porosity_message(phi, totals, 9, 9 * 1.1e-4, "cosim"))
        echo = p.next()[1]
        self.assertEqual((echo.sender, echo.window, echo.time), ("dem", 9, 9 * 1.1e-4))
        phi_back, totals_back = scp.read_porosity_message(echo, mesh.n_triangles)
        self.assertEqual(phi_back.tobytes(), phi.tobytes())
        self.assertEqual(totals_back, totals)

        pressure = rng.uniform(-5e6, 5e6, mesh.n_nodes)
        flux = np.array([-1e-6, 0.0, 5e-324])
        p.hub.send("dem", scp.make_pressure_message(pressure, flux, {"iterations": 3.0}, 9,
                                                    9 * 1.1e-4, "cosim"))
        p_back, q_back, stats = scp.read_pressure_message(p.next()[1], mesh.n_nodes, 3)
        self.assertEqual(p_back.tobytes(), pressure.tobytes())
        self.assertEqual(q_back.tobytes(), flux.tobytes())
        self.assertEqual(stats, {"iterations": 3.0})
        p.bye()

    def test_heartbeats_keep_a_slow_cpp_peer_alive(self):
        p = self.peer("--slow-seconds", "0.8")  # 4 heartbeat intervals, ~half the timeout
        worst = 0.0
        for k in range(2):
            m = scp.Message("POROSITY", "cosim", k, 0.0)
            m.add("porosity", [0.5])
            p.hub.send("dem", m)
            while True:
                got = p.hub.receive(0.05)
                if got:
                    break
                worst = max(worst, p.hub.silence("dem"))
            self.assertEqual(got[1].window, k)
        # heard every 0.2 s while it slept (0.8 s of silence otherwise); slack for a loaded
        # 2-core machine
        self.assertLess(worst, 0.7)
        p.bye()

    def test_a_stopped_cpp_peer_is_declared_dead_after_the_peer_timeout(self):
        p = self.peer("--hang-at-message", "0")
        p.hub.send("dem", scp.Message("POROSITY", "cosim", 0, 0.0))
        t0 = time.monotonic()
        while p.hub.silence("dem") <= TIMEOUT:
            self.assertIsNone(p.hub.receive(0.05), "a stopped peer sent something")
            self.assertLess(time.monotonic() - t0, 10.0, "never declared dead")
        waited = time.monotonic() - t0
        with open("/proc/%d/stat" % p.proc.pid) as f:
            self.assertEqual(f.read().rsplit(")", 1)[1].split()[0], "T")  # stopped
        self.assertGreater(waited, TIMEOUT - HEARTBEAT - 0.05)
        self.assertLess(waited, TIMEOUT + 1.0)  # plus poll slices on a loaded machine
        p.proc.send_signal(signal.SIGKILL)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
