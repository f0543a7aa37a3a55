#!/usr/bin/python3
"""The LAMMPS DEM participant (dem_solver/lammps) under MPI, and what it refuses:

* `participants.NAME.ranks = 2` on both sides: cosim starts LAMMPS and the FEniCSx fluid under
  mpirun, each decomposes its domain over two ranks and rank 0 alone speaks the protocol; the
  coupled seepage bed gives the serial run's grains, porosity and pressure;
* a case it cannot run ends the run at once, with cosim's exit status 2 and a message in both
  logs that names the case file, the key and what to run instead. (What it runs is checked by the coupled cases it
shares with dem_solver: verification.coupled_seepage_bed_lammps, coupled_heave_onset_lammps,
radial_well_cosim_lammps.)
"""

import sys
import tempfile

import h5py
import numpy as np
import time
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
import coupled_support as cs  # noqa: E402

CASES = cs.SOURCE / "cases"


def last_snapshot(dem_h5):
    with h5py.File(dem_h5, "r") as g:
        s = g["snapshots"][sorted(g["snapshots"])[-1]]
        order = np.argsort(s["id"][:])
        return float(s.attrs["time"]), s["position"][:][order], s["radius"][:][order]


@unittest.skipIf(not (cs.BIN / "lammps_dem").exists(), f"lammps_dem not built in {cs.BIN}")
class LammpsDemMpi(unittest.TestCase):
    def test_two_ranks_on_both_sides_give_the_serial_run(self):
        # LAMMPS as the DEM and DOLFINx as the fluid, each on 1 and then on 2 MPI ranks.
        text = (CASES / "seepage_bed" / "case.toml").read_text()
        with tempfile.TemporaryDirectory() as tmp:
            runs = {}
            for ranks in (1, 2):
                case = cs.write_variant(
                    text, [("[participants.fluid]\nprogram = \"flow_solver\"",
                            f'[participants.dem]\nprogram = "lammps_dem"\nranks = {ranks}\n\n'
                            f'[participants.fluid]\nprogram = "flow_fenicsx"\nranks = {ranks}')],
                    Path(tmp) / f"ranks{ranks}.toml")
                out = Path(tmp) / f"ranks{ranks}"
                r = cs.run(["cosim", "run", case, "--out", out, "--quiet", "--no-progress"],
                           timeout=300)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                self.assertIn(f"{ranks} MPI rank(s)", (out / "dem.log").read_text())
                with h5py.File(out / "flow_fenicsx.h5", "r") as f:
                    self.assertEqual(int(f.attrs["n_ranks"]), ranks)
                with h5py.File(out / "coupling.h5", "r") as f:
                    runs[ranks] = (last_snapshot(out / "dem.h5"), f["windows/porosity"][:],
                                   f["windows/pressure"][:])
                cs.assert_checks_passed(self, out / "coupling.h5", 4)
            (t1, x1, r1), phi1, p1 = runs[1]
            (t2, x2, r2), phi2, p2 = runs[2]
            self.assertEqual(t1, t2)
            moved = np.max(np.linalg.norm(x2 - x1, axis=1) / r1)
            dp = 1.0e3  # Pa, the case's inlet minus outlet pressure
            print(f"\n2 ranks vs 1 on both sides: grains {moved:.1e} r, porosity "
                  f"{np.nanmax(np.abs(phi2 - phi1)):.1e}, pressure "
                  f"{np.nanmax(np.abs(p2 - p1)) / dp:.1e} dp")
            # LAMMPS may sum a grain's contact forces in another order over two subdomains:
            # round-off over 400 steps of a bed at rest, far below the 1e-3 r the fluid load
            # moves it. The porosity follows the grains; the pressure is two decompositions of
            # one linear system, each solved to 1e-10 relative residual (flow.solver.rtol).
            self.assertLess(moved, 1e-9)
            np.testing.assert_allclose(phi2, phi1, atol=1e-12)
            np.testing.assert_allclose(p2, p1, atol=1e-9 * dp)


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

    def test_cosim_check_gives_the_same_verdicts(self):
        with tempfile.TemporaryDirectory() as tmp:
            for name, ok in (("seepage_bed", True), ("sand_production", False)):
                case = cs.write_variant(
                    (CASES / name / "case.toml").read_text(),
                    [("[participants.fluid]",
                      '[participants.dem]\nprogram = "lammps_dem"\n\n[participants.fluid]')],
                    Path(tmp) / f"{name}.toml")
                r = cs.run(["cosim", "check", case], timeout=60)
                said = r.stdout + r.stderr
                if ok:
                    self.assertEqual(r.returncode, 0, said)
                    self.assertIn("dem OK (LAMMPS participant", said)
                else:
                    self.assertNotEqual(r.returncode, 0, said)
                    self.assertIn("key 'dem.bonds'", said)
                    self.assertIn("no bonded-particle package", said)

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
