"""A test file that skips a test is never counted as passed: tests/strict_unittest.py exits 77
(ctest: skipped) when a test skipped, 1 with SANDCOSIM_NO_SKIP=1 (what `make test` sets), 1
when nothing ran, and 0 only when every test ran and passed."""
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
BODY = """import sys, unittest
sys.path.insert(0, {tests!r})
import strict_unittest
class T(unittest.TestCase):
{methods}
if __name__ == "__main__":
    strict_unittest.main()
"""


def run(methods, no_skip):
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "demo.py"
        f.write_text(BODY.format(tests=str(TESTS), methods=methods))
        env = {k: v for k, v in os.environ.items() if k != "SANDCOSIM_NO_SKIP"}
        if no_skip:
            env["SANDCOSIM_NO_SKIP"] = "1"
        return subprocess.run([sys.executable, str(f)], capture_output=True, text=True,
                              env=env).returncode


class SkipAccounting(unittest.TestCase):
    def test_exit_codes(self):
        skip = "    def test_a(self): self.skipTest('why')\n    def test_b(self): pass\n"
        ok = "    def test_b(self): pass\n"
        fail = "    def test_b(self): self.fail('no')\n"
        self.assertEqual(run(skip, False), 77)
        self.assertEqual(run(skip, True), 1)
        self.assertEqual(run(ok, False), 0)
        self.assertEqual(run(ok, True), 0)
        self.assertEqual(run(fail, False), 1)
        self.assertEqual(run("    pass\n", False), 1)  # no test ran


if __name__ == "__main__":
    sys.path.insert(0, str(TESTS))
    import strict_unittest
    strict_unittest.main()
