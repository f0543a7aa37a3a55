"""Reading and validating a sandcosim case file (the Python twin of coupler/src/case_file.cpp).

Both readers load every coupler/schema/*.toml and apply the same rules in the same order, so a
bad case is rejected by both with the same code, key, line and message. The rules are written
down in docs/CASE_FORMAT.md (generated from the schema by scripts/gen_case_format.py).

    load_case(path) -> dict         the validated case with defaults filled in
    CaseError                       .file .line .key .code .message; str() = "FILE:LINE: key 'K': M"

CLI: /usr/bin/python3 -m sandcosim.case_file CASE.toml [--json]   prints OK (or the filled case
as canonical JSON) and exits 0, or prints the error and exits 2.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import re
import sys
import tomllib
from pathlib import Path

#: The case-format version this reader understands (the `schema` key).
CASE_FORMAT_VERSION = 1

#: Error codes, shared with the C++ reader.
ERROR_CODES = (
    "syntax",
    "unknown_key",
    "wrong_type",
    "out_of_range",
    "bad_choice",
    "missing_key",
    "bad_schema_version",
    "inconsistent",
    "invalid_schema",
)

TYPES = (
    "integer",
    "float",
    "string",
    "bool",
    "array_float",
    "array_integer",
    "array_string",
    "table_array",
    "table",
)

SPEC_FIELDS = {
    "type",
    "required",
    "default",
    "min",
    "max",
    "min_exclusive",
    "max_exclusive",
    "choices",
    "pattern",
    "length",
    "names",
    "unit",
    "doc",
    "default_from",
    "default_map",
    "also",
    "required_unless",
}
SECTION_FIELDS = {"name", "required", "doc"}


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


# ---------------------------------------------------------------------------------------------
# Schema


class KeySpec:
    """One [keys."PATTERN"] entry of a schema file."""

    def __init__(self, section: str, pattern: str, fields: dict, file: str, implied=False):
        self.section = section
        self.pattern = pattern
        self.parts = pattern.split(".")
        self.file = file
        self.implied = implied
        self.type = fields.get("type")
        self.required = bool(fields.get("required", False))
        self.has_default = "default" in fields
        self.default = fields.get("default")
        self.min = fields.get("min")
        self.max = fields.get("max")
        self.min_exclusive = bool(fields.get("min_exclusive", False))
        self.max_exclusive = bool(fields.get("max_exclusive", False))
        self.choices = fields.get("choices")
        self.pattern_re = fields.get("pattern")
        self.length = fields.get("length")
        self.names = fields.get("names")
        self.unit = fields.get("unit", "")
        self.doc = fields.get("doc", "")
        self.default_from = fields.get("default_from")
        self.default_map = fields.get("default_map")
        # Strings a number key also takes (exchange_every = "auto").
        self.also = fields.get("also") or []
        # A required key is not required where a sibling holds this word.
        self.required_unless = fields.get("required_unless") or {}

    @property
    def full_key(self) -> str:
        return join_key(self.section, self.pattern)

    @property
    def element_type(self):
        return {"array_float": "float", "array_integer": "integer", "array_string": "string"}.get(
            self.type
        )

    def expected(self) -> str:
        """The noun phrase for what the key takes, with its range."""
        return noun(self.type, self.length) + range_text(self) + "".join(
            " or " + quote(a) for a in self.also)


def join_key(prefix: str, rest: str) -> str:
    if not prefix:
        return rest
    if not rest:
        return prefix
    return prefix + "." + rest


def noun(type_: str, length=None) -> str:
    if type_ and type_.startswith("array_") and length is not None:
        base = {"array_float": "floats", "array_integer": "integers", "array_string": "strings"}
        return "an array of %d %s" % (length, base[type_])
    return {
        "integer": "an integer",
        "float": "a float",
        "string": "a string",
        "bool": "a boolean",
        "array_float": "an array of floats",
        "array_integer": "an array of integers",
        "array_string": "an array of strings",
        "table_array": "an array of tables",
        "table": "a table",
    }[type_]


def range_text(spec: KeySpec) -> str:
    lo, hi = spec.min, spec.max
    if lo is not None and hi is not None:
        return " in %s%s, %s%s" % (
            "(" if spec.min_exclusive else "[",
            fmt_number(lo),
            fmt_number(hi),
            ")" if spec.max_exclusive else "]",
        )
    if lo is not None:
        return " %s %s" % (">" if spec.min_exclusive else ">=", fmt_number(lo))
    if hi is not None:
        return " %s %s" % ("<" if spec.max_exclusive else "<=", fmt_number(hi))
    return ""


class Section:
    def __init__(self, name: str, required: bool, doc: str, file: str):
        self.name = name
        self.required = required
        self.doc = doc
        self.file = file
        self.keys: list[KeySpec] = []  # in file order

    def lookup(self, parts: list[str]):
        """The most specific spec whose pattern matches the concrete relative path `parts`."""
        best, best_score = None, None
        for spec in self.keys:
            if len(spec.parts) != len(parts):
                continue
            score = []
            ok = True
            for sp, p in zip(spec.parts, parts):
                if sp == p:
                    score.append(0)
                elif sp == "*" and not p.endswith("[]"):
                    score.append(1)
                else:
                    ok = False
                    break
            if not ok:
                continue
            if spec.parts[-1] == "*" and spec.names is not None and parts[-1] not in spec.names:
                continue
            if best_score is None or score < best_score:
                best, best_score = spec, score
        return best

    def children(self, parts: list[str]):
        """Specs that are direct children of the concrete relative path `parts` (literal names
        first, in file order, then the wildcard ones)."""
        out = []
        for spec in self.keys:
            if len(spec.parts) != len(parts) + 1:
                continue
            if all(sp == p or (sp == "*" and not p.endswith("[]")) for sp, p in zip(spec.parts, parts)):
                out.append(spec)
        return out


class Schema:
    def __init__(self, directory: Path):
        self.directory = Path(directory)
        self.sections: dict[str, Section] = {}
        files = sorted(self.directory.glob("*.toml"))
        if not files:
            raise CaseError(str(self.directory), 0, "", "invalid_schema", "no *.toml schema files")
        for f in files:
            self._load_file(f)

    def _bad(self, file, key, message):
        return CaseError(str(file), 0, key, "invalid_schema", message)

    def _load_file(self, f: Path):
        try:
            doc = tomllib.loads(f.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as e:
            raise self._bad(f, "", f"TOML syntax error: {e}") from None
        for k in doc:
            if k not in ("section", "keys"):
                raise self._bad(f, k, "unknown top-level table (expected [section] and [keys.*])")
        head = doc.get("section")
        if not isinstance(head, dict):
            raise self._bad(f, "section", "missing [section] table")
        for k in head:
            if k not in SECTION_FIELDS:
                raise self._bad(f, "section." + k, "unknown field")
        name = head.get("name")
        if not isinstance(name, str):
            raise self._bad(f, "section.name", "expected a string")
        if name in self.sections:
            raise self._bad(f, "section.name", f"section {quote(name)} is already described in "
                            f"{self.sections[name].file}")
        section = Section(name, bool(head.get("required", False)), head.get("doc", ""), str(f))
        keys = doc.get("keys", {})
        if not isinstance(keys, dict):
            raise self._bad(f, "keys", "expected a table of key entries")
        for pattern, fields in keys.items():
            where = f"keys.{pattern}"
            if not isinstance(fields, dict):
                raise self._bad(f, where, "expected a table")
            for k in fields:
                if k not in SPEC_FIELDS:
                    raise self._bad(f, f"{where}.{k}", "unknown field")
            if fields.get("type") not in TYPES:
                raise self._bad(f, f"{where}.type", "expected one of " + ", ".join(TYPES))
            spec = KeySpec(name, pattern, fields, str(f))
            self._check_spec(f, where, spec)
            section.keys.append(spec)
        self._add_implied(section)
        self.sections[name] = section

    def _check_spec(self, f, where, spec: KeySpec):
        if spec.required and spec.has_default:
            raise self._bad(f, where, "a key cannot be both required and defaulted")
        if spec.names is not None and spec.parts[-1] != "*":
            raise self._bad(f, where, "names is only for `*` patterns")
        if spec.type == "table" and spec.has_default and spec.default != {}:
            raise self._bad(f, where, "a table's default must be {}")
        if spec.has_default and spec.type not in ("table",):
            problem = check_value(spec, spec.default)
            if problem is not None:
                raise self._bad(f, f"{where}.default", problem[1])
        if spec.required_unless and (not spec.required or not isinstance(
                spec.required_unless, dict) or not all(
                isinstance(v, str) for v in spec.required_unless.values())):
            raise self._bad(f, f"{where}.required_unless",
                            "expected a table of strings, on a required key")
        if spec.also and (spec.type not in ("integer", "float") or
                          not all(isinstance(a, str) for a in spec.also)):
            raise self._bad(f, f"{where}.also", "expected strings, on an integer or float key")
        if spec.default_from is not None and not isinstance(spec.default_map, dict):
            raise self._bad(f, where, "default_from needs a default_map table")

    def _add_implied(self, section: Section):
        # Parents of dotted patterns are tables even when not declared ("a.b" implies "a").
        declared = list(section.keys)
        for spec in declared:
            for n in range(1, len(spec.parts)):
                parts = spec.parts[:n]
                last = parts[-1]
                if last.endswith("[]"):
                    base = Section(section.name, False, "", section.file)
                    base.keys = section.keys
                    if base.lookup(parts[:-1] + [last[:-2]]) is None:
                        raise self._bad(section.file, spec.pattern,
                                        f"{'.'.join(parts)[:-2]} must be declared as table_array")
                    continue
                pattern = ".".join(parts)
                if all(s.pattern != pattern for s in section.keys) and section.lookup(parts) is None:
                    section.keys.append(
                        KeySpec(section.name, ".".join(parts), {"type": "table"}, section.file,
                                implied=True)
                    )

    def ordered_sections(self) -> list[Section]:
        preferred = ["", "case", "coupling", "participants", "dem", "flow", "ledger", "output"]
        first = [self.sections[n] for n in preferred if n in self.sections]
        rest = [self.sections[n] for n in sorted(self.sections) if n not in preferred]
        return first + rest


def default_schema_dir() -> Path:
    env = os.environ.get("SANDCOSIM_SCHEMA_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "schema"


_schema_cache: dict[str, Schema] = {}


def load_schema(directory=None) -> Schema:
    d = Path(directory) if directory is not None else default_schema_dir()
    key = str(d.resolve())
    if key not in _schema_cache:
        _schema_cache[key] = Schema(d)
    return _schema_cache[key]


# ---------------------------------------------------------------------------------------------
# Where things are in the text. tomllib gives no positions, so we walk the (already valid) TOML
# ourselves and record the line where each table, array element and key begins, with the same
# rules toml++ uses: a key's line is that of its value; a table's that of its [header] when it has
# one, else of the statement that first created it.

_BARE = re.compile(r"[A-Za-z0-9_-]+")


class _Scanner:
    def __init__(self, text: str):
        self.s = text
        self.i = 0
        self.line = 1
        self.lines: dict[tuple, int] = {}
        self.explicit: set[tuple] = set()
        self.aot_count: dict[tuple, int] = {}

    # -- low level
    def peek(self, n=0):
        j = self.i + n
        return self.s[j] if j < len(self.s) else ""

    def advance(self, n=1):
        for _ in range(n):
            if self.i < len(self.s):
                if self.s[self.i] == "\n":
                    self.line += 1
                self.i += 1

    def skip_ws(self):
        while self.peek() in (" ", "\t"):
            self.advance()

    def skip_ws_nl_comments(self):
        while True:
            c = self.peek()
            if c in (" ", "\t", "\r", "\n"):
                self.advance()
            elif c == "#":
                self.skip_comment()
            else:
                return

    def skip_comment(self):
        while self.peek() not in ("\n", ""):
            self.advance()

    def note(self, path: tuple, line: int, explicit=False):
        if explicit:
            self.lines[path] = line
            self.explicit.add(path)
        elif path not in self.lines:
            self.lines[path] = line

    # -- keys and strings
    def read_string(self) -> str:
        s = self.s
        if s.startswith('"""', self.i) or s.startswith("'''", self.i):
            q = s[self.i : self.i + 3]
            self.advance(3)
            end = self.i
            while True:
                end = s.index(q, end)
                if q == '"""':
                    # An escaped quote does not end the string.
                    bs = 0
                    k = end - 1
                    while s[k] == "\\":
                        bs += 1
                        k -= 1
                    if bs % 2:
                        end += 1
                        continue
                # Up to two more quotes may belong to the content.
                while s.startswith(q[0], end + 3):
                    end += 1
                break
            raw = s[self.i : end]
            self.advance(end + 3 - self.i)
            return raw
        q = self.peek()
        self.advance()
        start = self.i
        while True:
            c = self.peek()
            if c == "\\" and q == '"':
                self.advance(2)
                continue
            if c == q:
                break
            self.advance()
        raw = s[start : self.i]
        self.advance()
        if q == '"':
            return tomllib.loads("k = " + '"' + raw + '"')["k"]
        return raw

    def read_key(self) -> list[str]:
        parts = []
        while True:
            self.skip_ws()
            c = self.peek()
            if c in ('"', "'"):
                parts.append(self.read_string())
            else:
                m = _BARE.match(self.s, self.i)
                parts.append(m.group(0))
                self.advance(m.end() - self.i)
            self.skip_ws()
            if self.peek() == ".":
                self.advance()
                continue
            return parts

    # -- values
    def read_value(self, path: tuple):
        self.note(path, self.line)
        c = self.peek()
        if c in ('"', "'"):
            self.read_string()
        elif c == "[":
            self.advance()
            idx = 0
            while True:
                self.skip_ws_nl_comments()
                if self.peek() == "]":
                    self.advance()
                    return
                self.read_value(path + (idx,))
                idx += 1
                self.skip_ws_nl_comments()
                if self.peek() == ",":
                    self.advance()
        elif c == "{":
            self.advance()
            while True:
                self.skip_ws()
                if self.peek() == "}":
                    self.advance()
                    return
                self.read_keyval(path)
                self.skip_ws()
                if self.peek() == ",":
                    self.advance()
        else:
            m = re.compile(r"[^,\]\}\s#]+( [0-9][^,\]\}\s#]*)?").match(self.s, self.i)
            self.advance(m.end() - self.i)

    def read_keyval(self, table: tuple):
        line = self.line
        parts = self.read_key()
        for n in range(1, len(parts)):
            self.note(table + tuple(parts[:n]), line)
        self.skip_ws()
        self.advance()  # '='
        self.skip_ws()
        self.read_value(table + tuple(parts))

    def run(self) -> dict:
        table: tuple = ()
        while True:
            self.skip_ws_nl_comments()
            c = self.peek()
            if c == "":
                return self.lines
            if c == "[":
                line = self.line
                aot = self.peek(1) == "["
                self.advance(2 if aot else 1)
                parts = tuple(self.read_key())
                self.skip_ws()
                self.advance(2 if aot else 1)
                # Implicit parents, then the table itself.
                for n in range(1, len(parts)):
                    sub = self._resolve(parts[:n])
                    self.note(sub, line)
                if aot:
                    base = self._resolve(parts[:-1]) + (parts[-1],)
                    k = self.aot_count.get(base, 0)
                    self.aot_count[base] = k + 1
                    self.note(base, line)
                    table = base + (k,)
                    self.note(table, line, explicit=True)
                else:
                    table = self._resolve(parts)
                    self.note(table, line, explicit=True)
            else:
                self.read_keyval(table)

    def _resolve(self, parts: tuple) -> tuple:
        # A header path goes through the last element of any array of tables on the way.
        out: tuple = ()
        for p in parts:
            out = out + (p,)
            if out in self.aot_count:
                out = out + (self.aot_count[out] - 1,)
        return out


