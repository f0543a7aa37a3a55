#!/usr/bin/python3
"""coupling.exchange_every = "auto" on case B (cases/sand_production), 8,000 DEM steps: the
drawdown ramp starts at 2 ms (step ~3,800) and is half in at the end.

* The run covers exactly coupling.auto.steps; each window's length (the `steps` field of the
  POROSITY that ends it, recorded in coupling.h5) is within [auto.min, auto.max], at most
  twice the one before, and the window times are the cumulative steps times dt (the protocol
  carries the schedule the DEM stepped).
* A window ends at the ramp's start; before it (no fluid force, grains at rest) the windows
  grow to auto.max; once the force changes they shrink.
* The same case run again chooses the same windows, bit for bit the same times.
* cosim check refuses what auto cannot be combined with, naming the key.
"""
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
import coupled_support as cs  # noqa: E402
from sandcosim.case_variant import write_variant  # noqa: E402

CASE = cs.SOURCE / "cases" / "sand_production" / "case.toml"
STEPS, MIN, MAX = 8000, 4, 800
RAMP_START = 2.0e-3  # s, the case's flow.ramp.start


def schedule(out: Path):
    with h5py.File(out / "coupling.h5", "r") as f:
        g = f["participants/dem"]
        names = [n.decode() for n in g["field_names"][:]]
        steps = g["fields"][:, names.index("steps")]
        times = f["windows/time"][:]
    return steps, times


class ExchangeAuto(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="exchange_auto_")
        cls.dir = Path(cls.tmp.name)
        cls.case = write_variant(CASE, {"coupling.windows": None,
                                        "coupling.exchange_every": "auto",
                                        "coupling.auto.steps": STEPS, "coupling.auto.min": MIN,
                                        "coupling.auto.max": MAX},
                                 cls.dir / "auto" / "case.toml")
        cls.runs = []
        for name in ("first", "again"):
            r = cs.run(["cosim", "run", cls.case, "--out", cls.dir / name, "--no-progress"])
            cls.runs.append((r, cls.dir / name))
        # The same steps in 8 fixed windows of 1000: the guide's warning once the force comes.
        cls.fixed_case = write_variant(CASE, {"coupling.windows": STEPS // 1000,
                                              "coupling.exchange_every": 1000},
                                       cls.dir / "fixed" / "case.toml")
        cls.fixed = cs.run(["cosim", "run", cls.fixed_case, "--out", cls.dir / "fixed_out",
                            "--no-progress", "--quiet"])

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_the_schedule_is_carried_recorded_and_bounded(self):
        r, out = self.runs[0]
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        steps, times = schedule(out)
        self.assertTrue(np.isnan(steps[0]))  # POROSITY(0) ends no window
        m = steps[1:].astype(int)
        self.assertEqual(int(m.sum()), STEPS)
        self.assertEqual(len(m), len(times) - 1)
        self.assertTrue(np.all(m <= MAX), m)
        self.assertTrue(np.all(m[:-1] >= 1), m)
        self.assertEqual(m[0], MIN)
        self.assertTrue(np.all(m[1:] <= 2 * m[:-1] + (m[1:] == MAX)), m)  # at most doubling
        # t_k = (steps so far) dt: the times the DEM stamped follow the lengths it reported.
        dt = times[-1] / STEPS
        np.testing.assert_allclose(times[1:], np.cumsum(m) * dt, rtol=1e-9)
        # A window ends at the ramp's start, long windows before it, short ones after.
        k = int(np.argmin(np.abs(times - RAMP_START)))
        self.assertLess(abs(times[k] - RAMP_START), dt)
        self.assertEqual(m[:k].max(), MAX)
        self.assertLess(m[k:k + 5].max(), MAX / 4)
        self.assertIn('coupling.exchange_every = "auto": 8000 steps in',
                      (out / "dem.log").read_text())
        print(f"\nexchange_auto: {len(m)} windows, {m.min()}..{m.max()} steps "
              f"(fixed n = 100 takes {STEPS // 100})")

    def test_the_interval_guide_prints_the_time_scales_and_warns_on_a_long_window(self):
        r, _ = self.runs[0]
        self.assertIn("cosim: time scales: DEM dt = ", r.stderr)
        self.assertIn('windows chosen by the DEM (exchange_every = "auto")', r.stderr)
        self.assertNotIn("warning: window", r.stderr)  # auto sizes its own windows
        f = self.fixed
        self.assertEqual(f.returncode, 0, f.stderr[-3000:])
        self.assertIn("window = 1000 dt = ", f.stderr)
        warnings = [x for x in f.stderr.splitlines() if "the fastest grain needs to move" in x]
        self.assertEqual(len(warnings), 1, f.stderr)  # once
        # The interval it names keeps the window below 0.5 x the move time it states.
        import re
        m = re.search(r"is ([0-9.]+) x the time .* set coupling.exchange_every <= (\d+)",
                      warnings[0])
        self.assertIsNotNone(m, warnings[0])
        ratio, safe = float(m.group(1)), int(m.group(2))
        self.assertGreater(ratio, 0.5)
        self.assertLessEqual(safe * ratio / 1000, 0.5 + 1e-9)
        self.assertGreater((safe + 1) * ratio / 1000, 0.5 - 1e-3)

    def test_a_rerun_chooses_the_same_windows(self):
        (r1, out1), (r2, out2) = self.runs
        self.assertEqual(r2.returncode, 0, r2.stderr[-3000:])
        s1, t1 = schedule(out1)
        s2, t2 = schedule(out2)
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(t1, t2)

    def test_what_auto_cannot_be_combined_with_is_refused(self):
        cases = {
            "with_windows": ({"coupling.windows": 10}, "coupling.windows"),
            "no_steps": ({"coupling.auto.steps": None}, "coupling.auto.steps"),
            "checkpoints": ({"coupling.checkpoint_every": 5}, "checkpoints need a fixed"),
            "transient": ({"flow.model": "darcy_transient"}, "darcy_transient"),
            "min_above_max": ({"coupling.auto.min": 900}, "coupling.auto.max"),
            "bad_word": ({"coupling.exchange_every": "sometimes", "coupling.windows": 10},
                         'expected an integer or "auto"'),
            "zero": ({"coupling.exchange_every": 0, "coupling.windows": 10},
                     'expected an integer >= 1 or "auto"'),
            "windows_needed": ({"coupling.exchange_every": 10},
                               "key 'coupling.windows': missing required key"),
        }
        for name, (over, needle) in cases.items():
            with self.subTest(name):
                case = write_variant(self.case, over, self.dir / name / "case.toml")
                r = cs.run(["cosim", "check", case])
                self.assertNotEqual(r.returncode, 0, name)
                self.assertIn(needle, r.stdout + r.stderr, name)
        r = cs.run(["cosim", "check", self.case])
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("8000 steps in windows of 4 to 800 steps chosen by the DEM", r.stdout)


if __name__ == "__main__":
    unittest.main()
