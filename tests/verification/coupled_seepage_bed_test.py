#!/usr/bin/python3
"""cases/seepage_bed through cosim (dem_solver + flow_solver): a packed column held by walls, a
pressure difference dp across it. Derivations in docs/COUPLING.md "Seepage through a fixed bed".

* Darcy: the flux is bracketed by the two variational bounds of the bed's own mapped
  permeability field k_e = k(phi_e) (series of columns above, parallel of rows below), which are
  close because the mapped porosity is nearly uniform; Darcy with k(mean phi) lies within them;
  the column-mean pressures follow the series-of-columns profile.
* Force: with `overlap` forces the DEM's total fluid force is (1 - phi) dp A (A = t H), to the
  Cauchy-Schwarz bound of the porosity/gradient covariance; with `seepage` it is dp A to
  round-off.
* The conservation checks pass at every window (exact map + overlap force); the bed does not move.
"""

import tempfile
import time
import unittest
from pathlib import Path

import h5py
import numpy as np

import coupled_support as cs

CASE = cs.SOURCE / "cases" / "seepage_bed" / "case.toml"


def bounds(k, xy, tri, areas, nx, ny, width, height, mu, t, dp):
    """(Q_lower, Q_upper), m^3/s, for the P1 flux across a rectangle of k per triangle.

    Upper: the Dirichlet principle with trial pressures p(x) piecewise linear over the mesh's
    columns (they lie in the P1 space, whose minimiser is the FEM solution): columns in series,
    each column's conductance sum_e k_e A_e / (mu dx^2). Lower: the Thomson principle with trial
    fluxes q = q_j(y) e_x constant in each row (divergence-free, no flux through the sides): rows
    in parallel, each row's resistance mu sum_e A_e / k_e / dy^2. The FEM flux is above the exact
    one (conforming elements overestimate the energy), which is above the lower bound.
    """
    dx, dy = width / nx, height / ny
    c = xy[tri].mean(axis=1)
    col = np.floor(c[:, 0] / dx).astype(int)
    row = np.floor(c[:, 1] / dy).astype(int)
    conductance = np.array([(k * areas)[col == i].sum() / (mu * dx * dx) for i in range(nx)])
    resistance = np.array([mu * (areas / k)[row == j].sum() / (dy * dy) for j in range(ny)])
    return t * dp * np.sum(1.0 / resistance), t * dp / np.sum(1.0 / conductance), conductance


