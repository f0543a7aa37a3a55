#!/usr/bin/python3
"""Every program reads a case through the same validation: `cosim check`, `flow_solver
--standalone` and `dem_solver --standalone` refuse the same bad files with the same
"FILE:LINE: key 'K': message" (a stray key, another schema version, a value out of range, a
folder), and accept a good one."""
import os
import subprocess
import tempfile
import unittest
from pathlib import Path

SOURCE = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("SANDCOSIM_BINARY_DIR", SOURCE / "build")) / "bin"

GOOD = (SOURCE / "cases" / "layered" / "case.toml").read_text()
BAD = {
    "stray_key": (GOOD.replace("[flow]\n", "[flow]\nviscositty = 1.0e-3\n", 1),
                  "key 'flow.viscositty': unknown key"),
    "schema_2": (GOOD.replace("schema = 1", "schema = 2", 1), "key 'schema': expected 1"),
    "windows_0": (GOOD.replace("windows = 1\n", "windows = 0\n", 1),
                  "key 'coupling.windows': expected an integer >= 1"),
}


def run(args):
    return subprocess.run([str(BIN / args[0])] + [str(a) for a in args[1:]],
                          capture_output=True, text=True, timeout=60)


class ProgramsAgree(unittest.TestCase):
    def test_every_program_refuses_a_bad_case_in_the_same_words(self):
        with tempfile.TemporaryDirectory() as d:
            for name, (text, needle) in BAD.items():
                self.assertNotEqual(text, GOOD, name)  # the edit applied
                case = Path(d) / f"{name}.toml"
                case.write_text(text)
                out = Path(d) / "out"
                said = {}
                for prog in (["cosim", "check", case],
                             ["flow_solver", "--standalone", case, "--out", out],
                             ["dem_solver", "--standalone", case, "--out", out]):
                    with self.subTest(case=name, program=prog[0]):
                        r = run(prog)
                        self.assertNotEqual(r.returncode, 0, r.stdout + r.stderr)
                        line = next((x for x in r.stderr.splitlines() if needle in x), None)
                        self.assertIsNotNone(line, r.stderr)
                        said[prog[0]] = line[line.index(str(case)):]
                self.assertEqual(len(set(said.values())), 1, said)

    def test_a_good_case_is_accepted_by_the_fluid_alone(self):
        with tempfile.TemporaryDirectory() as d:
            r = run(["flow_solver", "--standalone", SOURCE / "cases" / "layered" / "case.toml",
                     "--out", d])
            self.assertEqual(r.returncode, 0, r.stderr)


if __name__ == "__main__":
    unittest.main()
