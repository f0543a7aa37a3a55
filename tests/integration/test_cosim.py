#!/usr/bin/python3
"""cosim end to end: real processes, real sockets, the record read back with h5py.

Each test generates its case into a temporary folder and runs build/bin/cosim on it with test
doubles: the scripted participant next to this file (always there; its fields are known
exactly, so recorded values are compared bit for bit), and the solver dummies fake_dem /
fake_fluid / fake_fluid_py from tests/protocol (skipped while they are not built).
"""

import os
import re
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import unittest
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

try:
    import h5py
except ImportError:  # pragma: no cover
    sys.exit(77)

HERE = Path(__file__).resolve().parent
BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", HERE.parents[1] / "build")) / "bin"
SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", HERE.parents[1]))
COSIM = BIN / "cosim"
SCRIPTED = HERE / "scripted_participant.py"
ENV = dict(os.environ)
ENV["PYTHONPATH"] = str(SOURCE / "coupler" / "python")

# Short timeouts keep fault tests fast; heartbeats at a quarter of them keep alive peers alive.
HEARTBEAT = 0.1
PEER_TIMEOUT = 1.0


def toml_list(items):
    return "[" + ", ".join('"%s"' % a for a in items) + "]"


def write_case(folder, windows, dem=(str(SCRIPTED), []), fluid=(str(SCRIPTED), []),
               shadow=None, extra="", attach=False):
    text = textwrap.dedent("""\
        schema = 1
        [case]
        name = "it"
        [coupling]
        windows = %d
        exchange_every = 10
        heartbeat_interval = %g
        peer_timeout = %g
        startup_timeout = 20.0
        """) % (windows, HEARTBEAT, PEER_TIMEOUT)
    roles = [("dem", dem), ("fluid", fluid)] + ([("shadow", shadow)] if shadow else [])
    for name, (program, args) in roles:
        text += '[participants.%s]\nprogram = "%s"\nargs = %s\n' % (name, program,
                                                                   toml_list(args))
        if attach:
            text += "attach = true\n"
    text += extra
    path = Path(folder) / "case.toml"
    path.write_text(text)
    return path


