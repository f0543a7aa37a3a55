"""The schema of case files (coupler/case/schema/*.toml): its key specifications and sections, read
once per folder. Shared by the case reader (case_file.py) and the generator of
docs/CASE_FORMAT.md."""

from __future__ import annotations

import math
import os
import re
import tomllib
from pathlib import Path

from .case_text import CaseError, describe, fmt_number, quote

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
        preferred = ["", "case", "coupling", "participants", "dem", "flow", "checks", "output"]
        first = [self.sections[n] for n in preferred if n in self.sections]
        rest = [self.sections[n] for n in sorted(self.sections) if n not in preferred]
        return first + rest


def default_schema_dir() -> Path:
    env = os.environ.get("SANDCOSIM_SCHEMA_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "case" / "schema"


_schema_cache: dict[str, Schema] = {}


def load_schema(directory=None) -> Schema:
    d = Path(directory) if directory is not None else default_schema_dir()
    key = str(d.resolve())
    if key not in _schema_cache:
        _schema_cache[key] = Schema(d)
    return _schema_cache[key]


# Checking one value against its specification (the schema's own defaults, and the case's).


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
