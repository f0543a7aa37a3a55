#!/usr/bin/python3
"""The sink and the domain limit in a coupled run: cases/dem_fake_fluid with a sink at the
centre, a circular domain limit inside the packing and strong gravity, run by cosim. cosim's
inventory check (totals.n_initial = n_particles + n_removed + n_left) must close at every
window while particles really are removed by both."""

import os
import subprocess
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", Path(__file__).resolve().parents[2] / "build")) / "bin"
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
COSIM = BIN / "cosim"
CASE = SOURCE / "cases" / "dem_fake_fluid" / "case.toml"

EXTRA = """
[dem.sink]
center = [0.0, 0.0]
radius = 0.12

[dem.limit]
kind = "circle"
radius = 0.95
"""


class SinkInCosim(unittest.TestCase):
    def test_inventory_closes_with_removals(self):
        with tempfile.TemporaryDirectory() as tmp:
            text = CASE.read_text()
            self.assertIn("gravity = [0.0, 0.0]", text)
            # strong gravity: the discs above the hole fall into the sink within 100 steps
            text = text.replace("gravity = [0.0, 0.0]", "gravity = [0.0, -400.0]") + EXTRA
            case = Path(tmp) / "case.toml"
            case.write_text(text)
            out = Path(tmp) / "out"
            r = subprocess.run([str(COSIM), "run", str(case), "--out", str(out)],
                               capture_output=True, text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            with h5py.File(out / "dem.h5") as f:
                reason = f["removed/reason"][:]
                snaps = sorted(f["snapshots"])
                n_first = len(f["snapshots"][snaps[0]]["id"])
                n_last = len(f["snapshots"][snaps[-1]]["id"])
            self.assertGreater(np.count_nonzero(reason == 0), 0)  # produced (sink)
            self.assertGreater(np.count_nonzero(reason == 1), 0)  # left the domain
            self.assertEqual(n_first, n_last + len(reason))
            with h5py.File(out / "coupling.h5") as g:
                inv = g["checks/inventory"]
                value, reference = inv["value"][:], inv["reference"][:]
                status = inv["status"][:]
            self.assertTrue(np.all(status == 0), status)  # ok at every window
            self.assertTrue(np.all(value == reference))  # counts: exact
            self.assertTrue(np.all(reference == n_first))  # n_initial: after the cut
            # The coupled run reports produced sand per output step, as a standalone run does.
            log = (out / "dem.log").read_text()
            produced = [l for l in log.splitlines() if "produced sand" in l]
            self.assertGreater(len(produced), 1, log[-2000:])
            self.assertIn(f"({np.count_nonzero(reason == 0)} particles)", produced[-1])


if __name__ == "__main__":
    if not COSIM.exists() or not (BIN / "dem_solver").exists() or not (BIN / "fake_fluid").exists():
        print(f"skipped: cosim, dem_solver or fake_fluid not built in {BIN}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
