"""scripts/plot_run.py and scripts/sand_report.py on a real coupled run (cases/radial_well:
dem_solver + flow_solver, 3 windows, run once for both). plot_run draws the last solved window
and refuses a folder with no record, naming it; on a DEM-only run of discs and superquadric
polygons (cases/dem_polygon_settle) it draws each polygon as a polygon. sand_report, on this
scene it was not made for (no bonds, no loading ring), leaves out the ring it does not have and
writes summary.json as strict JSON (null where a figure does not exist; NaN is no JSON)."""
import json
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ["SANDCOSIM_SOURCE_DIR"])
BIN = Path(os.environ["SANDCOSIM_BINARY_DIR"]) / "bin"
PLOT = SOURCE / "scripts" / "plot_run.py"
REPORT = SOURCE / "scripts" / "sand_report.py"


class CoupledRun(unittest.TestCase):
    """The radial_well run both scripts read, made once."""

    @classmethod
    def setUpClass(cls):
        cls._tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls._tmp.name) / "run"
        cls.cosim = subprocess.run([str(BIN / "cosim"), "run",
                                  str(SOURCE / "cases/radial_well/case.toml"), "--out",
                                  str(cls.out), "--windows", "3", "--quiet"],
                                 capture_output=True, text=True, timeout=120)

    @classmethod
    def tearDownClass(cls):
        cls._tmp.cleanup()

    def setUp(self):
        self.assertEqual(self.cosim.returncode, 0, self.cosim.stderr)

    def test_plots_a_coupled_run(self):
        out = self.out
        r = subprocess.run([sys.executable, str(PLOT), str(out)], capture_output=True,
                           text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        png = out / "run.png"
        self.assertTrue(png.exists())
        self.assertEqual(png.read_bytes()[:8], b"\x89PNG\r\n\x1a\n")
        self.assertGreater(png.stat().st_size, 20_000)  # three filled panels, not a blank page
        # window 3 is the DEM's final state (no pressure): the default draws window 2
        self.assertIn("run.png", r.stdout)
        r = subprocess.run([sys.executable, str(PLOT), str(out), "--window", "7"],
                           capture_output=True, text=True, timeout=60)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("window 7", r.stderr)

    def test_sand_report_on_a_scene_without_a_ring(self):
        r = subprocess.run([sys.executable, str(REPORT), str(self.out), "--no-plots"],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("cavity radius", r.stdout)
        self.assertNotIn("ring's inner face", r.stdout)
        self.assertNotIn("nan", r.stdout)

        def refuse(name):
            raise ValueError(f"summary.json holds {name}")
        s = json.loads((self.out / "summary.json").read_text(), parse_constant=refuse)
        self.assertIsNone(s["ring_inner_face"])
        self.assertIsNone(s["ring_inner_face_end"])
        self.assertEqual(s["produced_grains"], 0)  # nothing is produced in 3 windows


class PlotRun(unittest.TestCase):

    def test_plots_a_dem_only_run_with_polygons(self):
        import h5py
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "dem"
            r = subprocess.run([str(BIN / "dem_solver"), "--standalone",
                                str(SOURCE / "cases/dem_polygon_settle/case.toml"), "--out",
                                str(out), "--steps", "200"], capture_output=True, text=True,
                               timeout=120)
            self.assertEqual(r.returncode, 0, r.stderr)
            with h5py.File(out / "dem.h5", "r") as f:
                g = f["snapshots"][sorted(f["snapshots"])[-1]]
                n_poly = int((g["polygon"][:] >= 0).sum())
                n = len(g["id"])
            self.assertGreater(n_poly, 0)
            r = subprocess.run([sys.executable, str(PLOT), str(out)], capture_output=True,
                               text=True, timeout=120)
            self.assertEqual(r.returncode, 0, r.stderr)
            # Every polygon of the snapshot became a polygon patch, every disc a circle.
            self.assertIn(f"drew {n - n_poly} discs and {n_poly} polygons", r.stdout)
            self.assertGreater((out / "run.png").stat().st_size, 20_000)

    def test_no_record_is_named(self):
        with tempfile.TemporaryDirectory() as tmp:
            r = subprocess.run([sys.executable, str(PLOT), tmp], capture_output=True, text=True,
                               timeout=60)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("coupling.h5", r.stderr)


if __name__ == "__main__":
    if not (BIN / "cosim").exists() or not (BIN / "dem_solver").exists():
        print(f"skipped: cosim or dem_solver not built in {BIN}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