def scan_lines(text: str) -> dict:
    """Line of every table, key and array element of a valid TOML text, keyed by path tuples."""
    return _Scanner(text).run()


# ---------------------------------------------------------------------------------------------
# Validation


def _is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _scalar_problem(spec: KeySpec, type_: str, v, where: str = ""):
    """(code, message) when the scalar `v` does not fit, else None. `where` names an element."""
    at = f" at index {where}" if where != "" else ""
    what = spec.expected()
    if type_ in ("integer", "float") and isinstance(v, str) and v in spec.also:
        return None
    if type_ == "integer":
        if not _is_int(v):
            return "wrong_type", f"expected {noun(spec.type, spec.length)}{also_text(spec)}, got {describe(v)}{at}"
    elif type_ == "float":
        if not _is_num(v):
            return "wrong_type", f"expected {noun(spec.type, spec.length)}, got {describe(v)}{at}"
        if isinstance(v, float) and not math.isfinite(v):
            return "out_of_range", f"expected a finite float, got {describe(v)}{at}"
    elif type_ == "string":
        if not isinstance(v, str):
            return "wrong_type", f"expected {noun(spec.type, spec.length)}, got {describe(v)}{at}"
        if spec.choices is not None and v not in spec.choices:
            opts = ", ".join(quote(c) for c in spec.choices)
            return "bad_choice", f"expected one of {opts}, got {describe(v)}{at}"
        if spec.pattern_re is not None and re.fullmatch(spec.pattern_re, v) is None:
            return "bad_choice", f"expected a string matching {spec.pattern_re}, got {describe(v)}{at}"
        return None
    elif type_ == "bool":
        if not isinstance(v, bool):
            return "wrong_type", f"expected {noun(spec.type)}, got {describe(v)}"
        return None
    # numbers: range
    lo, hi = spec.min, spec.max
    bad = False
    if lo is not None and (v < lo or (spec.min_exclusive and v == lo)):
        bad = True
    if hi is not None and (v > hi or (spec.max_exclusive and v == hi)):
        bad = True
    if bad:
        return "out_of_range", f"expected {what}, got {describe(v)}{at}"
    if spec.choices is not None and v not in spec.choices:
        opts = ", ".join(fmt_number(c) for c in spec.choices)
        return "bad_choice", f"expected one of {opts}, got {describe(v)}{at}"
    return None


