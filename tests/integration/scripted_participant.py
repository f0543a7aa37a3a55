#!/usr/bin/python3
"""A scripted coupling participant for the cosim integration tests (a test double, never run by
`make run`). It plays the DEM (--name dem) or a fluid model (any other name) over the Python
Link, follows the protocol-v1 dialog exactly, and sends fields whose totals are exact,
so every check cosim computes closes to round-off unless a fault option says otherwise:

  fluid: a structured (cells x cells) triangulation of the unit square, tags outer (x = 0),
         well (x = 1), wall (y = 0, 1); pressure p = P0 (1 - x) (linear, so cosim's gradient is
         exact) and fluxes -q, +q, 0 that balance.
  dem:   porosity 0.4 + 0.1 sin(e + k); totals.solid_area = sum (1 - phi_e) A_e; counts that
         add up; totals.fluid_force_x/y = -t sum S_e grad p from the previous window.

Fault options (window K counted in this participant's own loop):
  --crash-at-window K  --exit-at-window K --exit-code C  --hang-at-window K (SIGSTOP itself)
  --garbage-at-window K  --bad-porosity-at-window K (NaN)  --wrong-hash  --wrong-solid-area
  --drop-force-at-window K (action_reaction becomes n/a)
  --step-seconds S (sleep per window)
Log lines: --warn-at-window K [--warnings N] prints N warning lines and one that is not a
warning to stderr (its log) at window K.
"""

import argparse
import math
import os
import signal
import sys
import time

import numpy as np

from sandcosim.mesh import (CouplingMesh, make_mesh_message, make_porosity_message,
                            make_pressure_message, mesh_hash_hex, read_mesh_message,
                            read_pressure_message)
from sandcosim.protocol import Message
from sandcosim.transport import Link

P0 = 1.0e5  # Pa at the outer boundary
Q = 2.5e-4  # m^3/s through the domain
DT = 1.0e-3  # s per window
THICKNESS = 0.5  # m


def square_mesh(cells):
    n = cells + 1
    xs = np.linspace(0.0, 1.0, n)
    xy = np.array([[x, y] for y in xs for x in xs]).reshape(-1)
    tri, edges, tags = [], [], []
    node = lambda i, j: j * n + i
    for j in range(cells):
        for i in range(cells):
            a, b, c, d = node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)
            tri += [a, b, c, a, c, d]
    for j in range(cells):
        edges += [node(0, j), node(0, j + 1)]
        tags.append(0)
        edges += [node(cells, j), node(cells, j + 1)]
        tags.append(1)
    for i in range(cells):
        edges += [node(i, 0), node(i + 1, 0)]
        tags.append(2)
        edges += [node(i, cells), node(i + 1, cells)]
        tags.append(2)
    return CouplingMesh(xy, tri, edges, tags, ["outer", "well", "wall"])


def fluid_force(mesh, areas, phi, p):
    xy = mesh.xy.reshape(-1, 2)
    t = mesh.triangles.reshape(-1, 3)
    f = np.zeros(2)
    for e, (i, j, k) in enumerate(t):
        a, b = xy[j] - xy[i], xy[k] - xy[i]
        det = a[0] * b[1] - a[1] * b[0]
        r1, r2 = p[j] - p[i], p[k] - p[i]
        g = np.array([(r1 * b[1] - a[1] * r2) / det, (a[0] * r2 - b[0] * r1) / det])
        f -= THICKNESS * (1.0 - phi[e]) * areas[e] * g
    return f


def fault(args, k, link):
    if args.warn_at_window == k:
        for i in range(args.warnings):
            print("scripted_participant %s: warning: number %d at window %d" % (args.name, i, k),
                  file=sys.stderr)
        print("scripted_participant %s: a line that is no warning" % args.name, file=sys.stderr)
        sys.stderr.flush()
    if args.crash_at_window == k:
        os.abort()
    if args.exit_at_window == k:
        sys.stdout.flush()
        os._exit(args.exit_code)
    if args.hang_at_window == k:
        os.kill(os.getpid(), signal.SIGSTOP)
    if args.garbage_at_window == k:
        # Frames no codec accepts (header line without '='), sent past the Message encoder.
        link._pipe.send_multipart([b"S", b"SCP/1", b"type=POROSITY\nthis is not a header"])
        return True
    return False


