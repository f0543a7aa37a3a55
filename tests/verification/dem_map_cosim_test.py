#!/usr/bin/python3
"""dem_solver's porosity maps and fluid forces through cosim with the fake fluid (Thiem pressure
on an annulus mesh): with exact maps and overlap forces the solid_volume and action_reaction
checks close to round-off at every window; a cheaper map reports its error; a deliberately
broken map (dem.coupling.test_drop_solid) makes solid_volume fail (cosim exit code 3)."""

import os
import re
import subprocess
import tempfile
import unittest
from pathlib import Path

BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", Path(__file__).resolve().parents[2] / "build")) / "bin"
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BASE = SOURCE / "cases" / "dem_fake_fluid" / "case.toml"
LINE = re.compile(r"^window (\d+) .*solid_volume (\S+)\s+(\w+)\s+.*fluid_mass .*action_reaction (\S+)\s+(\w+)")


def run(tmp, extra, cells=4):
    text = BASE.read_text().replace('args = ["--cells", "4"]', f'args = ["--cells", "{cells}"]')
    case = Path(tmp) / "case.toml"
    case.write_text(text + "\n" + extra)
    r = subprocess.run([str(BIN / "cosim"), "run", str(case), "--out", str(Path(tmp) / "out")],
                       capture_output=True, text=True, timeout=300)
    rows = []
    for line in r.stdout.splitlines():
        m = LINE.match(line)
        if m:
            rows.append((int(m[1]), m[2], m[3], m[4], m[5]))
    return r, rows


def value(s):
    return float("nan") if s == "n/a" else float(s)


@unittest.skipUnless((BIN / "cosim").exists() and (BIN / "fake_fluid").exists()
                     and (BIN / "dem_solver").exists(), "cosim, fake_fluid or dem_solver not built")
class Maps(unittest.TestCase):
    def test_exact_overlap_closes_to_round_off(self):
        # 16 cells: the mesh is fine enough that many discs are split over several triangles.
        for cells in (4, 16):
            with tempfile.TemporaryDirectory() as tmp:
                r, rows = run(tmp, '[dem.coupling]\nporosity_map = "exact"\nfluid_force = "overlap"\n',
                              cells)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                self.assertEqual(len(rows), 6, r.stdout)
                for k, sv, svs, ar, ars in rows:
                    # The case's (default) tolerance 1e-12 is what "ok" means here.
                    self.assertEqual(svs, "ok", r.stdout)
                    self.assertLessEqual(value(sv), 1e-12)
                    if k > 0:  # window 0 has no force applied yet
                        self.assertEqual(ars, "ok", r.stdout)
                        self.assertLessEqual(value(ar), 1e-12)

    def test_cheaper_map_reports_its_error(self):
        with tempfile.TemporaryDirectory() as tmp:
            r, rows = run(tmp, '[dem.coupling]\nporosity_map = "centroid"\n\n'
                               '[checks.solid_volume]\naction = "warn"\n', 16)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            # Discs straddling triangle edges and the mesh boundary move solid between
            # triangles and out of the mesh: far more than round-off, and said so.
            errors = [value(sv) for _, sv, _, _, _ in rows]
            self.assertGreater(min(errors), 1e-6, r.stdout)
            self.assertIn("WARN", r.stdout)

    def test_broken_map_fails_the_solid_volume_check(self):
        with tempfile.TemporaryDirectory() as tmp:
            r, rows = run(tmp, '[dem.coupling]\ntest_drop_solid = true\n')
            self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
            self.assertTrue(rows and rows[0][2].lower() == "fail", r.stdout)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