def also_text(spec: KeySpec) -> str:
    return "".join(" or " + quote(a) for a in spec.also)


def check_value(spec: KeySpec, v):
    """(code, message) when `v` is not a valid value for a non-table `spec`, else None."""
    t = spec.type
    if t in ("table", "table_array"):
        if t == "table" and not isinstance(v, dict):
            return "wrong_type", f"expected a table, got {describe(v)}"
        if t == "table_array":
            if not isinstance(v, list):
                return "wrong_type", f"expected an array of tables, got {describe(v)}"
            for i, e in enumerate(v):
                if not isinstance(e, dict):
                    return "wrong_type", f"expected an array of tables, got {describe(e)} at index {i}"
        return None
    et = spec.element_type
    if et is None:
        return _scalar_problem(spec, t, v)
    if not isinstance(v, list):
        return "wrong_type", f"expected {noun(t, spec.length)}, got {describe(v)}"
    if spec.length is not None and len(v) != spec.length:
        return "wrong_type", f"expected {noun(t, spec.length)}, got {describe(v)}"
    for i, e in enumerate(v):
        problem = _scalar_problem(spec, et, e, str(i))
        if problem is not None:
            return problem
    return None


def _convert(spec: KeySpec, v):
    """Integers where floats are expected become floats, so the filled case is typed."""
    if spec.type == "float":
        return float(v)
    if spec.type == "array_float":
        return [float(x) for x in v]
    if isinstance(v, list):
        return list(v)
    if isinstance(v, dict):
        return dict(v)
    return v


