"""Reading and validating a sandcosim case file (the Python twin of coupler/case/src/case_file.cpp).

Both readers load every coupler/case/schema/*.toml and apply the same rules in the same order, so a
bad case is rejected by both with the same code, key, line and message. The rules are written
down in docs/CASE_FORMAT.md (generated from the schema by scripts/gen_case_format.py).

    load_case(path) -> dict         the validated case with defaults filled in
    CaseError                       .file .line .key .code .message; str() = "FILE:LINE: key 'K': M"

CLI: /usr/bin/python3 -m sandcosim.case_file CASE.toml [--json]   prints OK (or the filled case
as canonical JSON) and exits 0, or prints the error and exits 2.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tomllib
from pathlib import Path

# The parts (errors and value text, the schema, positions in the text) live in their own
# modules; their names stay reachable here, where the tools and tests look for them.
from .case_schema import (  # noqa: F401
    CASE_FORMAT_VERSION,
    ERROR_CODES,
    SECTION_FIELDS,
    SPEC_FIELDS,
    TYPES,
    KeySpec,
    _convert,
    _is_int,
    _is_num,
    _scalar_problem,
    also_text,
    check_value,
    Schema,
    Section,
    default_schema_dir,
    join_key,
    load_schema,
    noun,
    range_text,
)
from .case_text import CaseError, describe, fmt_float, fmt_number, format_error, quote, to_json  # noqa: F401
from .toml_lines import scan_lines  # noqa: F401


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
