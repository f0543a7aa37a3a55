"""Fails when a git-tracked C++ file (*.cpp, *.hpp) is not clang-format clean.

Uses the repository's .clang-format. Exit 77 (skipped) outside a git checkout or without
clang-format. Fix with: clang-format -i FILE (or: git ls-files '*.cpp' '*.hpp' | xargs clang-format -i).
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

SKIP = 77


def main() -> int:
    src = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
    clang_format = shutil.which("clang-format")
    if clang_format is None:
        print("clang-format not found: skipped")
        return SKIP
    git = shutil.which("git")
    if git is None:
        print("git not found: skipped")
        return SKIP
    r = subprocess.run([git, "-C", str(src), "ls-files", "-z", "--", "*.cpp", "*.hpp"],
                       capture_output=True, timeout=60)
    if r.returncode != 0:
        print(f"{src} is not a git checkout: skipped")
        return SKIP
    files = [f for f in r.stdout.decode().split("\0") if f and (src / f).is_file()]
    if not files:
        print("no tracked C++ files")
        return 0
    bad = []
    # Batches keep the command line short; one clang-format per file would be slow.
    for i in range(0, len(files), 100):
        batch = files[i : i + 100]
        res = subprocess.run([clang_format, "--dry-run", "--Werror", *batch], cwd=src,
                             capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            # Each violation is reported as "FILE:LINE:COL: error: ..."; name the files.
            starts = {line.split(":", 1)[0] for line in res.stderr.splitlines() if ":" in line}
            named = {f for f in batch if f in starts}
            if not named:  # some other failure (a file clang-format cannot parse...)
                print(res.stderr)
                named = set(batch)
            bad.extend(sorted(named))
    if bad:
        print(f"{len(bad)} of {len(files)} tracked C++ files are not clang-format clean:")
        for f in bad:
            print(f"  {f}")
        print("fix with: clang-format -i " + " ".join(bad))
        return 1
    print(f"{len(files)} tracked C++ files are clang-format clean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
