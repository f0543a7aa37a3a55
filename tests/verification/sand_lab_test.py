"""The virtual laboratory test of the sand-production study (cases/sand_production/lab.toml
through scripts/lab_test.py): the bonded sample's peak deviator q_f rises with the bond
strength; at A's strength it cannot hold sigma_0 once its sides are released, at C's it holds
far more; and the collapse threshold it predicts (q_f = sigma_0) lies between A (which the
coupled study shows collapsing) and B (which it shows standing)."""
import os
import re
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import coupled_support as cs  # noqa: E402

LAB = cs.SOURCE / "scripts" / "lab_test.py"


class SandLab(unittest.TestCase):
    def test_strength_rises_with_bonds_and_predicts_the_collapse_between_a_and_b(self):
        with tempfile.TemporaryDirectory() as tmp:
            r = subprocess.run([sys.executable, str(LAB), "--out", tmp, "--strengths",
                                "1000,1700,3000", "--seeds", "1"], capture_output=True,
                               text=True, timeout=600,
                               env={**os.environ, "SANDCOSIM_BINARY_DIR": str(cs.BIN.parent)})
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            q = {float(s): float(v) for s, v in
                 re.findall(r"S =\s+(\d+) N: ([0-9.]+)", r.stdout)}
            self.assertEqual(sorted(q), [1000.0, 1700.0, 3000.0], r.stdout)
            self.assertLess(q[1000.0], q[1700.0])
            self.assertLess(q[1700.0], q[3000.0])
            self.assertLess(q[1000.0], 1.0)  # A: a free face cannot stand
            self.assertGreater(q[3000.0], 1.5)
            s_collapse = float(re.search(r"predicted collapse below S = (\d+) N", r.stdout)[1])
            self.assertGreater(s_collapse, 1000.0)
            self.assertLess(s_collapse, 1700.0)
            self.assertTrue((Path(tmp) / "lab.png").exists())


if __name__ == "__main__":
    if not (cs.BIN / "dem_solver").exists():
        print(f"skipped: dem_solver not built in {cs.BIN}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
