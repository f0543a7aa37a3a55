"""unittest's main with skips that ctest can see: a test file exits 0 only when every test ran
and passed; a test that skipped makes it exit 77 (ctest's SKIP_RETURN_CODE: shown as skipped,
never as passed), or 1 with SANDCOSIM_NO_SKIP=1 (`make test` sets it: its set-up installs
everything, so nothing has a reason to skip there)."""
import os
import sys
import unittest

SKIP = 77


def main():
    prog = unittest.main(exit=False)
    r = prog.result
    if not r.wasSuccessful():
        sys.exit(1)
    if r.skipped:
        for test, why in r.skipped:
            print(f"skipped: {test.id()}: {why}")
        if os.environ.get("SANDCOSIM_NO_SKIP") == "1":
            print(f"{len(r.skipped)} test(s) skipped with SANDCOSIM_NO_SKIP=1: failing")
            sys.exit(1)
        sys.exit(SKIP)
    if r.testsRun == 0:
        print("no test ran")
        sys.exit(1)
    sys.exit(0)
