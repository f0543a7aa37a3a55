#!/usr/bin/python3
"""The minimal example fluid participants (examples/participants/column_fluid.cpp and .py, each
a whole fluid model on the Participant API) swapped into cases/seepage_bed in place of
flow_solver, through cosim with the real DEM:

* the run ends cleanly (cosim's conservation checks pass, every participant says BYE);
* the flux is the example's Darcy column, t H k(phi) dp / (mu L) with the Kozeny-Carman k of the
  area-weighted mean of the porosity the DEM sent, balanced in and out;
* the DEM's total fluid force is -t sum_e (1 - phi_e) A_e grad p: with the example's linear
  pressure, t (dp / L) sum_e (1 - phi_e) A_e, to round-off (the whole chain: the example's
  pressure, the DEM's gradients and overlap forces);
* the C++ and the Python example give the same answer on the same packing.
"""

import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
import coupled_support as cs  # noqa: E402

CASE = cs.SOURCE / "cases" / "seepage_bed" / "case.toml"


class ExampleParticipants(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        tmp = Path(cls.tmp.name)
        cls.case = cs.load_case(CASE)
        text = CASE.read_text()
        cls.runs = {}
        packing = None
        for program in ("column_fluid", "column_fluid_py"):
            edits = [('program = "flow_solver"', f'program = "{program}"')]
            if packing is not None:  # the first run's packing: the same bed for both
                edits.append(('source = "packing"', f'source = "file"\nfile = "{packing}"'))
            case = cs.write_variant(text, edits, tmp / f"{program}.toml")
            out = tmp / program
            cls.runs[program] = (cs.cosim_run(case, out), out)
            packing = tmp / "column_fluid" / "packing.h5"

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def fields(self, out):
        with h5py.File(out / "coupling.h5", "r") as f:
            tags = [n.decode() if isinstance(n, bytes) else n for n in f["mesh/tag_names"][:]]
            return dict(xy=f["mesh/xy"][:], areas=f["mesh/areas"][:], phi=f["windows/porosity"][:],
                        p=f["windows/pressure"][:], flux=f["windows/flux"][:], tags=tags,
                        fx=cs.dem_figure(f, "fluid_force_x"), fy=cs.dem_figure(f, "fluid_force_y"))

    def test_each_example_couples_with_the_dem(self):
        fl = self.case["flow"]
        mu, t = fl["viscosity"], fl["thickness"]
        L, H = fl["mesh"]["width"], fl["mesh"]["height"]
        dp = fl["boundary"]["left"]["pressure"] - fl["boundary"]["right"]["pressure"]
        c_kc = fl["permeability"]["coefficient"]
        windows = self.case["coupling"]["windows"]
        for program, (r, out) in self.runs.items():
            with self.subTest(program=program):
                self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-3000:])
                cs.assert_checks_passed(self, out / "coupling.h5", windows, program)
                f = self.fields(out)
                for k in range(windows):
                    phi = np.sum(f["phi"][k] * f["areas"]) / np.sum(f["areas"])
                    e = phi / (1.0 - phi)
                    q = t * H * c_kc * e ** 3 / (1.0 + e) * dp / (mu * L)
                    q_in = -f["flux"][k][f["tags"].index("left")]
                    q_out = f["flux"][k][f["tags"].index("right")]
                    # the same formula on the same numbers, summed in another order: 1e-12
                    self.assertAlmostEqual(q_in / q, 1.0, delta=1e-12)
                    self.assertEqual(q_in, q_out)
                # The force of window k is reported in POROSITY(k+1): -t sum_e S_e grad p with
                # grad p = (-dp / L, 0) and S_e = (1 - phi_e) A_e (exact map) of POROSITY(k).
                for k in range(windows):
                    expected = t * dp / L * np.sum((1.0 - f["phi"][k]) * f["areas"])
                    self.assertAlmostEqual(f["fx"][k + 1] / expected, 1.0, delta=1e-9)
                    self.assertLess(abs(f["fy"][k + 1]), 1e-9 * expected)

    def test_the_two_languages_agree(self):
        (_, a), (_, b) = self.runs["column_fluid"], self.runs["column_fluid_py"]
        fa, fb = self.fields(a), self.fields(b)
        np.testing.assert_array_equal(fa["xy"], fb["xy"])  # the same mesh, node for node
        np.testing.assert_allclose(fa["p"][:-1], fb["p"][:-1], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(fa["flux"][:-1], fb["flux"][:-1], rtol=1e-12)


if __name__ == "__main__":
    unittest.main(verbosity=2)
