#!/usr/bin/python3
"""The Python codec on its own (mirror of tests/unit/protocol_codec_test.cpp and
protocol_mesh_test.cpp): FNV-1a vectors, round trips, the strict number grammar, encoder
refusals, limits, mesh validation and the typed readers."""

import math
import os
import struct
import sys
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from sandcosim.protocol import parse_f64, parse_i64  # noqa: E402


def code_of(f):
    try:
        f()
    except scp.ProtocolError as e:
        return e.code
    return "accepted"


def square():
    return scp.CouplingMesh([0, 0, 1, 0, 1, 1, 0, 1], [0, 1, 2, 0, 2, 3],
                            [0, 1, 1, 2, 2, 3, 3, 0], [1, 0, 1, 0], ["outer", "well"])


class Codec(unittest.TestCase):
    def test_fnv1a64_reference_vectors(self):
        self.assertEqual(scp.fnv1a64(b""), 0xcbf29ce484222325)
        self.assertEqual(scp.fnv1a64(b"a"), 0xaf63dc4c8601ec8c)
        self.assertEqual(scp.fnv1a64(b"foobar"), 0x85944171f73967e8)
        self.assertEqual(scp.fnv1a64(b"bar", scp.fnv1a64(b"foo")), scp.fnv1a64(b"foobar"))

    def test_round_trip_bit_for_bit(self):
        rng = np.random.default_rng(7)
        bits = rng.integers(0, 2**63, 1000, dtype=np.uint64)
        f = bits.view(np.float64).copy()
        f[~np.isfinite(f)] = 0.5
        m = scp.Message("PRESSURE", "fluid", 12, 0.1 + 0.2)
        m.add("a", f)
        m.add("b", np.array([-2**31, -1, 0, 2**31 - 1], dtype=np.int32))
        m.add("c", np.array([-2**63, 42], dtype=np.int64))
        m.add("d", np.array([0, 255], dtype=np.uint8))
        m.add("big_endian_input", np.array([1.5, 2.5], dtype=">f8"))  # stored little-endian
        m.set("stats.residual", 1e-300)
        m.set("text", "UTF-8 ü and = signs")
        r = scp.decode(scp.encode(m))
        self.assertEqual((r.type, r.sender, r.window, r.time), ("PRESSURE", "fluid", 12, 0.1 + 0.2))
        self.assertEqual(r.fields, m.fields)
        for (n1, a1), (n2, a2) in zip(m.arrays, r.arrays):
            self.assertEqual((n1, a1.dtype, a1.tobytes()), (n2, a2.dtype, a2.tobytes()))
        self.assertEqual(list(r.array("big_endian_input")), [1.5, 2.5])
        self.assertEqual(r.get_f64("stats.residual"), 1e-300)

    def test_time_text_round_trips_every_double(self):
        rng = np.random.default_rng(11)
        for b in rng.integers(0, 2**64 - 1, 20000, dtype=np.uint64):
            t = struct.unpack("<d", struct.pack("<Q", int(b)))[0]
            if not math.isfinite(t):
                continue
            back = scp.decode(scp.encode(scp.Message("HEARTBEAT", "x", -1, t))).time
            self.assertEqual(struct.pack("<d", back), struct.pack("<d", t))

    def test_header_is_canonical(self):
        m = scp.Message("POROSITY", "dem", 3, 0.003)
        m.set("zeta", "1")
        m.set("alpha", "2")
        m.add("porosity", [0.5])
        self.assertEqual(scp.encode(m)[1], b"type=POROSITY\nsender=dem\nwindow=3\n"
                         b"time=0.0030000000000000001\narray=porosity f64 1\nalpha=2\nzeta=1\n")

    def test_number_grammar_is_strict(self):
        for text, want in (("1", 1.0), ("+1.5e3", 1500.0), (".5", 0.5), ("5.", 5.0),
                           ("-inf", -math.inf), ("1e999", math.inf), ("1e-999", 0.0)):
            self.assertEqual(parse_f64(text), want, text)
        self.assertTrue(math.isnan(parse_f64("nan")))
        for bad in ("", " 1", "1 ", "1_0", "0x10", "infinity", "1e", "e5", ".", "1.2.3", "--1",
                    "NaN", "١"):  # the last: an Arabic-Indic digit, which float() accepts
            self.assertIsNone(parse_f64(bad), bad)
        self.assertEqual(parse_i64("-12"), -12)
        for bad in ("+1", "1.0", "99999999999999999999", "", "1e3", "1_0"):
            self.assertIsNone(parse_i64(bad), bad)
        m = scp.Message("WELCOME", "cosim")
        m.set("x", "abc")
        self.assertEqual(code_of(lambda: m.get_f64("x")), "malformed")
        self.assertEqual(code_of(lambda: m.get("absent")), "malformed")

    def test_encoder_refuses_what_a_decoder_would_reject(self):
        def enc(edit):
            m = scp.Message("BYE", "cosim")
            edit(m)
            return code_of(lambda: scp.encode(m))

        self.assertEqual(enc(lambda m: m.set("bad key", "v")), "malformed")
        self.assertEqual(enc(lambda m: m.set("k", "two\nlines")), "malformed")
        self.assertEqual(enc(lambda m: m.set("window", 1)), "malformed")
        self.assertEqual(enc(lambda m: setattr(m, "sender", "")), "malformed")
        self.assertEqual(enc(lambda m: setattr(m, "type", "NOPE")), "malformed")
        self.assertEqual(enc(lambda m: setattr(m, "time", float("nan"))), "non_finite")
        self.assertEqual(enc(lambda m: setattr(m, "window", -5)), "out_of_range")
        self.assertEqual(enc(lambda m: (m.add("a", [1.0]), m.add("a", [2.0]))), "bad_array")
        self.assertEqual(enc(lambda m: m.set("k", "v")), "accepted")
        self.assertEqual(code_of(lambda: scp.Message("BYE", "x").add("c", np.array([1j]))),
                         "bad_array")

    def test_limits(self):
        m = scp.Message("POROSITY", "dem")
        m.add("porosity", np.full(100, 0.5))
        frames = scp.encode(m)
        self.assertEqual(code_of(lambda: scp.decode(frames, scp.Limits(800))), "oversize")
        self.assertEqual(code_of(lambda: scp.decode(frames, scp.Limits(max_arrays=0))), "oversize")
        self.assertEqual(code_of(lambda: scp.decode(frames, scp.Limits(max_header_bytes=10))),
                         "oversize")
        huge = [frames[0], frames[1].replace(b"f64 100", b"f64 9223372036854775807")] + frames[2:]
        self.assertEqual(code_of(lambda: scp.decode(huge)), "oversize")


