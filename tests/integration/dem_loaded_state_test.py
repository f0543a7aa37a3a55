"""A loaded state dem_solver made itself is run as it is: case B under a five-fold in-situ
stress (8 MPa) leaves a grain overlapping past half its radius (deeper than the check on
initial overlaps, 0.5 for the program's own states, accepts); the run goes on with a warning
naming the pair and the depth, and that depth is the one the run's first snapshot holds."""

import os
import re
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build")) / "bin"
sys.path.insert(0, str(SOURCE / "coupler" / "python"))
from sandcosim.case_variant import write_variant  # noqa: E402


class LoadedStateOverlap(unittest.TestCase):
    def test_deep_overlap_after_loading_warns_and_runs(self):
        with tempfile.TemporaryDirectory() as tmp:
            # 7.5 sigma_0: the ring contracts so far that a grain ends the load wedged between
            # two arcs' ends (how deep depends on the packing; 0.67 of its radius here).
            case = write_variant(SOURCE / "cases" / "sand_production" / "case.toml",
                                 {"dem.confinement.stress": 1.2e7}, Path(tmp) / "case.toml")
            out = Path(tmp) / "out"
            r = subprocess.run([str(BIN / "dem_solver"), "--standalone", str(case), "--out",
                                str(out), "--steps", "10"], capture_output=True, text=True,
                               timeout=300)
            self.assertEqual(r.returncode, 0, r.stderr[-3000:])
            m = re.search(r"warning: after loading, grains (\d+) and (\d+) overlap by ([\d.]+) of "
                          r"the smaller radius", r.stderr)
            self.assertIsNotNone(m, r.stderr[-3000:])
            a, b, depth = int(m.group(1)), int(m.group(2)), float(m.group(3))
            self.assertGreater(depth, 0.5)
            # The first snapshot is the loaded state: its deepest pair (grains of two different
            # arcs do not interact, so such pairs are left out) is the one named, as deep.
            with h5py.File(out / "dem.h5", "r") as f:
                snap = f["snapshots"][sorted(f["snapshots"].keys())[0]]
                xy = snap["position"][...].reshape(-1, 2)
                rad = snap["radius"][...]
                ids = snap["id"][...]
                group = np.full(int(ids.max()) + 1, -1)
                for k, name in enumerate(f["groups"]):
                    group[f["groups"][name]["ids"][...]] = k
            from scipy.spatial import cKDTree
            pairs = cKDTree(xy).query_pairs(2.0 * rad.max(), output_type="ndarray")
            gi, gj = group[ids[pairs[:, 0]]], group[ids[pairs[:, 1]]]
            pairs = pairs[~((gi >= 0) & (gj >= 0) & (gi != gj))]
            d = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
            ratio = (rad[pairs[:, 0]] + rad[pairs[:, 1]] - d) / np.minimum(rad[pairs[:, 0]],
                                                                             rad[pairs[:, 1]])
            k = int(np.argmax(ratio))
            self.assertEqual({int(ids[pairs[k, 0]]), int(ids[pairs[k, 1]])}, {a, b})
            self.assertAlmostEqual(ratio[k], depth, delta=5e-4)  # printed to 3 decimals


if __name__ == "__main__":
    unittest.main()
