#!/usr/bin/python3
"""Participants over tcp with CURVE (PROTOCOL.md §12), end to end through cosim:

* `cosim keys DIR` writes cosim's pair and one per participant, secrets readable by the owner
  only, and never replaces keys by accident;
* a run over tcp on loopback with coupling.keys: the real DEM and fluid (C++), and the C++ DEM
  dummy with the Python fluid dummy (the Python side of CURVE), end cleanly;
* a participant whose key cosim does not accept is refused at the handshake, in words, by both
  sides, long before the peer timeout: the C++ and the Python Link;
* `cosim check` refuses a key folder without a participant's key, and a tcp address beyond
  loopback without keys.
"""

import os
import shutil
import stat
import sys
import tempfile
import time
import unittest
from pathlib import Path

import h5py

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
import coupled_support as cs  # noqa: E402

BIN = cs.BIN.resolve()
SEEPAGE = cs.SOURCE / "cases" / "seepage_bed" / "case.toml"
PEER_TIMEOUT = 20.0  # s: a refusal must come well before it (the test asserts < 10 s)


def dummy_case(folder, keys, fluid="fake_fluid", extra=""):
    text = f"""schema = 1
[case]
name = "curve"
[coupling]
windows = 5
exchange_every = 10
transport = "tcp"
address = "127.0.0.1"
keys = "{keys}"
heartbeat_interval = 0.2
peer_timeout = {PEER_TIMEOUT}
{extra}
[participants.dem]
program = "{BIN / 'fake_dem'}"
[participants.fluid]
program = "{BIN / fluid}"
"""
    path = Path(folder) / "case.toml"
    path.write_text(text)
    return path



class Curve(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        self.keys = self.dir / "keys"
        r = cs.run(["cosim", "keys", self.keys, "--names", "dem,fluid"])
        self.assertEqual(r.returncode, 0, r.stderr)

    def tearDown(self):
        self.tmp.cleanup()

    def test_keys_folder(self):
        names = sorted(p.name for p in self.keys.iterdir())
        self.assertEqual(names, ["cosim.key", "cosim.pub", "dem.key", "dem.pub", "fluid.key",
                                 "fluid.pub"])
        self.assertEqual(stat.S_IMODE(self.keys.stat().st_mode), 0o700)
        for p in self.keys.glob("*.key"):
            self.assertEqual(stat.S_IMODE(p.stat().st_mode), 0o600, p)
            self.assertIn("secret-key = ", p.read_text())
        for p in self.keys.glob("*.pub"):
            self.assertNotIn("secret", p.read_text().split("\n", 1)[1], p)
        before = (self.keys / "dem.key").read_text()
        r = cs.run(["cosim", "keys", self.keys])
        self.assertEqual(r.returncode, 1)
        self.assertIn("exists: give --replace", r.stderr)
        self.assertEqual((self.keys / "dem.key").read_text(), before)
        r = cs.run(["cosim", "keys", self.keys, "--names", "dem,fluid", "--replace"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotEqual((self.keys / "dem.key").read_text(), before)

    def check_run(self, case, out, windows):
        r = cs.run(["cosim", "run", case, "--out", out, "--quiet"], timeout=300)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertNotIn("refused", r.stderr)
        with h5py.File(Path(out) / "coupling.h5", "r") as f:
            attr = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            self.assertTrue(attr["endpoint"].startswith("tcp://127.0.0.1:"), attr["endpoint"])
            self.assertEqual(attr["security"], "curve")
            # exchange 0 (the initial state) and one per window
            self.assertEqual(f["windows/porosity"].shape[0], windows + 1)
        return r

    def test_dummies_over_tcp_with_keys_cpp_and_python(self):
        for fluid in ("fake_fluid", "fake_fluid_py"):
            with self.subTest(fluid=fluid):
                case = dummy_case(self.dir, self.keys, fluid)
                self.check_run(case, self.dir / ("out_" + fluid), 5)

    def test_the_real_solvers_over_tcp_with_keys(self):
        text = SEEPAGE.read_text()
        case = cs.write_variant(text, [("windows = 4 ", "windows = 2 ")], self.dir / "seep.toml")
        text = case.read_text().replace(
            "[coupling]\n", f'[coupling]\ntransport = "tcp"\nkeys = "{self.keys}"\n', 1)
        case.write_text(text)
        self.check_run(case, self.dir / "seep", 2)

    def refused(self, fluid):
        # cosim accepts the fluid.pub of its folder; the fluid presents another pair's key.
        other = self.dir / "other"
        self.assertEqual(cs.run(["cosim", "keys", other, "--names", "fluid"]).returncode, 0)
        shutil.copy(other / "fluid.key", self.keys / "fluid.key")
        case = dummy_case(self.dir, self.keys, fluid)
        t0 = time.monotonic()
        r = cs.run(["cosim", "run", case, "--out", self.dir / ("refused_" + fluid), "--quiet"], 120)
        seconds = time.monotonic() - t0
        said = r.stdout + r.stderr
        self.assertEqual(r.returncode, 2, said)
        self.assertIn("refused a connection from 127.0.0.1: its CURVE key is none of the "
                      "participants' keys cosim accepts", said)
        self.assertIn("refused the CURVE key of 'fluid'", said)  # the participant's own words
        self.assertLess(seconds, PEER_TIMEOUT / 2, said)

    def test_a_key_cosim_does_not_accept_is_refused_cpp(self):
        self.refused("fake_fluid")

    def test_a_key_cosim_does_not_accept_is_refused_python(self):
        self.refused("fake_fluid_py")

    def test_check_refuses_what_a_run_would(self):
        os.remove(self.keys / "fluid.pub")
        r = cs.run(["cosim", "check", dummy_case(self.dir, self.keys)])
        self.assertEqual(r.returncode, 1)
        self.assertIn("key 'coupling.keys'", r.stderr)
        self.assertIn("no fluid.pub", r.stderr)
        case = dummy_case(self.dir, self.keys).read_text()
        case = case.replace('address = "127.0.0.1"', 'address = "0.0.0.0"')
        case = "\n".join(line for line in case.splitlines() if not line.startswith("keys ="))
        path = self.dir / "open.toml"
        path.write_text(case)
        r = cs.run(["cosim", "check", path])
        self.assertEqual(r.returncode, 1)
        self.assertIn("key 'coupling.address' = \"0.0.0.0\"", r.stderr)
        self.assertIn("cosim keys DIR", r.stderr)


if __name__ == "__main__":
    from strict_unittest import main
    main()