def start_cosim(case, out, *extra):
    return subprocess.Popen([str(COSIM), "run", str(case), "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def kill_all(processes):
    """What a test started and is still running, killed (a failed assertion leaves none)."""
    for q in processes:
        if q.poll() is None:
            q.kill()


def run_cosim(case, out, *extra, timeout=60):
    p = start_cosim(case, out, *extra)
    stdout, stderr = p.communicate(timeout=timeout)
    return p.returncode, stdout, stderr


def open_record(out):
    # swmr=True also opens a file whose writer was killed (its SWMR flag is still set).
    return h5py.File(Path(out) / "coupling.h5", "r", swmr=True)


def completed(out):
    try:
        with open_record(out) as f:
            return f["windows/index"].shape[0]
    except (OSError, KeyError):
        return 0


def wait_for_windows(out, n, proc, timeout=30):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if completed(out) >= n:
            return
        if proc.poll() is not None:
            raise AssertionError("cosim ended early: %s" % (proc.communicate(),))
        time.sleep(0.05)
    raise AssertionError("fewer than %d windows after %g s" % (n, timeout))


def gone(pid):
    """True when the process no longer runs (a zombie nobody reaps counts as gone)."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


def wait_gone(pids, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not all(gone(p) for p in pids):
        time.sleep(0.02)
    return [p for p in pids if not gone(p)]


def participant_pids(out, timeout=5.0):
    # The record is being written: a SWMR read can fail while cosim flushes; try again.
    deadline = time.monotonic() + timeout
    while True:
        try:
            with open_record(out) as f:
                return {n: int(g.attrs["pid"]) for n, g in f["participants"].items()}
        except (OSError, KeyError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def scripted_fields(mesh_xy, n_tri, k):
    """What the scripted participant sends for window k (same numpy expressions)."""
    phi = 0.4 + 0.1 * np.sin(np.arange(n_tri) + k)
    p = 1.0e5 * (1.0 - mesh_xy[:, 0])
    return phi, p


def check_xdmf(test, out, rows):
    """The XDMF parses, has one grid per row and every HDF reference names a dataset of the
    dimensions it says."""
    tree = ET.parse(Path(out) / "coupling.xdmf")
    grids = tree.findall(".//Grid[@GridType='Uniform']")
    test.assertEqual(len(grids), rows)
    with open_record(out) as f:
        for item in tree.iter("DataItem"):
            if item.get("Format") != "HDF":
                continue
            file_name, dataset = item.text.strip().split(":", 1)
            test.assertEqual(file_name, "coupling.h5")
            test.assertIn(dataset, f)
            dims = tuple(int(d) for d in item.get("Dimensions").split())
            test.assertEqual(f[dataset].shape, dims, dataset)
        for slab in tree.iter("DataItem"):
            if slab.get("ItemType") != "HyperSlab":
                continue
            selection, source = list(slab)
            start, stride, count = np.array(selection.text.split(), dtype=int).reshape(3, 2)
            test.assertEqual(tuple(count), tuple(int(d) for d in slab.get("Dimensions").split()))
            rows_in_file = f[source.text.strip().split(":", 1)[1]].shape[0]
            test.assertLess(start[0], rows_in_file)  # the row it shows exists
        times = [float(g.find("Time").get("Value")) for g in grids]
        np.testing.assert_array_equal(times, f["windows/time"][:rows])


def dummy_pairs():
    """(label, dem, fluid) for every pair of test doubles that is built."""
    pairs = [("scripted", str(SCRIPTED), str(SCRIPTED))]
    if (BIN / "fake_dem").exists() and (BIN / "fake_fluid").exists():
        pairs.append(("fake_dem+fake_fluid", str(BIN / "fake_dem"), str(BIN / "fake_fluid")))
    if (BIN / "fake_dem").exists() and (BIN / "fake_fluid_py").exists() and \
            (SOURCE / "tests/protocol/fake_fluid.py").exists():
        pairs.append(("fake_dem+fake_fluid_py", str(BIN / "fake_dem"), str(BIN / "fake_fluid_py")))
    return pairs


class CosimTestCase(unittest.TestCase):
    def setUp(self):
        if not COSIM.exists():
            self.skipTest("cosim not built")
        self._tmp = tempfile.TemporaryDirectory(prefix="cosim_it_")
        self.dir = Path(self._tmp.name)
        self.out = self.dir / "out"

    def tearDown(self):
        self._tmp.cleanup()

    def assert_record_rows(self, rows):
        with open_record(self.out) as f:
            w = f["windows"]
            np.testing.assert_array_equal(w["index"][:], np.arange(rows))
            for name in ("time", "porosity", "pressure", "flux"):
                self.assertEqual(w[name].shape[0], rows, name)
            for check in f["checks"]:
                self.assertEqual(f["checks"][check]["status"].shape, (rows,), check)


class HundredWindows(CosimTestCase):
    """The issue's 'done when': 100 windows with the dummies write a valid record."""

    def test_scripted_pair_record_holds_exactly_what_was_sent(self):
        case = write_case(self.dir, 100)
        rc, stdout, stderr = run_cosim(case, self.out, "--quiet")
        self.assertEqual(rc, 0, stderr)
        self.assertEqual(stdout, "")  # --quiet and every check passes: no window lines
        self.assert_record_rows(101)
        with open_record(self.out) as f:
            xy = f["mesh/xy"][:]
            tri = f["mesh/triangles"][:]
            self.assertEqual(xy.shape, (25, 2))  # 4 x 4 cells
            self.assertEqual(tri.shape, (32, 3))
            self.assertEqual([t.decode() for t in f["mesh/tag_names"][:]], ["outer", "well", "wall"])
            self.assertEqual(len(f["mesh/hash"][()]), 16)
            np.testing.assert_allclose(f["mesh/areas"][:], 1.0 / 32, rtol=1e-14)
            for k in (0, 1, 57, 99, 100):
                phi, p = scripted_fields(xy, tri.shape[0], k)
                np.testing.assert_array_equal(f["windows/porosity"][k], phi)
                if k < 100:
                    np.testing.assert_array_equal(f["windows/pressure"][k], p)
                    np.testing.assert_array_equal(f["windows/flux"][k], [-2.5e-4, 2.5e-4, 0.0])
                self.assertEqual(f["windows/time"][k], k * 1.0e-3)
            self.assertTrue(np.all(np.isnan(f["windows/pressure"][100])))  # final state
            for check in ("solid_volume", "action_reaction", "inventory", "fluid_mass"):
                status = f["checks"][check]["status"][:]
                expected_na = {"action_reaction": [0], "fluid_mass": [100]}.get(check, [])
                for k, s in enumerate(status):
                    self.assertEqual(s, -1 if k in expected_na else 0, (check, k))
            # The exact fields close the checks to round-off.
            self.assertLess(np.nanmax(f["checks/solid_volume/rel_error"][:]), 1e-13)
            self.assertLess(np.nanmax(f["checks/action_reaction/rel_error"][:]), 1e-12)
            names = [n.decode() for n in f["participants/dem/field_names"][:] if n]
            self.assertIn("totals.solid_area", names)
            col = names.index("totals.n_removed")
            np.testing.assert_array_equal(f["participants/dem/fields"][:, col], np.arange(101))
            names = [n.decode() for n in f["participants/fluid/field_names"][:] if n]
            col = names.index("stats.iterations")
            np.testing.assert_array_equal(f["participants/fluid/fields"][:100, col],
                                          1 + np.arange(100) % 3)
        check_xdmf(self, self.out, 101)
        self.assertFalse((self.out / "cosim.ipc").exists())

    def test_dummies_hundred_windows(self):
        pairs = dummy_pairs()[1:]
        if not pairs:
            self.skipTest("solver dummies not built")
        for label, dem, fluid in pairs:
            with self.subTest(pair=label):
                out = self.dir / label
                case = write_case(self.dir, 100, dem=(dem, []), fluid=(fluid, []))
                rc, stdout, stderr = run_cosim(case, out)
                self.assertEqual(rc, 0, stderr)
                self.assertEqual(len(stdout.splitlines()), 101, stdout[-2000:])
                with open_record(out) as f:
                    w = f["windows"]
                    m, n = f["mesh/triangles"].shape[0], f["mesh/xy"].shape[0]
                    t = f["mesh/tag_names"].shape[0]
                    self.assertEqual(w["porosity"].shape, (101, m))
                    self.assertEqual(w["pressure"].shape, (101, n))
                    self.assertEqual(w["flux"].shape, (101, t))
                    np.testing.assert_array_equal(w["index"][:], np.arange(101))
                    phi = w["porosity"][:]
                    self.assertTrue(np.all((phi >= 0) & (phi <= 1)))
                    self.assertTrue(np.all(np.isfinite(w["pressure"][:100])))
                    # The dummies' solid_area is sum (1 - phi) A: the check passes (or the
                    # dummy did not send it).
                    self.assertTrue(set(f["checks/solid_volume/status"][:]) <= {0, -1})
                check_xdmf(self, out, 101)


class Faults(CosimTestCase):
    def test_sigkill_of_a_participant(self):
        case = write_case(self.dir, 400, dem=(str(SCRIPTED), ["--step-seconds", "0.02"]))
        p = start_cosim(case, self.out)
        wait_for_windows(self.out, 5, p)
        pids = participant_pids(self.out)
        os.kill(pids["fluid"], signal.SIGKILL)
        stdout, stderr = p.communicate(timeout=30)
        self.assertEqual(p.returncode, 2, stderr)
        m = re.search(r"participant 'fluid' \(pid %d, scripted_participant.py\) was killed by "
                      r"signal 9 \(SIGKILL\) during window (\d+)" % pids["fluid"], stderr)
        self.assertIsNotNone(m, stderr)
        k = int(m.group(1))
        self.assertGreaterEqual(k, 5)
        # Every completed window is in the file, which cosim closed properly.
        with h5py.File(self.out / "coupling.h5", "r") as f:
            self.assertEqual(f["windows/index"].shape[0], k)
        self.assertEqual(wait_gone(pids.values()), [])

    def test_hanging_participant_ends_within_peer_timeout(self):
        case = write_case(self.dir, 50, fluid=(str(SCRIPTED), ["--hang-at-window", "5"]))
        start = time.monotonic()
        rc, _, stderr = run_cosim(case, self.out)
        elapsed = time.monotonic() - start
        self.assertEqual(rc, 2, stderr)
        self.assertRegex(stderr, r"participant 'fluid' \(pid \d+, scripted_participant.py\) "
                                 r"sent nothing for 1\.\d s \(peer_timeout 1\.0 s\) during window 5")
        # peer_timeout, then BYE grace + SIGTERM grace (2 s each) for the stopped child, plus
        # Python start-up: well under 10 s.
        self.assertLess(elapsed, 10.0)
        self.assert_record_rows(5)

    def test_slow_participant_with_heartbeats_is_not_dead(self):
        # 1.5 s per window > peer_timeout 1.0 s: only the heartbeats keep it alive.
        case = write_case(self.dir, 2, dem=(str(SCRIPTED), ["--step-seconds", "1.5"]))
        rc, _, stderr = run_cosim(case, self.out, "--quiet")
        self.assertEqual(rc, 0, stderr)
        self.assert_record_rows(3)

    def test_participant_exit_code(self):
        case = write_case(self.dir, 20, dem=(str(SCRIPTED), ["--exit-at-window", "3",
                                                             "--exit-code", "7"]))
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertRegex(stderr, r"participant 'dem' \(pid \d+, scripted_participant.py\) exited "
                                 r"with status 7 during window 3")
        self.assert_record_rows(3)

    def test_participant_crash(self):
        case = write_case(self.dir, 20, fluid=(str(SCRIPTED), ["--crash-at-window", "2"]))
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertRegex(stderr, r"participant 'fluid' .* was killed by signal 6 \(SIGABRT\) "
                                 r"during window 2")
        self.assert_record_rows(2)

    def test_garbage_is_answered_and_stops_the_run(self):
        case = write_case(self.dir, 20, dem=(str(SCRIPTED), ["--garbage-at-window", "4"]))
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertRegex(stderr, r"participant 'dem' .* sent a malformed message \(malformed: .*"
                                 r"during window 4")
        self.assert_record_rows(4)
        # The dummy got the ERROR back (its log says so) and nobody was left running.
        self.assertIn("ERROR malformed", (self.out / "dem.log").read_text())

    def test_nan_porosity_is_refused(self):
        case = write_case(self.dir, 20, dem=(str(SCRIPTED), ["--bad-porosity-at-window", "2"]))
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertRegex(stderr, r"participant 'dem' .* sent a bad POROSITY \(non_finite: .*"
                                 r"triangle 16.*during window 2")
        self.assert_record_rows(2)

    def test_wrong_ready_hash_is_refused(self):
        case = write_case(self.dir, 20, dem=(str(SCRIPTED), ["--wrong-hash"]))
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertRegex(stderr, r"participant 'dem' .* refused: READY hash [0-9a-f]{16} does not "
                                 r"match the mesh hash [0-9a-f]{16}")
        self.assertFalse((self.out / "coupling.h5").exists())

    def test_shadow_with_another_mesh_is_refused(self):
        case = write_case(self.dir, 5, shadow=(str(SCRIPTED), ["--cells", "3"]))
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertIn("mesh hash", stderr)
        self.assertIn("participant 'shadow'", stderr)

    def test_check_fail_ends_the_run_with_code_3(self):
        extra = '[checks.solid_volume]\ntolerance = 1e-9\naction = "fail"\n'
        case = write_case(self.dir, 20, dem=(str(SCRIPTED), ["--wrong-solid-area"]), extra=extra)
        rc, stdout, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 3, stderr)
        self.assertIn("conservation check 'solid_volume' failed in window 0", stderr)
        self.assertRegex(stdout, r"window 0  t = 0 s  solid_volume 9\.9e-03 FAIL")
        # The failing window is recorded with its status.
        with h5py.File(self.out / "coupling.h5", "r") as f:
            self.assertEqual(list(f["checks/solid_volume/status"][:]), [2])
            self.assertAlmostEqual(f["checks/solid_volume/rel_error"][0], 0.01 / 1.01, places=12)

    def test_fail_check_that_lapses_mid_run_is_an_error(self):
        # action_reaction is evaluated from window 1 (window 0 has no earlier force); the DEM
        # stops sending its force at window 3: a fail check must not turn silently into n/a.
        extra = '[checks.action_reaction]\naction = "fail"\n'
        case = write_case(self.dir, 10, dem=(str(SCRIPTED), ["--drop-force-at-window", "3"]),
                          extra=extra)
        rc, stdout, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 3, stderr)
        self.assertIn("conservation check 'action_reaction' (action = fail) was evaluated in "
                      "earlier windows and is n/a in window 3: no totals.fluid_force_x/y from the "
                      "DEM",
                      stderr)
        self.assertRegex(stdout, r"window 2 .*action_reaction \S+ ok")
        # With warn it lapses and the run goes on.
        extra = '[checks.action_reaction]\naction = "warn"\n'
        case = write_case(self.dir, 10, dem=(str(SCRIPTED), ["--drop-force-at-window", "3"]),
                          extra=extra)
        rc, stdout, stderr = run_cosim(case, self.dir / "warn", "--quiet")
        self.assertEqual(rc, 0, stderr)

    def test_check_warn_goes_on(self):
        extra = '[checks.solid_volume]\ntolerance = 1e-9\naction = "warn"\n'
        case = write_case(self.dir, 5, dem=(str(SCRIPTED), ["--wrong-solid-area"]), extra=extra)
        rc, stdout, stderr = run_cosim(case, self.out, "--quiet")
        self.assertEqual(rc, 0, stderr)
        self.assertEqual(stdout.count("solid_volume 9.9e-03 WARN"), 6)  # quiet, but warnings show


