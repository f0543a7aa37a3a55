#!/usr/bin/python3
"""Regenerates tests/protocol/transcripts/{good,bad}.scpt with the Python codec.

    PYTHONPATH=coupler/python /usr/bin/python3 tests/protocol/make_transcripts.py

Both codecs replay the files (protocol_transcripts_test.cpp, test_transcripts.py): the good
messages must decode to the `check` lines and re-encode byte for byte; the bad ones must be
rejected with the `expect error` code. Deterministic: no clocks, no random numbers.
"""

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from transcript_format import Entry, array_tokens, write  # noqa: E402


def square_mesh():
    """Unit square split into 4 CCW triangles around its centre; tags inlet (x=0),
    outlet (x=1), wall (y=0 and y=1). 5 nodes, 4 triangles, 3 tags."""
    xy = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.5, 0.5]
    triangles = [0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4]
    edges = [0, 1, 1, 2, 2, 3, 3, 0]
    tags = [2, 1, 2, 0]
    return scp.CouplingMesh(xy, triangles, edges, tags, ["inlet", "outlet", "wall"])


MESH = square_mesh()
SIZES = (MESH.n_nodes, MESH.n_triangles, MESH.n_tags)


def checks_of(m):
    c = [["type", m.type], ["sender", m.sender], ["window", str(m.window)],
         ["time", scp.protocol.format_f64(m.time)]]
    for k in sorted(m.fields):
        c.append(["field", k, m.fields[k]])
    for name, a in m.arrays:
        c.append(["array", name, scp.protocol._DTYPE_NAMES[a.dtype]] + array_tokens(a))
    return c


def good(name, m, read=None, comment=()):
    e = Entry(name)
    e.comment = list(comment)
    e.frames = scp.encode(m)
    e.checks = checks_of(m)
    e.read = read
    return e


def bad(name, code, frames, comment, limits=None, read=None):
    e = Entry(name)
    e.comment = [comment]
    e.expect = code
    e.frames = [bytes(f) for f in frames]
    e.limits = limits
    e.read = read
    return e


def porosity_message(window=3, values=(0.25, 0.5, 0.0, 1.0)):
    areas = MESH.triangle_areas()[:len(values)]
    totals = {"solid_area": float(np.dot(1.0 - np.array(values), areas)),
              "removed_area": 0.0125, "n_particles": 118.0, "n_removed": 2.0, "n_left": 116.0,
              "fluid_force_x": -3.5e-2, "fluid_force_y": 1.0e-17}
    return scp.make_porosity_message(np.array(values), totals, window, window * 1e-3, "dem")


def _with(m, key, value):
    m.set(key, value)
    return m


def pressure_message():
    p = np.array([1.0e6, 0.0, 0.0, 1.0e6, 5.0e5])
    q = np.array([-2.5e-7, 2.5e-7, 0.0])
    stats = {"iterations": 1.0, "residual": 3.0e-16, "solve_seconds": 0.001,
             "storage_change": 0.0}
    return scp.make_pressure_message(p, q, stats, 3, 3e-3, "fluid")


def header_replace(frames, old, new):
    f = list(frames)
    f[1] = f[1].replace(old, new)
    return f


