#!/usr/bin/python3
"""coupling.scheme = "pipelined" against "staggered" (docs/COUPLING.md "Coupling schemes").

cases/radial_well (without its FEniCSx shadow), 10 windows, run once per scheme:

1. Both pass every conservation check at every window: pipelining moves where the exchange runs, not
   what it exchanges, so the solid volume, action-reaction (the force of exchange k reported in
   POROSITY(k+1), from the map and pressure of exchange k) and inventory close as tightly.
2. The lag is exactly one window: window 0 applies the force of exchange 0 in both schemes, so
   POROSITY and PRESSURE of windows 0 and 1 are bitwise the same; then staggered window w
   applies the force of exchange w, pipelined window w (w >= 1) that of exchange w - 1 — seen in
   dem.h5, whose snapshot at the start of window w holds the force that window applies, against
   the totals the DEM reported to cosim, and grain by grain: a grain wholly inside one triangle
   gets F = -t pi r^2 grad p of that triangle, from the positions and pressure of the exchange
   the scheme says (a neighbour re-sort inside a window puts the pipelined force in place by
   particle id: the run must contain one). Later windows differ, by what one window of lag
   moves.
3. The timing says which scheme ran: /timing/handoff and /timing/wait only pipelined, and the
   DEM's path (steps + hand-over + wait) fits in the wall time.
4. A check failure in the middle of a pipelined run ends it with cosim's check exit code,
   soon, with the DEM told (not waiting out the peer timeout).
"""

import re
import sys
import tempfile
import time
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import coupled_support as cs  # noqa: E402

SKIP = 77
CASE = cs.SOURCE / "cases" / "radial_well" / "case.toml"
WINDOWS = 10  # enough for a neighbour re-sort inside a window (the force then goes by id)
EXIT_CHECK = 3  # kExitCheckFailure (coupler/cosim/include/coupler/cosim/run_plan.hpp)