def edit_distance(a: str, b: str) -> int:
    """Levenshtein distance (insert, delete, substitute), for "did you mean" hints."""
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i]
        for j, cb in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb)))
        prev = cur
    return prev[-1]


def closest(name: str, known: list) -> str | None:
    """The known name nearest a mistyped one (at most 2 edits and fewer than its length), the
    first in sorted order on a tie; None if nothing is that near."""
    best, best_d = None, None
    for k in known:
        d = edit_distance(name, k)
        if d <= 2 and d < len(name) and (best_d is None or d < best_d):
            best, best_d = k, d
    return best


class _Validator:
    def __init__(self, schema: Schema, file: str, lines: dict):
        self.schema = schema
        self.file = file
        self.lines = lines
        self.errors: list[CaseError] = []
        self.deferred: list = []  # (container dict, key, spec) for default_from

    def err(self, line, key, code, message):
        self.errors.append(CaseError(self.file, line, key, code, message))

    def line_of(self, path: tuple, fallback: int) -> int:
        return self.lines.get(path, fallback)

    def run(self, doc: dict) -> dict:
        out: dict = {}
        root = self.schema.sections.get("")
        for k in sorted(doc):
            v = doc[k]
            path = (k,)
            if k in self.schema.sections and k != "":
                sec = self.schema.sections[k]
                if not isinstance(v, dict):
                    self.err(self.line_of(path, 1), k, "wrong_type",
                             f"expected a table (section [{k}]), got {describe(v)}")
                    continue
                out[k] = self.table(sec, [], v, path, k, self.line_of(path, 1))
            elif root is not None and root.lookup([k]) is not None:
                spec = root.lookup([k])
                out[k] = self.value(root, spec, [k], v, path, k)
            else:
                self.err(self.line_of(path, 1), k, "unknown_key", self.unknown_message(None, [], k))
        # Required and defaulted things that are absent.
        if root is not None:
            self.fill(root, [], doc, out, (), "", 1)
        for name in sorted(self.schema.sections):
            if name == "" or name in doc:
                continue
            sec = self.schema.sections[name]
            if sec.required:
                self.err(1, name, "missing_key", f"missing required section: expected a [{name}] table")
                continue
            out[name] = self.table(sec, [], {}, None, name, 1)
        return out

    def unknown_message(self, section, parts, name):
        if section is None:
            known = {n for n in self.schema.sections if n != ""}
            root = self.schema.sections.get("")
            if root is not None:
                known.update(s.pattern for s in root.keys if len(s.parts) == 1)
        else:
            known = set()
            for spec in section.children(parts):
                last = spec.parts[-1]
                if last == "*":
                    if spec.names is not None:
                        known.update(spec.names)
                else:
                    known.add(last)
        if not known:
            return "unknown key; this table takes no keys"
        known = sorted(known)
        hint = ""
        near = closest(name, known)
        if near is not None:
            hint = f" (did you mean '{near}'?)"
        return f"unknown key{hint}; expected one of: " + ", ".join(known)

    def value(self, section, spec, parts, v, path, key):
        problem = check_value(spec, v)
        if problem is not None:
            self.err(self.line_of(path, 1), key, problem[0], problem[1])
            return None
        if spec.type == "table":
            return self.table(section, parts, v, path, key, self.line_of(path, 1))
        if spec.type == "table_array":
            res = []
            for i, e in enumerate(v):
                epath = path + (i,)
                res.append(
                    self.table(section, parts[:-1] + [parts[-1] + "[]"], e, epath,
                               f"{key}[{i}]", self.line_of(epath, 1))
                )
            return res
        return _convert(spec, v)

    def table(self, section, parts, node: dict, path, key, line):
        """Validate the table `node` at concrete relative path `parts`; path is None when the
        table is not in the file (materialised from defaults)."""
        out: dict = {}
        for k in sorted(node):
            sub = parts + [k]
            subkey = join_key(key, k)
            spath = path + (k,) if path is not None else None
            spec = section.lookup(sub)
            if spec is None:
                self.err(self.line_of(spath, line), subkey, "unknown_key",
                         self.unknown_message(section, parts, k))
                continue
            res = self.value(section, spec, sub, node[k], spath, subkey)
            if res is not None:
                out[k] = res
        self.fill(section, parts, node, out, path, key, line)
        return out

    def fill(self, section, parts, node, out, path, key, line):
        for spec in section.children(parts):
            last = spec.parts[-1]
            if last == "*":
                if spec.type == "table" and spec.names is not None and spec.has_default:
                    for n in spec.names:
                        if n not in node:
                            out[n] = self.table(section, parts + [n], {}, None,
                                                join_key(key, n), line)
                continue
            if last in node:
                continue
            subkey = join_key(key, last)
            required = spec.required and not any(
                isinstance(node.get(k), str) and node.get(k) == w
                for k, w in spec.required_unless.items())
            if required:
                self.err(line, subkey, "missing_key", f"missing required key: expected {spec.expected()}")
            elif spec.required:
                pass  # excused by its sibling: absent, no default
            elif spec.type == "table":
                if spec.has_default or spec.implied:
                    out[last] = self.table(section, parts + [last], {}, None, subkey, line)
            elif spec.default_from is not None:
                self.deferred.append((out, last, spec))
            elif spec.has_default:
                out[last] = _convert(spec, spec.default)

    def resolve_deferred(self, filled: dict):
        for container, k, spec in self.deferred:
            src = _get(filled, spec.default_from)
            if isinstance(src, str) and src in spec.default_map:
                container[k] = spec.default_map[src]
            elif spec.has_default:
                container[k] = _convert(spec, spec.default)


