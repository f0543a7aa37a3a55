#!/usr/bin/python3
"""cosim's --fluid / --shadow switches, with no case edit.

* cases/radial_well with `--shadow fenicsx`: the FEniCSx model shadows the C++ flow_solver;
  coupling.h5 must hold a shadow pressure equal to the primary's to 1e-9 of the pressure span
  at every window, and cosim must exit 0. Skipped (77) when dolfinx cannot be imported.
* `--fluid darcy_transient` on a sudden drawdown (fake_dem as the DEM): the boundary fluxes do
  not balance (the reservoir is draining), and the fluid_mass conservation check, which adds the
  model's storage_change, closes to solver accuracy.
"""

import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SKIP = 77
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BINARY = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build"))
COSIM = BINARY / "bin" / "cosim"


def dolfinx_missing():
    try:
        import dolfinx  # noqa: F401
    except ImportError as e:
        return str(e)
    return None


def run(args, timeout):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


TRANSIENT_CASE = """schema = 1
[case]
name = "transient_switch"
[coupling]
windows = 4
exchange_every = 10
[participants.dem]
program = "fake_dem"
[flow]
thickness = 2.0
[flow.mesh]
kind = "perforation"
outer_radius = 0.1
well_radius = 0.01
size_well = 0.002
size_outer = 0.01
[flow.boundary.outer]
pressure = 1.0e6
[flow.boundary.well]
pressure = 0.0
[flow.solver]
type = "direct"
[flow.transient]
storage = 1.0e-9     # 1/Pa
initial = "uniform"
initial_pressure = 1.0e6
window = 1.0e-4      # s: c = k/(mu S) ~ 7e-3 m^2/s, so the drawdown front moves ~1 mm per window
"""


class FluidSwitch(unittest.TestCase):
    def test_radial_well_with_fenicsx_shadow(self):
        why = dolfinx_missing()
        if why:
            self.skipTest("dolfinx: " + why)
        import h5py
        import numpy as np

        out = Path(tempfile.mkdtemp(prefix="i5shadow"))
        r = run([COSIM, "run", SOURCE / "cases" / "radial_well" / "case.toml", "--shadow",
                 "fenicsx", "--windows", "3", "--quiet", "--no-progress", "--out", out], 600)
        self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
        with h5py.File(out / "coupling.h5", "r") as f:
            p = f["windows/pressure"][...]
            ps = f["windows/shadow_pressure"][...]
            solved = ~np.isnan(p).any(axis=1)  # the final-state row carries no PRESSURE
            self.assertGreaterEqual(solved.sum(), 3)
            p, ps = p[solved], ps[solved]
            self.assertFalse(np.isnan(ps).any(), "a window without a shadow pressure")
            span = p.max() - p.min()
            self.assertGreater(span, 0.0)
            # The cross-check tests' bound: both solve the same P1 system to rtol 1e-10.
            self.assertLessEqual(np.abs(p - ps).max() / span, 1e-9)
            rel = f["checks/shadow_pressure/rel_error"][...]
            self.assertLessEqual(np.nanmax(rel), 1e-9)

    def test_darcy_transient_closes_the_fluid_mass_check(self):
        if not (BINARY / "bin" / "fake_dem").exists():
            self.skipTest("fake_dem not built")
        import h5py
        import numpy as np

        tmp = Path(tempfile.mkdtemp(prefix="i5transient"))
        case = tmp / "case.toml"
        case.write_text(TRANSIENT_CASE)
        out = tmp / "out"
        r = run([COSIM, "run", case, "--fluid", "darcy_transient", "--quiet", "--no-progress",
                 "--out", out], 120)
        self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
        with h5py.File(out / "coupling.h5", "r") as f:
            q = f["windows/flux"][...]
            q = q[~np.isnan(q).any(axis=1)]  # rows of windows without a PRESSURE are NaN
            self.assertGreater(len(q), 0)
            # Draining: far more leaves through the well than enters at r_e, so the fluxes alone
            # are far from balanced (steady Darcy would give ~1e-12 here).
            for row in q:
                self.assertGreater(abs(row.sum()) / np.abs(row).max(), 0.1)
            rel = f["checks/fluid_mass/rel_error"][...]
            # Direct solves: the storage change matches the reactions to round-off.
            self.assertLess(np.nanmax(rel), 1e-9)


if __name__ == "__main__":
    if not COSIM.exists():
        print("cosim not built:", COSIM)
        sys.exit(SKIP)
    res = unittest.main(exit=False).result
    if not res.wasSuccessful():
        sys.exit(1)
    if res.skipped and len(res.skipped) == res.testsRun:
        sys.exit(SKIP)
    sys.exit(0)
