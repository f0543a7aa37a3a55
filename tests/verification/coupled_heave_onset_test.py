#!/usr/bin/python3
"""cases/heave_onset through cosim (dem_solver + flow_solver): upward seepage through an unbonded
bed under gravity. Derivation in docs/COUPLING.md "Heave onset".

With overlap forces a grain piece in triangle e gets t |P ∩ T_e| (-dp/dy)_e upwards, and the
DEM's gravity is the buoyant one, g' = g (1 - rho_f / rho_s), so the part of the bed above a
level y lifts when its solid-weighted mean gradient reaches G_c = rho_s g' = (rho_s - rho_f) g:

    R(y) = sum_{e above y} S_e (-dp/dy)_e / (G_c sum_{e above y} S_e) = 1.

R is linear in the inlet pressure for a given porosity, so one probe window gives the inlet
pressure of onset, dp_c = dp_probe / max_y R(y), at the weakest level. The test

1. makes the settled bed (cases/heave_onset/packing.toml);
2. probes it: R per level from the 2-D fields, checked against the 1-D layered Darcy answer
   (strips in series, each strip's k the parallel mean of its triangles);
3. runs 0.9 dp_c: the bed stays put (top surface and centroid rise far below a radius, at rest
   in the second half); 1.1 dp_c: the bed lifts by more than a radius, still rising, at about
   the plug acceleration (R - 1) g'.
The conservation checks (exact map + overlap force) pass at every window of every run.
"""

import tempfile
import time
import unittest
from pathlib import Path

import h5py
import numpy as np

import coupled_support as cs

FOLDER = cs.SOURCE / "cases" / "heave_onset"
CASE = FOLDER / "case.toml"
RHO_F = 1000.0  # kg/m^3, water: the buoyancy the case's gravity takes off
G = 9.81        # m/s^2


def levels(f, row0, case):
    """R per unit inlet pressure at each strip boundary j (the bed above y_j), from the FEM
    fields of `row0`, and the same from the 1-D layered model of the strips' porosity."""
    m = case["flow"]["mesh"]
    xy, tri, areas = f["mesh/xy"][:], f["mesh/triangles"][:], f["mesh/areas"][:]
    phi, p = f["windows/porosity"][row0], f["windows/pressure"][row0]
    boundary = case["flow"]["boundary"]
    dp = boundary["bottom"]["pressure"] - boundary["top"]["pressure"]
    g_c = case["dem"]["density"] * -case["dem"]["gravity"][1]
    _, gy = cs.p1_gradients(xy, tri, p)
    solid = (1.0 - phi) * areas
    h = m["height"] / m["ny"]
    strip = np.floor(xy[tri].mean(axis=1)[:, 1] / h).astype(int)
    k = cs.permeability(phi, case)
    # 1-D: flux q per unit width the same in every strip, gradient mu q / k_j in strip j.
    k_strip = np.array([np.sum((k * areas)[strip == j]) / np.sum(areas[strip == j])
                        for j in range(m["ny"])])
    s_strip = np.array([np.sum(solid[strip == j]) for j in range(m["ny"])])
    grad_1d = (1.0 / k_strip) / np.sum(h / k_strip)  # (-dp/dy) per unit dp in each strip
    fem, layered = [], []
    for j in range(m["ny"]):
        above = strip >= j
        if np.sum(s_strip[j:]) <= 0.0:
            break
        fem.append(np.sum(solid[above] * -gy[above]) / (g_c * np.sum(solid[above])) / dp)
        layered.append(np.sum(s_strip[j:] * grad_1d[j:]) / (g_c * np.sum(s_strip[j:])))
    return np.array(fem), np.array(layered)


