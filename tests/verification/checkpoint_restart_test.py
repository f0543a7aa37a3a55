"""Checkpoint and restart of a coupled run (cosim + dem_solver + flow_solver), on the
sand-production case B: a run split in two at a checkpoint equals the uninterrupted run bitwise
— positions, velocities and angles of every grain, the bonds broken (when, which), the sand
produced (when, which), the pressure of every window after the checkpoint — and every
conservation check of the restarted run passes from its first window (cosim keeps the exchange the
action_reaction check needs). A checkpoint asked for with SIGUSR1 restarts the same way. What
cannot be restarted is refused with a message that names it.
"""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import coupled_support as cs  # noqa: E402
from sandcosim.case_variant import write_variant  # noqa: E402

CASE = cs.SOURCE / "cases" / "sand_production" / "case.toml"
WINDOWS, EVERY = 80, 40  # 4.2 ms: the checkpoint at 2.1 ms, bonds break and sand comes after it


def final_state(run: Path):
    with h5py.File(run / "dem.h5", "r") as f:
        g = f["snapshots"][sorted(f["snapshots"])[-1]]
        order = np.argsort(g["id"][:])
        out = {k: g[name][:][order] for k, name in
               (("id", "id"), ("x", "position"), ("v", "velocity"), ("theta", "theta"))}
        out["time"] = g.attrs["time"]
        for log in ("breaks", "removed"):
            out[log] = {k: f[log][k][:] for k in f[log]} if log in f else {}
    return out


class CheckpointRestart(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="checkpoint_")
        d = Path(cls.tmp.name)
        cls.case = write_variant(CASE, {"coupling.windows": WINDOWS,
                                        "coupling.checkpoint_every": EVERY,
                                        "dem.output.every": 100}, d / "case.toml")
        cls.full = d / "full"
        cls.r_full = cs.cosim_run(cls.case, cls.full)
        cls.ckpt = cls.full / "checkpoint" / f"{EVERY:06d}"
        cls.second = d / "second"
        cls.r_second = cs.run(["cosim", "run", cls.case, "--out", cls.second, "--quiet",
                               "--restart", cls.ckpt])

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_split_run_equals_the_full_run_bitwise(self):
        self.assertEqual(self.r_full.returncode, 0, self.r_full.stderr[-2000:])
        self.assertEqual(self.r_second.returncode, 0, self.r_second.stderr[-2000:])
        self.assertTrue((self.ckpt / "complete").exists())
        a, b = final_state(self.full), final_state(self.second)
        self.assertEqual(a["time"], b["time"])
        for k in ("id", "x", "v", "theta"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        for log in ("breaks", "removed"):
            self.assertEqual(sorted(a[log]), sorted(b[log]), log)
            for k in a[log]:
                np.testing.assert_array_equal(a[log][k], b[log][k], err_msg=f"{log}/{k}")
        # The checkpoint must sit where things happen, or this shows little.
        t_ckpt = EVERY * (a["time"] / WINDOWS)
        self.assertGreater(np.count_nonzero(a["breaks"]["time"] > t_ckpt), 10)
        self.assertGreater(np.count_nonzero(a["removed"]["time"] > t_ckpt), 2)

    def test_restarted_record_holds_the_windows_after_the_checkpoint(self):
        with h5py.File(self.full / "coupling.h5", "r") as f, \
                h5py.File(self.second / "coupling.h5", "r") as g:
            index = g["windows/index"][:]
            np.testing.assert_array_equal(index, np.arange(EVERY + 1, WINDOWS + 1))
            np.testing.assert_array_equal(g["windows/pressure"][:], f["windows/pressure"][EVERY + 1:])
            np.testing.assert_array_equal(g["windows/porosity"][:], f["windows/porosity"][EVERY + 1:])
        status = cs.check_status(self.second / "coupling.h5")
        for check in ("solid_volume", "action_reaction", "inventory"):
            self.assertTrue(np.all(status[check] == 0), f"{check}: {status[check]}")
        self.assertTrue(np.all(status["fluid_mass"][:-1] == 0))

    def test_refusals_name_the_problem(self):
        r = cs.run(["cosim", "run", self.case, "--out", self.full, "--restart", self.ckpt])
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("would overwrite", r.stderr)
        broken = Path(self.tmp.name) / "broken"
        shutil.copytree(self.ckpt, broken)
        (broken / "complete").unlink()
        r = cs.run(["cosim", "run", self.case, "--out", Path(self.tmp.name) / "x", "--restart",
                    broken])
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("incomplete", r.stderr)
        # A participant that cannot checkpoint (the solver dummy) is refused before any window.
        fake = write_variant(cs.SOURCE / "cases" / "dem_fake_fluid" / "case.toml",
                             {"coupling.checkpoint_every": 2}, Path(self.tmp.name) / "fake.toml")
        r = cs.run(["cosim", "run", fake, "--out", Path(self.tmp.name) / "fake", "--quiet"])
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("checkpoint", r.stderr)

    def test_checkpoint_on_request_restarts_the_same_way(self):
        d = Path(self.tmp.name)
        case = write_variant(CASE, {"dem.output.every": 100}, d / "asked.toml")
        out = d / "asked"
        p = subprocess.Popen([str(cs.BIN / "cosim"), "run", str(case), "--out", str(out),
                              "--quiet", "--no-progress"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while not (out / "coupling.h5").exists() and time.monotonic() < deadline:
            time.sleep(0.05)  # the window loop has begun: cosim has its SIGUSR1 handler
        time.sleep(0.3)
        p.send_signal(signal.SIGUSR1)
        _, err = p.communicate(timeout=300)
        self.assertEqual(p.returncode, 0, err[-2000:])
        done = sorted((out / "checkpoint").glob("*/complete"))
        self.assertEqual(len(done), 1, err[-2000:])
        r = cs.run(["cosim", "run", case, "--out", d / "asked_second", "--quiet", "--restart",
                    done[0].parent])
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        a, b = final_state(out), final_state(d / "asked_second")
        for k in ("id", "x", "v"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


if __name__ == "__main__":
    if cs.programs_missing():
        print(f"skipped: not built in {cs.BIN}: {cs.programs_missing()}")
        raise SystemExit(77)
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
