#!/usr/bin/python3
"""bench/speed_vs_error/run.py --quick (radial_well, 400 DEM steps): the study a user runs.

* Every run ends and is measured; the reference's error against itself is 0 and its two
  perturbed copies (p_e x (1 +- 1e-6)) differ from it by about 1e-6 in the fields (the
  perturbation, not more: the pipeline compares like with like).
* The fields are compared across meshes: the run on a mesh twice as coarse, interpolated onto
  the fine reference's nodes, errs more in the pressure than n = 20 on the case's mesh, and by
  less than 20 % (P1 on a coarser mesh of the same geometry).
* A longer window errs more than a shorter one (n = 100 against n = 20), and "auto" reaches
  n = 100's pressure error or better with fewer windows than n = 20.
* table.md, a Pareto plot per quantity, results.json and recommended.md are written.
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build"))


class SpeedVsError(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="speed_vs_error_")
        out = Path(cls.tmp.name)
        cls.proc = subprocess.run(
            ["/usr/bin/python3", str(SOURCE / "bench" / "speed_vs_error" / "run.py"), "--quick",
             "--out", str(out)], capture_output=True, text=True, timeout=280,
            env={**os.environ, "BUILD_DIR": str(BUILD)})
        cls.dir = out / "radial_well"

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_the_study_runs_and_compares_like_with_like(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr[-3000:])
        data = json.loads((self.dir / "results.json").read_text())
        runs = data["runs"]
        self.assertEqual(set(runs), {"ref", "ref_fine", "ref_p", "ref_m", "n20", "n100", "auto05",
                                     "mesh2"})
        for name, r in runs.items():
            for q, v in r["errors"].items():
                self.assertTrue(v == v and v >= 0.0, (name, q, v))  # finite, not NaN
        self.assertTrue(all(v == 0.0 for v in runs["ref"]["errors"].values()))
        for name in ("ref_p", "ref_m"):
            e = runs[name]["errors"]
            self.assertLess(e["pressure_L2"], 1e-5, e)
            self.assertGreater(e["pressure_L2"], 1e-8, e)
        n20, n100, auto, coarse = (runs[n]["errors"] for n in ("n20", "n100", "auto05", "mesh2"))
        self.assertEqual(runs["mesh2"]["against"], "ref_fine")
        self.assertGreater(coarse["pressure_L2"], n20["pressure_L2"])
        self.assertLess(coarse["pressure_L2"], 0.2)
        self.assertGreater(n100["pressure_L2"], n20["pressure_L2"])
        self.assertLessEqual(auto["pressure_L2"], n100["pressure_L2"] * 1.05)
        self.assertLess(runs["auto05"]["windows"], runs["n20"]["windows"])

    def test_the_report_is_written(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr[-3000:])
        table = (self.dir / "table.md").read_text()
        self.assertIn("| n = 20 | 20 |", table)
        self.assertIn("reference spread", table)
        for q in ("sand_L1", "sand_end", "bonds_end", "pressure_L2", "force_L2"):
            self.assertGreater((self.dir / f"pareto_{q}.png").stat().st_size, 10000, q)
        self.assertIn("Recommended for radial_well", (self.dir / "recommended.md").read_text())


if __name__ == "__main__":
    unittest.main()
