#!/usr/bin/python3
"""flow.update through cosim, on cases/radial_well (no shadow, 8 windows): the DEM's packing
creeps towards the well under the fluid load, so the mapped porosity drifts a little more every
window (max |phi_k - phi_0| grows from ~4e-4 to ~2e-2 over the run).

* `once`: one solve, N - 1 skipped; the pressure of every window is bitwise the first one.
* `on_change` with update_tolerance = 3e-3: the solves cosim counts are exactly the windows
  where the porosity moved more than the tolerance since the last solve (replayed from the
  porosity in coupling.h5), with at least two solves and at least one skip; a skipped window
  carries bitwise the last solved pressure.
* both: the per-window lines (stdout) say `fluid solved` / `fluid skipped`, the end summary
  (stderr) gives the counts, coupling.h5 has /windows/fluid_solved and /summary/counts, and the cost-of-coupling
  shares are reported (stderr and /summary/shares) and sum to 100 %; each participant's peak
  resident memory is printed and in /summary/peak_memory (MiB, one column per participant).
"""

import os
import re
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

SKIP = 77
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BINARY = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build"))
COSIM = BINARY / "bin" / "cosim"
CASE = SOURCE / "cases" / "radial_well" / "case.toml"
WINDOWS = 8
TOLERANCE = 3.0e-3  # between the first windows' drift (4e-4, 1.5e-3) and the later ones (> 5e-3)


def case_text(update, tolerance=None):
    text = CASE.read_text()
    text, n = re.subn(r'(?ms)^\[participants\.shadow\]\n.*?(?=^\[)', "", text)
    assert n == 1
    line = f'update = "{update}"' + (f"\nupdate_tolerance = {tolerance!r}" if tolerance else "")
    text, n = re.subn(r'(?m)^update = "every_window"$', line, text)
    assert n == 1
    return text


def run(text, tmp):
    case = Path(tmp) / "case.toml"
    case.write_text(text)
    out = Path(tmp) / "out"
    r = subprocess.run([str(COSIM), "run", str(case), "--windows", str(WINDOWS), "--no-progress",
                        "--out", str(out)], capture_output=True, text=True, timeout=250)
    return r, out


class FlowUpdate(unittest.TestCase):
    def check_common(self, r, out, solved_expected):
        import h5py
        import numpy as np
        self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
        n_solves = int(sum(solved_expected))
        n_skipped = WINDOWS - n_solves
        lines = [ln for ln in r.stdout.splitlines() if ln.startswith("window ")]
        self.assertEqual(len(lines), WINDOWS + 1)
        for k, flag in enumerate(solved_expected):
            self.assertTrue(lines[k].endswith("fluid solved" if flag else "fluid skipped"),
                            lines[k])
        self.assertNotIn("fluid s", lines[WINDOWS])  # the final state has no PRESSURE
        self.assertIn(f"cosim: fluid: {n_solves} solves, {n_skipped} skipped", r.stderr)
        with h5py.File(out / "coupling.h5", "r") as f:
            flags = f["windows/fluid_solved"][...]
            self.assertEqual(list(flags[:WINDOWS]), [int(x) for x in solved_expected])
            self.assertEqual(flags[WINDOWS], -1)
            self.assertEqual(list(f["summary/counts"][...]), [n_solves, n_skipped, WINDOWS])
            shares = f["summary/shares"][...]  # wall, dem, fluid, map, transport
            secs = f["summary/seconds"][...]
            wall = f["timing/wall"][...]
            self.assertEqual(len(wall), WINDOWS)
            self.assertTrue(np.all(wall > 0.0))
            self.assertAlmostEqual(secs[0], wall.sum(), delta=1e-9 * secs[0])
            # transport is the remainder, so the four shares sum to 1 up to round-off.
            self.assertAlmostEqual(shares[0], 1.0, places=12)
            self.assertAlmostEqual(shares[1:].sum(), 1.0, places=9)
            self.assertTrue(np.all(shares[1:4] > 0.0), shares)
            # Peak memory: one column per participant, what the printed line says (to the MiB
            # it rounds to); a real solver process holds more than 2 MiB and this small case
            # far less than 2 GiB.
            mem = f["summary/peak_memory"]
            cols = mem.attrs["columns"]
            cols = [c.strip() for c in (cols.decode() if isinstance(cols, bytes) else cols).split(",")]
            self.assertEqual(sorted(cols), ["dem", "fluid"])
            m = re.search(r"peak resident memory: (.*)", r.stderr)
            self.assertIsNotNone(m, r.stderr[-2000:])
            for name, mib in zip(cols, mem[...]):
                self.assertTrue(2.0 < mib < 2048.0, (name, mib))
                printed = re.search(name + r" \([a-z_]+\) (\d+) MiB", m.group(1))
                self.assertIsNotNone(printed, m.group(1))
                self.assertLessEqual(abs(float(printed.group(1)) - mib), 0.5)
            p = f["windows/pressure"][:WINDOWS]
            last = None
            for k, flag in enumerate(solved_expected):
                if flag:
                    last = p[k]
                else:  # bitwise the last solved pressure
                    self.assertTrue(np.array_equal(p[k], last), f"window {k}")
            fluid = f["timing/fluid"][...]
            self.assertTrue(np.all(fluid[~np.array(solved_expected[:WINDOWS], bool)] == 0.0))
        m = re.search(r"cost of coupling \(\d+ windows, wall [0-9.]+ s\): DEM ([0-9.]+) %, "
                      r"fluid ([0-9.]+) %, mapping ([0-9.]+) %, transport (-?[0-9.]+) %", r.stderr)
        self.assertIsNotNone(m, r.stderr[-2000:])
        total = sum(float(x) for x in m.groups())
        self.assertAlmostEqual(total, 100.0, delta=0.3)  # four figures rounded to 0.1 %

    def test_once_solves_once_and_reuses_bitwise(self):
        with tempfile.TemporaryDirectory(prefix="update_once") as tmp:
            r, out = run(case_text("once"), tmp)
            self.check_common(r, out, [True] + [False] * (WINDOWS - 1))

    def test_on_change_solves_when_the_porosity_moved(self):
        import h5py
        import numpy as np
        with tempfile.TemporaryDirectory(prefix="update_on_change") as tmp:
            r, out = run(case_text("on_change", TOLERANCE), tmp)
            self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-3000:])
            with h5py.File(out / "coupling.h5", "r") as f:
                phi = f["windows/porosity"][:WINDOWS]
            # Replay the policy on the porosity that was sent.
            expected, ref = [], None
            for k in range(WINDOWS):
                solve = ref is None or np.abs(phi[k] - ref).max() > TOLERANCE
                expected.append(bool(solve))
                if solve:
                    ref = phi[k]
            print("on_change solves:", "".join("S" if x else "." for x in expected))
            self.assertGreaterEqual(sum(expected), 2)
            self.assertGreaterEqual(WINDOWS - sum(expected), 1)
            self.check_common(r, out, expected)


if __name__ == "__main__":
    if not COSIM.exists() or not (BINARY / "bin" / "dem_solver").exists():
        print("cosim or dem_solver not built in", BINARY)
        sys.exit(SKIP)
    res = unittest.main(exit=False, verbosity=2).result
    sys.exit(0 if res.wasSuccessful() else 1)