class Pipelined(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        import h5py
        import numpy as np
        cls.tmp = tempfile.TemporaryDirectory()
        base, n = re.subn(r'(?ms)^\[participants\.shadow\]\n.*?(?=^\[)', "", CASE.read_text())
        assert n == 1
        cls.runs = {}
        for scheme in ("staggered", "pipelined"):
            d = Path(cls.tmp.name) / scheme
            d.mkdir()
            case = cs.write_variant(
                base, [("exchange_every = 20", f'exchange_every = 20\nscheme = "{scheme}"')],
                d / "case.toml")
            r = cs.run(["cosim", "run", case, "--windows", WINDOWS, "--no-progress", "--out",
                        d / "out"], timeout=250)
            run = {"rc": r.returncode, "log": r.stdout[-3000:] + r.stderr[-3000:],
                   "stderr": r.stderr, "h5": d / "out" / "coupling.h5"}
            if r.returncode == 0:
                with h5py.File(run["h5"], "r") as f:
                    scheme_attr = f.attrs["scheme"]
                    run["scheme"] = (scheme_attr.decode() if isinstance(scheme_attr, bytes)
                                     else str(scheme_attr))
                    run["phi"] = f["windows/porosity"][...]
                    run["p"] = f["windows/pressure"][...]
                    run["fx"] = cs.dem_figure(f, "fluid_force_x")
                    run["fy"] = cs.dem_figure(f, "fluid_force_y")
                    run["timing"] = {k: f["timing/" + k][...]
                                     for k in ("wall", "dem", "handoff", "wait")}
                    run["wall"] = float(f["summary/seconds"][0])
                    run["dem_path"] = f["summary/dem_path"][...]
                    run["xy"], run["tri"] = f["mesh/xy"][...], f["mesh/triangles"][...]
                with h5py.File(d / "out" / "dem.h5", "r") as g:
                    # The force each snapshot holds, summed (snapshots at every window start),
                    # and per grain: id, position, radius, force.
                    snaps = [g["snapshots"][s] for s in sorted(g["snapshots"])]
                    run["snap_force"] = np.array(
                        [s["fluid_force"][...].sum(0) if "fluid_force" in s else [np.nan] * 2
                         for s in snaps])
                    run["snaps"] = [
                        {"id": s["id"][...], "pos": s["position"][...], "r": s["radius"][...],
                         "force": s["fluid_force"][...] if "fluid_force" in s else None}
                        for s in snaps]
            cls.runs[scheme] = run

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_both_schemes_pass_the_checks_at_every_window(self):
        for scheme, run in self.runs.items():
            self.assertEqual(run["rc"], 0, f"{scheme}: {run['log']}")
            self.assertEqual(run["scheme"], scheme)
            cs.assert_checks_passed(self, run["h5"], WINDOWS, scheme)

    def test_the_lag_is_one_window(self):
        import numpy as np
        s, p = self.runs["staggered"], self.runs["pipelined"]
        self.assertEqual((s["rc"], p["rc"]), (0, 0), s["log"] + p["log"])
        for k in (0, 1):  # both windows follow exchange 0's force
            np.testing.assert_array_equal(s["phi"][k], p["phi"][k], f"porosity {k}")
            np.testing.assert_array_equal(s["p"][k], p["p"][k], f"pressure {k}")
        self.assertGreater(np.abs(s["p"][3] - p["p"][3]).max(), 0.0,
                           "window 1 applied another force, so window 3 must differ")
        # One window of lag (20 steps) barely moves these stiff grains: 1e-3 of p_e = 1 MPa is
        # 7x the largest difference measured over 8 windows (1.4e-4 at window 9 of 10).
        self.assertLess(np.nanmax(np.abs(s["p"][:-1] - p["p"][:-1])), 1e-3 * 1.0e6)
        # What each window applied (dem.h5 snapshot at its start, which the DEM writes before
        # it steps) against the totals it reported: POROSITY(k+1) holds exchange k's force.
        reported = np.stack([s["fx"], s["fy"]], 1)
        # 1e-12 relative: the same forces summed in two orders (the DEM's map, numpy's).
        scale = np.abs(reported[1:]).max()
        for w in range(WINDOWS):  # staggered: window w applies exchange w
            np.testing.assert_allclose(s["snap_force"][w], reported[w + 1], rtol=0,
                                       atol=1e-12 * scale, err_msg=f"staggered window {w}")
        reported = np.stack([p["fx"], p["fy"]], 1)
        np.testing.assert_allclose(p["snap_force"][0], reported[1], rtol=0, atol=1e-12 * scale)
        for w in range(1, WINDOWS):  # pipelined: window w applies exchange w - 1
            np.testing.assert_allclose(p["snap_force"][w], reported[w], rtol=0,
                                       atol=1e-12 * scale, err_msg=f"pipelined window {w}")

    def test_grains_inside_one_triangle_get_the_force_of_the_right_exchange(self):
        import numpy as np
        s, p = self.runs["staggered"], self.runs["pipelined"]
        self.assertEqual((s["rc"], p["rc"]), (0, 0), s["log"] + p["log"])
        xy, tri = s["xy"], s["tri"]
        v = xy[tri]  # (T, 3, 2)

        def expected(snap, pressure):
            """-t pi r^2 grad p for the grains whose disc lies inside one triangle, by id."""
            gx, gy = cs.p1_gradients(xy, tri, pressure)
            pos, r = snap["pos"], snap["r"]
            inside = np.full(len(r), -1)
            for t in range(len(tri)):  # distance of each centre to each edge line, inward
                d = []
                for a in range(3):
                    e0, e1, opp = v[t, a], v[t, (a + 1) % 3], v[t, (a + 2) % 3]
                    n = np.array([e1[1] - e0[1], e0[0] - e1[0]])
                    n /= np.hypot(*n)
                    if np.dot(opp - e0, n) < 0:
                        n = -n
                    d.append((pos - e0) @ n)
                d = np.min(d, axis=0)
                inside[d >= r] = t
            ok = inside >= 0
            f = -1.0 * np.pi * r[ok, None] ** 2 * np.stack([gx[inside[ok]], gy[inside[ok]]], 1)
            return dict(zip(snap["id"][ok], f))

        checked = reordered = 0
        for run, lag in ((s, 0), (p, 1)):
            for w in range(1, WINDOWS):
                applied = run["snaps"][w]
                source = run["snaps"][w - lag]  # the state the exchange was mapped from
                want = expected(source, run["p"][w - lag])
                by_id = dict(zip(applied["id"], applied["force"]))
                got = np.array([by_id[i] for i in want])
                ref = np.array(list(want.values()))
                # 1e-12 of the largest: the DEM's overlap area of a wholly inside disc is
                # pi r^2 up to round-off, and the gradient is the same P1 formula.
                np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max(),
                                           err_msg=f"{run['scheme']} window {w}")
                checked += len(want)
                if lag and not np.array_equal(applied["id"], source["id"]):
                    reordered += 1
        self.assertGreater(checked, 1000)
        self.assertGreater(reordered, 0, "no re-sort inside a pipelined window: the by-id "
                                         "hand-over of the force is not exercised")

    def test_timing_names_the_scheme_and_the_dem_path_fits_the_wall(self):
        import numpy as np
        s, p = self.runs["staggered"], self.runs["pipelined"]
        self.assertEqual((s["rc"], p["rc"]), (0, 0), s["log"] + p["log"])
        self.assertTrue(np.all(np.isnan(s["timing"]["handoff"])))
        self.assertTrue(np.all(np.isnan(s["timing"]["wait"])))
        for k in ("handoff", "wait"):
            v = p["timing"][k]
            self.assertEqual(v.shape, (WINDOWS,))
            self.assertTrue(np.all(np.isfinite(v) & (v >= 0.0)), f"{k}: {v}")
        dem, handoff, wait = p["dem_path"]
        np.testing.assert_allclose(dem, p["timing"]["dem"].sum(), rtol=1e-12)
        # The DEM's steps, hand-over and wait are all inside the windows cosim times (from
        # POROSITY(0) taken to POROSITY(N) arriving); 1e-4 s for the two clocks' reads.
        self.assertLessEqual(dem + handoff + wait, p["wall"] + 1e-4)
        self.assertIn("cost of coupling (pipelined", p["stderr"])
        self.assertIn("waiting for the force", p["stderr"])

    def test_check_failure_mid_run_ends_the_pipelined_run(self):
        import h5py
        base, _ = re.subn(r'(?ms)^\[participants\.shadow\]\n.*?(?=^\[)', "", CASE.read_text())
        d = Path(self.tmp.name) / "failing"
        d.mkdir()
        # The test hook drops a triangle's solid from the porosity from window 1 on, while the
        # exchange thread has that window in flight: solid_volume must fail there.
        case = cs.write_variant(
            base, [("exchange_every = 20", 'exchange_every = 20\nscheme = "pipelined"'),
                   ('fluid_force = "overlap"',
                    'fluid_force = "overlap"\ntest_drop_solid = true\ntest_drop_solid_window = 1')],
            d / "case.toml")
        t0 = time.monotonic()
        r = cs.run(["cosim", "run", case, "--windows", WINDOWS, "--no-progress", "--out",
                    d / "out"], timeout=250)
        elapsed = time.monotonic() - t0
        self.assertEqual(r.returncode, EXIT_CHECK, r.stdout[-2000:] + r.stderr[-2000:])
        self.assertIn("solid_volume", r.stdout + r.stderr)
        # The peer timeout is 30 s: a DEM left waiting would hold the run that long.
        self.assertLess(elapsed, 25.0)
        with h5py.File(d / "out" / "coupling.h5", "r") as f:
            status = f["checks/solid_volume/status"][...]
        self.assertEqual(int(status[1]), 2, f"window 1 must be the failing one: {status}")


if __name__ == "__main__":
    missing = cs.programs_missing()
    if missing:
        print("not built: " + ", ".join(missing))
        sys.exit(SKIP)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