def good_entries():
    hello = scp.Message("HELLO", "dem")
    hello.set("name", "dem")
    hello.set("role", "dem")
    hello.set("protocol", 1)
    hello.set("pid", 4242)
    hello.set("capabilities", "totals,fluid_force")
    hello.set("capability.fluid_force", "overlap")
    hello.set("capability.totals", "1")
    welcome = scp.Message("WELCOME", "cosim")
    welcome.set("run_id", "radial_well-0001")
    welcome.set("windows", 100)
    welcome.set("exchange_every", 50)
    welcome.set("heartbeat_interval", 0.5)
    welcome.set("peer_timeout", 30.0)
    ready = scp.Message("READY", "dem")
    ready.set("hash", scp.mesh_hash_hex(MESH))
    error = scp.Message("ERROR", "cosim", 7, 7e-3)
    error.set("code", "length_mismatch")
    error.set("text", "POROSITY from 'dem' (window 7): array 'porosity' has 3 values, "
                      "the mesh has 4 triangles — ünïcode ok")
    bye = scp.Message("BYE", "cosim")
    bye.set("reason", "done")
    odd = scp.Message("POROSITY", "dem", 0, 0.0)
    odd.add("porosity", np.array([-0.0, 5e-324, 1.0 - 2**-53, 0.1]), "f64")
    odd.add("ids", np.array([-(2**63), 2**63 - 1, 0], dtype="<i8"))
    odd.add("flags", np.array([0, 1, 255], dtype="u1"))
    odd.add("empty", np.zeros(0, dtype="<i4"))
    odd.set("totals.solid_area", 2.5e-300)
    odd.set("note", "a=b=c, spaces and = signs are fine in values")
    final = porosity_message(window=100, values=(0.3, 0.3, 0.3, 0.3))
    final.time = 0.1
    final.set("steps", 50)
    final.set("final", 1)
    welcome_auto = scp.Message("WELCOME", "cosim")
    welcome_auto.set("run_id", "sand_production-0002")
    welcome_auto.set("windows", 20000)
    welcome_auto.set("exchange_every", "auto")
    welcome_auto.set("auto.steps", 20000)
    welcome_auto.set("auto.min", 1)
    welcome_auto.set("auto.max", 1000)
    welcome_auto.set("auto.displacement", 0.05)
    welcome_auto.set("auto.force", 0.05)
    welcome_auto.set("scheme", "staggered")
    welcome_auto.set("heartbeat_interval", 0.5)
    welcome_auto.set("peer_timeout", 30.0)
    windowed = porosity_message()
    windowed.set("steps", 37)
    return [
        good("hello", hello),
        good("welcome", welcome),
        good("mesh", scp.make_mesh_message(MESH, "fluid"), read=("MESH",) + SIZES,
             comment=["the unit square of make_transcripts.py: 5 nodes, 4 triangles, 3 tags"]),
        good("ready", ready),
        good("porosity", porosity_message(), read=("POROSITY",) + SIZES),
        good("pressure", pressure_message(), read=("PRESSURE",) + SIZES),
        good("heartbeat", scp.Message("HEARTBEAT", "fluid")),
        good("error", error),
        good("bye", bye),
        good("porosity_final_window", final, read=("POROSITY",) + SIZES,
             comment=["POROSITY(N, t_N) after the last PRESSURE: the last window's 50 steps, "
                      "final=1"]),
        good("welcome_auto", welcome_auto,
             comment=['exchange_every = "auto": the DEM chooses the windows (windows = the most)']),
        good("porosity_window_steps", windowed, read=("POROSITY",) + SIZES,
             comment=["POROSITY(3) ending a window of 37 steps"]),
        good("odd_values", odd, comment=["-0, the smallest denormal, extreme i64, u8, an empty "
                                         "array, '=' in a value"]),
    ]