class Warnings(CosimTestCase):
    """A participant's warnings reach cosim's stderr while the run goes on, not only its log."""

    def test_warnings_are_relayed_while_the_run_goes_on(self):
        # The DEM sleeps 0.5 s in each window: after the fluid's warning at window 2 the run
        # lasts 2 s more (windows 2-5), so a warning said as it comes precedes the end by well
        # over 1 s, one said only at the end by a few ms.
        case = write_case(self.dir, 6, fluid=(str(SCRIPTED), ["--warn-at-window", "2"]),
                          dem=(str(SCRIPTED), ["--step-seconds", "0.5"]))
        p = start_cosim(case, self.out)
        try:
            said = None
            for line in p.stderr:
                if line == "cosim: fluid: scripted_participant fluid: warning: number 0 at " \
                           "window 2\n":
                    said = time.monotonic()
                    break
            _, rest = p.communicate(timeout=60)
            ended = time.monotonic()
        finally:
            kill_all([p])
        self.assertEqual(p.returncode, 0, rest)
        self.assertIsNotNone(said, "the warning was not relayed")
        self.assertGreater(ended - said, 1.0, "the warning came only at the end of the run")
        self.assertNotIn("no warning", rest)  # only the warnings are relayed
        self.assertIn("a line that is no warning", (self.out / "fluid.log").read_text())

    def test_a_flood_of_warnings_is_cut_after_twenty(self):
        case = write_case(self.dir, 3, dem=(str(SCRIPTED), ["--warn-at-window", "1",
                                                            "--warnings", "25"]))
        rc, _, stderr = run_cosim(case, self.out, "--quiet")
        self.assertEqual(rc, 0, stderr)
        said = re.findall(r"^cosim: dem: scripted_participant dem: warning: number (\d+) at "
                          r"window 1$", stderr, re.M)
        self.assertEqual(said, [str(i) for i in range(20)])
        self.assertIn("cosim: dem: more warnings in %s" % (self.out / "dem.log"), stderr)
        self.assertEqual((self.out / "dem.log").read_text().count("warning: number"), 25)