class Mesh(unittest.TestCase):
    def test_areas_and_hash(self):
        self.assertEqual(list(square().triangle_areas()), [0.5, 0.5])
        h = square().hash()
        moved = square()
        moved.xy[4] = np.nextafter(1.0, 2.0)
        renamed = square()
        renamed.tag_names = ["outer", "wel"]
        retagged = square()
        retagged.edge_tags[0] = 0
        for m in (moved, renamed, retagged):
            self.assertNotEqual(m.hash(), h)
        self.assertEqual(len(scp.mesh_hash_hex(square())), 16)

    def test_validate_names_the_first_bad_entry(self):
        def bad(edit):
            m = square()
            edit(m)
            try:
                m.validate()
            except scp.ProtocolError as e:
                return "%s: %s" % (e.code, e)
            return "accepted"

        self.assertEqual(bad(lambda m: None), "accepted")
        self.assertEqual(bad(lambda m: m.triangles.__setitem__(4, 9)),
                         "bad_mesh: mesh: triangle 1 refers to node 9 (there are 4)")
        self.assertEqual(bad(lambda m: m.triangles.__setitem__(slice(4, 6), [3, 2])),
                         "bad_mesh: mesh: triangle 1 has area -0.5 (clockwise or degenerate)")
        self.assertEqual(bad(lambda m: m.xy.__setitem__(3, np.nan)),
                         "bad_mesh: mesh: node 1 has a non-finite coordinate")
        self.assertEqual(bad(lambda m: m.edge_tags.__setitem__(2, 2)),
                         "bad_mesh: mesh: boundary edge 2 has tag 2 (there are 2 tags)")
        self.assertEqual(bad(lambda m: m.tag_names.__setitem__(1, "a,b")),
                         "bad_mesh: mesh: tag name 'a,b' is not [A-Za-z0-9_.-]+")

    def test_typed_readers(self):
        msg = scp.make_porosity_message([0.25, 0.75], {"solid_area": 0.5}, 4, 0.004, "dem")
        phi, totals = scp.read_porosity_message(scp.decode(scp.encode(msg)), 2)
        self.assertEqual((list(phi), totals), ([0.25, 0.75], {"solid_area": 0.5}))
        self.assertEqual(code_of(lambda: scp.read_porosity_message(msg, 3)), "length_mismatch")
        for value, code in ((float("nan"), "non_finite"), (-math.inf, "non_finite"),
                            (1.0000000000000002, "out_of_range"), (-0.0, "accepted")):
            m = scp.make_porosity_message([0.5, value], {}, 4, 0.004, "dem")
            self.assertEqual(code_of(lambda: scp.read_porosity_message(m, 2)), code, value)
        p = scp.make_pressure_message([1e6, 0, 0, 1e6], [-1e-6, 1e-6], {"iterations": 3.0},
                                      0, 0.0, "fluid")
        pr, q, st = scp.read_pressure_message(p, 4, 2)
        self.assertEqual((list(pr), list(q), st), ([1e6, 0, 0, 1e6], [-1e-6, 1e-6],
                                                    {"iterations": 3.0}))
        self.assertEqual(code_of(lambda: scp.read_pressure_message(p, 4, 3)), "length_mismatch")
        self.assertEqual(code_of(lambda: scp.read_mesh_message(p)), "unexpected")
        mesh = scp.read_mesh_message(scp.decode(scp.encode(scp.make_mesh_message(square(), "f"))))
        self.assertEqual(mesh.hash(), square().hash())


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