def bad_entries():
    por = scp.encode(porosity_message())
    prs = scp.encode(pressure_message())
    mesh = scp.encode(scp.make_mesh_message(MESH, "fluid"))
    hb = scp.encode(scp.Message("HEARTBEAT", "dem"))
    small = (512, 256, 8)  # limits small enough that a transcript can exceed them
    cw = square_mesh()
    cw.triangles = cw.triangles.copy()
    cw.triangles[0:3] = [0, 4, 1]  # clockwise, hash recomputed so only the orientation is wrong
    cw_msg = scp.Message("MESH", "fluid")
    for name, arr in (("xy", cw.xy), ("triangles", cw.triangles),
                      ("boundary_edges", cw.boundary_edges), ("edge_tags", cw.edge_tags)):
        cw_msg.add(name, arr)
    cw_msg.set("tags", "inlet,outlet,wall")
    cw_msg.set("hash", scp.mesh_hash_hex(cw))
    cw_msg.set("n_nodes", 5)
    cw_msg.set("n_triangles", 4)
    por_nan = scp.encode(porosity_message(values=(0.25, float("nan"), 0.0, 1.0)))
    por_big = scp.encode(porosity_message(values=(0.25, 0.5, 1.5, 1.0)))
    por_short = scp.encode(porosity_message(values=(0.25, 0.5, 0.0)))
    prs_inf = list(prs)
    p = np.frombuffer(prs[2], dtype="<f8").copy()
    p[4] = np.inf
    prs_inf[2] = p.tobytes()
    por_f32 = header_replace(por, b"porosity f64 4", b"porosity f32 4")
    return [
        bad("tag_next_version", "bad_version", [b"SCP/2"] + hb[1:], "a future version's tag"),
        bad("tag_garbage", "bad_version", [b"GET / HTTP/1.1"] + hb[1:], "not our protocol"),
        bad("one_frame", "malformed", [b"SCP/1"], "no header frame"),
        bad("empty_frames", "malformed", [], "no frames at all"),
        bad("header_line_no_equals", "malformed", header_replace(hb, b"window=-1", b"window -1"),
            "a header line without '='"),
        bad("header_no_final_newline", "malformed", [hb[0], hb[1][:-1]],
            "the last header line lacks its newline"),
        bad("header_blank_line", "malformed", header_replace(hb, b"window=-1\n", b"window=-1\n\n"),
            "an empty header line"),
        bad("header_not_utf8", "malformed", header_replace(hb, b"sender=dem", b"sender=d\xffm"),
            "header bytes that are not UTF-8"),
        bad("header_bad_key", "malformed", header_replace(por, b"totals.n_left", b"totals n_left"),
            "a key with a space"),
        bad("unknown_type", "malformed", header_replace(hb, b"HEARTBEAT", b"HEARTBEEP"),
            "a message type that does not exist"),
        bad("lowercase_type", "malformed", header_replace(hb, b"HEARTBEAT", b"heartbeat"),
            "types are upper case"),
        bad("duplicate_window", "malformed", header_replace(hb, b"window=-1\n",
                                                            b"window=-1\nwindow=2\n"),
            "window twice"),
        bad("duplicate_field", "malformed",
            header_replace(por, b"totals.n_left=116\n", b"totals.n_left=116\ntotals.n_left=1\n"),
            "a scalar field twice"),
        bad("missing_time", "malformed", header_replace(hb, b"time=0\n", b""), "no time line"),
        bad("missing_sender", "malformed", header_replace(hb, b"sender=dem\n", b""),
            "no sender line"),
        bad("empty_sender", "malformed", header_replace(hb, b"sender=dem", b"sender="),
            "an empty sender"),
        bad("window_not_integer", "malformed", header_replace(por, b"window=3", b"window=3.0"),
            "window must be an integer"),
        bad("window_overflow", "malformed",
            header_replace(por, b"window=3", b"window=99999999999999999999"),
            "window beyond int64"),
        bad("window_below_minus_one", "out_of_range", header_replace(por, b"window=3",
                                                                     b"window=-2"),
            "-1 is the only negative window"),
        bad("time_nan", "non_finite", header_replace(hb, b"time=0", b"time=nan"),
            "time must be finite"),
        bad("time_infinity_spelling", "malformed", header_replace(hb, b"time=0", b"time=infinity"),
            "the grammar has 'inf', not 'infinity' (Python's float() would take it)"),
        bad("time_underscore", "malformed", header_replace(hb, b"time=0", b"time=1_0"),
            "no digit separators (Python's float() would take them)"),
        bad("time_trailing_junk", "malformed", header_replace(hb, b"time=0", b"time=0.1s"),
            "units do not belong in the value"),
        bad("array_unknown_dtype", "bad_array", por_f32, "dtype f32 is not in the protocol"),
        bad("array_negative_count", "malformed",
            header_replace(por, b"porosity f64 4", b"porosity f64 -4"), "a negative count"),
        bad("array_line_two_parts", "malformed",
            header_replace(por, b"porosity f64 4", b"porosity f64"), "NAME DTYPE COUNT"),
        bad("array_missing_frame", "bad_array", por[:2],
            "the header lists an array the message does not carry"),
        bad("array_extra_frame", "bad_array", hb + [b"\x00" * 8],
            "a frame the header does not list"),
        bad("array_length_mismatch", "length_mismatch", por[:2] + [por[2][:24]],
            "the header says 4 f64 (32 bytes), the frame has 24"),
        bad("array_partial_element", "length_mismatch", por[:2] + [por[2] + b"\x00"],
            "33 bytes for 4 f64"),
        bad("array_duplicate_name", "bad_array",
            [prs[0], prs[1].replace(b"array=flux f64 3", b"array=pressure f64 3"), prs[2],
             prs[3]], "two arrays with one name"),
        bad("oversize_message", "oversize", por, "the whole message exceeds max_message_bytes",
            limits=(256, 256, 8)),
        bad("oversize_header", "oversize", por, "the header exceeds max_header_bytes",
            limits=(1 << 20, 64, 8)),
        bad("oversize_declared_array", "oversize",
            header_replace(por, b"porosity f64 4", b"porosity f64 4000000000000"),
            "a header promising 32 TB: rejected before anything is allocated"),
        bad("oversize_array_count", "oversize", prs, "more arrays than max_arrays",
            limits=(1 << 20, 1 << 16, 1)),
        bad("porosity_nan", "non_finite", por_nan, "NaN porosity at triangle 1",
            read=("POROSITY",) + SIZES),
        bad("porosity_above_one", "out_of_range", por_big, "porosity 1.5 at triangle 2",
            read=("POROSITY",) + SIZES),
        bad("porosity_length_vs_mesh", "length_mismatch", por_short,
            "3 porosity values for a 4-triangle mesh", read=("POROSITY",) + SIZES),
        bad("porosity_wrong_dtype", "bad_array",
            [por[0], por[1].replace(b"porosity f64 4", b"porosity i64 4"), por[2]],
            "porosity sent as i64", read=("POROSITY",) + SIZES),
        bad("totals_not_a_number", "malformed",
            header_replace(por, b"totals.n_left=116", b"totals.n_left=many"),
            "a totals figure that is not a number", read=("POROSITY",) + SIZES),
        bad("porosity_zero_steps", "out_of_range", header_replace(
                scp.encode(_with(porosity_message(), "steps", 37)), b"steps=37", b"steps=0"),
            "a window of 0 steps", read=("POROSITY",) + SIZES),
        bad("porosity_final_two", "out_of_range", header_replace(
                scp.encode(_with(porosity_message(), "final", 1)), b"final=1", b"final=2"),
            "final is 0 or 1", read=("POROSITY",) + SIZES),
        bad("porosity_steps_not_integer", "malformed", header_replace(
                scp.encode(_with(porosity_message(), "steps", 37)), b"steps=37", b"steps=3.5"),
            "a window length that is not an integer", read=("POROSITY",) + SIZES),
        bad("totals_inf", "non_finite",
            header_replace(por, b"totals.n_left=116", b"totals.n_left=inf"),
            "a totals figure that is not finite", read=("POROSITY",) + SIZES),
        bad("pressure_inf", "non_finite", prs_inf, "pressure +inf at node 4",
            read=("PRESSURE",) + SIZES),
        bad("pressure_flux_per_tag", "length_mismatch",
            [prs[0], prs[1].replace(b"flux f64 3", b"flux f64 2"), prs[2], prs[3][:16]],
            "2 fluxes for 3 tags", read=("PRESSURE",) + SIZES),
        bad("porosity_read_as_pressure", "unexpected", por,
            "a POROSITY where a PRESSURE was expected", read=("PRESSURE",) + SIZES),
        bad("mesh_wrong_hash", "bad_mesh",
            header_replace(mesh, b"hash=" + scp.mesh_hash_hex(MESH).encode(),
                           b"hash=0123456789abcdef"), "the hash field disagrees with the arrays",
            read=("MESH",) + SIZES),
        bad("mesh_clockwise_triangle", "bad_mesh", scp.encode(cw_msg),
            "triangle 0 clockwise (hash consistent)", read=("MESH",) + SIZES),
        bad("mesh_node_count_field", "length_mismatch",
            header_replace(mesh, b"n_nodes=5", b"n_nodes=6"), "n_nodes disagrees with xy",
            read=("MESH",) + SIZES),
        bad("mesh_triangles_as_f64", "bad_array",
            [mesh[0], mesh[1].replace(b"triangles i32 12", b"triangles f64 6")] + mesh[2:],
            "triangles must be i32", read=("MESH",) + SIZES),
    ]


PREAMBLE = [
    "SCP transcript (format: tests/protocol/transcripts/README.md).",
    "Generated by tests/protocol/make_transcripts.py; do not edit by hand.",
]


def main():
    out = os.path.join(HERE, "transcripts")
    os.makedirs(out, exist_ok=True)
    write(os.path.join(out, "good.scpt"), good_entries(), PREAMBLE)
    write(os.path.join(out, "bad.scpt"), bad_entries(), PREAMBLE)
    print("wrote", out)


if __name__ == "__main__":
    main()