def bed_motion(dem_h5):
    """Per snapshot: time, top-surface rise, centroid rise (both / mean radius), and the
    displacement of every grain / its radius, all from the first snapshot."""
    snaps = cs.snapshots(dem_h5)
    _, x0, r = snaps[0]
    n_top = max(len(r) // 20, 1)  # the top surface: the highest 5 % of centres

    def top(x):
        return np.sort(x[:, 1])[-n_top:].mean()

    out = []
    for t, x, _ in snaps:
        out.append((t, (top(x) - top(x0)) / r.mean(), np.mean(x[:, 1] - x0[:, 1]) / r.mean(),
                    np.linalg.norm(x - x0, axis=1) / r, x))
    return out, r


@unittest.skipIf(cs.programs_missing(), f"not built in {cs.BIN}: {cs.programs_missing()}")
class HeaveOnset(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        tmp = Path(cls.tmp.name)
        cls.case = cs.load_case(CASE)
        cls.runs = {}
        t0 = time.perf_counter()
        cls.packing = cs.run(["dem_solver", "--standalone", FOLDER / "packing.toml", "--out",
                              tmp / "packing"])
        if cls.packing.returncode != 0:
            return
        text = CASE.read_text()
        file_line = 'file = "../../out/heave_onset_packing/packing.h5"'
        with_bed = [(file_line, f'file = "{tmp / "packing" / "packing.h5"}"')]
        # One window: the fields of the settled bed at the case's inlet pressure.
        probe = cs.write_variant(text, with_bed + [("windows = 100", "windows = 1")],
                                 tmp / "probe.toml")
        cls.runs["probe"] = cs.cosim_run(probe, tmp / "probe")
        if cls.runs["probe"].returncode != 0:
            return
        with h5py.File(tmp / "probe" / "coupling.h5", "r") as f:
            cls.r_fem, cls.r_layered = levels(f, 0, cls.case)
        cls.dp_c = 1.0 / np.max(cls.r_fem)  # Pa: onset at the weakest level
        inlet = f'pressure = {cls.case["flow"]["boundary"]["bottom"]["pressure"]}'
        for factor in (0.9, 1.1):
            case = cs.write_variant(text, with_bed + [(inlet, f"pressure = {factor * cls.dp_c!r}")],
                                    tmp / f"heave_{factor}.toml")
            cls.runs[factor] = cs.cosim_run(case, tmp / f"heave_{factor}")
        cls.out = tmp
        print(f"\nheave_onset: packing + probe + two runs {time.perf_counter() - t0:.1f} s")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def setUp(self):
        self.assertEqual(self.packing.returncode, 0, self.packing.stdout + self.packing.stderr)
        for name, r in self.runs.items():
            self.assertEqual(r.returncode, 0, f"{name}: {r.stdout}{r.stderr}")
        self.assertEqual(len(self.runs), 3)

    def test_dem_gravity_is_the_buoyant_weight(self):
        # G_c = rho_s g' must be the submerged unit weight (rho_s - rho_f) g; 1e-6: the six
        # digits g' is written with.
        rho_s = self.case["dem"]["density"]
        g_c = rho_s * -self.case["dem"]["gravity"][1]
        self.assertAlmostEqual(g_c / ((rho_s - RHO_F) * G), 1.0, delta=1e-6)
        self.assertEqual(self.case["dem"]["coupling"]["fluid_force"], "overlap")

    def test_onset_pressure_matches_the_layered_darcy_answer(self):
        print(f"\nheave_onset: dp_c = {self.dp_c:.2f} Pa (case: 1.1 dp_c = "
              f"{self.case['flow']['boundary']['bottom']['pressure']} Pa); per level "
              f"dp_c(FEM) = {np.round(1 / self.r_fem, 1)}, "
              f"layered {np.round(1 / self.r_layered, 1)}")
        # The 1-D model takes each strip's two triangles in parallel and the strips in series.
        # For the whole bed (level 0) the strips' contrasts average out: 1 % (2.5e-4 .. 5e-3
        # measured over four packings). Higher up fewer strips are averaged and the FEM's flow
        # is not 1-D where a strip's two triangles differ much in k (the surface strip), so
        # there the models differ by a few % to several times; the test takes the FEM's R.
        self.assertAlmostEqual(self.r_fem[0] / self.r_layered[0], 1.0, delta=1e-2)
        # Onset is at or near the base, never in the loose surface strip: the column above the
        # weakest level holds most of the bed.
        self.assertLessEqual(int(np.argmax(self.r_fem)), 1)
        # The committed case is a heave run of this packing: above onset, near 1.1 (the exact
        # figure moves a little with the packing, i.e. with the DEM's round-off).
        ratio = self.case["flow"]["boundary"]["bottom"]["pressure"] / self.dp_c
        self.assertGreater(ratio, 1.02)
        self.assertLess(ratio, 1.25)

    def test_checks_pass_at_every_window(self):
        for factor in (0.9, 1.1):
            cs.assert_checks_passed(self, self.out / f"heave_{factor}" / "coupling.h5",
                                    self.case["coupling"]["windows"], str(factor))

    def test_bed_stays_put_at_0_9(self):
        motion, r = bed_motion(self.out / "heave_0.9" / "dem.h5")
        _, top, centroid, disp, x_end = motion[-1]
        _, top_half, _, _, x_half = motion[len(motion) // 2]
        late = np.linalg.norm(x_end - x_half, axis=1) / r  # second half of the run
        moved = np.mean(disp > 0.1)
        print(f"\nheave_onset 0.9: top rise {top:+.4f} r, centroid {centroid:+.4f} r, "
              f"{moved:.1%} of grains moved > 0.1 r (max {disp.max():.2f} r); second half: top "
              f"{top - top_half:+.1e} r, 95 %, 98 % of grains < {np.percentile(late, 95):.1e}, "
              f"{np.percentile(late, 98):.1e} r")
        # Unloading 90 % of the effective weight relaxes the contacts' elastic compression:
        # the centroid rises by ~0.02 r (kn = 1e3 N/m), the top surface by 0.014-0.03 r over
        # four packings (a surface grain floating adds to it). A bed that lifts rises by radii.
        self.assertLess(abs(top), 0.1)
        self.assertLess(abs(centroid), 0.05)
        # The local gradient varies from triangle to triangle with the porosity (k ~ phi^3):
        # at 0.9 of the critical mean it exceeds G_c in a few triangles (up to ~1.2 G_c), where
        # the grains the structure does not hold down (1.5-2.8 % over four packings) float up
        # into their pores, by up to ~1.4 r; the packing itself does not move.
        self.assertLess(moved, 0.05)
        # ... and it is at rest: in the second half the top moves < 1 % of a radius, and so do
        # all but the few floating grains (95th percentile 1.5e-4 .. 1.8e-3 r).
        self.assertLess(abs(top - top_half), 0.01)
        self.assertLess(np.percentile(late, 95), 0.01)

    def test_bed_lifts_at_1_1(self):
        motion, r = bed_motion(self.out / "heave_1.1" / "dem.h5")
        t_end, top, centroid, _, x_end = motion[-1]
        t_mid, top_mid, centroid_mid, _, x_mid = motion[len(motion) // 2]
        # The part above the weakest level y_J has R = 1.1: as a rigid plug it accelerates at
        # (R - 1) g' and its grains rise by (R - 1) g' t^2 / 2, until the widening gap below it
        # changes the field.
        m = self.case["flow"]["mesh"]
        y_weak = np.argmax(self.r_fem) * m["height"] / m["ny"]
        x0 = motion[0][4]
        upper = x0[:, 1] > y_weak
        rise_mid = np.mean(x_mid[upper, 1] - x0[upper, 1]) / r.mean()
        g_prime = -self.case["dem"]["gravity"][1]
        plug = 0.5 * 0.1 * g_prime * t_mid**2 / r.mean()
        print(f"\nheave_onset 1.1: top rise {top_mid:.2f} r at {t_mid * 1e3:.0f} ms, {top:.2f} r "
              f"at {t_end * 1e3:.0f} ms; grains above the weakest level (y = {y_weak * 1e3:.0f} "
              f"mm) {rise_mid:.2f} r at {t_mid * 1e3:.0f} ms (rigid plug {plug:.2f} r)")
        self.assertGreater(top, 1.0)                # lifted by more than a grain radius
        self.assertGreater(top - top_mid, 0.5)      # and still rising
        self.assertGreater(centroid, centroid_mid)  # the bed, not a few grains
        # 30 %: the grains at the bottom of the plug lag as the gap opens, and the contacts'
        # elastic relaxation adds ~0.02 r (measured -14 .. -3 % at 36 ms over four packings).
        self.assertAlmostEqual(rise_mid / plug, 1.0, delta=0.3)

if __name__ == "__main__":
    if cs.programs_missing():
        print(f"skipped: not built in {cs.BIN}: {cs.programs_missing()}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
