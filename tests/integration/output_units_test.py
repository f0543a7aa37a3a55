"""Every physical dataset a coupled run writes says its unit: the attribute `units` on each
floating-point dataset of dem.h5, coupling.h5 and flow.h5 (case B, 3 windows), as
docs/OUTPUT.md gives it, so h5py and HDFView show it. Exceptions are named: the
participants' figure tables (one column per figure, each its own unit, named in field_names)
and energy/step (a count)."""
import os
import subprocess
import tempfile
import unittest
from pathlib import Path

import h5py

SOURCE = Path(os.environ["SANDCOSIM_SOURCE_DIR"])
BIN = Path(os.environ["SANDCOSIM_BINARY_DIR"]) / "bin"
NO_UNIT = {"participants/dem/fields", "participants/fluid/fields", "energy/step"}
# A sample of docs/OUTPUT.md's units, one per kind of quantity and file.
EXPECTED = {
    # FIRST / LAST: dem.h5's first and last snapshot.
    "dem.h5": {"FIRST/position": "m", "FIRST/velocity": "m/s", "FIRST/theta": "rad",
               "FIRST/omega": "rad/s", "FIRST/radius": "m", "FIRST/fluid_force": "N",
               "LAST/position": "m",
               "energy/kinetic": "J", "energy/balance": "J", "energy/time": "s",
               "stress/radial_0": "Pa", "stress/hoop_5": "Pa", "stress/r_min": "m",
               "breaks/force": "N"},
    "coupling.h5": {"mesh/xy": "m", "mesh/areas": "m^2", "windows/time": "s",
                    "windows/porosity": "1", "windows/pressure": "Pa", "windows/flux": "m^3/s",
                    "timing/wall": "s", "timing/hop_to_dem": "s", "summary/seconds": "s",
                    "checks/solid_volume/value": "m^2", "checks/fluid_mass/value": "m^3/s",
                    "checks/action_reaction/reference": "N",
                    "checks/action_reaction/value_xy": "N", "checks/inventory/value": "1",
                    "checks/solid_volume/rel_error": "1"},
    "flow.h5": {"mesh/xy": "m", "pressure": "Pa", "permeability": "m^2", "velocity": "m/s",
                "flux": "m^3/s", "porosity": "1"},
}


def units(d):
    u = d.attrs.get("units")
    return u.decode() if isinstance(u, bytes) else u


class OutputUnits(unittest.TestCase):
    def test_every_float_dataset_says_its_unit(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "run"
            r = subprocess.run([str(BIN / "cosim"), "run",
                                str(SOURCE / "cases" / "sand_production" / "case.toml"),
                                "--out", str(out), "--windows", "3", "--quiet"],
                               capture_output=True, text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            for name, expected in EXPECTED.items():
                with h5py.File(out / name, "r") as f:
                    missing = []

                    def visit(path, obj):
                        if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f" \
                                and path not in NO_UNIT and units(obj) is None:
                            missing.append(path)
                    f.visititems(visit)
                    self.assertEqual(missing, [], name)
                    snaps = sorted(f["snapshots"]) if "snapshots" in f else []
                    for path, unit in expected.items():
                        if snaps:
                            path = path.replace("FIRST", "snapshots/" + snaps[0])
                            path = path.replace("LAST", "snapshots/" + snaps[-1])
                        self.assertIn(path, f, name)
                        self.assertEqual(units(f[path]), unit, f"{name}:{path}")


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