_MISSING = object()
_INDEX = re.compile(r"\[(\d+)\]")


def get(case: dict, key: str, default=_MISSING):
    """A value of a filled case by dotted key ("coupling.windows", "dem.groups[1].force"), as
    coupler::Case's getters name them. An absent key returns `default`, or raises KeyError."""
    cur = case
    for part in key.split("."):
        name = part.split("[", 1)[0]
        if not isinstance(cur, dict) or name not in cur:
            cur = _MISSING
            break
        cur = cur[name]
        for m in _INDEX.finditer(part):
            i = int(m.group(1))
            if not isinstance(cur, list) or i >= len(cur):
                cur = _MISSING
                break
            cur = cur[i]
        if cur is _MISSING:
            break
    if cur is _MISSING:
        if default is _MISSING:
            raise KeyError(key)
        return default
    return cur


def _get(d, dotted: str):
    return get(d, dotted, None)


def _check_consistency(v: _Validator, filled: dict):
    """Rules that involve more than one key. Same list, same order as the C++ reader."""
    c = filled.get("coupling")
    if not isinstance(c, dict):
        return
    if c.get("transport") == "ipc" and c.get("port", 0) != 0:
        v.err(v.line_of(("coupling", "port"), 1), "coupling.port", "inconsistent",
              f"expected port = 0 with transport = \"ipc\" (a port is only used with \"tcp\"), "
              f"got {c['port']}")
    hb, pt = c.get("heartbeat_interval"), c.get("peer_timeout")
    if hb is not None and pt is not None and not pt > hb:
        line = v.lines.get(("coupling", "peer_timeout"))
        if line is None:
            line = v.lines.get(("coupling", "heartbeat_interval"), v.lines.get(("coupling",), 1))
        v.err(line, "coupling.peer_timeout", "inconsistent",
              f"expected peer_timeout > heartbeat_interval = {fmt_float(hb)}, got {fmt_float(pt)}"
              " (a live peer would be declared dead between two heartbeats)")


