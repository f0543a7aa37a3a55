"""Shared by the Python corpus tests: where the corpora are and how to read an expectation."""

import os
import re
import sys
from pathlib import Path

SOURCE_DIR = Path(os.environ.get("SANDCOSIM_SOURCE_DIR", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(SOURCE_DIR / "coupler" / "python"))

HERE = SOURCE_DIR / "tests" / "case_files"
REAL_SCHEMA = SOURCE_DIR / "coupler" / "case" / "schema"
TYPES_SCHEMA = HERE / "types" / "schema"

# (folder of cases, schema folder, bad?)
CORPORA = [
    (HERE / "bad", REAL_SCHEMA, True),
    (HERE / "good", REAL_SCHEMA, False),
    (HERE / "types" / "bad", TYPES_SCHEMA, True),
    (HERE / "types" / "good", TYPES_SCHEMA, False),
]

_EXPECT = re.compile(r"^# expect: (\S+)(?: (\S+))? line (\d+)\s*$")


def expectation(path: Path):
    """(code, key, line) from the first line "# expect: CODE [KEY] line N"."""
    # bytes: a file of the corpus may hold invalid UTF-8 after its first line
    first = path.read_bytes().split(b"\n", 1)[0].decode("utf-8")
    m = _EXPECT.match(first)
    if m is None:
        raise AssertionError(f"{path}: first line is not '# expect: CODE [KEY] line N': {first!r}")
    return m.group(1), m.group(2) or "", int(m.group(3))


def cases(folder: Path):
    return sorted(folder.glob("*.toml"))