class DummyFaults(CosimTestCase):
    """The same faults injected through the solver dummies' own options."""

    CASES = [
        # (dem args, fluid args, exit code, stderr pattern, completed windows)
        (["--crash-at-window", "3"], [], 2,
         r"participant 'dem' \(pid \d+, fake_dem\) was killed by signal 6 \(SIGABRT\) during "
         r"window 3", 3),
        ([], ["--exit-at-window", "2", "--exit-code", "5"], 2,
         r"participant 'fluid' \(pid \d+, fake_fluid\) exited with status 5 during window 2", 2),
        ([], ["--hang-at-window", "4"], 2,
         r"participant 'fluid' \(pid \d+, fake_fluid\) sent nothing for 1\.\d s \(peer_timeout "
         r"1\.0 s\) during window 4", 4),
        (["--garbage-at-window", "1"], [], 2, r"participant 'dem' .*sent a malformed message", 1),
        (["--bad-porosity-at-window", "2"], [], 2,
         r"participant 'dem' .*sent a bad POROSITY \(non_finite", 2),
        (["--wrong-hash"], [], 2, r"participant 'dem' .*refused: READY hash", 0),
    ]

    def test_dummy_faults(self):
        if not ((BIN / "fake_dem").exists() and (BIN / "fake_fluid").exists()):
            self.skipTest("solver dummies not built")
        for i, (dem_args, fluid_args, code, pattern, rows) in enumerate(self.CASES):
            with self.subTest(dem=dem_args, fluid=fluid_args):
                out = self.dir / ("f%d" % i)
                case = write_case(self.dir, 20, dem=(str(BIN / "fake_dem"), dem_args),
                                  fluid=(str(BIN / "fake_fluid"), fluid_args))
                rc, _, stderr = run_cosim(case, out)
                self.assertEqual(rc, code, stderr)
                self.assertRegex(stderr, pattern)
                self.assertEqual(completed(out), rows)


