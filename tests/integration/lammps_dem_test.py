#!/usr/bin/python3
"""What the LAMMPS DEM participant (dem_solver/lammps) refuses, and how: a case it cannot run
ends the run at once, with cosim's exit status 2 and a message in both logs that names the
case file, the key and what to run instead. (What it runs is checked by the coupled cases it
shares with dem_solver: verification.coupled_seepage_bed_lammps, coupled_heave_onset_lammps,
radial_well_cosim_lammps.)
"""

import sys
import tempfile
import time
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
import coupled_support as cs  # noqa: E402

CASES = cs.SOURCE / "cases"


@unittest.skipIf(not (cs.BIN / "lammps_dem").exists(), f"lammps_dem not built in {cs.BIN}")
class LammpsDemRefuses(unittest.TestCase):
    def refused(self, case, key, words, extra_args=()):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            r = cs.run(["cosim", "run", case, "--out", Path(tmp) / "out", "--quiet",
                        "--no-progress", "--dem", "lammps", *extra_args], timeout=120)
            seconds = time.perf_counter() - t0
            dem_log = (Path(tmp) / "out" / "dem.log").read_text()
        text = r.stdout + r.stderr
        self.assertEqual(r.returncode, 2, text)
        self.assertIn("bad_case", text)
        for where in (text, dem_log):
            self.assertIn(f"key '{key}'", where)
            self.assertIn(str(case), where)
            for w in words:
                self.assertIn(w, where)
        # Refused before any grain is packed or stepped: a few seconds at most (0.4 s
        # measured), far from the 60 s a packing of these cases takes.
        self.assertLess(seconds, 20.0)

    def test_bonded_case(self):
        self.refused(CASES / "sand_production" / "case.toml", "dem.bonds",
                     ["no bonded-particle package", "dem_solver"])

    def test_tilted_wall(self):
        with tempfile.TemporaryDirectory() as tmp:
            variant = cs.write_variant(
                (CASES / "seepage_bed" / "case.toml").read_text(),
                [("normal = [1.0, 0.0]", "normal = [0.8, 0.6]")], Path(tmp) / "tilted.toml")
            self.refused(variant, "dem.walls", ["axis-aligned", "dem_solver"])

    def test_pipelined_scheme(self):
        with tempfile.TemporaryDirectory() as tmp:
            variant = cs.write_variant(
                (CASES / "seepage_bed" / "case.toml").read_text(),
                [("[coupling]\n", '[coupling]\nscheme = "pipelined"\n')],
                Path(tmp) / "pipelined.toml")
            self.refused(variant, "coupling.scheme", ["staggered"])


if __name__ == "__main__":
    from strict_unittest import main
    main()
