#!/usr/bin/python3
"""`cosim check` gives the verdict a run would: it runs each participant of the project's own
(dem_solver, flow_solver) with --check, which builds the mesh, the particles, the groups and
the time step without a step, so what a run refuses at start-up check refuses too, in the
participant's words; a good case is OK with each participant's summary."""
import os
import re
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build")) / "bin"
sys.path.insert(0, str(SOURCE / "coupler" / "python"))
from sandcosim.case_variant import write_variant  # noqa: E402

BED = SOURCE / "cases" / "seepage_bed" / "case.toml"
SAND = SOURCE / "cases" / "sand_production" / "case.toml"
HEAVE = SOURCE / "cases" / "heave_onset" / "case.toml"
HARD = SOURCE / "tests" / "hard_cases"


def check(case):
    return subprocess.run([str(BIN / "cosim"), "check", str(case)], capture_output=True,
                          text=True, timeout=120)


class CosimCheck(unittest.TestCase):
    def test_a_good_case_is_ok_with_every_participants_summary(self):
        r = check(SAND)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("dem: ", r.stdout)
        self.assertIn("DEM OK (a packing of 1750 grains", r.stdout)
        self.assertIn("fluid OK (", r.stdout)

    def test_what_a_run_refuses_at_start_up_check_refuses(self):
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            cases = {
                # a mesh file that does not exist
                "missing_mesh": (BED, {"flow.mesh.kind": "file",
                                       "flow.mesh.file": str(d / "nowhere.msh")},
                                 "mesh file not found"),
                # a folded mesh (areas 1.5x the domain)
                "folded": (BED, {"flow.mesh.kind": "file", "flow.mesh.file": str(HARD / "folded.msh"),
                                 "flow.mesh.untagged_boundary": "no_flow"}, "folded"),
                # a mesh without the boundary the case names
                "no_boundary": (BED, {"flow.mesh.kind": "file",
                                      "flow.mesh.file": str(HARD / "untagged.msh"),
                                      "flow.mesh.untagged_boundary": "no_flow",
                                      "flow.boundary.inlet.pressure": 1.0},
                                "boundary 'inlet'"),
                # a particles file that is missing
                "missing_particles": (HEAVE, {"dem.particles.file": str(d / "nowhere.h5")},
                                      "nowhere.h5: file not found"),
                # a lattice whose rows end below its first: no particles (it used to say "dt: no
                # contact stiffness to derive it from")
                "no_particles": (HEAVE, {"dem.particles.source": "lattice_hex",
                                         "dem.particles.ny_max": 0.0001},
                                 "the scene has no particles"),
                # a particles file that is not HDF5: our words, not HDF5's diagnostic stack
                "not_hdf5": (HEAVE, {"dem.particles.file": str(SOURCE / "README.md")},
                             "README.md: not an HDF5 file"),
                # a time step above the explicit limit (a lattice: no packing to grow)
                "dt_over": (HEAVE, {"dem.particles.source": "lattice_hex", "dem.time.dt": 1e-3},
                            "dt_crit"),
                # a DEM range error: the file, the line, the key and the value
                "negative_radius": (HEAVE, {"dem.particles.source": "lattice_hex",
                                            "dem.particles.radius": -0.0005},
                                    r"case\.toml:\d+: key 'dem\.particles\.radius': a radius "
                                    r"must be positive, got -0\.0005 m"),
                # particles that overlap: the setting that allows it is named
                "overlap": (HEAVE, {"dem.particles.source": "lattice_hex",
                                    "dem.particles.spacing": 0.0005},
                            r"more than dem\.time\.overlap_tolerance = 0\.01"),
            }
            for name, (base, over, needle) in cases.items():
                with self.subTest(name):
                    case = write_variant(base, over, d / name / "case.toml")
                    r = check(case)
                    self.assertNotEqual(r.returncode, 0, r.stdout)
                    self.assertIn("refuses the case", r.stderr)
                    self.assertRegex(r.stderr, needle if name in ("negative_radius", "overlap")
                                     else re.escape(needle))
                    self.assertNotIn("HDF5-DIAG", r.stderr)
                    # and a run says the same before any window
                    run = subprocess.run([str(BIN / "cosim"), "run", str(case), "--out",
                                          str(d / name / "out"), "--quiet"],
                                         capture_output=True, text=True, timeout=120)
                    self.assertNotEqual(run.returncode, 0)
                    self.assertNotIn("\nwindow ", "\n" + run.stdout)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
