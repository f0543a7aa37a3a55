#!/usr/bin/python3
"""Replays the recorded transcripts against the Python codec (the C++ codec replays the same
files in protocol_transcripts_test.cpp)."""

import os
import sys
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from transcript_format import read, same_bits  # noqa: E402

TRANSCRIPTS = os.path.join(HERE, "transcripts")


def limits_of(e):
    return scp.Limits(*e.limits) if e.limits else scp.Limits()


def read_against_mesh(e, m):
    kind, n_nodes, n_triangles, n_tags = e.read
    if kind == "MESH":
        mesh = scp.read_mesh_message(m)
        assert (mesh.n_nodes, mesh.n_triangles, mesh.n_tags) == (n_nodes, n_triangles, n_tags)
    elif kind == "POROSITY":
        scp.read_porosity_message(m, n_triangles)
    elif kind == "PRESSURE":
        scp.read_pressure_message(m, n_nodes, n_tags)
    else:
        raise ValueError("unknown read kind " + kind)


class GoodTranscripts(unittest.TestCase):
    def test_every_message_type_is_recorded(self):
        types = {c[1] for e in read(os.path.join(TRANSCRIPTS, "good.scpt"))
                 for c in e.checks if c[0] == "type"}
        self.assertEqual(types, set(scp.MESSAGE_TYPES))

    def test_decode_matches_checks_and_reencodes_identically(self):
        for e in read(os.path.join(TRANSCRIPTS, "good.scpt")):
            with self.subTest(message=e.name):
                m = scp.decode(e.frames, limits_of(e))
                if e.read:
                    read_against_mesh(e, m)
                n_fields = n_arrays = 0
                for c in e.checks:
                    if c[0] == "type":
                        self.assertEqual(m.type, c[1])
                    elif c[0] == "sender":
                        self.assertEqual(m.sender, c[1])
                    elif c[0] == "window":
                        self.assertEqual(m.window, int(c[1]))
                    elif c[0] == "time":
                        # bit for bit: %.17g text round-trips a double exactly
                        self.assertEqual(np.float64(m.time).tobytes(),
                                         np.float64(float(c[1])).tobytes())
                    elif c[0] == "field":
                        n_fields += 1
                        self.assertEqual(m.get(c[1]), c[2] if len(c) > 2 else "")
                    elif c[0] == "array":
                        n_arrays += 1
                        a = m.array(c[1], c[2])
                        self.assertTrue(same_bits(a, c[3:]), "array %s differs" % c[1])
                self.assertEqual(len(m.fields), n_fields, "fields not in the checks")
                self.assertEqual(len(m.arrays), n_arrays, "arrays not in the checks")
                self.assertEqual(scp.encode(m), e.frames)


class BadTranscripts(unittest.TestCase):
    def test_each_is_rejected_with_its_code(self):
        entries = read(os.path.join(TRANSCRIPTS, "bad.scpt"))
        self.assertGreaterEqual(len(entries), 40)
        for e in entries:
            with self.subTest(message=e.name):
                with self.assertRaises(scp.ProtocolError) as ctx:
                    m = scp.decode(e.frames, limits_of(e))
                    if e.read:
                        read_against_mesh(e, m)
                self.assertEqual(ctx.exception.code, e.expect, str(ctx.exception))

    def test_an_error_names_the_triangle(self):
        e = {x.name: x for x in read(os.path.join(TRANSCRIPTS, "bad.scpt"))}["porosity_nan"]
        with self.assertRaises(scp.ProtocolError) as ctx:
            scp.read_porosity_message(scp.decode(e.frames), 4)
        self.assertIn("triangle 1", str(ctx.exception))


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
