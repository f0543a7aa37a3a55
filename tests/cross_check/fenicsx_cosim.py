#!/usr/bin/python3
"""The FEniCSx model in a real cosim run, chosen by the case key alone: flow.model = "fenicsx"
makes flow_fenicsx the primary fluid (here on 2 MPI ranks), with the C++ flow_solver as the
shadow and the DEM dummy (fake_dem) as the DEM. cosim compares the two pressures every window
(checks.shadow_pressure, action "fail" past 1e-9 of the pressure span), so a clean exit means
the FEniCSx and C++ answers agreed at every window and both spoke the dialog to the end.
Skipped (77) when dolfinx, cosim, fake_dem or a fluid program is missing.
"""

import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fenicsx_common as fc  # noqa: E402

COSIM = os.path.join(fc.BINARY_DIR, "bin", "cosim")
FAKE_DEM = os.path.join(fc.BINARY_DIR, "bin", "fake_dem")

CASE = """schema = 1
[case]
name = "fenicsx_cosim"
[coupling]
windows = 3
exchange_every = 2
peer_timeout = 120.0
[flow]
model = "fenicsx"
thickness = 1.0
[flow.mesh]
kind = "perforation"
outer_radius = 0.1
well_radius = 0.01
size_well = 0.0015
size_outer = 0.01
[flow.boundary.outer]
pressure = 1.0e6
[flow.boundary.well]
pressure = 0.0
[flow.solver]
type = "direct"
[participants.dem]
program = "fake_dem"
[participants.fluid]
args = ["--np", "2"]
[participants.shadow]
program = "flow_solver"
[checks.shadow_pressure]
tolerance = 1e-9
action = "fail"
"""


class CosimRun(fc.Case):
    def test_fenicsx_primary_cpp_shadow(self):
        import h5py

        tmp = tempfile.mkdtemp(prefix="fxcosim")
        case = os.path.join(tmp, "case.toml")
        with open(case, "w") as f:
            f.write(CASE)
        out = os.path.join(tmp, "out")
        r = fc.run([COSIM, "run", case, "--out", out], timeout=280)
        print(r.stdout[-3000:])
        self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
        self.assertIn("shadow_pressure", r.stdout)
        self.assertTrue(os.path.isfile(os.path.join(out, "coupling.h5")))
        with h5py.File(os.path.join(out, "flow_fenicsx.h5"), "r") as f:
            self.assertEqual(int(f.attrs["n_ranks"]), 2)


if __name__ == "__main__":
    fc.skip_unless(fc.FLOW_FENICSX, fc.FLOW_SOLVER, COSIM, FAKE_DEM)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
