#!/usr/bin/python3
"""coupling.scheme = "pipelined" against "staggered" (docs/COUPLING.md "Coupling schemes").

cases/radial_well (without its FEniCSx shadow), 8 windows, run once per scheme:

1. Both pass every ledger check at every window: pipelining moves where the exchange runs, not
   what it exchanges, so the solid volume, action-reaction (the force of exchange k reported in
   POROSITY(k+1), from the map and pressure of exchange k) and inventory close as tightly.
2. The lag is exactly one window: window 0 applies the force of exchange 0 in both schemes, so
   POROSITY and PRESSURE of windows 0 and 1 are bitwise the same; then staggered window w
   applies the force of exchange w, pipelined window w (w >= 1) that of exchange w - 1 — seen in
   dem.h5, whose snapshot at the start of window w holds the force that window applies, against
   the totals the DEM reported to cosim. Later windows differ, by what one window of lag moves.
3. The timing says which scheme ran: /timing/handoff and /timing/wait only pipelined, and the
   DEM's path (steps + hand-over + wait) fits in the wall time.
4. A ledger failure in the middle of a pipelined run ends it with cosim's ledger exit code,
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
WINDOWS = 8
EXIT_LEDGER = 3  # kExitLedgerFailure (coupler/include/coupler/cosim/coupling_run.hpp)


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
                    run["scheme"] = f.attrs["scheme"]
                    run["phi"] = f["windows/porosity"][...]
                    run["p"] = f["windows/pressure"][...]
                    run["fx"] = cs.dem_figure(f, "fluid_force_x")
                    run["fy"] = cs.dem_figure(f, "fluid_force_y")
                    run["timing"] = {k: f["timing/" + k][...]
                                     for k in ("wall", "dem", "handoff", "wait")}
                    run["wall"] = float(f["summary/seconds"][0])
                    run["dem_path"] = f["summary/dem_path"][...]
                with h5py.File(d / "out" / "dem.h5", "r") as g:
                    # The force each snapshot holds, summed (snapshots at every window start).
                    run["snap_force"] = np.array(
                        [g["snapshots"][s]["fluid_force"][...].sum(0)
                         if "fluid_force" in g["snapshots"][s] else [np.nan, np.nan]
                         for s in sorted(g["snapshots"])])
            cls.runs[scheme] = run

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_both_schemes_close_the_ledger_at_every_window(self):
        for scheme, run in self.runs.items():
            self.assertEqual(run["rc"], 0, f"{scheme}: {run['log']}")
            self.assertEqual(run["scheme"], scheme.encode() if isinstance(run["scheme"], bytes)
                             else scheme)
            cs.assert_ledger_passed(self, run["h5"], WINDOWS, scheme)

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

    def test_ledger_failure_mid_run_ends_the_pipelined_run(self):
        import h5py
        base, _ = re.subn(r'(?ms)^\[participants\.shadow\]\n.*?(?=^\[)', "", CASE.read_text())
        d = Path(self.tmp.name) / "failing"
        d.mkdir()
        # The centre force is not the porosity's own overlap force: action_reaction, checked
        # from window 1 on (when the DEM reports exchange 0's force), must fail at 1e-12.
        case = cs.write_variant(
            base, [("exchange_every = 20", 'exchange_every = 20\nscheme = "pipelined"'),
                   ('fluid_force = "overlap"', 'fluid_force = "centre"')], d / "case.toml")
        t0 = time.monotonic()
        r = cs.run(["cosim", "run", case, "--windows", WINDOWS, "--no-progress", "--out",
                    d / "out"], timeout=250)
        elapsed = time.monotonic() - t0
        self.assertEqual(r.returncode, EXIT_LEDGER, r.stdout[-2000:] + r.stderr[-2000:])
        self.assertIn("action_reaction", r.stdout + r.stderr)
        # The peer timeout is 30 s: a DEM left waiting would hold the run that long.
        self.assertLess(elapsed, 25.0)
        with h5py.File(d / "out" / "coupling.h5", "r") as f:
            status = f["ledger/action_reaction/status"][...]
        self.assertEqual(int(status[1]), 2, f"window 1 must be the failing one: {status}")


if __name__ == "__main__":
    missing = cs.programs_missing()
    if missing:
        print("not built: " + ", ".join(missing))
        sys.exit(SKIP)
    unittest.main()
