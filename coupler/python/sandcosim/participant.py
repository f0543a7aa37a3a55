"""The participant side of the coupling protocol (coupler/PROTOCOL.md), twin of the C++
coupler::Participant (coupler/transport/include/coupler/participant.hpp), so that a solver keeps only its
physics. It owns the dialog: HELLO / WELCOME with the solver's capabilities, the mesh agreement,
each window's POROSITY and PRESSURE with their checks, ERROR for a message it cannot use, the
heartbeats (the Link's thread), and the end: cosim's BYE, at any point, answered with BYE
reason=done.

A fluid model:

    with Participant(endpoint, name, "fluid", {"steady": "1"}) as p:
        p.publish_mesh(mesh)
        for w in p.windows(mesh.n_triangles):
            p.send_pressure(*solve(w.porosity))
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

from .curve_keys import link_curve_settings
from .mesh import (make_mesh_message, make_pressure_message, mesh_hash_hex, read_mesh_message,
                   read_porosity_message)
from .protocol import Message, ProtocolError
from .transport import Link


@dataclass
class PorosityWindow:
    """One window's porosity as the fluid side receives it."""
    window: int
    time: float  # s, the simulated time at the window's start
    porosity: object  # numpy array, per triangle, checked against the mesh
    totals: dict = field(default_factory=dict)
    message: Message = None  # as received: its other fields (checkpoint, scale.*, stats.*)


def clock_seconds():
    """The monotonic clock in seconds: cosim on the same host times the hops with it."""
    return _time.monotonic()


class Participant:
    def __init__(self, endpoint, name, role, capabilities=None, keys=None, **link_options):
        """keys: the --keys folder (CURVE: NAME.key and cosim.pub), or None."""
        if role not in ("dem", "fluid"):
            raise ValueError(f"participant role {role!r} (expected dem or fluid)")
        if keys:
            link_options["curve"] = link_curve_settings(keys, name)
        self.name = name
        self.link = Link(endpoint, name, role, **link_options)
        self.ongoing = True
        self.end_reason = ""
        self._window, self._time = -1, 0.0
        self._pressure_at = None
        try:
            self.welcome = self.link.handshake(capabilities or {})
        except BaseException:
            self.link.close()
            raise

    def close(self):
        self.link.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _answer_bye(self, m):
        if m.type != "BYE":
            return False
        # cosim's reason: "done" for a clean end; "error", "interrupted", ... for a failed run
        self.end_reason = m.fields.get("reason", "done")
        bye = Message("BYE", self.name)
        bye.set("reason", "done")
        self.link.send(bye)
        self.ongoing = False
        return True

    # --- the mesh agreement
    def publish_mesh(self, mesh):
        """Fluid: MESH (validated and hashed; ProtocolError for a bad mesh)."""
        self.link.send(make_mesh_message(mesh, self.name))

    def receive_mesh(self):
        """DEM: cosim's MESH, checked and answered with READY and its hash."""
        while True:
            m = self.link.receive()
            if self._answer_bye(m):
                raise RuntimeError("cosim ended the run before the mesh agreement")
            if m.type != "MESH":
                self.link.send_error("unexpected", f"{m.type} where MESH was expected")
                continue
            mesh = read_mesh_message(m)
            ready = Message("READY", self.name)
            ready.set("hash", mesh_hash_hex(mesh))
            self.link.send(ready)
            return mesh

    # --- the windows, fluid side
    def receive_porosity(self, n_triangles):
        """The next POROSITY, decoded, or None once cosim said BYE (answered). Anything else,
        or a POROSITY that fails its checks, is answered with ERROR and skipped."""
        while self.ongoing:
            m = self.link.receive()
            if self._answer_bye(m):
                break
            if m.type != "POROSITY":
                self.link.send_error("unexpected", f"{m.type} where POROSITY or BYE was expected")
                continue
            self._window, self._time = m.window, m.time
            try:
                phi, totals = read_porosity_message(m, n_triangles)
            except ProtocolError as e:
                self.refuse(e.code, e.text)
                continue
            return PorosityWindow(m.window, m.time, phi, totals, m)
        return None

    def windows(self, n_triangles):
        """Every window's porosity until cosim ends the coupling."""
        while True:
            w = self.receive_porosity(n_triangles)
            if w is None:
                return
            yield w

    def send_pressure(self, pressure, flux, stats=None, fields=None):
        """Answers the window last received: PRESSURE (Pa per node, m^3/s per tag), stats.*
        and `fields` as they are (scale.*)."""
        if self._window < 0:
            raise RuntimeError("send_pressure() before any POROSITY")
        m = make_pressure_message(pressure, flux, stats or {}, self._window, self._time,
                                  self.name)
        for key, value in (fields or {}).items():
            m.set(key, value)
        self.link.send(m)

    def refuse(self, code, text, fields=None):
        """Answers the window last received with ERROR(code, text) and extra fields."""
        err = Message("ERROR", self.name, max(self._window, 0), self._time)
        err.set("code", code)
        err.set("text", text)
        for key, value in (fields or {}).items():
            err.set(key, value)
        self.link.send(err)

    # --- the windows, DEM side
    def send_porosity(self, m):
        """A POROSITY the solver made, stamped with stats.pressure_at and, last, stats.sent_at."""
        if self._pressure_at is not None:
            m.set("stats.pressure_at", self._pressure_at)
        m.set("stats.sent_at", clock_seconds())
        self.link.send(m)

    def receive_pressure(self):
        """The window's PRESSURE, or None once cosim said BYE (answered); anything else is
        answered with ERROR(unexpected) and raises RuntimeError."""
        if not self.ongoing:
            return None
        m = self.link.receive()
        if self._answer_bye(m):
            return None
        if m.type != "PRESSURE":
            self.link.send_error("unexpected", f"expected PRESSURE, got {m.type}")
            raise RuntimeError(f"unexpected {m.type} where PRESSURE was expected")
        self._pressure_at = clock_seconds()
        return m

    # --- either side
    def send_error(self, code, text):
        self.link.send_error(code, text)

    def finalize(self):
        """Waits for cosim's BYE (heartbeats go on) and answers it."""
        while self.ongoing:
            self._answer_bye(self.link.receive())