def _syntax_line(text: str, err: tomllib.TOMLDecodeError) -> int:
    m = re.search(r"\(at line (\d+), column \d+\)", str(err))
    if m:
        return int(m.group(1))
    # "at end of document": toml++ names the last line that has content.
    return text.rstrip("\n").count("\n") + 1


def _unrepresentable(doc, lines, text_lines):
    """(line, message) of the earliest value the C++ reader cannot represent, or None."""
    found = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, x in node.items():
                walk(x, path + (k,))
        elif isinstance(node, list):
            for i, x in enumerate(node):
                walk(x, path + (i,))
        elif _is_int(node) and not (-(2 ** 63) <= node < 2 ** 63):
            line = _line_of(lines, path)
            found.append((line, f"'{node}' is not representable in 64 bits"))
        elif isinstance(node, float) and not math.isfinite(node):
            line = _line_of(lines, path)
            raw = text_lines[line - 1] if 0 < line <= len(text_lines) else ""
            if not re.search(r"(?<![\w.])[+-]?(inf|nan)(?![\w.])", raw.split("#")[0]):
                found.append((line, "a float literal beyond the double range could not be "
                                    "interpreted as a value"))

    walk(doc, ())
    return min(found) if found else None


def _line_of(lines, path):
    """The line of a path, or of its nearest ancestor the scanner recorded."""
    while path:
        if path in lines:
            return lines[path]
        path = path[:-1]
    return 1


