#!/usr/bin/python3
"""fake_fluid_py: the Python solver dummy for the fluid side (test double), twin of
fake_participants/fake_fluid.cpp: same options, the same annulus mesh bit for bit (so it can
run as a shadow of the C++ one: same hash), the same Thiem pressure and balanced fluxes.

Sample runs (build/bin/fake_fluid_py wraps this file with PYTHONPATH=coupler/python):
    fake_fluid_py --cells 4 --cosim ipc:///tmp/run/cosim.ipc --name shadow --case c.toml --out /tmp/run
    fake_fluid_py --hang-at-window 2 --cosim ... --name fluid
"""

import argparse
import math
import os
import signal
import sys
import time

import sandcosim as scp
from sandcosim.participant import Participant
from sandcosim.transport import PeerError, TimeoutError


def annulus(n_r, n_theta, r_well, r_outer):
    """fake_common.hpp's annulus(), operation for operation."""
    xy = []
    two_pi = 2.0 * math.acos(-1.0)
    for i in range(n_r + 1):
        r = r_well * math.pow(r_outer / r_well, float(i) / n_r)
        for j in range(n_theta):
            theta = two_pi * j / n_theta
            xy += [r * math.cos(theta), r * math.sin(theta)]

    def node(i, j):
        return i * n_theta + (j % n_theta)

    tri = []
    for i in range(n_r):
        for j in range(n_theta):
            a, b, c, d = node(i, j), node(i, j + 1), node(i + 1, j + 1), node(i + 1, j)
            tri += [a, d, c, a, c, b]
    edges, tags = [], []
    for j in range(n_theta):
        edges += [node(n_r, j), node(n_r, j + 1)]
        tags.append(0)
    for j in range(n_theta):
        edges += [node(0, j + 1), node(0, j)]
        tags.append(1)
    return scp.CouplingMesh(xy, tri, edges, tags, ["outer", "well"])


def main():
    ap = argparse.ArgumentParser(description="fake_fluid_py: solver dummy (fluid)")
    ap.add_argument("--cosim", required=True)
    ap.add_argument("--name", default="fluid")
    ap.add_argument("--case")
    ap.add_argument("--out")
    ap.add_argument("--keys")
    ap.add_argument("--cells", type=int, default=4)
    ap.add_argument("--r-well", type=float, default=0.1)
    ap.add_argument("--r-outer", type=float, default=1.0)
    ap.add_argument("--p-outer", type=float, default=1.0e6)
    ap.add_argument("--p-well", type=float, default=0.0)
    ap.add_argument("--thickness", type=float, default=1.0)
    ap.add_argument("--viscosity", type=float, default=1.0e-3)
    ap.add_argument("--k0", type=float, default=1.0e-12)
    ap.add_argument("--crash-at-window", type=int, default=-1)
    ap.add_argument("--exit-at-window", type=int, default=-1)
    ap.add_argument("--exit-code", type=int, default=1)
    ap.add_argument("--hang-at-window", type=int, default=-1)
    ap.add_argument("--garbage-at-window", type=int, default=-1)
    ap.add_argument("--bad-pressure-at-window", type=int, default=-1)
    ap.add_argument("--slow-seconds", type=float, default=0.0)
    a = ap.parse_args()
    who = "fake_fluid_py " + a.name

    n_r, n_theta = a.cells, max(8, 4 * a.cells)
    mesh = annulus(n_r, n_theta, a.r_well, a.r_outer)
    areas = [float(x) for x in mesh.triangle_areas()]
    log_ratio = math.log(a.r_outer / a.r_well)
    pressure = []
    for n in range(mesh.n_nodes):
        r = a.r_well * math.pow(a.r_outer / a.r_well, float(n // n_theta) / n_r)
        pressure.append(a.p_well + (a.p_outer - a.p_well) * math.log(r / a.r_well) / log_ratio)
    try:
        with Participant(a.cosim, a.name, "fluid", {"model": "thiem", "transient": "0"},
                         keys=a.keys) as p:
            link = p.link
            p.publish_mesh(mesh)
            for w in p.windows(mesh.n_triangles):
                t0 = time.monotonic()
                k = w.window
                if k == a.crash_at_window:
                    print("%s: crashing at window %d" % (who, k), file=sys.stderr, flush=True)
                    os.abort()
                if k == a.exit_at_window:
                    print("%s: exiting with %d at window %d" % (who, a.exit_code, k),
                          file=sys.stderr, flush=True)
                    os._exit(a.exit_code)
                if k == a.hang_at_window:
                    os.kill(os.getpid(), signal.SIGSTOP)
                if a.slow_seconds > 0:
                    time.sleep(a.slow_seconds)
                if k == a.garbage_at_window:
                    link.send_frames([scp.PROTOCOL_TAG,
                                      b"this is not a header: window %d\n" % k])
                    continue
                phi_e = w.porosity
                area = pore = 0.0
                for e, A in enumerate(areas):  # sequential, as the C++ dummy sums
                    area += A
                    pore += float(phi_e[e]) * A
                phi = min(max(pore / area, 0.01), 0.99)
                k_perm = a.k0 * phi * phi * phi / ((1 - phi) * (1 - phi))
                q = (2.0 * math.acos(-1.0) * a.thickness * (k_perm / a.viscosity)
                     * (a.p_outer - a.p_well) / log_ratio)
                pressure_k = list(pressure)
                if k == a.bad_pressure_at_window:
                    pressure_k[len(pressure_k) // 2] = float("nan")
                stats = {"iterations": 1.0, "residual": 0.0, "permeability": k_perm,
                         "storage_change": 0.0, "solve_seconds": time.monotonic() - t0}
                p.send_pressure(pressure_k, [-q, q], stats)
            return 0
    except PeerError as e:
        print("%s: %s" % (who, e), file=sys.stderr)
        return 2
    except TimeoutError as e:
        print("%s: %s" % (who, e), file=sys.stderr)
        return 3
    except Exception as e:
        print("%s: %s: %s" % (who, type(e).__name__, e), file=sys.stderr)
        return 4


if __name__ == "__main__":
    sys.exit(main())
