#!/usr/bin/python3
"""sandcosim.participant.Participant against a Hub in this process playing cosim: each side's
dialog (HELLO/WELCOME, the mesh agreement, the windows, BYE at any point answered with
reason=done), a POROSITY that fails its checks or a stray message answered with ERROR without
ending the run, and the DEM's timing stamps."""

import os
import sys
import threading
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from sandcosim.participant import Participant  # noqa: E402
from sandcosim.transport import Hub  # noqa: E402

_n = 0


def fresh_ipc():
    global _n
    _n += 1
    return "ipc:///tmp/scp-part-%d-%d.ipc" % (os.getpid(), _n)


def square():
    """Two triangles of the unit square, tags left and right."""
    return scp.CouplingMesh([0, 0, 1, 0, 1, 1, 0, 1], [0, 1, 2, 0, 2, 3],
                            [3, 0, 1, 2], [0, 1], ["left", "right"])


class Cosim:
    """Hub-side helper: the next message from the participant."""

    def __init__(self, hub):
        self.hub = hub

    def next(self, timeout=3.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            got = self.hub.receive(0.1)
            if got is not None:
                return got[1]
        raise AssertionError("nothing from the participant")

    def welcome(self, peer):
        w = scp.Message("WELCOME", "cosim")
        w.set("windows", 2)
        w.set("exchange_every", 10)
        w.set("heartbeat_interval", 0.1)
        w.set("peer_timeout", 2.0)
        self.hub.send(peer, w)


def run_participant(target):
    box = {}

    def body():
        try:
            box["result"] = target()
        except BaseException as e:  # reported to the test thread
            box["error"] = e
    t = threading.Thread(target=body, daemon=True)
    t.start()
    return t, box


class FluidSide(unittest.TestCase):
    def test_the_dialog_refusals_and_bye(self):
        mesh = square()
        with Hub(fresh_ipc(), heartbeat_interval=0.1) as hub:
            c = Cosim(hub)

            def fluid():
                seen = []
                with Participant(hub.endpoint, "fluid", "fluid", {"steady": "1"}) as p:
                    p.publish_mesh(mesh)
                    for w in p.windows(mesh.n_triangles):
                        seen.append((w.window, w.time, list(w.porosity)))
                        p.send_pressure([1.0, 2.0, 3.0, 4.0], [-0.5, 0.5], {"iterations": 3})
                    return seen, p.ongoing
            t, box = run_participant(fluid)
            hello = c.next()
            self.assertEqual(hello.type, "HELLO")
            self.assertEqual(hello.get("capability.steady"), "1")
            c.welcome("fluid")
            m = c.next()
            self.assertEqual(m.type, "MESH")
            self.assertEqual(m.get("hash"), scp.mesh_hash_hex(mesh))
            # A stray message: ERROR unexpected, and the participant waits on.
            hub.send("fluid", scp.Message("READY", "cosim"))
            err = c.next()
            self.assertEqual((err.type, err.get("code")), ("ERROR", "unexpected"))
            # A POROSITY of the wrong length: ERROR for its window, the run goes on.
            bad = scp.Message("POROSITY", "cosim", 0, 0.0)
            bad.add("porosity", np.array([0.3]), "f64")
            hub.send("fluid", bad)
            err = c.next()
            self.assertEqual((err.type, err.get("code"), err.window),
                             ("ERROR", "length_mismatch", 0))
            good = scp.Message("POROSITY", "cosim", 0, 0.25)
            good.add("porosity", np.array([0.3, 0.4]), "f64")
            hub.send("fluid", good)
            p = c.next()
            self.assertEqual((p.type, p.window, p.time), ("PRESSURE", 0, 0.25))
            self.assertEqual(list(p.array("flux", "f64")), [-0.5, 0.5])
            self.assertEqual(p.get("stats.iterations"), "3")
            bye = scp.Message("BYE", "cosim")
            bye.set("reason", "done")
            hub.send("fluid", bye)
            answer = c.next()
            self.assertEqual((answer.type, answer.get("reason")), ("BYE", "done"))
            t.join(5.0)
            self.assertNotIn("error", box, box.get("error"))
            seen, ongoing = box["result"]
            self.assertEqual(seen, [(0, 0.25, [0.3, 0.4])])
            self.assertFalse(ongoing)


class DemSide(unittest.TestCase):
    def test_mesh_agreement_stamps_and_bye_in_place_of_pressure(self):
        mesh = square()
        with Hub(fresh_ipc(), heartbeat_interval=0.1) as hub:
            c = Cosim(hub)

            def dem():
                with Participant(hub.endpoint, "dem", "dem") as p:
                    got = p.receive_mesh()
                    m = scp.Message("POROSITY", "dem", 0, 0.0)
                    m.add("porosity", np.array([0.3, 0.3]), "f64")
                    p.send_porosity(m)
                    first = p.receive_pressure()
                    m = scp.Message("POROSITY", "dem", 1, 1e-3)
                    m.add("porosity", np.array([0.3, 0.3]), "f64")
                    p.send_porosity(m)
                    second = p.receive_pressure()  # cosim says BYE instead
                    return got.n_triangles, first.window, second, p.ongoing
            t, box = run_participant(dem)
            self.assertEqual(c.next().type, "HELLO")
            c.welcome("dem")
            hub.send("dem", scp.make_mesh_message(mesh, "cosim"))
            ready = c.next()
            self.assertEqual((ready.type, ready.get("hash")), ("READY", scp.mesh_hash_hex(mesh)))
            p0 = c.next()
            sent_at = p0.get_f64("stats.sent_at")
            self.assertLess(abs(sent_at - time.monotonic()), 5.0)  # the same steady clock
            self.assertFalse(p0.has("stats.pressure_at"))  # no PRESSURE yet
            hub.send("dem", scp.make_pressure_message([0.0] * 4, [0.0, 0.0], {}, 0, 0.0, "f"))
            p1 = c.next()
            self.assertGreaterEqual(p1.get_f64("stats.pressure_at"), sent_at)
            self.assertGreaterEqual(p1.get_f64("stats.sent_at"), p1.get_f64("stats.pressure_at"))
            bye = scp.Message("BYE", "cosim")
            bye.set("reason", "interrupted")
            hub.send("dem", bye)
            answer = c.next()
            self.assertEqual((answer.type, answer.get("reason")), ("BYE", "done"))
            t.join(5.0)
            self.assertNotIn("error", box, box.get("error"))
            self.assertEqual(box["result"], (2, 0, None, False))


if __name__ == "__main__":
    unittest.main(verbosity=2)