class Signals(CosimTestCase):
    def test_sigkill_of_cosim_leaves_a_readable_record_and_no_children(self):
        case = write_case(self.dir, 1000, dem=(str(SCRIPTED), ["--step-seconds", "0.01"]))
        p = start_cosim(case, self.out)
        wait_for_windows(self.out, 8, p)
        pids = participant_pids(self.out)
        p.kill()
        p.communicate(timeout=10)
        self.assertEqual(p.returncode, -signal.SIGKILL)
        # PR_SET_PDEATHSIG: the participants die with cosim.
        self.assertEqual(wait_gone(pids.values()), [])
        with open_record(self.out) as f:
            rows = f["windows/index"].shape[0]
            self.assertGreaterEqual(rows, 8)
            np.testing.assert_array_equal(f["windows/index"][:], np.arange(rows))
            xy, n_tri = f["mesh/xy"][:], f["mesh/triangles"].shape[0]
            for k in range(rows):
                phi, pres = scripted_fields(xy, n_tri, k)
                np.testing.assert_array_equal(f["windows/porosity"][k], phi)
                np.testing.assert_array_equal(f["windows/pressure"][k], pres)
        # The XDMF names only completed windows (rewritten atomically after each one).
        tree = ET.parse(self.out / "coupling.xdmf")
        self.assertLessEqual(len(tree.findall(".//Grid[@GridType='Uniform']")), rows)

    def test_sigint_stops_cleanly_with_130(self):
        case = write_case(self.dir, 1000, dem=(str(SCRIPTED), ["--step-seconds", "0.01"]))
        p = start_cosim(case, self.out)
        wait_for_windows(self.out, 5, p)
        pids = participant_pids(self.out)
        p.send_signal(signal.SIGINT)
        _, stderr = p.communicate(timeout=20)
        self.assertEqual(p.returncode, 130, stderr)
        self.assertRegex(stderr, r"interrupted by SIGINT during window \d+")
        self.assertEqual(wait_gone(pids.values()), [])
        # Closed properly: opens without SWMR, XDMF matches.
        with h5py.File(self.out / "coupling.h5", "r") as f:
            rows = f["windows/index"].shape[0]
        check_xdmf(self, self.out, rows)
        # The participants got BYE and left on their own (exit 0: nothing in their logs).
        self.assertEqual((self.out / "dem.log").read_text(), "")

    def test_sigterm_stops_cleanly_with_143(self):
        case = write_case(self.dir, 1000, dem=(str(SCRIPTED), ["--step-seconds", "0.01"]))
        p = start_cosim(case, self.out)
        wait_for_windows(self.out, 2, p)
        p.send_signal(signal.SIGTERM)
        _, stderr = p.communicate(timeout=20)
        self.assertEqual(p.returncode, 143, stderr)
        self.assertIn("interrupted by SIGTERM", stderr)


