"""The participant mode of darcy_fenicsx.py: the coupling dialog of coupler/PROTOCOL.md, spoken
through sandcosim's Participant (coupler/python/sandcosim/participant.py), which owns it.

    F: HELLO  ->  C: WELCOME
    F: MESH (original .msh order, the same arrays and hash as the C++ flow_solver)
    loop:  C: POROSITY(k)  ->  F: PRESSURE(k)      (or ERROR, and wait for the next message)
    C: BYE  ->  F: BYE, write <out>/flow_fenicsx.h5, exit 0

Rank 0 owns the Link; the other ranks wait for its commands. They poll (Iprobe + sleep) rather
than block in a collective, because OpenMPI's blocking calls spin and would steal a core from
the DEM while the fluid has nothing to do.
"""

from __future__ import annotations

import os
import time

import numpy as np

CMD_TAG = 7301  # MPI tag of rank 0's commands to the other ranks
POLL_SECONDS = 0.005


class Commander:
    """Rank 0 tells the other ranks what to do next: ("solve", None) or ("stop", status)."""

    def __init__(self, comm):
        self.comm = comm

    def tell(self, command):
        for r in range(1, self.comm.size):
            self.comm.send(command, dest=r, tag=CMD_TAG)

    def wait(self):
        while not self.comm.Iprobe(source=0, tag=CMD_TAG):
            time.sleep(POLL_SECONDS)
        return self.comm.recv(source=0, tag=CMD_TAG)


class Ramp:
    """[flow.ramp]: boundary pressures from `reference` at `start` to their value at
    start + duration; steady Darcy is linear in them, so the field is the full one scaled."""

    def __init__(self, start, duration, reference):
        self.start, self.duration, self.reference = start, duration, reference

    def __call__(self, t):
        return min(max((t - self.start) / self.duration, 0.0), 1.0)


def drawdown_ramp(flow_case):
    """The case's Ramp, or None when the drawdown is full from the start."""
    r = flow_case.get("ramp", {}) or {}
    duration = float(r.get("duration", 0.0))
    if duration <= 0.0:
        return None
    pressures = [float(b["pressure"]) for b in flow_case.get("boundary", {}).values()]
    reference = float(r.get("reference", max(pressures)))
    return Ramp(float(r.get("start", 0.0)), duration, reference)


def stats_fields(problem, n_floored, n_capped):
    s = problem.stats
    inflow = float(np.sum(np.abs(problem.flux[problem.flux < 0.0])))
    outflow = float(np.sum(problem.flux[problem.flux > 0.0]))
    scale = max(inflow, outflow)
    return {
        "iterations": s["iterations"],
        "residual": s["residual"],
        "solve_seconds": s["solve_seconds"],
        "refresh_seconds": s["assemble_seconds"],
        "total_seconds": s["exchange_seconds"],
        "mass_balance": abs(float(problem.flux.sum())) / scale if scale > 0 else 0.0,
        "n_floored": float(n_floored),
        "n_capped": float(n_capped),
        "n_ranks": float(problem.comm.size),
        "setup_reused": s.get("setup_reused", 0.0),
    }


def run_participant(comm, args, setup):
    """Returns the exit status (0 after an orderly BYE)."""
    from fenicsx_output import write_h5

    # 1. make_grid before connecting: a bad case or mesh is reported on stderr, exit 2.
    problem, flow_case, source = setup(comm, args, args.case)
    cmd = Commander(comm)
    if comm.rank != 0:
        return follow(comm, cmd, problem)

    import sandcosim
    from sandcosim.participant import Participant
    from sandcosim.transport import PeerError, TimeoutError
    from permeability import PorosityError

    cm = problem.coupling_mesh
    update = str(flow_case.get("update"))
    tolerance = float(flow_case.get("update_tolerance"))
    law = problem.settings.permeability
    ramp = drawdown_ramp(flow_case)
    status = 0
    solved_porosity = None
    last = None  # (pressure, flux, stats)
    link = None
    try:
        link = Participant(args.cosim, args.name, "fluid",
                           {"steady": "1", "flux": "1", "mpi_ranks": str(comm.size)},
                           keys=args.keys)
        mesh = cm.to_protocol()
        link.publish_mesh(mesh)
        for w in link.windows(cm.n_triangles):
            phi = w.porosity
            try:
                law(phi)  # raises PorosityError naming the triangle, before any rank moves
            except PorosityError as e:
                link.refuse("out_of_range", str(e), {"triangle": e.triangle})
                continue
            # 2. policy, as the C++ solver: `once` keeps the first solution; `on_change`
            #    re-solves only when some triangle's porosity moved more than the tolerance.
            resolve = last is None or update == "every_window"
            if last is not None and update == "on_change":
                resolve = float(np.max(np.abs(phi - solved_porosity))) > tolerance
            if resolve:
                cmd.tell(("solve", None))
                try:
                    pressure, flux = problem.run(phi)
                except RuntimeError as e:
                    link.refuse("solver_failed", str(e))
                    continue
                raw = law.raw(phi)
                last = (pressure, flux.copy(),
                        stats_fields(problem, np.count_nonzero(raw < law.floor),
                                     np.count_nonzero(raw > law.cap)))
                solved_porosity = phi.copy()
                stats = last[2]
            else:
                stats = dict(last[2], iterations=0.0, solve_seconds=0.0, reused_solution=1.0)
            pressure, flux = last[0], last[1]
            if ramp is not None:  # the full solution scaled, as flow_solver does
                share = ramp(w.time)
                stats = dict(stats, ramp=share)
                if share < 1.0:
                    pressure = ramp.reference + share * (pressure - ramp.reference)
                    flux = share * flux
            link.send_pressure(pressure, flux, stats)
    except (TimeoutError, PeerError, sandcosim.ProtocolError) as e:
        print(f"flow_fenicsx ({args.name}): {e}", flush=True)
        status = 3
    finally:
        if link is not None:
            link.close()
    cmd.tell(("stop", status))
    if last is not None:
        permeability = problem.permeability_original()
        write_h5(os.path.join(args.out, "flow_fenicsx.h5"), problem, solved_porosity,
                 permeability, last[0], last[2], source)
    return status


def follow(comm, cmd, problem):
    """Ranks > 0: solve when rank 0 says so, until it says stop."""
    solved = False
    while True:
        what, value = cmd.wait()
        if what == "stop":
            if solved:
                problem.permeability_original()  # collective: rank 0 writes the output
            return value
        try:
            problem.run(None)
            solved = True
        except RuntimeError:
            pass  # rank 0 reports it to cosim