def wait_for_bye(link):
    while True:
        m = link.receive()
        if m.type == "BYE":
            link.send(Message("BYE", link.name))
            time.sleep(0.05)  # let the I/O thread flush before the socket closes
            return 0


def run_fluid(args, link):
    mesh = square_mesh(args.cells)
    link.send(make_mesh_message(mesh, args.name))
    x = mesh.xy.reshape(-1, 2)[:, 0]
    while True:
        m = link.receive()
        if m.type == "BYE":
            link.send(Message("BYE", link.name))
            time.sleep(0.05)
            return 0
        if m.type != "POROSITY":
            continue
        k = m.window
        if fault(args, k, link):
            continue
        p = P0 * (1.0 - x)
        stats = {"iterations": 1 + k % 3, "residual": 0.0, "solve_seconds": 0.0}
        link.send(make_pressure_message(p, np.array([-Q, Q, 0.0]), stats, k, m.time, args.name))


def run_dem(args, link, windows):
    m = link.receive()
    mesh = read_mesh_message(m)
    h = mesh_hash_hex(mesh)
    if args.wrong_hash:
        h = "%016x" % (int(h, 16) ^ 1)
    ready = Message("READY", args.name)
    ready.set("hash", h)
    link.send(ready)
    areas = mesh.triangle_areas()
    n_tri = mesh.n_triangles
    prev = None
    for k in range(windows + 1):
        if fault(args, k, link):
            m = link.receive()  # cosim answers garbage with ERROR, raised here
            continue
        phi = 0.4 + 0.1 * np.sin(np.arange(n_tri) + k)
        if args.bad_porosity_at_window == k:
            phi[n_tri // 2] = math.nan
        totals = {"solid_area": float(np.sum((1.0 - phi) * areas)) * (1.01 if args.wrong_solid_area else 1.0),
                  "n_initial": 100, "n_particles": 100 - k, "n_removed": k, "n_left": 0,
                  "thickness": THICKNESS}
        if prev is not None and not (0 <= args.drop_force_at_window <= k):
            f = fluid_force(mesh, areas, prev[0], prev[1])
            totals["fluid_force_x"], totals["fluid_force_y"] = float(f[0]), float(f[1])
        link.send(make_porosity_message(phi, totals, k, k * DT, args.name))
        if k == windows:
            break
        while True:
            m = link.receive()
            if m.type == "PRESSURE":
                break
        p, _, _ = read_pressure_message(m, mesh.n_nodes, mesh.n_tags)
        prev = (phi, p)
        if args.step_seconds > 0:
            time.sleep(args.step_seconds)
    return wait_for_bye(link)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cosim", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--case")
    ap.add_argument("--out")
    ap.add_argument("--cells", type=int, default=4)
    for opt in ("crash", "exit", "hang", "garbage", "bad-porosity", "warn"):
        ap.add_argument("--%s-at-window" % opt, type=int, default=-1)
    ap.add_argument("--exit-code", type=int, default=1)
    ap.add_argument("--warnings", type=int, default=1)
    ap.add_argument("--wrong-hash", action="store_true")
    ap.add_argument("--wrong-solid-area", action="store_true")
    ap.add_argument("--drop-force-at-window", type=int, default=-1,
                    help="stop sending totals.fluid_force_x/y from window K on")
    ap.add_argument("--step-seconds", type=float, default=0.0)
    args = ap.parse_args()
    role = "dem" if args.name == "dem" else "fluid"
    link = Link(args.cosim, args.name, role)
    try:
        welcome = link.handshake()
        windows = welcome.get_i64("windows")
        code = run_dem(args, link, windows) if role == "dem" else run_fluid(args, link)
    except Exception as e:  # noqa: BLE001 (a test double reports and exits non-zero)
        print("scripted_participant %s: %s: %s" % (args.name, type(e).__name__, e), file=sys.stderr)
        code = 1
    finally:
        link.close()
    return code


if __name__ == "__main__":
    sys.exit(main())
