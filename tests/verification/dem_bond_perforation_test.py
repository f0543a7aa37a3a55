#!/usr/bin/python3
"""The bonded perforation (cases/dem_bonded_perforation/small.toml) run by dem_solver at the
paper's three bond strengths: fewer bonds break and less sand is produced as the strength
rises; dem.h5 logs every break and removal, and the particle inventory closes exactly."""

import os
import re
import subprocess
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", Path(__file__).resolve().parents[2] / "build")) / "bin"
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
DEM = BIN / "dem_solver"
CASE = SOURCE / "cases" / "dem_bonded_perforation" / "small.toml"
STRENGTHS = (1000.0, 1700.0, 3000.0)  # N, the paper's


def with_strength(text, strength):
    text, n = re.subn(r"(?m)^tensile_strength = \S+", f"tensile_strength = {strength}", text)
    assert n == 1
    text, n = re.subn(r"(?m)^shear_strength = \S+", f"shear_strength = {strength}", text)
    assert n == 1
    return text


class BondedPerforation(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.runs = {}
        for s in STRENGTHS:
            folder = Path(cls.tmp.name) / f"T{int(s)}"
            folder.mkdir()
            case = folder / "case.toml"
            case.write_text(with_strength(CASE.read_text(), s))
            out = folder / "out"
            r = subprocess.run([str(DEM), "--standalone", str(case), "--out", str(out)],
                               capture_output=True, text=True, timeout=300)
            cls.runs[s] = (r, out / "dem.h5")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def summary(self, s):
        r, h5 = self.runs[s]
        self.assertEqual(r.returncode, 0, r.stderr)
        with h5py.File(h5) as f:
            breaks = len(f["breaks/time"])
            removed = f["removed"] if "removed" in f else None
            reason = removed["reason"][:] if removed is not None else np.zeros(0)
            mass = removed["mass"][:] if removed is not None else np.zeros(0)
            return breaks, float(mass[reason == 0].sum())

    def test_fewer_breaks_and_less_sand_as_strength_rises(self):
        b = [self.summary(s) for s in STRENGTHS]
        breaks = [x[0] for x in b]
        sand = [x[1] for x in b]
        self.assertGreater(breaks[0], breaks[1], breaks)
        self.assertGreater(breaks[1], breaks[2], breaks)
        self.assertGreater(sand[0], sand[1], sand)  # the weakest rock produces the most
        self.assertGreaterEqual(sand[1], sand[2], sand)

    def test_log_and_inventory(self):
        for s in STRENGTHS:
            r, h5 = self.runs[s]
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("bonds broke", r.stderr)
            self.assertIn("produced sand", r.stderr)
            with h5py.File(h5) as f:
                snaps = sorted(f["snapshots"])
                first = set(f["snapshots"][snaps[0]]["id"][:].tolist())
                last = set(f["snapshots"][snaps[-1]]["id"][:].tolist())
                gone = f["removed/id"][:].tolist() if "removed" in f else []
                # every initial particle is in the domain or removed, exactly once
                self.assertEqual(len(gone), len(set(gone)))
                self.assertFalse(last & set(gone))
                self.assertEqual(first, last | set(gone))
                br = f["breaks"]
                self.assertTrue(np.all(np.diff(br["time"][:]) >= 0))  # in time order
                force, mode = br["force"][:], br["mode"][:]
                self.assertTrue(np.all(np.isin(mode, [0, 1])))
                # a break is logged with the force that exceeded the strength
                self.assertTrue(np.all(force > s), (s, force.min() if len(force) else None))



class BadInput(unittest.TestCase):
    """Bad [dem.bonds] / [[dem.groups]] / [dem.limit] input: exit 2, naming file, key, value."""

    def run_case(self, text):
        with tempfile.TemporaryDirectory() as tmp:
            case = Path(tmp) / "case.toml"
            case.write_text(text)
            return subprocess.run([str(DEM), "--standalone", str(case), "--out", str(Path(tmp) / "o")],
                                  capture_output=True, text=True, timeout=60), str(case)

    def test_group_without_members(self):
        text = CASE.read_text().replace('region = "box"\nbox = [-0.011, -0.0088, -0.0075, 0.0075]\n', "", 1)
        self.assertNotEqual(text, CASE.read_text())
        r, path = self.run_case(text)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(path, r.stderr)
        self.assertIn("dem.groups[0]", r.stderr)
        self.assertIn("ids or a region", r.stderr)

    def test_negative_strength(self):
        r, path = self.run_case(with_strength(CASE.read_text(), -5.0))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("tensile_strength", r.stderr)
        self.assertIn("-5", r.stderr)

    def test_overlapping_groups(self):
        text = CASE.read_text().replace("box = [0.0088, 0.011, -0.0075, 0.0075]",
                                        "box = [-0.011, 0.011, -0.0075, 0.0075]")
        r, _ = self.run_case(text)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("already in another group", r.stderr)


if __name__ == "__main__":
    if not DEM.exists():
        print(f"skipped: {DEM} not built")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