def check_case(text: str, name: str, schema_dir=None):
    """(filled case or None, every error found, earliest first). parse_case raises the first;
    this is for tools and tests that want them all. A syntax error or a wrong version stops the
    check at once, so it is then the only error."""
    schema = load_schema(schema_dir)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)$", "", str(e))
        return None, [CaseError(name, _syntax_line(text, e), "", "syntax",
                                "TOML syntax error: " + msg)]
    lines = scan_lines(text)
    # What toml++ (the C++ reader) refuses as syntax and tomllib accepts: an integer beyond
    # int64 and a float literal that overflows (1e400; the literal `inf` is valid TOML).
    bad = _unrepresentable(doc, lines, text.split("\n"))
    if bad is not None:
        return None, [CaseError(name, bad[0], "", "syntax", "TOML syntax error: " + bad[1])]
    v = _Validator(schema, name, lines)
    # The version first: a file for another version is not worth checking key by key.
    if "schema" not in doc:
        return None, [CaseError(name, 1, "schema", "missing_key",
                                f"missing required key: expected an integer (the case-format "
                                f"version, {CASE_FORMAT_VERSION} for this build)")]
    ver = doc["schema"]
    if not _is_int(ver):
        return None, [CaseError(name, lines.get(("schema",), 1), "schema", "wrong_type",
                                f"expected an integer, got {describe(ver)}")]
    if ver != CASE_FORMAT_VERSION:
        return None, [CaseError(name, lines.get(("schema",), 1), "schema", "bad_schema_version",
                                f"expected {CASE_FORMAT_VERSION} (the case-format version this "
                                f"build reads), got {ver}")]
    filled = v.run(doc)
    if not v.errors:
        # Cross-key rules only make sense on a case whose keys are each valid.
        v.resolve_deferred(filled)
        _check_consistency(v, filled)
    errors = sorted(v.errors, key=lambda e: (e.line, e.key))
    return (None if errors else filled), errors