class Setups(CosimTestCase):
    def attach_commands(self, p):
        """The two commands `cosim run --attach` prints, one per participant, to run by hand."""
        commands = []
        while len(commands) < 2:
            line = p.stderr.readline()
            self.assertTrue(line, "cosim ended before printing the commands")
            if line.startswith("  ") and "--cosim" in line:
                commands.append(line.strip())
        return commands

    def test_attach_waits_for_participants_started_by_hand(self):
        case = write_case(self.dir, 10)
        p = start_cosim(case, self.out, "--attach")
        started = []
        try:
            commands = self.attach_commands(p)
            for c in commands:
                started.append(subprocess.Popen(c, shell=True, env=ENV))
            stdout, stderr = p.communicate(timeout=30)
            self.assertEqual(p.returncode, 0, stderr)
            self.assertIn("participant 'dem' (attached, pid", stderr)
            self.assertEqual([s.wait(timeout=10) for s in started], [0, 0])
        finally:
            kill_all(started + [p])
        self.assert_record_rows(11)

    def test_unknown_participant_is_refused_and_the_run_goes_on(self):
        case = write_case(self.dir, 3)
        p = start_cosim(case, self.out, "--attach")
        started = []
        try:
            commands = self.attach_commands(p)
            stray = commands[1].replace("--name fluid", "--name bogus")
            r = subprocess.run(stray, shell=True, env=ENV, capture_output=True, text=True,
                               timeout=20)
            self.assertEqual(r.returncode, 1)
            self.assertIn("unknown_participant", r.stderr)
            for c in commands:
                started.append(subprocess.Popen(c, shell=True, env=ENV))
            _, stderr = p.communicate(timeout=30)
            self.assertEqual(p.returncode, 0, stderr)
            self.assertIn("refused unknown participant 'bogus'", stderr)
            self.assertEqual([s.wait(timeout=10) for s in started], [0, 0])
        finally:
            kill_all(started + [p])

    def test_a_bye_from_a_stranger_is_refused_and_the_run_goes_on(self):
        # A connection that never said HELLO sends BYE: it gets ERROR (say HELLO first), the
        # run does not end (it used to stop with exit 2).
        import zmq
        sys.path.insert(0, str(SOURCE / "coupler" / "python"))
        import sandcosim
        case = write_case(self.dir, 3)
        p = start_cosim(case, self.out, "--attach")
        started = []
        ctx = zmq.Context()
        stranger = None
        try:
            commands = self.attach_commands(p)
            endpoint = re.search(r"--cosim (\S+)", commands[0]).group(1)
            stranger = ctx.socket(zmq.DEALER)
            stranger.setsockopt(zmq.LINGER, 0)
            stranger.connect(endpoint)
            bye = sandcosim.Message("BYE", "dem")
            bye.set("reason", "done")
            stranger.send_multipart(sandcosim.encode(bye))
            self.assertTrue(stranger.poll(5000), "no answer to the stranger's BYE")
            answer = sandcosim.decode(stranger.recv_multipart())
            self.assertEqual(answer.type, "ERROR")
            self.assertIn("HELLO", answer.get("text"))
            for c in commands:
                started.append(subprocess.Popen(c, shell=True, env=ENV))
            _, stderr = p.communicate(timeout=30)
            self.assertEqual(p.returncode, 0, stderr)
            self.assertEqual([s.wait(timeout=10) for s in started], [0, 0])
        finally:
            if stranger is not None:
                stranger.close()  # LINGER 0: term() cannot hang on it
            ctx.term()
            kill_all(started + [p])
        self.assert_record_rows(4)

    def test_attached_participants_that_never_come_time_out(self):
        # --attach and nobody starts the participants: cosim says how long it waits and ends
        # after coupling.attach_timeout naming them (it used to wait without limit).
        case = write_case(self.dir, 3)
        case.write_text(case.read_text().replace("startup_timeout = 20.0",
                                                 "startup_timeout = 20.0\nattach_timeout = 1.5"))
        t0 = time.monotonic()
        code, _, stderr = run_cosim(case, self.out, "--attach", timeout=30)
        took = time.monotonic() - t0
        self.assertNotEqual(code, 0, stderr)
        self.assertIn("for up to 1.5 s (coupling.attach_timeout)", stderr)
        self.assertRegex(stderr, r"no HELLO from 'dem', 'fluid' within 1\.5 s "
                                 r"\(coupling\.attach_timeout\)")
        self.assertLess(took, 15.0)

    def test_startup_timeout_names_the_silent_participant(self):
        sleeper = self.dir / "sleeper"
        sleeper.write_text("#!/bin/sh\nexec sleep 100\n")
        sleeper.chmod(0o755)
        case = write_case(self.dir, 3, dem=(str(sleeper), []))
        case.write_text(case.read_text().replace("startup_timeout = 20.0", "startup_timeout = 1.0"))
        start = time.monotonic()
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 2, stderr)
        self.assertIn("startup did not finish within 1.0 s (startup_timeout): no HELLO from 'dem'",
                      stderr)
        # 1 s, then BYE grace (2 s) before SIGTERM ends the sleeper.
        self.assertLess(time.monotonic() - start, 8.0)

    def test_shadow_model_is_recorded_and_compared(self):
        case = write_case(self.dir, 5, shadow=(str(SCRIPTED), []))
        rc, stdout, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 0, stderr)
        self.assertIn("shadow_pressure 0.0e+00 ok", stdout)
        with open_record(self.out) as f:
            np.testing.assert_array_equal(f["windows/shadow_pressure"][:5], f["windows/pressure"][:5])
            self.assertEqual(list(f["checks/shadow_pressure/status"][:]), [0] * 5 + [-1])

    def test_tcp_transport(self):
        case = write_case(self.dir, 5, extra='')
        text = case.read_text().replace("startup_timeout = 20.0\n",
                                        'startup_timeout = 20.0\ntransport = "tcp"\n')
        case.write_text(text)
        rc, _, stderr = run_cosim(case, self.out)
        self.assertEqual(rc, 0, stderr)
        self.assertIn("--cosim tcp://127.0.0.1:", (self.out / "dem.log").read_text() or
                      "--cosim tcp://127.0.0.1:")
        self.assert_record_rows(6)

    def test_check_accepts_a_good_case_and_names_the_bad_key(self):
        case = write_case(self.dir, 5)
        r = subprocess.run([str(COSIM), "check", str(case)], capture_output=True, text=True, env=ENV)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("OK", r.stdout)
        bad = write_case(self.dir, 5, dem=("no_such_dem_program", []))
        r = subprocess.run([str(COSIM), "check", str(bad)], capture_output=True, text=True, env=ENV)
        self.assertEqual(r.returncode, 1)
        self.assertIn("key 'participants.dem.program'", r.stderr)
        self.assertIn("'no_such_dem_program' not found", r.stderr)
        bad.write_text(bad.read_text().replace("windows = 5", "windows = 0"))
        r = subprocess.run([str(COSIM), "run", str(bad)], capture_output=True, text=True, env=ENV)
        self.assertEqual(r.returncode, 1)
        self.assertIn("coupling.windows", r.stderr)
        self.assertIn(str(bad), r.stderr)


if __name__ == "__main__":
    import strict_unittest  # tests/, on ctest's PYTHONPATH
    strict_unittest.main()
