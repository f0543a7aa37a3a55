#!/usr/bin/python3
"""Python twin of fake_participants/scp_echo_peer.cpp: READY for MESH, echo for the rest,
BYE ends it. Options: --cosim --name --role --slow-seconds S --hang-at-message K."""

import argparse
import os
import signal
import sys
import time

import sandcosim as scp
from sandcosim.transport import Link


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cosim", required=True)
    ap.add_argument("--name", default="echo")
    ap.add_argument("--role", default="fluid")
    ap.add_argument("--slow-seconds", type=float, default=0.0)
    ap.add_argument("--hang-at-message", type=int, default=-1)
    a = ap.parse_args()
    try:
        with Link(a.cosim, a.name, a.role) as link:
            link.handshake({"echo": "1"})
            count = 0
            while True:
                m = link.receive()
                if m.type == "BYE":
                    link.send(scp.Message("BYE", a.name))
                    return 0
                if count == a.hang_at_message:
                    os.kill(os.getpid(), signal.SIGSTOP)
                count += 1
                if a.slow_seconds > 0:
                    time.sleep(a.slow_seconds)
                if m.type == "MESH":
                    ready = scp.Message("READY", a.name)
                    ready.set("hash", scp.mesh_hash_hex(scp.read_mesh_message(m)))
                    link.send(ready)
                    continue
                m.sender = a.name
                link.send(m)
    except Exception as e:  # a test double reports and exits non-zero, never hangs
        print("echo_peer.py %s: %s: %s" % (a.name, type(e).__name__, e), file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
