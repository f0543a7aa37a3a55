"""scripts/sand_report.py on a scene it was not made for (cases/radial_well: no bonds, no loading
ring, 3 windows): it reports, leaves out the ring it does not have, and writes summary.json as
strict JSON (null where a figure does not exist; NaN is no JSON and strict readers refuse it)."""
import json
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ["SANDCOSIM_SOURCE_DIR"])
BIN = Path(os.environ["SANDCOSIM_BINARY_DIR"]) / "bin"
REPORT = SOURCE / "scripts" / "sand_report.py"


def refuse_constant(name):
    raise ValueError(f"summary.json holds {name}")


class SandReport(unittest.TestCase):
    def test_a_scene_without_a_ring(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "run"
            r = subprocess.run([str(BIN / "cosim"), "run", str(SOURCE / "cases/radial_well/case.toml"),
                                "--out", str(out), "--windows", "3", "--quiet"],
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(r.returncode, 0, r.stderr)
            r = subprocess.run([sys.executable, str(REPORT), str(out), "--no-plots"],
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("cavity radius", r.stdout)
            self.assertNotIn("ring's inner face", r.stdout)
            self.assertNotIn("nan", r.stdout)
            s = json.loads((out / "summary.json").read_text(), parse_constant=refuse_constant)
            self.assertIsNone(s["ring_inner_face"])
            self.assertIsNone(s["ring_inner_face_end"])
            self.assertEqual(s["produced_grains"], 0)  # nothing is produced in 3 windows


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
