#!/usr/bin/python3
"""The solver dummies (fake_dem, fake_fluid, fake_fluid_py) against a minimal scripted cosim
written on the Python Hub: the whole dialog with its physics checks, a Python shadow of the
C++ fluid, and every fault option. Short timeouts (0.2 s heartbeat, 1.5 s peer timeout)."""

import math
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
HEARTBEAT, TIMEOUT = 0.2, 1.5
EVERY, DT = 10, 1e-5
P_OUTER, R_WELL, R_OUTER = 1.0e6, 0.1, 1.0  # the dummies' defaults
_n = 0


class Dead(Exception):
    def __init__(self, name, status):
        super().__init__("%s exited with %s" % (name, status))
        self.name, self.status = name, status


class Silent(Exception):
    def __init__(self, name):
        super().__init__("%s silent for more than %.1f s" % (name, TIMEOUT))
        self.name = name


class ScriptedCosim:
    """Just enough of cosim to drive the dialog of PROTOCOL.md §4 and watch the peers."""

    def __init__(self, windows):
        global _n
        _n += 1
        self.windows = windows
        self.hub = Hub("ipc:///tmp/scp-fake-%d-%d.ipc" % (os.getpid(), _n),
                       heartbeat_interval=HEARTBEAT, peer_timeout=TIMEOUT)
        self.procs = {}
        self.worst_silence = {}
        self.early = []  # messages that arrived while other peers were still saying HELLO

    def start(self, name, program, *options):
        argv = [os.path.join(BIN, program)] + list(options) + [
            "--cosim", self.hub.endpoint, "--name", name, "--case", "/nonexistent/case.toml",
            "--out", "/tmp"]
        self.procs[name] = subprocess.Popen(argv, stderr=subprocess.PIPE)
        self.worst_silence[name] = 0.0

    def expect(self, name, mtype):
        return self.expect_from((name,), mtype)[1]

    def expect_from(self, names, mtype):
        """(peer, message) for the next message, which must be of type mtype from one of
        `names`; raises Dead or Silent."""
        while True:
            got = self.early.pop(0) if self.early else self.hub.receive(0.05)
            for peer, p in self.procs.items():
                if p.poll() is not None and not (got and got[0] == peer):
                    raise Dead(peer, p.returncode)
                if self.hub.knows(peer):
                    s = self.hub.silence(peer)
                    self.worst_silence[peer] = max(self.worst_silence[peer], s)
                    if s > TIMEOUT:
                        raise Silent(peer)
            if got is None:
                continue
            peer, m = got
            if peer not in names:
                raise AssertionError("%s from %s while waiting for %s from %s"
                                     % (m.type, peer, mtype, "/".join(names)))
            if m.type != mtype:
                raise AssertionError("%s from %s, expected %s: %s" % (m.type, peer, mtype,
                                                                      m.fields))
            return peer, m

    def handshake(self):
        pending = set(self.procs)
        deadline = time.monotonic() + 15  # interpreters start slowly on a loaded machine
        while pending:
            got = self.hub.receive(0.1)
            self.assertAlive()
            if time.monotonic() > deadline:
                raise AssertionError("no HELLO from %s" % pending)
            if got is None:
                continue
            peer, hello = got
            if hello.type != "HELLO":
                self.early.append(got)
                continue
            assert peer in pending, (peer, hello)
            assert hello.get("protocol") == "1"
            w = scp.Message("WELCOME", "cosim")
            w.set("run_id", "test")
            w.set("windows", self.windows)
            w.set("exchange_every", EVERY)
            w.set("dt", DT)
            w.set("heartbeat_interval", HEARTBEAT)
            w.set("peer_timeout", TIMEOUT)
            self.hub.send(peer, w)
            pending.discard(peer)

    def assertAlive(self):
        for peer, p in self.procs.items():
            if p.poll() is not None:
                raise Dead(peer, p.returncode)

    def run(self, fluids=("fluid",)):
        """The dialog; returns (mesh, [(porosity msg, {fluid: pressure msg})...], final)."""
        self.handshake()
        meshes = dict(self.expect_from(fluids, "MESH") for _ in fluids)
        mesh = scp.read_mesh_message(meshes[fluids[0]])
        for f in fluids[1:]:
            assert meshes[f].get("hash") == meshes[fluids[0]].get("hash"), "mesh_mismatch"
        self.hub.send("dem", meshes[fluids[0]])
        ready = self.expect("dem", "READY")
        if ready.get("hash") != scp.mesh_hash_hex(mesh):
            raise AssertionError("READY hash %s, MESH hash %s"
                                 % (ready.get("hash"), scp.mesh_hash_hex(mesh)))
        record = []
        for k in range(self.windows):
            por = self.expect("dem", "POROSITY")
            scp.read_porosity_message(por, mesh.n_triangles)
            answers = {}
            for f in fluids:
                self.hub.send(f, por)
            while len(answers) < len(fluids):  # the fluids answer in any order
                f, m = self.expect_from([f for f in fluids if f not in answers], "PRESSURE")
                scp.read_pressure_message(m, mesh.n_nodes, mesh.n_tags)
                answers[f] = m
            self.hub.send("dem", answers[fluids[0]])
            record.append((por, answers))
        final = self.expect("dem", "POROSITY")
        scp.read_porosity_message(final, mesh.n_triangles)
        return mesh, record, final

    def bye(self, reason="done"):
        b = scp.Message("BYE", "cosim")
        b.set("reason", reason)
        for peer in self.procs:
            if self.hub.knows(peer) and self.procs[peer].poll() is None:
                self.hub.send(peer, b)
        statuses = {}
        for peer, p in self.procs.items():
            statuses[peer] = p.wait(10)
        return statuses

    def close(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
            p.stderr.close()
        self.hub.close()


def force_from(mesh, phi, p, thickness=1.0):
    """-t sum_e S_e grad(p)_e, S_e = (1 - phi_e) A_e: what fake_dem must report."""
    xy = mesh.xy.reshape(-1, 2)
    t = mesh.triangles.reshape(-1, 3)
    areas = mesh.triangle_areas()
    a, b, c = xy[t[:, 0]], xy[t[:, 1]], xy[t[:, 2]]
    pa, pb, pc = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    gx = (pa * (b[:, 1] - c[:, 1]) + pb * (c[:, 1] - a[:, 1]) + pc * (a[:, 1] - b[:, 1])) / (2 * areas)
    gy = (pa * (c[:, 0] - b[:, 0]) + pb * (a[:, 0] - c[:, 0]) + pc * (b[:, 0] - a[:, 0])) / (2 * areas)
    s = (1 - phi) * areas
    # The scale of the terms: on a symmetric annulus the net force is ~0, so round-off is
    # judged against the sum of the magnitudes, not against the result.
    scale = thickness * np.sum(s * np.hypot(gx, gy))
    return -thickness * np.sum(s * gx), -thickness * np.sum(s * gy), scale


@unittest.skipUnless(os.path.exists(os.path.join(BIN, "fake_dem")), "dummies not built")
class Dialog(unittest.TestCase):
    def setUp(self):
        self.cosim = None

    def tearDown(self):
        if self.cosim:
            self.cosim.close()

    def make(self, windows, dem=(), fluid=(), fluid_program="fake_fluid", shadow=None):
        self.cosim = ScriptedCosim(windows)
        self.cosim.start("dem", "fake_dem", *dem)
        self.cosim.start("fluid", fluid_program, "--cells", "3", *fluid)
        if shadow:
            self.cosim.start("shadow", shadow, "--cells", "3")
        return self.cosim

    def check_physics(self, mesh, record, final, windows):
        areas = mesh.triangle_areas()
        r = np.hypot(mesh.xy[0::2], mesh.xy[1::2])
        thiem = P_OUTER * np.log(r / R_WELL) / math.log(R_OUTER / R_WELL)
        prev = None
        for k, (por, answers) in enumerate(record + [(final, None)]):
            self.assertEqual(por.window, k)
            self.assertEqual(por.time, k * EVERY * DT)  # same product as fake_dem: exact
            phi, totals = scp.read_porosity_message(por, mesh.n_triangles)
            solid = float(np.dot(1 - phi, areas))
            # different summation order from the C++ loop: a few ulps of the sum
            self.assertAlmostEqual(totals["solid_area"] / solid, 1.0, delta=1e-12)
            self.assertEqual(totals["n_initial"],
                             totals["n_particles"] + totals["n_removed"] + totals["n_left"])
            self.assertGreaterEqual(totals["removed_area"], 0.0)
            if prev is None:
                self.assertEqual((totals["fluid_force_x"], totals["fluid_force_y"]), (0.0, 0.0))
            else:
                fx, fy, scale = force_from(mesh, *prev)
                self.assertGreater(scale, 0.0)
                # summation order again: 1e-12 of the summed magnitudes (~1e-16 per term)
                self.assertLess(abs(totals["fluid_force_x"] - fx), 1e-12 * scale)
                self.assertLess(abs(totals["fluid_force_y"] - fy), 1e-12 * scale)
            if answers is None:
                break
            p, q, stats = scp.read_pressure_message(answers["fluid"], mesh.n_nodes, 2)
            self.assertEqual(answers["fluid"].window, k)
            # Thiem from hypot(x, y) vs the dummy's exact ring radius: a few ulps of r, which
            # ln() turns into ~1e-15 relative; 1e-9 of p_outer is far above it.
            self.assertLess(np.max(np.abs(p - thiem)), 1e-9 * P_OUTER)
            self.assertEqual(q[0] + q[1], 0.0)  # -Q + Q: exact balance
            self.assertGreater(q[1], 0.0)       # out of the domain at the well
            self.assertEqual(stats["iterations"], 1.0)
            prev = (phi, p)
        return

    def test_full_dialog_with_the_cpp_dummies(self):
        c = self.make(5)
        mesh, record, final = c.run()
        self.assertEqual((mesh.n_nodes, mesh.n_triangles, mesh.tag_names), (48, 72, ["outer", "well"]))
        self.check_physics(mesh, record, final, 5)
        # the porosity erodes towards the well as windows pass
        phi0, _ = scp.read_porosity_message(record[0][0], mesh.n_triangles)
        phiN, _ = scp.read_porosity_message(final, mesh.n_triangles)
        self.assertTrue(np.all(phiN >= phi0) and np.max(phiN) > np.max(phi0))
        self.assertEqual(c.bye(), {"dem": 0, "fluid": 0})

    def test_python_fluid_is_an_exact_shadow_of_the_cpp_fluid(self):
        c = self.make(3, shadow="fake_fluid_py")
        mesh, record, final = c.run(fluids=("fluid", "shadow"))
        self.check_physics(mesh, record, final, 3)
        for por, answers in record:
            pc, qc, _ = scp.read_pressure_message(answers["fluid"], mesh.n_nodes, 2)
            pp, qp, _ = scp.read_pressure_message(answers["shadow"], mesh.n_nodes, 2)
            self.assertEqual(pc.tobytes(), pp.tobytes())  # same libm calls, same order
            # the flux goes through the triangle areas (numpy vs C++ arithmetic): ulps
            np.testing.assert_allclose(qp, qc, rtol=1e-12)
        self.assertEqual(c.bye(), {"dem": 0, "fluid": 0, "shadow": 0})

    def test_python_fluid_runs_the_whole_dialog(self):
        c = self.make(4, fluid_program="fake_fluid_py")
        mesh, record, final = c.run()
        self.check_physics(mesh, record, final, 4)
        self.assertEqual(c.bye(), {"dem": 0, "fluid": 0})

    def test_slow_participants_stay_alive(self):
        # 1.0 s a window: five heartbeat intervals, under the 1.5 s peer timeout. Without
        # heartbeats the silence would pass 1.0 s; with them it stays near 0.2 s (0.9: slack
        # for a loaded 2-core machine).
        c = self.make(2, dem=("--slow-seconds", "1.0"), fluid=("--slow-seconds", "1.0"))
        c.run()
        self.assertLess(max(c.worst_silence.values()), 0.9)
        self.assertEqual(c.bye(), {"dem": 0, "fluid": 0})

    def test_step_seconds_only_slows_the_dem(self):
        c = self.make(3, dem=("--step-seconds", "0.2"))
        t0 = time.monotonic()
        c.run()
        self.assertGreater(time.monotonic() - t0, 3 * 0.2)
        self.assertEqual(c.bye(), {"dem": 0, "fluid": 0})


@unittest.skipUnless(os.path.exists(os.path.join(BIN, "fake_dem")), "dummies not built")
class Faults(unittest.TestCase):
    def setUp(self):
        self.cosim = None

    def tearDown(self):
        if self.cosim:
            self.cosim.close()

    def make(self, windows=4, dem=(), fluid=(), fluid_program="fake_fluid"):
        self.cosim = ScriptedCosim(windows)
        self.cosim.start("dem", "fake_dem", *dem)
        self.cosim.start("fluid", fluid_program, "--cells", "2", *fluid)
        return self.cosim

    def test_crash_is_seen_as_death_by_sigabrt(self):
        for who, program in (("dem", "fake_fluid"), ("fluid", "fake_fluid"),
                             ("fluid", "fake_fluid_py")):
            with self.subTest(who=who, program=program):
                opt = ("--crash-at-window", "2")
                c = self.make(dem=opt if who == "dem" else (),
                              fluid=opt if who == "fluid" else (), fluid_program=program)
                with self.assertRaises(Dead) as ctx:
                    c.run()
                self.assertEqual((ctx.exception.name, ctx.exception.status),
                                 (who, -signal.SIGABRT))
                other = "fluid" if who == "dem" else "dem"
                self.assertEqual(c.bye("error")[other], 0)
                c.close()
                self.cosim = None

    def test_exit_code_is_passed_through(self):
        for program in ("fake_fluid", "fake_fluid_py"):
            with self.subTest(program=program):
                c = self.make(fluid=("--exit-at-window", "1", "--exit-code", "7"),
                              fluid_program=program)
                with self.assertRaises(Dead) as ctx:
                    c.run()
                self.assertEqual((ctx.exception.name, ctx.exception.status), ("fluid", 7))
                c.close()
                self.cosim = None
        c = self.make(dem=("--exit-at-window", "0", "--exit-code", "5"))
        with self.assertRaises(Dead) as ctx:
            c.run()
        self.assertEqual((ctx.exception.name, ctx.exception.status), ("dem", 5))

    def test_hang_is_seen_as_silence_after_the_peer_timeout(self):
        for who, program in (("dem", "fake_fluid"), ("fluid", "fake_fluid_py")):
            with self.subTest(who=who, program=program):
                opt = ("--hang-at-window", "1")
                c = self.make(dem=opt if who == "dem" else (),
                              fluid=opt if who == "fluid" else (), fluid_program=program)
                t0 = time.monotonic()
                with self.assertRaises(Silent) as ctx:
                    c.run()
                self.assertEqual(ctx.exception.name, who)
                with open("/proc/%d/stat" % c.procs[who].pid) as f:
                    self.assertEqual(f.read().rsplit(")", 1)[1].split()[0], "T")
                self.assertLess(time.monotonic() - t0, 15.0)
                c.procs[who].send_signal(signal.SIGKILL)
                c.close()
                self.cosim = None

    def test_garbage_gets_an_error_and_the_run_can_end_cleanly(self):
        for who, program in (("dem", "fake_fluid"), ("fluid", "fake_fluid"),
                             ("fluid", "fake_fluid_py")):
            with self.subTest(who=who, program=program):
                opt = ("--garbage-at-window", "1")
                c = self.make(dem=opt if who == "dem" else (),
                              fluid=opt if who == "fluid" else (), fluid_program=program)
                with self.assertRaises(AssertionError) as ctx:
                    c.run()
                self.assertIn("ERROR from %s" % who, str(ctx.exception))
                self.assertIn("'code': 'malformed'", str(ctx.exception))
                self.assertIn("'source': 'hub'", str(ctx.exception))
                # the hub told the sender ERROR(malformed): it exits 2; the other one says BYE
                other = "fluid" if who == "dem" else "dem"
                self.assertEqual(c.bye("error"), {who: 2, other: 0})
                c.close()
                self.cosim = None

    def test_bad_porosity_is_rejected_naming_the_triangle(self):
        c = self.make(dem=("--bad-porosity-at-window", "2"))
        with self.assertRaises(scp.ProtocolError) as ctx:
            c.run()
        self.assertEqual(ctx.exception.code, "non_finite")
        # cells=2: 8 x 2 cells, 32 triangles; the dummy poisons triangle n/2
        self.assertIn("triangle 16 is nan", str(ctx.exception))
        self.assertIn("(window 2)", str(ctx.exception))
        e = scp.Message("ERROR", "cosim", 2, 0.0)
        e.set("code", ctx.exception.code)
        e.set("text", str(ctx.exception))
        c.hub.send("dem", e)
        self.assertEqual(c.procs["dem"].wait(10), 2)  # a participant told ERROR exits 2

    def test_bad_pressure_is_rejected_naming_the_node(self):
        for program in ("fake_fluid", "fake_fluid_py"):
            with self.subTest(program=program):
                c = self.make(fluid=("--bad-pressure-at-window", "1"), fluid_program=program)
                with self.assertRaises(scp.ProtocolError) as ctx:
                    c.run()
                self.assertEqual(ctx.exception.code, "non_finite")
                self.assertIn("pressure of node", str(ctx.exception))
                c.close()
                self.cosim = None

    def test_wrong_hash_is_caught_at_ready(self):
        c = self.make(dem=("--wrong-hash",))
        with self.assertRaises(AssertionError) as ctx:
            c.run()
        self.assertIn("READY hash", str(ctx.exception))
        self.assertEqual(c.bye("error"), {"dem": 0, "fluid": 0})

    def test_a_participant_exits_3_when_cosim_goes_silent(self):
        c = self.make()
        c.handshake()
        c.expect("fluid", "MESH")
        # cosim stops listening (and so stops its heartbeats): both time out, status 3
        self.assertEqual(c.procs["fluid"].wait(10), 3)
        self.assertEqual(c.procs["dem"].wait(10), 3)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
