#!/usr/bin/python3
"""Differential test of the two codecs: thousands of mutated messages (bytes flipped, frames
cut, dropped or repeated, header lines deleted, repeated, swapped or given odd values, bytes
that are not UTF-8), decoded by the Python codec here and by the C++ codec (build/bin/
scp_decode), must get the same verdict: ok, or the same error code. Fixed seed."""

import os
import random
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "coupler", "python"))

import sandcosim as scp  # noqa: E402
from test_transcripts import read_against_mesh  # noqa: E402
from transcript_format import Entry, read, write  # noqa: E402

BIN = os.path.join(os.environ.get("SANDCOSIM_BINARY_DIR", os.path.join(HERE, "..", "..",
                                                                        "build")), "bin")
DECODE = os.path.join(BIN, "scp_decode")
N_MUTANTS = 4000

ODD_VALUES = [b"", b"nan", b"-nan", b"inf", b"-inf", b"infinity", b"1e999", b"-1e-999", b"-0",
              b"+3", b"+.5", b"5.", b".", b"1_0", b"0x1f", b" 1", b"1 ", b"-2", b"-1", b"007",
              b"99999999999999999999", b"9223372036854775807", b"4000000000000", b"f32",
              b"porosity f64 4", b"xy i32 2", b"HEARTBEAT", b"PRESSURE", b"a,b", b"outer,well",
              b"0123456789abcdef", b"1.5", b"2.5e-324", b"=", b"\xc3\x28", b"\xed\xa0\x80",
              b"\xf4\x90\x80\x80", b"\xc0\xaf", b"\xc3\xbc"]


def mutate(rng, frames):
    f = [bytearray(x) for x in frames]
    kind = rng.randrange(9)
    if kind == 0 and f:  # flip a byte
        i = rng.randrange(len(f))
        if f[i]:
            j = rng.randrange(len(f[i]))
            f[i][j] ^= 1 << rng.randrange(8)
    elif kind == 1 and f:  # cut a frame
        i = rng.randrange(len(f))
        f[i] = f[i][:rng.randrange(len(f[i]) + 1)]
    elif kind == 2 and f:  # drop a frame
        del f[rng.randrange(len(f))]
    elif kind == 3 and f:  # repeat a frame
        i = rng.randrange(len(f))
        f.insert(i, bytearray(f[i]))
    elif kind == 4:  # extra random frame
        f.append(bytearray(rng.randbytes(rng.choice([0, 1, 7, 8, 16]))))
    elif len(f) >= 2:
        lines = bytes(f[1]).split(b"\n")
        if kind == 5 and len(lines) > 1:  # delete a line
            del lines[rng.randrange(len(lines) - 1)]
        elif kind == 6 and len(lines) > 1:  # repeat a line
            i = rng.randrange(len(lines) - 1)
            lines.insert(i, lines[i])
        elif kind == 7 and len(lines) > 2:  # swap two lines
            i, j = rng.sample(range(len(lines) - 1), 2)
            lines[i], lines[j] = lines[j], lines[i]
        elif len(lines) > 1:  # an odd value (or key) on one line
            i = rng.randrange(len(lines) - 1)
            key, eq, value = lines[i].partition(b"=")
            if rng.random() < 0.8 and eq:
                if key == b"array" and rng.random() < 0.5:
                    parts = value.split(b" ")
                    parts[rng.randrange(len(parts))] = rng.choice(ODD_VALUES)
                    value = b" ".join(parts)
                else:
                    value = rng.choice(ODD_VALUES)
                lines[i] = key + b"=" + value
            else:
                lines[i] = rng.choice(ODD_VALUES) + b"=" + value
        f[1] = bytearray(b"\n".join(lines))
    return [bytes(x) for x in f]


def python_verdict(e):
    try:
        m = scp.decode(e.frames, scp.Limits(*e.limits) if e.limits else scp.Limits())
        if e.read:
            read_against_mesh(e, m)
        if scp.encode(scp.decode(scp.encode(m))) != scp.encode(m):
            return "reencode_differs"
        return "ok"
    except scp.ProtocolError as err:
        return err.code


@unittest.skipUnless(os.path.exists(DECODE), "scp_decode not built")
class Differential(unittest.TestCase):
    def test_both_codecs_give_the_same_verdict_on_mutated_messages(self):
        rng = random.Random(20261213)
        seeds = read(os.path.join(HERE, "transcripts", "good.scpt")) + \
            read(os.path.join(HERE, "transcripts", "bad.scpt"))
        mutants = []
        for n in range(N_MUTANTS):
            s = rng.choice(seeds)
            e = Entry("m%d_%s" % (n, s.name))
            e.read, e.limits = s.read, s.limits
            e.frames = s.frames
            for _ in range(rng.choice([1, 1, 2, 3])):
                e.frames = mutate(rng, e.frames)
            e.expect = "ok"
            mutants.append(e)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "mutants.scpt")
            write(path, mutants, ["mutants of the recorded transcripts"])
            out = subprocess.run([DECODE, path], capture_output=True, text=True, timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        cpp = dict(line.split(" ", 1) for line in out.stdout.splitlines())
        self.assertEqual(len(cpp), len(mutants))
        verdicts = {}
        disagreements = []
        for e in mutants:
            py = python_verdict(e)
            verdicts[py] = verdicts.get(py, 0) + 1
            if cpp[e.name] != py:
                disagreements.append("%s: C++ %s, Python %s" % (e.name, cpp[e.name], py))
        self.assertEqual(disagreements, [], "\n".join(disagreements[:20]))
        self.assertNotIn("reencode_differs", verdicts)
        # the mutants must exercise the codes, not just one of them
        for code in ("ok", "malformed", "bad_version", "bad_array", "length_mismatch",
                     "oversize", "non_finite", "out_of_range", "bad_mesh"):
            self.assertGreater(verdicts.get(code, 0), 0, "no mutant gave %s: %s" % (code, verdicts))
        print("verdicts:", dict(sorted(verdicts.items())), file=sys.stderr)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
