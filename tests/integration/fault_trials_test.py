#!/usr/bin/python3
"""Faults at random moments, on the real solvers: each of SIGKILL, SIGTERM and SIGSTOP sent to
each of cosim, the DEM and the fluid, once, after a random number of windows and a random part
of the next (the draws are seeded, so a failure replays). Every trial must end with:

* cosim's exit status the fault calls for: killed by the signal (SIGKILL), 143 (SIGTERM), 2 for
  a participant that died or hung; a stopped cosim, once continued, ends with 2 (its
  participants left when it fell silent);
* no process of the run left: every process whose command line names the run's folder gone
  within the peer timeout and cosim's grace;
* a consistent coupling.h5: it opens, /windows/index is 0, 1, ..., rows - 1 with at least the
  windows the fault waited for, every row's porosity and pressure finite (pressure NaN only for
  the final-state row), and the XDMF names no more rows than the record holds;
* flow.h5 absent (the fluid was killed) or whole, its `end` not "done" and its `window` one the
  record holds: never half, never taken for a clean end.
"""

import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "verification"))
import coupled_support as cs  # noqa: E402
from test_cosim import completed as rows_recorded, participant_pids  # noqa: E402

BIN = cs.BIN.resolve()
CASE = cs.SOURCE / "cases" / "seepage_bed" / "case.toml"
PEER_TIMEOUT = 2.0  # s: a hung peer is declared dead after this
GRACE = 2.0         # s: cosim's grace for a participant to exit (RunOptions::grace)
SEED = 20261221


