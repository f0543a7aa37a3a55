#!/usr/bin/python3
"""The split of transport (coupler/PROTOCOL.md Appendix A, docs/OUTPUT.md /timing) in a real coupled
run: cases/radial_well without its shadow, dem_solver + flow_solver through cosim, 8 windows.

* every split dataset has one finite row per timed window; the parts that are durations of
  work or of a hop are >= 0 (each is a difference of one host's steady clock, taken in the order
  the work happens, so a negative value would mean a stamp in the wrong place);
* dem_io + cosim_before + fluid_outside + hop_to_dem + hop_from_dem + rest = transport, and
  wall = dem + fluid + map + transport, per window;
* the named parts account for transport: the rest (the DEM's untimed loop) is small against
  it — a large rest would mean some of transport went unmeasured;
* /summary/transport_split is the sum of the per-window rows.
"""

import os
import re
import subprocess
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BINARY = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build"))
COSIM = BINARY / "bin" / "cosim"
CASE = SOURCE / "cases" / "radial_well" / "case.toml"
WINDOWS = 8
SPLIT = ("dem_io", "cosim_before", "fluid_outside", "hop_to_dem", "hop_from_dem", "rest",
         "cosim_after")


class TimingSplit(unittest.TestCase):
    def test_split_of_transport(self):
        import h5py
        import numpy as np
        text, n = re.subn(r'(?ms)^\[participants\.shadow\]\n.*?(?=^\[)', "",
                          CASE.read_text())
        self.assertEqual(n, 1)
        with tempfile.TemporaryDirectory() as tmp:
            case = Path(tmp) / "case.toml"
            case.write_text(text)
            out = Path(tmp) / "out"
            r = subprocess.run([str(COSIM), "run", str(case), "--windows", str(WINDOWS),
                                "--quiet", "--no-progress", "--out", str(out)],
                               capture_output=True, text=True, timeout=250)
            self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
            with h5py.File(out / "coupling.h5", "r") as f:
                t = {k: f["timing/" + k][...] for k in
                     ("wall", "dem", "fluid", "map", "transport") + SPLIT}
                total = f["summary/transport_split"][...]
                columns = f["summary/transport_split"].attrs["columns"]
        if isinstance(columns, bytes):
            columns = columns.decode()
        self.assertEqual([c.strip() for c in columns.split(",")], list(SPLIT))
        for k, v in t.items():
            self.assertEqual(v.shape, (WINDOWS,), k)
            self.assertTrue(np.all(np.isfinite(v)), f"{k}: {v}")
        # 1 us: float round-off of clock differences of ~1e4 s (steady clock since boot).
        for k in ("dem_io", "cosim_before", "fluid_outside", "hop_to_dem", "hop_from_dem",
                  "rest", "cosim_after"):
            self.assertTrue(np.all(t[k] >= -1e-6), f"{k}: {t[k]}")
        parts = sum(t[k] for k in SPLIT[:-1])
        # 1e-12 s: the rest is defined as the remainder, so only round-off separates the sums.
        np.testing.assert_allclose(parts, t["transport"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(t["dem"] + t["fluid"] + t["map"] + t["transport"], t["wall"],
                                   rtol=0, atol=1e-12)
        # The DEM's untimed work between its stamps is a few loop iterations (us); a rest of a
        # fifth of transport would mean a part of transport is not measured by any figure.
        self.assertLess(np.median(t["rest"]), 0.2 * np.median(t["transport"]),
                        f"rest {t['rest']} transport {t['transport']}")
        # The hops are real: each ZeroMQ hop between processes takes some microseconds at least.
        self.assertTrue(np.all(t["hop_to_dem"] > 0) and np.all(t["hop_from_dem"] > 0))
        np.testing.assert_allclose(total, [t[k].sum() for k in SPLIT], rtol=1e-12, atol=0)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
