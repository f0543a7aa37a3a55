#!/usr/bin/python3
"""dem_solver as a program: standalone runs and their dem.h5/dem.xdmf, clear errors for bad
input, deterministic packings reused as initial states, and the participant side of the
protocol end to end through cosim with the fake fluid."""

import os
import subprocess
import tempfile
import textwrap
import unittest
from pathlib import Path

import h5py
import numpy as np

BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", Path(__file__).resolve().parents[2] / "build")) / "bin"
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
DEM = BIN / "dem_solver"

HEAD = """\
schema = 1
[case]
name = "t"
[coupling]
windows = 1
"""


def write(folder, body):
    path = Path(folder) / "case.toml"
    path.write_text(HEAD + textwrap.dedent(body))
    return path


def run(case, out, *extra):
    return subprocess.run([str(DEM), "--standalone", str(case), "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=300)


TWO_DISCS = """\
[dem]
thickness = 1.0e-3
gravity = [0.0, 0.0]
[dem.domain]
xmin = -0.01
xmax = 0.01
ymin = -0.01
ymax = 0.01
[dem.contact]
kn = 1.0e4
damping = "restitution"
restitution = 0.5
[dem.time]
safety = 0.03
steps = 2000
[dem.particles]
source = "list"
x = [-0.0011, 0.0011]
y = [0.0, 0.0]
r = [1.0e-3, 1.0e-3]
vx = [0.1, -0.1]
[dem.output]
every = 500
"""


class Standalone(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def test_snapshots_ledger_and_xdmf(self):
        r = run(write(self.dir, TWO_DISCS), self.dir / "out")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("dt/dt_crit = 0.030", r.stderr)
        with h5py.File(self.dir / "out" / "dem.h5", "r") as f:
            snaps = sorted(f["snapshots"].keys())
            self.assertEqual(len(snaps), 5)  # steps 0, 500, ..., 2000
            last = f["snapshots"][snaps[-1]]
            self.assertEqual(sorted(last["id"][:]), [0, 1])
            self.assertEqual(last["position"].shape, (2, 2))
            self.assertEqual(int(last.attrs["step"]), 2000)
            v = last["velocity"][:]
            # After the impact they separate at e * 0.2 m/s (restitution 0.5; 2 % at t_c/dt ~ 50).
            self.assertAlmostEqual(abs(v[0, 0] - v[1, 0]), 0.1, delta=0.004)
            e = f["energy"]
            self.assertEqual(e["kinetic"].shape, (5,))
            self.assertGreater(e["dissipated_normal"][-1], 0.0)
            # The ledger closes: kinetic + dissipated = initial kinetic (no gravity, no friction).
            k0 = e["kinetic"][0]
            self.assertAlmostEqual(e["kinetic"][-1] + e["dissipated_normal"][-1], k0, delta=0.02 * k0)
        xdmf = (self.dir / "out" / "dem.xdmf").read_text()
        self.assertEqual(xdmf.count("<Grid Name=\"step\""), 5)
        self.assertIn("dem.h5:/snapshots/000004/position", xdmf)

    def expect_error(self, body, *needles, code=2):
        r = run(write(self.dir, body), self.dir / "out")
        self.assertEqual(r.returncode, code, r.stderr)
        for n in needles:
            self.assertIn(n, r.stderr)

    def test_negative_radius_names_key_and_value(self):
        self.expect_error(TWO_DISCS.replace("r = [1.0e-3, 1.0e-3]", "r = [1.0e-3, -1.0e-3]"),
                          "dem.particles.r", "-0.001", "positive")

    def test_non_positive_density_is_rejected(self):
        self.expect_error(TWO_DISCS.replace("thickness = 1.0e-3", "thickness = 1.0e-3\ndensity = 0.0"),
                          "dem.density")

    def test_initial_overlap_beyond_tolerance(self):
        self.expect_error(TWO_DISCS.replace("x = [-0.0011, 0.0011]", "x = [-0.0009, 0.0009]"),
                          "particles id 0 and 1 overlap", "tolerance")

    def test_particle_outside_domain(self):
        self.expect_error(TWO_DISCS.replace("y = [0.0, 0.0]", "y = [0.0, 0.5]"),
                          "particle id 1", "outside the domain")

    def test_dt_above_critical(self):
        self.expect_error(TWO_DISCS.replace("steps = 2000", "steps = 2000\ndt = 1.0e-3"),
                          "above the critical time step", "allow_supercritical")

    def test_forced_supercritical_run_stops_with_message(self):
        body = TWO_DISCS.replace("safety = 0.03\nsteps = 2000", "steps = 400\ndt = 6.0e-5\nallow_supercritical = true")
        body = body.replace('damping = "restitution"', 'damping = "none"')
        r = run(write(self.dir, body), self.dir / "out")
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("energy grew without a source", r.stderr)
        with h5py.File(self.dir / "out" / "dem.h5", "r") as f:
            last = f["snapshots"][sorted(f["snapshots"].keys())[-1]]
            self.assertTrue(np.all(np.isfinite(last["position"][:])))

    def test_a_lattice_too_large_is_refused_before_allocation(self):
        body = TWO_DISCS.replace('source = "list"\nx = [-0.0011, 0.0011]\ny = [0.0, 0.0]\n'
                                 'r = [1.0e-3, 1.0e-3]\nvx = [0.1, -0.1]',
                                 'source = "lattice_hex"\nspacing = 1.0e-6\nradius = 4.0e-7\n'
                                 'nx = 50000\nny_max = 0.05\norigin = [-0.01, -0.01]')
        self.assertNotEqual(body, TWO_DISCS)
        self.expect_error(body, "dem.particles.ny_max", "more than dem.max_particles = 50000000",
                          "nothing was allocated")

    def test_sink_outside_the_domain_is_refused(self):
        self.expect_error(TWO_DISCS + "[dem.sink]\ncenter = [0.5, 0.5]\nradius = 1.0e-3\n",
                          "dem.sink.center", "outside the domain", "take nothing")

    def test_two_groups_of_one_name_are_refused(self):
        groups = ('[[dem.groups]]\nname = "pair"\nids = [0]\n'
                  '[[dem.groups]]\nname = "pair"\nids = [1]\n')
        self.expect_error(TWO_DISCS + groups, "dem.groups", "two groups are named 'pair'")

    def test_unknown_key_is_an_error(self):
        self.expect_error(TWO_DISCS.replace("kn = 1.0e4", "kn = 1.0e4\nkm = 3.0"), "dem.contact.km")


PACKING = """\
[dem]
thickness = 1.0e-3
gravity = [0.0, 0.0]
[dem.domain]
xmin = 0.0
xmax = 0.01
ymin = 0.0
ymax = 0.01
[dem.contact]
kn = 1.0e4
restitution = 0.3
[dem.time]
steps = 100
[dem.particles]
source = "packing"
[dem.packing]
n = 120
radius_min = 3.0e-4
radius_max = 4.0e-4
method = "compression"
seed = 11
settle_steps = 4000
[[dem.walls]]
kind = "line"
point = [0.0, 0.0]
normal = [0.0, 1.0]
[[dem.walls]]
kind = "line"
point = [0.0, 0.01]
normal = [0.0, -1.0]
[[dem.walls]]
kind = "line"
point = [0.0, 0.0]
normal = [1.0, 0.0]
[[dem.walls]]
kind = "segment"
p0 = [0.01, 0.0]
p1 = [0.01, 0.01]
"""


class Packing(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def positions(self, out):
        with h5py.File(out / "packing.h5", "r") as f:
            s = f["snapshots"]["000000"]
            order = np.argsort(s["id"][:])
            return s["position"][:][order], s["radius"][:][order]

    def test_same_seed_same_packing_and_reuse_as_initial_state(self):
        case = write(self.dir, PACKING)
        for out in ("a", "b"):
            r = run(case, self.dir / out)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("packing of 120 grains (0 polygons) settled", r.stderr)
        pa, ra = self.positions(self.dir / "a")
        pb, rb = self.positions(self.dir / "b")
        np.testing.assert_array_equal(pa, pb)  # deterministic for a seed
        np.testing.assert_array_equal(ra, rb)
        self.assertTrue(np.all((ra >= 3.0e-4) & (ra <= 4.0e-4)))
        # Grown to full size inside the box, overlaps small (settled, not exploded).
        d = np.hypot(*(pa[:, None, :] - pa[None, :, :]).transpose(2, 0, 1))
        overlap = (ra[:, None] + ra[None, :] - d)[np.triu_indices(len(ra), 1)]
        self.assertLess(overlap.max(), 0.01 * ra.min())
        # A second case starts from the file.
        other = Path(self.dir) / "reuse"
        other.mkdir()
        body = PACKING.replace('source = "packing"', 'source = "file"\nfile = "../a/packing.h5"')
        r = run(write(other, body), other / "out")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("120 particles", r.stderr)


class SceneCache(unittest.TestCase):
    """SANDCOSIM_SCENE_CACHE: a packing and its loading built once and reused by a case that
    differs in [dem.bonds] only, bitwise the run that builds it; any other [dem] change, or an
    unreadable file, builds it again (cases/sand_production: packing, loading, bonds)."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        self.cache = self.dir / "cache"
        self.base = (SOURCE / "cases" / "sand_production" / "case.toml").read_text()

    def tearDown(self):
        self.tmp.cleanup()

    def case(self, name, strength=1700.0, seed=1):
        text = self.base.replace("tensile_strength = 1700.0", f"tensile_strength = {strength}")
        text = text.replace("\nseed = 1\n", f"\nseed = {seed}\n")
        self.assertNotEqual(text == self.base, strength != 1700.0 or seed != 1)
        path = self.dir / f"{name}.toml"
        path.write_text(text)
        return path

    def run_case(self, case, out, cached=True):
        env = dict(os.environ, OMP_NUM_THREADS="1")
        if cached:
            env["SANDCOSIM_SCENE_CACHE"] = str(self.cache)
        else:
            env.pop("SANDCOSIM_SCENE_CACHE", None)
        r = subprocess.run([str(DEM), "--standalone", str(case), "--out", str(self.dir / out),
                            "--steps", "400", "--threads", "1"],
                           capture_output=True, text=True, timeout=300, env=env)
        self.assertEqual(r.returncode, 0, r.stderr)
        return r.stderr

    def assert_same_run(self, a, b):
        with h5py.File(self.dir / a / "dem.h5", "r") as fa, \
                h5py.File(self.dir / b / "dem.h5", "r") as fb:
            names = []
            fa.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
            self.assertGreater(len(names), 50)
            for n in names:
                np.testing.assert_array_equal(fa[n][()], fb[n][()], err_msg=n)

    def files(self):
        return sorted(self.cache.glob("scene-*.bin"))

    def test_reused_across_bond_strengths_bitwise_and_rebuilt_for_another_packing(self):
        self.run_case(self.case("plain"), "plain", cached=False)
        log = self.run_case(self.case("strong", strength=2500.0), "strong")  # builds, keeps
        self.assertNotIn("from the scene cache", log)
        self.assertIn("scene kept in the cache", log)
        self.assertEqual(len(self.files()), 1)
        log = self.run_case(self.case("again"), "again")  # B's strength: the kept scene
        self.assertIn("settled in 8000 steps (from the scene cache)", log)
        self.assertIn("loaded by 16 arcs", log)
        self.assertEqual(len(self.files()), 1)
        self.assert_same_run("plain", "again")
        # Another seed is another scene.
        log = self.run_case(self.case("seed2", seed=2), "seed2")
        self.assertNotIn("from the scene cache", log)
        self.assertEqual(len(self.files()), 2)
        # A damaged file is reported and built again, with the same run.
        for f in self.files():
            f.write_bytes(f.read_bytes()[:1000])
        log = self.run_case(self.case("damaged"), "damaged")
        self.assertIn("truncated", log)
        self.assertIn("building the scene again", log)
        self.assert_same_run("plain", "damaged")
        # A cache that cannot be made (a file in its place) is reported; the run goes on.
        self.cache = self.dir / "not_a_folder"
        self.cache.write_text("")
        log = self.run_case(self.case("nocache"), "nocache")
        self.assertIn("the scene is built and not kept", log)
        self.assert_same_run("plain", "nocache")


class Participant(unittest.TestCase):
    def test_cosim_with_fake_fluid(self):
        cosim, fluid = BIN / "cosim", BIN / "fake_fluid"
        if not cosim.exists() or not fluid.exists():
            raise unittest.SkipTest("cosim or fake_fluid not built")
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out"
            case = SOURCE / "cases" / "dem_fake_fluid" / "case.toml"
            r = subprocess.run([str(cosim), "run", str(case), "--out", str(out)],
                               capture_output=True, text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            with h5py.File(out / "dem.h5", "r") as f:
                self.assertGreaterEqual(len(f["snapshots"]), 6)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
