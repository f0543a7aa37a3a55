"""bench/sand_scale at the case's own size (1,750 grains): the benchmark a user runs at 1e5
still runs, and its row holds what it claims: the stages' seconds, the coupled run's cost split
(shares that sum to 1), each process's peak memory, the in-situ stress the load reached (case B
holds sigma_0 within 10 % ring by ring, as tests/verification/sand_production_test.py asks) and
produced sand."""

import json
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))


class SandScale(unittest.TestCase):
    def test_case_b_row(self):
        with tempfile.TemporaryDirectory() as tmp:
            r = subprocess.run([sys.executable, str(SOURCE / "bench" / "sand_scale" / "run.py"),
                                "--sizes", "1750", "--out", tmp, "--threads", "2"],
                               capture_output=True, text=True, timeout=600)
            self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
            self.assertIn("| 1,750 |", r.stdout)
            rows = json.loads((Path(tmp) / "results.json").read_text())
            self.assertEqual(len(rows), 1)
            row = rows[0]
            self.assertEqual(row["grains"], 1750)
            self.assertAlmostEqual(row["outer_radius"], 0.025, places=12)  # the case itself
            for key in ("packing_s", "loading_s", "coupled_s", "total_s"):
                self.assertGreater(row[key], 0.0, key)
            self.assertLess(row["coupled_s"], row["total_s"])
            self.assertAlmostEqual(sum(row["shares"].values()), 1.0, places=9)
            self.assertGreater(row["shares"]["dem"], 0.5)  # case B is DEM-bound
            for name in ("dem", "fluid"):
                self.assertTrue(2.0 < row["peak_memory_mib"][name] < 2048.0, row["peak_memory_mib"])
            self.assertEqual(len(row["radial_stress"]), 4)
            # The load reaches sigma_0 up to what friction locks into a sample: ring by ring
            # 0.83-1.01 sigma_0 across the bench's sizes and packings (bench/sand_scale).
            for s in row["radial_stress"]:
                self.assertTrue(0.8 <= s <= 1.1, row["radial_stress"])
            self.assertGreater(row["produced_grains"], 0)
            self.assertGreater(row["bonds_broken"], 0)


if __name__ == "__main__":
    unittest.main()
