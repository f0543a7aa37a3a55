#!/usr/bin/python3
"""The Python Hub and Link in one process, and raw zmq sockets sending garbage to each."""

import os
import sys
import threading
import time
import unittest

import zmq

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from sandcosim.transport import Hub, Link, PeerError, TimeoutError, check_endpoint  # noqa: E402

_n = 0


def fresh_ipc():
    global _n
    _n += 1
    return "ipc:///tmp/scp-pyt-%d-%d.ipc" % (os.getpid(), _n)


class Endpoints(unittest.TestCase):
    def test_checks(self):
        check_endpoint("ipc:///tmp/a.ipc")
        check_endpoint("tcp://127.0.0.1:0")
        for bad in ("tcp://127.0.0.1:65536", "tcp://127.0.0.1", "udp://x:1", "ipc://",
                    "ipc:///tmp/" + "x" * 100 + ".ipc"):
            with self.assertRaises(ValueError, msg=bad):
                check_endpoint(bad)

    def test_tcp_port_zero_gives_the_real_port(self):
        with Hub("tcp://127.0.0.1:0") as hub:
            port = int(hub.endpoint.rsplit(":", 1)[1])
            self.assertTrue(0 < port <= 65535)


class HubAndLink(unittest.TestCase):
    def test_handshake_adopts_welcome_timing_and_errors_become_peer_errors(self):
        with Hub(fresh_ipc(), heartbeat_interval=0.1) as hub:
            result = {}

            def participant():
                with Link(hub.endpoint, "fluid", "fluid") as link:
                    w = link.handshake({"mpi_ranks": 4})
                    result["timing"] = (link.heartbeat_interval, link.peer_timeout)
                    result["run"] = w.get("run_id")
                    try:
                        link.receive()
                    except PeerError as e:
                        result["code"] = e.code

            t = threading.Thread(target=participant)
            t.start()
            peer, hello = hub.receive(5.0)
            self.assertEqual((peer, hello.get("role"), hello.get("capabilities"),
                              hello.get("capability.mpi_ranks"), hello.get_i64("pid")),
                             ("fluid", "fluid", "mpi_ranks", "4", os.getpid()))
            w = scp.Message("WELCOME", "cosim")
            w.set("run_id", "r1")
            w.set("heartbeat_interval", 0.25)
            w.set("peer_timeout", 2.0)
            hub.send("fluid", w)
            e = scp.Message("ERROR", "cosim")
            e.set("code", "mesh_mismatch")
            hub.send("fluid", e)
            t.join(5)
            self.assertEqual(result, {"timing": (0.25, 2.0), "run": "r1", "code": "mesh_mismatch"})

    def test_link_times_out_on_a_silent_hub_but_not_on_a_heartbeating_one(self):
        with Hub(fresh_ipc(), heartbeat_interval=0.1) as hub:
            with Link(hub.endpoint, "dem", "dem", 0.1, 0.5) as link:
                link.send(scp.Message("HELLO", "dem"))
                t0 = time.monotonic()
                with self.assertRaises(TimeoutError):
                    link.receive()
                # 0.5 s timeout from connect, plus a 50 ms poll slice; loaded-machine slack
                self.assertTrue(0.4 < time.monotonic() - t0 < 1.5)
        with Hub(fresh_ipc(), heartbeat_interval=0.1) as hub:
            stop = threading.Event()

            def cosim():
                while not stop.is_set():
                    hub.receive(0.02)

            with Link(hub.endpoint, "dem", "dem", 0.1, 0.5) as link:
                link.send(scp.Message("HELLO", "dem"))
                t = threading.Thread(target=cosim)
                t.start()
                self.assertIsNone(link.receive_for(1.5))  # three timeouts of heartbeats only
                stop.set()
                t.join()

    def test_idle_link_heartbeats(self):
        with Hub(fresh_ipc(), heartbeat_interval=0.1) as hub:
            with Link(hub.endpoint, "dem", "dem", 0.1, 5.0) as link:
                link.send(scp.Message("HELLO", "dem"))
                hub.receive(5.0)
                worst = 0.0
                end = time.monotonic() + 1.0
                while time.monotonic() < end:
                    self.assertIsNone(hub.receive(0.05))
                    worst = max(worst, hub.silence("dem"))
                # 1.0 s without heartbeats; ~0.1-0.2 s with them; room for a loaded machine
                self.assertLess(worst, 0.6)


class Garbage(unittest.TestCase):
    def test_hub_answers_garbage_with_error_and_carries_on(self):
        with Hub(fresh_ipc()) as hub:
            ctx = zmq.Context.instance()
            raw = ctx.socket(zmq.DEALER)
            raw.setsockopt(zmq.LINGER, 0)
            raw.connect(hub.endpoint)
            cases = [([b"hello"], "malformed"),
                     ([b"SCP/0", b"type=HELLO\n"], "bad_version"),
                     ([b"SCP/1", b"type=HELLO\nsender=x\nwindow=-1\ntime=0\narray=a f64 2\n",
                       b"short"], "length_mismatch"),
                     ([b"SCP/1", b"\xff\xfe\x00"], "malformed"),
                     # a HEARTBEAT in name only: answered as malformed, not taken for liveness
                     ([b"SCP/1", b"type=HEARTBEAT\nsender=x\nwindow=abc\ntime=0\n"],
                      "malformed"),
                     ([b"SCP/1", b"type=HEARTBEAT\n"], "malformed")]
            for frames, code in cases:
                raw.send_multipart(frames)
                peer, report = hub.receive(5.0)
                self.assertEqual((report.type, report.get("code"), report.get("source")),
                                 ("ERROR", code, "hub"))
                self.assertTrue(peer.startswith("#"))
                self.assertTrue(raw.poll(2000))
                reply = scp.decode(raw.recv_multipart())
                self.assertEqual((reply.type, reply.get("code")), ("ERROR", code))
            raw.close()
            with Link(hub.endpoint, "dem", "dem") as link:
                link.send(scp.Message("HELLO", "dem"))
                self.assertEqual(hub.receive(5.0)[0], "dem")

    def test_link_answers_garbage_and_raises(self):
        ctx = zmq.Context.instance()
        router = ctx.socket(zmq.ROUTER)
        router.setsockopt(zmq.LINGER, 0)
        ep = fresh_ipc()
        router.bind(ep)
        with Link(ep, "dem", "dem", 0.1, 5.0) as link:
            link.send(scp.Message("HELLO", "dem"))
            self.assertTrue(router.poll(2000))
            identity = router.recv_multipart()[0]
            router.send_multipart([identity, b"SCP/2", b"type=PRESSURE\n"])
            with self.assertRaises(scp.ProtocolError) as ctx_:
                link.receive_for(2.0)
            self.assertEqual(ctx_.exception.code, "bad_version")
            for _ in range(50):
                if not router.poll(200):
                    continue
                m = scp.decode(router.recv_multipart()[1:])
                if m.type == "ERROR":
                    self.assertEqual(m.get("code"), "bad_version")
                    break
            else:
                self.fail("no ERROR reached cosim")
        router.close()


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