def run_processes(marker):
    """PIDs of running (not zombie) processes whose command line holds `marker`."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open("/proc/%s/cmdline" % entry, "rb") as f:
                cmdline = f.read()
            with open("/proc/%s/stat" % entry) as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker.encode() in cmdline and state not in ("Z", "X"):
            pids.append(int(entry))
    return pids


class FaultTrials(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = Path(cls.tmp.name)
        text = CASE.read_text()
        # Long enough that every fault lands mid-run; timeouts short so a hung peer is found fast.
        cls.case = cs.write_variant(
            text, [("windows = 4 ", "windows = 3000 ")], cls.dir / "case.toml")
        cls.case.write_text(cls.case.read_text().replace(
            "[coupling]\n", "[coupling]\nheartbeat_interval = 0.2\npeer_timeout = %g\n"
            % PEER_TIMEOUT, 1))
        cls.rng = random.Random(SEED)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def trial(self, target, sig):
        out = self.dir / ("%s_%s" % (target, sig.name))
        wait_rows = self.rng.randint(2, 40)
        extra = self.rng.uniform(0.0, 0.05)  # s: the fault's phase inside a window
        label = "%s to %s after %d windows + %.3f s (seed %d)" % (sig.name, target, wait_rows,
                                                                extra, SEED)
        p = subprocess.Popen([str(BIN / "cosim"), "run", str(self.case), "--out", str(out),
                              "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 60
            while rows_recorded(out) < wait_rows:
                if p.poll() is not None:
                    self.fail("%s: cosim ended before the fault: %s" % (label, p.communicate()))
                self.assertLess(time.monotonic(), deadline, label + ": no progress")
                time.sleep(0.02)
            time.sleep(extra)
            pids = participant_pids(out)
            victim = p.pid if target == "cosim" else pids[target]
            os.kill(victim, sig)
            if target == "cosim" and sig == signal.SIGSTOP:
                # Its participants fall silent on their side: they must leave by themselves.
                left = time.monotonic() + PEER_TIMEOUT + 10
                while time.monotonic() < left and any(
                        q != p.pid for q in run_processes(str(out))):
                    time.sleep(0.05)
                self.assertEqual([q for q in run_processes(str(out)) if q != p.pid], [],
                                 label + ": participants outlived a stopped cosim")
                os.kill(p.pid, signal.SIGCONT)
            _, stderr = p.communicate(timeout=PEER_TIMEOUT + 3 * GRACE + 20)
        finally:
            if p.poll() is None:
                os.kill(p.pid, signal.SIGKILL)
                p.communicate()
        expected = {("cosim", signal.SIGKILL): -signal.SIGKILL,
                    ("cosim", signal.SIGTERM): 143}.get((target, sig), 2)
        self.assertEqual(p.returncode, expected, "%s:\n%s" % (label, stderr))
        if target != "cosim":
            self.assertIn("participant '%s'" % target, stderr, label)
        # No process of the run is left.
        left = time.monotonic() + PEER_TIMEOUT + GRACE + 5
        while time.monotonic() < left and run_processes(str(out)):
            time.sleep(0.05)
        self.assertEqual(run_processes(str(out)), [], label + ": processes left")
        self.check_record(out, wait_rows, label, closed=sig != signal.SIGKILL or
                          target != "cosim")
        self.check_flow_output(out, label)

    def check_flow_output(self, out, label):
        # None when the fluid was killed; else whole, and saying the run did not end cleanly.
        if not (out / "flow.h5").exists():
            return
        with h5py.File(out / "flow.h5", "r") as f:
            end = f.attrs["end"].decode() if isinstance(f.attrs["end"], bytes) else f.attrs["end"]
            self.assertNotEqual(end, "done", label)
            self.assertEqual(f["pressure"].shape[0], f["mesh/xy"].shape[0], label)
            self.assertTrue(np.all(np.isfinite(f["pressure"][:])), label)
            window = int(f.attrs["window"])
        with h5py.File(out / "coupling.h5", "r", swmr=True) as c:
            self.assertLess(window, c["windows/index"].shape[0], label)

    def check_record(self, out, wait_rows, label, closed):
        # A record cosim closed opens without SWMR; one whose writer was killed needs it.
        with h5py.File(out / "coupling.h5", "r", swmr=not closed) as f:
            rows = f["windows/index"].shape[0]
            self.assertGreaterEqual(rows, wait_rows, label)
            np.testing.assert_array_equal(f["windows/index"][:], np.arange(rows), label)
            phi = f["windows/porosity"][:rows]
            self.assertTrue(np.all(np.isfinite(phi)), label)
            self.assertTrue(np.all((phi >= 0) & (phi <= 1)), label)
            pressure = f["windows/pressure"][:rows]
            finite = np.all(np.isfinite(pressure), axis=1)
            # Only a final-state row (the last) may lack a pressure.
            self.assertTrue(np.all(finite[:-1]), label)
        tree = ET.parse(out / "coupling.xdmf")
        self.assertLessEqual(len(tree.findall(".//Grid[@GridType='Uniform']")), rows, label)

    def test_a_clean_end_is_said_in_flow_h5(self):
        case = cs.write_variant(CASE.read_text(), [], self.dir / "clean.toml")
        out = self.dir / "clean"
        r = cs.cosim_run(case, out, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        with h5py.File(out / "flow.h5", "r") as f, h5py.File(out / "coupling.h5", "r") as c:
            end = f.attrs["end"].decode() if isinstance(f.attrs["end"], bytes) else f.attrs["end"]
            self.assertEqual(end, "done")
            # The fields are those of the last solve, the answer to its window (with
            # flow.update = "once", as here, window 0), and the answer of the last window too.
            window = int(f.attrs["window"])
            self.assertTrue(0 <= window < c["windows/index"].shape[0] - 1)
            np.testing.assert_array_equal(f["pressure"][:], c["windows/pressure"][window])
            np.testing.assert_array_equal(f["pressure"][:], c["windows/pressure"][-2])

    def test_every_fault_on_every_process(self):
        for target in ("cosim", "dem", "fluid"):
            for sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGSTOP):
                with self.subTest(target=target, signal=sig.name):
                    self.trial(target, sig)


if __name__ == "__main__":
    from strict_unittest import main
    main()
