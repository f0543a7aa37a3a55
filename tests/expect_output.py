"""Runs a program and passes only when it exits 0 AND its output (stdout + stderr) matches a
regular expression (Python re, DOTALL). ctest's PASS_REGULAR_EXPRESSION alone ignores the exit
code, so a program that prints the right line and then crashes would pass.

    python3 expect_output.py REGEX PROGRAM [ARGS...]
"""
import re
import subprocess
import sys


def main() -> int:
    if len(sys.argv) < 3:
        print("usage: expect_output.py REGEX PROGRAM [ARGS...]")
        return 2
    pattern, cmd = sys.argv[1], sys.argv[2:]
    r = subprocess.run(cmd, capture_output=True, text=True)
    out = r.stdout + r.stderr
    sys.stdout.write(out)
    if r.returncode != 0:
        print(f"expect_output: {cmd[0]} exited {r.returncode}")
        return 1
    if not re.search(pattern, out, re.S):
        print(f"expect_output: no match for {pattern!r}")
        return 1
    print("expect_output: exit 0 and the expected output")
    return 0


if __name__ == "__main__":
    sys.exit(main())
