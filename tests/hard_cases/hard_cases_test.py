"""Hard cases: scenes that try to break the coupled run (README.md beside this file says what
each stresses and what must hold; docs/STABILITY.md has the measured limits).

Each scene is a variant of a shipped case (cases/sand_production, cases/seepage_bed) written
with sandcosim.case_variant, so the suite follows the cases as they change.
"""
import os
import re
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "verification"))
import coupled_support as cs  # noqa: E402
from sandcosim.case_variant import write_variant  # noqa: E402

SAND = cs.SOURCE / "cases" / "sand_production" / "case.toml"
BED = cs.SOURCE / "cases" / "seepage_bed" / "case.toml"
LAYERED = cs.SOURCE / "cases" / "layered" / "case.toml"
LINE = re.compile(r"^window (\d+) .*")


def cosim(case: Path, out: Path, timeout=600):
    return subprocess.run([str(cs.BIN / "cosim"), "run", str(case), "--out", str(out)],
                          capture_output=True, text=True, timeout=timeout)


def status_of(line: str, check: str) -> str:
    m = re.search(check + r" (\S+) (\S+)", line)
    return m.group(2) if m else ""


class HardCases(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="hard_cases_")
        cls.dir = Path(cls.tmp.name)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def variant(self, base: Path, name: str, overrides: dict) -> Path:
        return write_variant(base, overrides, self.dir / name / "case.toml")

    def refused_before_any_step(self, name, msh, reason):
        """The bed on the mesh file `msh` (untagged edges accepted as no-flow, so the mesh's
        own fault is what is tested): refused with `reason` (a regex), no window, no DEM."""
        case = self.variant(BED, name, {"flow.mesh.kind": "file",
                                        "flow.mesh.file": str(HERE / msh),
                                        "flow.mesh.untagged_boundary": "no_flow"})
        out = self.dir / name / "out"
        r = cosim(case, out)
        self.assertNotEqual(r.returncode, 0)
        self.assertRegex(r.stderr, reason)
        self.assertNotRegex(r.stdout, r"(?m)^window ")  # no window ran
        self.assertFalse((out / "dem.h5").exists())  # the DEM built nothing

    def test_folded_mesh_is_refused_before_any_step(self):
        # The bed's rectangle as two triangles plus a third laid over the first with its own
        # nodes: no shared edge, the areas add up to 1.5x the domain.
        self.refused_before_any_step("folded", "folded.msh", "the mesh is folded")

    def test_a_near_zero_area_triangle_is_refused_before_any_step(self):
        # The bed's rectangle with a node 1e-9 m above the middle of its bottom edge: the
        # triangle under it has area 2e-11 m^2 against an edge of 0.04 m (area / edge^2 =
        # 1.25e-8, below the 1e-6 sliver bound).
        self.refused_before_any_step("sliver", "sliver.msh", r"triangle \d+ is a sliver")

    def test_a_boundary_without_tags_is_refused_unless_declared_no_flow(self):
        # The bed's rectangle as two triangles, only "left" and "right" tagged: its top and
        # bottom belong to no boundary.
        over = {"flow.mesh.kind": "file", "flow.mesh.file": str(HERE / "untagged.msh"),
                "coupling.windows": 2}
        case = self.variant(BED, "untagged", over)
        out = self.dir / "untagged" / "out"
        r = cosim(case, out)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("2 boundary edges belong to no tagged boundary", r.stderr)
        self.assertIn("flow.mesh.untagged_boundary", r.stderr)
        self.assertNotRegex(r.stdout, r"(?m)^window ")
        self.assertFalse((out / "dem.h5").exists())
        # Declared no-flow, the same mesh runs: the flux leaves through "right" only.
        case = self.variant(BED, "untagged_ok", {**over, "flow.mesh.untagged_boundary": "no_flow"})
        r = cosim(case, self.dir / "untagged_ok" / "out")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertRegex(r.stdout, r"(?m)^window 2 ")

    def test_a_contrast_of_1e8_and_a_clogged_band_keep_the_series_flux(self):
        # cases/layered with three bands across the flow: phi 0.35 | 0.001 (k 1e8 below) |
        # 0.35, and the same with the middle band clogged (phi 0: k at the floor, 1e10 below).
        # The flux must be the series (harmonic-mean) one: the direct solver to round-off
        # (1e-9), cg_amg and cg_sa to 1e-4 (the flux-balance rule: measured 1.9e-7 at 1e8, 1.9e-5
        # clogged, docs/STABILITY.md).
        c_kc, floor, cap = 1.0e-10, 1.0e-21, 1.0e-8

        def k_of(phi):
            e = phi / (1.0 - phi)
            return min(max(c_kc * e ** 3 / (1.0 + e), floor), cap)
        for middle in (0.001, 0.0):
            for solver, tol in (("direct", 1e-9), ("cg_amg", 1e-4), ("cg_sa", 1e-4)):
                name = f"contrast_{middle}_{solver}"
                case = self.variant(LAYERED, name, {
                    "flow.porosity.bounds": [0.0, 0.3, 0.7, 1.0],
                    "flow.porosity.values": [0.35, middle, 0.35],
                    "flow.permeability.floor": floor, "flow.permeability.cap": cap,
                    "flow.solver.type": solver})
                out = self.dir / name / "out"
                r = subprocess.run([str(cs.BIN / "flow_solver"), "--standalone", str(case),
                                    "--out", str(out)], capture_output=True, text=True,
                                   timeout=120)
                self.assertEqual(r.returncode, 0, r.stderr[-2000:])
                with h5py.File(out / "flow.h5", "r") as f:
                    names = f["flux"].attrs["tag_names"]
                    names = (names.decode() if isinstance(names, bytes) else names).split(",")
                    q_left = float(f["flux"][names.index("left")])
                    q_right = float(f["flux"][names.index("right")])
                    # the bands' k as the model has them (its law, floor and cap)
                    xy = f["mesh/xy"][:].reshape(-1, 2)
                    tri = f["mesh/triangles"][:].reshape(-1, 3)
                    cx = xy[tri, 0].mean(axis=1)
                    k_tri = f["permeability"][:]
                k = [float(np.median(k_tri[(cx > a) & (cx < b)]))
                     for a, b in ((0.0, 0.3), (0.3, 0.7), (0.7, 1.0))]
                self.assertAlmostEqual(k[1] / k_of(middle), 1.0, delta=1e-3)  # the law's k
                self.assertGreater(k[0] / k[1], 1e8)
                widths = [0.3, 0.4, 0.3]
                expected = 1.0 * 0.5 * 2.0e5 / 1.0e-3 / sum(w / ki for w, ki in zip(widths, k))
                self.assertLess(abs(q_right - expected) / expected, tol, (name, q_right, expected))
                # The inflow is the reaction on the high-k side, a difference of terms k_hi dp
                # where the pressure barely changes: its round-off is ~eps x the contrast
                # (measured: direct 7.2e-7 at 1e8 and 4.8e-6 at 1e10, cg_amg 1.3e-6 and
                # 9.7e-5), so the two fluxes balance to 100 eps x the contrast, not to 1e-9.
                contrast = k[0] / k[1]
                self.assertLess(abs(q_left + q_right) / expected, 100 * 2.2e-16 * contrast,
                                (name, q_left, q_right))

    def test_a_floor_that_clamps_most_of_the_solid_warns(self):
        # Case B's sandstone has porosity ~0.2; a floor of 0.6 clamps half its solid away.
        case = self.variant(SAND, "floor", {"dem.coupling.porosity_floor": 0.6,
                                            "coupling.windows": 3})
        r = cosim(case, self.dir / "floor" / "out")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        lines = [x for x in r.stdout.splitlines() if LINE.match(x)]
        self.assertEqual(len(lines), 4, r.stdout)
        for line in lines:
            self.assertEqual(status_of(line, "clamped_solid"), "WARN", line)
            share = float(re.search(r"clamped_solid (\S+)", line).group(1))
            self.assertGreater(share, 0.3, line)  # the share itself is reported

    def test_mesh_outside_the_grain_scale_warns(self):
        # Finer than the grains (h = 0.8 mm against d = 1 mm) and coarser than 20 grains (one
        # square 40 x 20 mm cut in two: h = 30 mm).
        fine = self.variant(SAND, "fine", {"flow.mesh.size_well": 0.0008,
                                           "flow.mesh.size_outer": 0.0008, "coupling.windows": 1})
        coarse = self.variant(BED, "coarse", {"flow.mesh.nx": 1, "flow.mesh.ny": 1,
                                              "coupling.windows": 1})
        for case, word in ((fine, "< 2"), (coarse, "> 20")):
            out = case.parent / "out"
            r = cosim(case, out)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            log = (out / "dem.log").read_text()
            self.assertRegex(log, r"warning: h/d = \S+ " + re.escape(word), case)
        # And the shipped cases are inside the range: no warning.
        self.assertNotIn("warning: h/d", (self.dir / "floor" / "out" / "dem.log").read_text()
                         if (self.dir / "floor" / "out" / "dem.log").exists() else "")

    def test_all_grains_produced_ends_cleanly(self):
        # Case A: the formation collapses and the sink takes every formation grain; the fluid
        # goes on solving an emptied annulus (porosity 1 in the cavity: the seepage factor's
        # limit, bounded as tests/unit/dem_map_porosity_test.cpp shows), the checks still
        # closes and the run ends with status 0.
        case = self.variant(SAND, "collapse", {"dem.bonds.tensile_strength": 1000.0,
                                               "dem.bonds.shear_strength": 1000.0})
        out = self.dir / "collapse" / "out"
        r = cosim(case, out)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        lines = [x for x in r.stdout.splitlines() if LINE.match(x)]
        for check in ("solid_volume", "inventory", "action_reaction", "clamped_solid",
                      "boundary_force"):
            self.assertEqual(status_of(lines[-1], check), "ok", lines[-1])
        # The independent force check holds through the collapse, the cavity included.
        for line in lines[1:]:
            self.assertEqual(status_of(line, "boundary_force"), "ok", line)
        self.assertEqual(status_of(lines[-2], "fluid_mass"), "ok", lines[-2])
        self.assertIn("fluid solved", lines[-2])
        with h5py.File(out / "coupling.h5", "r") as f:
            phi_end = f["windows/porosity"][-1]
            self.assertTrue(np.all(np.isfinite(f["windows/pressure"][-2])))
        with h5py.File(out / "dem.h5", "r") as f:
            removed = f["removed/reason"][:]
            left = len(f["snapshots"][sorted(f["snapshots"])[-1]]["id"])
        print(f"\nhard_cases: collapse: {int(np.sum(removed == 0))} grains produced, {left} left "
              f"(the ring's), cavity porosity up to {phi_end.max():.3f}")
        self.assertGreater(phi_end.max(), 0.999)  # the cavity is empty: phi -> 1 is reached
        self.assertGreater(np.sum(removed == 0), 1500)
        # The seepage force stays bounded as phi -> 1 (porosity 1 - A_grain / A_e for a lone
        # grain in a triangle): grain i feels sum_e a_ie f(phi_e) (-grad p_e) t, with the factor
        # f at most 1 / (1 - seepage_porosity_limit) = 1 / 0.3, so |F_i| <= A_i t max|grad p| / 0.3
        # over every snapshot (the unbounded 1 / (1 - phi) gave 1,600x in a nearly empty one).
        with h5py.File(out / "coupling.h5", "r") as f:
            xy, tri = f["mesh/xy"][:].reshape(-1, 2), f["mesh/triangles"][:].reshape(-1, 3)
            grad = 0.0
            for p in f["windows/pressure"][:]:
                a, b, c = xy[tri[:, 0]], xy[tri[:, 1]], xy[tri[:, 2]]
                det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
                dp1, dp2 = p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]
                gx = (dp1 * (c[:, 1] - a[:, 1]) - dp2 * (b[:, 1] - a[:, 1])) / det
                gy = (dp2 * (b[:, 0] - a[:, 0]) - dp1 * (c[:, 0] - a[:, 0])) / det
                grad = max(grad, float(np.max(np.hypot(gx, gy))))
        ratio = 0.0
        with h5py.File(out / "dem.h5", "r") as f:
            for name in f["snapshots"]:
                g = f["snapshots"][name]
                if "fluid_force" not in g:
                    continue
                force = np.hypot(*g["fluid_force"][:].reshape(-1, 2).T)
                area = np.pi * g["radius"][:] ** 2 * 1.0  # dem.thickness = 1 m
                ratio = max(ratio, float(np.max(force / (area * grad))))
        print(f"hard_cases: collapse: largest |F| / (A t max|grad p|) = {ratio:.3f} (bound 3.333)")
        self.assertGreater(ratio, 0.0)  # the forces were read
        self.assertLessEqual(ratio, 1.0 / 0.3 * (1 + 1e-9))


    def test_dt_above_the_limit_is_refused_or_stopped_before_nan(self):
        # The explicit limit dt_crit (dem_solver prints it): a dt above it is refused at set-up;
        # forced (allow_supercritical), the blow-up guard stops it with dt/dt_crit in the
        # message before a NaN reaches an output; safety 0.8 runs. (Between 0.9 and 1.3 dt_crit
        # case B's outcome depends on the run: docs/STABILITY.md.)
        over = self.variant(SAND, "dt_over", {"dem.time.dt": 6e-6, "coupling.windows": 5})
        r = cosim(over, over.parent / "out")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("is above the critical time step", r.stderr)
        self.assertIn("lower dt", r.stderr)
        forced = self.variant(SAND, "dt_forced", {"dem.time.dt": 6e-6, "coupling.windows": 5,
                                                  "dem.time.allow_supercritical": True})
        r = cosim(forced, forced.parent / "out")
        self.assertNotEqual(r.returncode, 0)
        self.assertRegex(r.stderr, r"non-finite velocity|overlap by|energy grew")
        self.assertIn("dt/dt_crit", r.stderr)
        self.assertIn("Run stopped", r.stderr)
        safe = self.variant(SAND, "safety08", {"dem.time.safety": 0.8, "coupling.windows": 40})
        r = cosim(safe, safe.parent / "out")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])

    def test_a_drawdown_that_blows_grains_out_stays_finite_or_stops_clearly(self):
        # 50 times case B's drawdown (40 MPa against sigma_0 = 1.6 MPa): grains are blown into
        # the well. Either the run ends with finite fields and every grain accounted for, or it
        # stops naming the quantity that went wrong.
        case = self.variant(SAND, "blowout", {"flow.boundary.outer.pressure": 40.0e6})
        out = case.parent / "out"
        r = cosim(case, out)
        if r.returncode == 0:
            lines = [x for x in r.stdout.splitlines() if LINE.match(x)]
            self.assertEqual(status_of(lines[-1], "inventory"), "ok", lines[-1])
            with h5py.File(out / "dem.h5", "r") as f:
                e = f["energy"]
                kinetic = e["kinetic"][:]
            self.assertTrue(np.all(np.isfinite(kinetic)))
        else:
            self.assertRegex(r.stderr, r"overlap by|energy grew|non-finite velocity")
            self.assertIn("Run stopped", r.stderr)
        with h5py.File(out / "coupling.h5", "r") as f:
            p = f["windows/pressure"][:]
            self.assertTrue(np.all(np.isfinite(p[:-1])))  # every window written before is kept


    def test_grains_off_the_mesh_or_out_of_the_domain_are_counted(self):
        # A fluid mesh that ends at 20 mm inside a packing out to 25 mm (the outer grains get
        # no fluid force and are counted), and a domain limit at 22.5 mm that removes the
        # ring and the outer formation while running (the arcs lose their grains).
        def dem_fields(out):
            with h5py.File(out / "coupling.h5", "r") as f:
                d = f["participants/dem"]
                names = [x.decode() if isinstance(x, bytes) else x for x in d["field_names"][:]]
                return names, d["fields"][:]
        mesh = self.variant(SAND, "small_mesh", {"flow.mesh.outer_radius": 0.02,
                                                 "coupling.windows": 20})
        limit = self.variant(SAND, "limit", {"dem.limit.radius": 0.0225, "coupling.windows": 20})
        for case, key in ((mesh, "totals.n_outside_mesh"), (limit, "totals.n_left")):
            out = case.parent / "out"
            r = cosim(case, out)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            lines = [x for x in r.stdout.splitlines() if LINE.match(x)]
            for check in ("inventory", "action_reaction", "solid_volume"):
                self.assertEqual(status_of(lines[-1], check), "ok", lines[-1])
            names, fields = dem_fields(out)
            counted = fields[-1, names.index(key)]
            print(f"\nhard_cases: {case.parent.name}: {key} = {counted:.0f}")
            self.assertGreater(counted, 100, key)
            # The grains off the mesh are said at the start, on cosim's stderr (the DEM's
            # warning relayed), as many as the first exchange's fluid force counts (in the
            # POROSITY of window 1); the limit case has none.
            said = re.search(r"^cosim: dem: dem_solver: warning: (\d+) of 1750 grains \(\S+ % of "
                             r"the solid area\) lie wholly off the fluid mesh at t = 0 s", r.stderr,
                             re.M)
            if case is mesh:
                self.assertIsNotNone(said, r.stderr[-2000:])
                self.assertEqual(int(said.group(1)), fields[1, names.index(key)])
            else:
                self.assertIsNone(said, r.stderr[-2000:])
        # A perforation mesh drawn in mm (every length 1000 times): every grain is off it, and
        # the warning says what the size ratio suggests.
        case = self.variant(SAND, "mesh_in_mm", {"flow.mesh.outer_radius": 25.0,
                                                 "flow.mesh.well_radius": 5.0,
                                                 "flow.mesh.size_well": 2.5,
                                                 "flow.mesh.size_outer": 3.5,
                                                 "coupling.windows": 1})
        r = cosim(case, case.parent / "out")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertRegex(r.stderr, r"warning: 1750 of 1750 grains \(100 % of the solid area\) lie "
                                   r"wholly off the fluid mesh .*; the mesh is 1\.\d+e\+03 times "
                                   r"the packing's size: both are read in m")
        # Where the mesh must cover the packing, dem.coupling.off_mesh = "refuse" stops the
        # run before its first step, naming the key; "allow" runs without the warning.
        for mode in ("refuse", "allow"):
            case = self.variant(SAND, "off_mesh_" + mode, {"flow.mesh.outer_radius": 0.02,
                                                           "coupling.windows": 1,
                                                           "dem.coupling.off_mesh": mode})
            r = cosim(case, case.parent / "out")
            if mode == "refuse":
                self.assertEqual(r.returncode, 2, r.stderr[-2000:])
                self.assertRegex(r.stderr, r"key 'dem.coupling.off_mesh': is \"refuse\" and \d+ of "
                                           r"1750 grains .* lie wholly off the fluid mesh")
            else:
                self.assertEqual(r.returncode, 0, r.stderr[-2000:])
                self.assertNotIn("off the fluid mesh", r.stderr)

    def test_the_sink_cutting_the_initial_state_is_reported(self):
        # A sink of 8 mm in the 5 mm hole takes 150 bonded grains at set-up: said, with their
        # mass, and kept out of the inventory (which still closes).
        case = self.variant(SAND, "big_sink", {"dem.sink.radius": 0.008, "coupling.windows": 5})
        out = case.parent / "out"
        r = cosim(case, out)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertRegex((out / "dem.log").read_text(),
                         r"the sink \(radius 0\.008 m\) cut \d+ grains \(\S+ kg\) out of the initial")
        lines = [x for x in r.stdout.splitlines() if LINE.match(x)]
        self.assertEqual(status_of(lines[-1], "inventory"), "ok", lines[-1])


    def test_a_window_too_long_for_the_drawdown_ramp_warns(self):
        # Case B's 2 ms ramp: 1000 steps per window (0.53 ms) agree with 10 for both schemes,
        # 2000 (1.05 ms) do not (docs/STABILITY.md): the DEM warns for the second only.
        for n, warns in ((1000, False), (2000, True)):
            case = self.variant(SAND, f"window{n}", {"coupling.scheme": "pipelined",
                                                     "coupling.exchange_every": n,
                                                     "coupling.windows": 4})
            out = case.parent / "out"
            r = cosim(case, out)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            log = (out / "dem.log").read_text()
            self.assertEqual("longer than a third of flow.ramp.duration" in log, warns, n)
            if warns:
                self.assertRegex(log, r"lower coupling.exchange_every to 1\d\d\d or less")


    def test_sharp_bonded_polygons_under_load(self):
        # Case B with near-rectangles and sharp squares (superquadric exponent 8-12, 4-6
        # vertices), bonded and loaded: the stress reaches sigma_0, energy does not grow.
        case = self.variant(SAND, "sharp", {
            "dem.packing.polygon_fraction": 1.0, "dem.packing.polygon_radius": "equivalent",
            "dem.packing.polygon_vertices_min": 4, "dem.packing.polygon_vertices_max": 6,
            "dem.packing.polygon_exponent": [8.0, 12.0], "dem.packing.polygon_aspect": [0.6, 1.0],
            "dem.contact.rolling": "none", "dem.time.steps": 8000,
            "coupling.exchange_every": 200, "coupling.windows": 40})
        out = case.parent / "out"
        r = cosim(case, out)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        lines = [x for x in r.stdout.splitlines() if LINE.match(x)]
        self.assertEqual(status_of(lines[-1], "inventory"), "ok", lines[-1])
        sigma0 = 1.6e6
        with h5py.File(out / "dem.h5", "r") as f:
            g = f["stress"]
            n = len(g["r_min"])
            lo, hi = g["r_min"][:], g["r_max"][:]
            radial = np.array([g[f"radial_{k}"][0] for k in range(n)])
            e = {k: f["energy"][k][-1] for k in f["energy"]}
        mean = float(np.sum(radial * (hi ** 2 - lo ** 2)) / np.sum(hi ** 2 - lo ** 2))
        scale = e["elastic_normal"] + e["elastic_tangential"] + e["elastic_bond"] + \
            e["external_work"] + e["dissipated_normal"] + e["dissipated_tangential"]
        print(f"\nhard_cases: sharp polygons: radial stress {mean / sigma0:.3f} sigma_0, energy "
              f"balance {e['balance'] / scale:+.2e} of the energy in play")
        # 15 %: the packing of sharp grains carries sigma_0 less evenly than rounded ones
        # (measured 1.04-1.11 by ring).
        self.assertLess(abs(mean / sigma0 - 1.0), 0.15)
        # No energy from nowhere: growth (a positive balance) below 1 % of the energy in play.
        self.assertLess(e["balance"] / scale, 0.01)


if __name__ == "__main__":
    import strict_unittest
    strict_unittest.main()