def parse_case(text: str, name: str, schema_dir=None) -> dict:
    """Validate a case given as text; `name` is the file name used in errors."""
    filled, errors = check_case(text, name, schema_dir)
    if errors:
        raise errors[0]
    return filled


def load_case(path, schema_dir=None) -> dict:
    """Read, validate and fill in a case file. Raises CaseError."""
    p = str(path)
    if Path(path).is_dir():
        raise CaseError(p, 0, "", "syntax", "cannot read the file: it is a folder, not a case file")
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise CaseError(p, 0, "", "syntax", f"cannot read the file: {e.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:  # the line of the first bad byte, as toml++ reports it
        raise CaseError(p, data[:e.start].count(b"\n") + 1, "", "syntax",
                        "TOML syntax error: invalid UTF-8") from None
    if text.startswith("\ufeff"):  # a UTF-8 byte-order mark: toml++ skips it, so do we
        text = text[1:]
    return parse_case(text, p, schema_dir)


def resolve(case_path, relative: str) -> Path:
    """A path from the case, relative to the case file's folder (absolute paths unchanged)."""
    r = Path(relative)
    if r.is_absolute():
        return r
    return Path(os.path.normpath(Path(case_path).resolve().parent / r))


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in args
    args = [a for a in args if a != "--json"]
    if len(args) != 1:
        print("usage: python3 -m sandcosim.case_file CASE.toml [--json]", file=sys.stderr)
        return 2
    try:
        filled = load_case(args[0])
    except CaseError as e:
        print(e, file=sys.stderr)
        return 2
    print(to_json(filled) if as_json else "OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
