"""The case reader's errors and the text of values, written as the C++ reader
(coupler/case/src/case_file.cpp) writes them, so both readers give the same messages."""

from __future__ import annotations

import datetime
import math


class CaseError(Exception):
    """An invalid case (or schema). str() is "FILE:LINE: key 'KEY': MESSAGE"."""

    def __init__(self, file: str, line: int, key: str, code: str, message: str):
        self.file = str(file)
        self.line = int(line)
        self.key = key
        self.code = code
        self.message = message
        super().__init__(format_error(self.file, self.line, key, message))


def format_error(file: str, line: int, key: str, message: str) -> str:
    if key:
        return f"{file}:{line}: key '{key}': {message}"
    return f"{file}:{line}: {message}"


# ---------------------------------------------------------------------------------------------
# Formatting values the same way the C++ reader does.


def fmt_float(x: float) -> str:
    # Python's repr is the reference: shortest round-trip digits, exponent outside [1e-4, 1e16).
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


def quote(s: str) -> str:
    out = ['"']
    for ch in s:
        o = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ch == "\r":
            out.append("\\r")
        elif ch == "\b":
            out.append("\\b")
        elif ch == "\f":
            out.append("\\f")
        elif o < 0x20:
            out.append("\\u%04x" % o)
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def fmt_number(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return fmt_float(v)


def describe(v) -> str:
    """What was found, as the error messages say it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return fmt_number(v)
    if isinstance(v, str):
        return quote(v)
    if isinstance(v, list):
        return "an array of %d element%s" % (len(v), "" if len(v) == 1 else "s")
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, datetime.datetime):
        return "a date-time"
    if isinstance(v, datetime.date):
        return "a date"
    if isinstance(v, datetime.time):
        return "a time"
    return "a value"


def to_json(v) -> str:
    """Canonical JSON (sorted keys, no spaces, repr floats): the C++ Case::to_json() twin."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return fmt_number(v)
    if isinstance(v, str):
        return quote(v)
    if isinstance(v, list):
        return "[" + ",".join(to_json(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ",".join(quote(k) + ":" + to_json(v[k]) for k in sorted(v)) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as JSON")