@unittest.skipIf(cs.programs_missing(), f"not built in {cs.BIN}: {cs.programs_missing()}")
class SeepageBed(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        tmp = Path(cls.tmp.name)
        cls.case = cs.load_case(CASE)
        t0 = time.perf_counter()
        # 1. The case as it is: overlap forces, its own packing (written to out/packing.h5).
        cls.out = tmp / "overlap"
        cls.r = cs.cosim_run(CASE, cls.out)
        cls.seconds = time.perf_counter() - t0
        if cls.r.returncode != 0:
            return
        # 2. The same bed (the packing file of run 1) with seepage forces, the checks as the
        #    case has it (every check fails the run): cosim's action_reaction reference follows
        #    the DEM's force model (the seepage identity -t sum_e A_e grad p_e), so a correct
        #    seepage run passes at round-off.
        text = CASE.read_text()
        variant = cs.write_variant(
            text, [('source = "packing"', f'source = "file"\nfile = "{cls.out / "packing.h5"}"'),
                   ('fluid_force = "overlap"', 'fluid_force = "seepage"')],
            tmp / "seepage.toml")
        cls.out_seepage = tmp / "seepage"
        cls.r_seepage = cs.cosim_run(variant, cls.out_seepage)
        print(f"\nseepage_bed: overlap run {cls.seconds:.1f} s (packing included), "
              f"total {time.perf_counter() - t0:.1f} s")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def setUp(self):
        self.assertEqual(self.r.returncode, 0, self.r.stdout + self.r.stderr)
        fl = self.case["flow"]
        self.mu, self.t = fl["viscosity"], fl["thickness"]
        self.width, self.height = fl["mesh"]["width"], fl["mesh"]["height"]
        self.dp = fl["boundary"]["left"]["pressure"] - fl["boundary"]["right"]["pressure"]
        self.area = self.t * self.height  # m^2, the cross-section A the flow crosses

    def fields(self, out):
        with h5py.File(out / "coupling.h5", "r") as f:
            tags = [n.decode() if isinstance(n, bytes) else n for n in f["mesh/tag_names"][:]]
            return dict(xy=f["mesh/xy"][:], tri=f["mesh/triangles"][:], areas=f["mesh/areas"][:],
                        phi=f["windows/porosity"][:], p=f["windows/pressure"][:],
                        flux=f["windows/flux"][:], tags=tags,
                        fx=cs.dem_figure(f, "fluid_force_x"), fy=cs.dem_figure(f, "fluid_force_y"),
                        ref_xy=f["checks/action_reaction/reference_xy"][:])

    def test_checks_pass_at_every_window(self):
        cs.assert_checks_passed(self, self.out / "coupling.h5", self.case["coupling"]["windows"])

    def test_bed_is_held_in_place(self):
        snaps = cs.snapshots(self.out / "dem.h5")
        _, x0, r = snaps[0]
        moved = max(np.max(np.linalg.norm(x - x0, axis=1) / r) for _, x, _ in snaps)
        # The fluid load compresses the walled packing elastically (~1e-3 r measured); a grain
        # rearrangement would move by a sizeable fraction of a radius.
        self.assertLess(moved, 0.01)
        phi = self.fields(self.out)["phi"]
        print(f"\nseepage_bed: grains moved <= {moved:.1e} r, porosity changed <= "
              f"{np.max(np.abs(phi - phi[0])):.1e}")
        # ... so the mapped porosity, hence k, is the same in every window and one solve
        # (flow.update = "once") is the steady answer for all of them.
        self.assertLess(np.max(np.abs(phi - phi[0])), 1e-4)

    def test_flux_is_darcy_with_the_mapped_permeability(self):
        f = self.fields(self.out)
        phi, areas = f["phi"][0], f["areas"]
        k = cs.permeability(phi, self.case)
        with h5py.File(self.out / "flow.h5", "r") as g:  # the last solve's field (the only one)
            np.testing.assert_allclose(g["permeability"][:], k, rtol=1e-12)
        q_in = -f["flux"][0][f["tags"].index("left")]
        q_out = f["flux"][0][f["tags"].index("right")]
        self.assertAlmostEqual(q_out / q_in, 1.0, delta=1e-9)  # no flow through the sides
        m = self.case["flow"]["mesh"]
        lo, up, conductance = bounds(k, f["xy"], f["tri"], areas, m["nx"], m["ny"], self.width,
                                     self.height, self.mu, self.t, self.dp)
        phi_mean = np.sum(phi * areas) / np.sum(areas)
        k_mean = cs.permeability(np.array([phi_mean]), self.case)[0]
        darcy = self.area * k_mean * self.dp / (self.mu * self.width)  # q = k/mu dp/L, times A
        width = (up - lo) / q_out
        phi_std = np.sqrt(np.sum(areas * (phi - phi_mean) ** 2) / np.sum(areas))
        print(f"\nseepage_bed: phi = {phi_mean:.4f} +- {phi_std:.4f}, Q = {q_out:.6e} m^3/s, "
              f"bounds [{lo:.6e}, {up:.6e}] (width {width:.2%}), Darcy k(phi) {darcy:.6e} "
              f"({q_out / darcy - 1:+.2%})")
        # Rigorous bounds; 1e-12 is round-off in the solver and the sums.
        self.assertGreaterEqual(q_out, lo * (1 - 1e-12))
        self.assertLessEqual(q_out, up * (1 + 1e-12))
        # "Nearly uniform": the bounds close to within 5 % (2.4 % measured), and Darcy with the
        # single k of the mean porosity falls within that spread.
        self.assertLess(width, 0.05)
        self.assertLess(abs(q_out / darcy - 1), width)
        # The pressure drop along the bed: each node column's mean pressure against the
        # series-of-columns profile (the 1-D Darcy answer for this k field). The part of the flow
        # that is not 1-D is what separates the two bounds, so their width is the tolerance.
        p, x = f["p"][0], f["xy"][:, 0]
        cum = np.concatenate([[0.0], np.cumsum(1.0 / conductance)]) / np.sum(1.0 / conductance)
        edges = np.linspace(0.0, self.width, m["nx"] + 1)
        worst = 0.0
        for i, xi in enumerate(edges):
            on = np.abs(x - xi) < 1e-9 * self.width
            expected = self.case["flow"]["boundary"]["left"]["pressure"] - self.dp * cum[i]
            self.assertLess(abs(p[on].mean() - expected) / self.dp, width, f"column {i}")
            worst = max(worst, abs(p[on].mean() - expected) / self.dp)
        print(f"seepage_bed: column-mean pressure vs series-of-columns profile <= {worst:.1e} dp")

    def covariance_bound(self, f, k):
        """((1 - phi) dp A, the Cauchy-Schwarz bound on |F_x / that - 1|) for window k's force."""
        phi, areas = f["phi"][k - 1], f["areas"]  # the force of window k-1 is sent in row k
        gx, _ = cs.p1_gradients(f["xy"], f["tri"], f["p"][k - 1])
        w = areas / areas.sum()
        g = -gx
        phi_mean, g_mean = np.sum(w * phi), np.sum(w * g)
        # sum_e A_e g_e = dp H exactly (divergence theorem for the P1 field; no flux term on
        # the sides in x), so F_x = t sum (1 - phi_e) A_e g_e = (1 - phi_mean) dp A - t A_tot
        # cov(phi, g), and |cov| <= std(phi) std(g).
        self.assertAlmostEqual(g_mean * areas.sum() / (self.dp * self.height), 1.0, delta=1e-12)
        std_phi = np.sqrt(np.sum(w * (phi - phi_mean) ** 2))
        std_g = np.sqrt(np.sum(w * (g - g_mean) ** 2))
        return (1 - phi_mean) * self.dp * self.area, std_phi * std_g / (g_mean * (1 - phi_mean))

    def test_overlap_force_is_solid_fraction_times_dp_area(self):
        f = self.fields(self.out)
        for k in range(1, len(f["fx"])):
            reference, bound = self.covariance_bound(f, k)
            err = f["fx"][k] / reference - 1
            if k == 1:
                print(f"\nseepage_bed overlap: F_x = {f['fx'][k]:.6e} N, (1-phi) dp A = "
                      f"{reference:.6e} N ({err:+.2e}, bound {bound:.2e}), dp A = "
                      f"{self.dp * self.area:.6e} N")
            self.assertLessEqual(abs(err), bound + 1e-12)  # 1e-12: round-off of the sums
            self.assertLess(bound, 0.01)  # the bound itself is tight: a real check

    def test_seepage_force_is_dp_times_area(self):
        r = self.r_seepage
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        cs.assert_checks_passed(self, self.out_seepage / "coupling.h5",
                                self.case["coupling"]["windows"], "seepage")
        f = self.fields(self.out_seepage)
        for k in range(1, len(f["fx"])):
            # sum over pieces of A_piece / (1 - phi_e) (-grad p_e) = sum_e A_e (-grad p_e), which
            # is -oint p n ds = dp H in x: exact up to the round-off of ~100 terms.
            self.assertAlmostEqual(f["fx"][k] / (self.dp * self.area), 1.0, delta=1e-12)
            # cosim's seepage reference is the same identity, from the fields alone.
            self.assertAlmostEqual(f["ref_xy"][k][0] / (self.dp * self.area), 1.0, delta=1e-12)
        err = f["fx"][1] / (self.dp * self.area) - 1
        print(f"\nseepage_bed seepage: F_x / (dp A) - 1 = {err:+.1e}")
        # The independent road: -t times the boundary integral of p n (every triangle here is a
        # grain matrix, porosity ~0.16), computed by cosim from the pressure and the boundary.
        with h5py.File(self.out_seepage / "coupling.h5", "r") as h:
            status = h["checks/boundary_force/status"][:]
            rel = h["checks/boundary_force/rel_error"][:]
            ref = h["checks/boundary_force/reference_xy"][:]
        self.assertTrue(np.all(status[1:] == 0), status)  # window 0 has no earlier force: n/a
        self.assertEqual(status[0], cs.STATUS_NA)
        self.assertLess(np.max(rel[1:]), 1e-12)  # round-off of ~100 edges and triangles
        self.assertAlmostEqual(ref[1][0] / (self.dp * self.area), 1.0, delta=1e-12)


if __name__ == "__main__":
    if cs.programs_missing():
        print(f"skipped: not built in {cs.BIN}: {cs.programs_missing()}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
