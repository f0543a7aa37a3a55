"""The sand-production study with the paper's grains (cases/sand_production/polygon_study.toml,
superquadric polygons packed by compression in the perforation geometry) against discs, through
the project's own sweep (scripts/sand_study.py), seed 1 at the paper's size.

* The polygon packing is the disc packing's grains in another shape: the same radii as
  area-equivalent radii, so the same grain masses (to round-off) and no bonds but where the
  shapes touch (about four per grain, not the bounding circles' many more).
* Under the in-situ stress, before the hole's support goes, the mean radial stress in the
  polygon packing (Love-Weber over the shape contacts) is sigma_0 within 10 %.
* The paper's trend with polygons: A (1000 N) collapses, B (1700 N) produces sand and then
  stops, C (3000 N) produces no more than B.
"""
import json
import os
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import coupled_support as cs  # noqa: E402

STUDY_FILE = cs.SOURCE / "cases" / "sand_production" / "polygon_study.toml"
STUDY = cs.SOURCE / "scripts" / "sand_study.py"
A, B, C = 1000.0, 1700.0, 3000.0


def label(shape, strength):
    return f"{shape}_S{strength:g}_seed1_every_window"


class SandPolygons(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="sand_polygons_")
        cls.out = Path(cls.tmp.name) / "shapes"
        only = [label("polygons", s) for s in (A, B, C)] + [label("discs", B)]
        r = subprocess.run([sys.executable, str(STUDY), str(STUDY_FILE), "--out", str(cls.out),
                            "--only", ",".join(only)],
                           capture_output=True, text=True, timeout=1500,
                           env={**os.environ, "SANDCOSIM_BINARY_DIR": str(cs.BIN.parent)})
        if r.returncode != 0:
            raise AssertionError(f"sand_study: exit {r.returncode}\n{r.stdout}\n{r.stderr}")
        with open(cs.SOURCE / "cases" / "sand_production" / "case.toml", "rb") as f:
            cls.case = tomllib.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def summary(self, shape, strength):
        return json.loads((self.out / label(shape, strength) / "summary.json").read_text())

    def first_snapshot(self, shape, strength):
        with h5py.File(self.out / label(shape, strength) / "dem.h5", "r") as f:
            s = f["snapshots/000000"]
            return {k: s[k][:] for k in ("id", "radius", "bonds")} | \
                {"has_shape": "shape" in s,
                 "shape": s["shape"][:] if "shape" in s else None,
                 "area": s["polygons/area"][:][s["polygon"][:]] if "polygons" in s else None}

    def test_polygons_have_the_discs_grain_volumes_and_touch_bonds(self):
        disc, poly = self.first_snapshot("discs", B), self.first_snapshot("polygons", B)
        self.assertFalse(disc["has_shape"])
        self.assertTrue(np.all(poly["shape"] == 1), "every grain a polygon")
        # Same seed, same radii drawn: the polygons' areas are pi r^2 of the discs' radii (the
        # grains the sink took during set-up aside).
        r_disc = dict(zip(disc["id"], disc["radius"]))
        common = [k for k, i in enumerate(poly["id"]) if i in r_disc]
        self.assertGreater(len(common), 0.95 * len(poly["id"]))
        area = poly["area"]  # each grain's row of the snapshot's shape table (docs/OUTPUT.md)
        expect = np.pi * np.array([r_disc[poly["id"][k]] for k in common]) ** 2
        np.testing.assert_allclose(area[common], expect, rtol=1e-9)  # round-off only
        # Bonds where the shapes touch: a jammed 2-D packing has ~4 contacts per grain; bonding
        # every bounding-circle overlap would give far more (the corners reach past neighbours).
        per_grain = poly["bonds"].sum() / len(poly["bonds"])
        print(f"\nsand_polygons: {per_grain:.2f} bonds per polygon, "
              f"{disc['bonds'].sum() / len(disc['bonds']):.2f} per disc")
        self.assertGreater(per_grain, 3.0)
        self.assertLess(per_grain, 5.0)

    def test_in_situ_stress_is_sigma_0_in_the_polygon_packing(self):
        sigma0 = self.case["dem"]["confinement"]["stress"]
        with h5py.File(self.out / label("polygons", C) / "dem.h5", "r") as f:
            g = f["stress"]
            n = len(g["r_min"])
            lo, hi = g["r_min"][:], g["r_max"][:]
            radial = np.array([g[f"radial_{k}"][0] for k in range(n)])
        area = hi ** 2 - lo ** 2
        mean = float(np.sum(radial * area) / np.sum(area))
        print(f"\nsand_polygons: mean radial stress {mean / sigma0:.3f} sigma_0")
        # 10 %: the figure, as for the discs (rings of 200-500 grains).
        self.assertLess(abs(mean / sigma0 - 1.0), 0.10)

    def test_the_papers_trend_holds_for_polygons(self):
        a, b, c = (self.summary("polygons", s) for s in (A, B, C))
        disc_b = self.summary("discs", B)
        print(f"\nsand_polygons: produced grains A {a['produced_grains']}, B {b['produced_grains']}"
              f", C {c['produced_grains']} (discs at B: {disc_b['produced_grains']})")
        self.assertTrue(a["produced_fraction"] >= 0.9 or a["cavity_reached_ring"])
        self.assertGreater(b["produced_grains"], 0)
        self.assertLess(b["produced_fraction"], 0.2)
        self.assertFalse(b["cavity_reached_ring"])
        # And then stops: the last fifth of the run produces at most a fifth of B's sand.
        self.assertLessEqual(b["produced_per_fifth"][-1], max(2, b["produced_grains"] // 5))
        self.assertLessEqual(c["produced_grains"], b["produced_grains"])


if __name__ == "__main__":
    import strict_unittest
    strict_unittest.main()
