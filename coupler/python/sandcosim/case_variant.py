"""Variants of a case file: the same text with some keys set to other values.

A study (a bond-strength sweep, packing seeds, fluid on and off) runs one case many times with
a few keys changed. `write_variant` copies the case text and replaces or adds those keys in
place, so the comments and the order stay as the author wrote them, and the variant is
checked by the same readers as any case.

    write_variant("cases/sand_production/case.toml",
                  {"dem.bonds.tensile_strength": 1000.0, "dem.packing.seed": 2},
                  "out/study/A_seed2/case.toml")

Keys are dotted paths whose last part is the key and the rest its table ("dem.bonds" for
"dem.bonds.tensile_strength"); a table that is absent is appended. Values are bool, int,
float, str, or lists of numbers; None removes the key (or the table it names). Relative file paths in the base case are made absolute, so
the variant can live in another folder.
"""
from __future__ import annotations

import re
from pathlib import Path

PATH_KEYS = ("file",)  # keys whose values are files relative to the case folder


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"case_variant: cannot write {v!r} ({type(v).__name__}) as a TOML value")


_HEADER = re.compile(r"^\s*\[([^\[\]]+)\]\s*(#.*)?$")


def drop_table(text: str, table: str) -> str:
    """Returns `text` without the table [table] (its header and keys, up to the next header)."""
    out, skipping = [], False
    for line in text.split("\n"):
        m = _HEADER.match(line)
        if m:
            skipping = m.group(1).strip() == table
        if not skipping:
            out.append(line)
    return "\n".join(out)


def set_key(text: str, dotted: str, value) -> str:
    """Returns `text` with `dotted` = value (replaced where it stands, else added; None
    removes it, or the whole table when `dotted` names one)."""
    if value is None and any((m := _HEADER.match(line)) and m.group(1).strip() == dotted
                             for line in text.split("\n")):
        return drop_table(text, dotted)
    if "." not in dotted:
        table, key = "", dotted
    else:
        table, key = dotted.rsplit(".", 1)
    lines = text.split("\n")
    line_re = re.compile(r"^(\s*)" + re.escape(key) + r"\s*=")
    current = ""
    start = 0 if table == "" else None  # line after the table's header
    end = len(lines)
    for n, line in enumerate(lines):
        m = _HEADER.match(line)
        if m:
            if start is not None and current == table:
                end = n
                break
            current = m.group(1).strip()
            if current == table:
                start = n + 1
    if start is None:
        if value is None:
            return text
        return text.rstrip("\n") + f"\n\n[{table}]\n{key} = {toml_value(value)}\n"
    for n in range(start, end):
        if line_re.match(lines[n]):
            if value is None:
                del lines[n]
                return "\n".join(lines)
            comment = ""
            if "#" in lines[n]:  # keep the author's comment unless it sat inside a string
                head, _, tail = lines[n].partition("#")
                if head.count('"') % 2 == 0:
                    comment = "  # " + tail.strip()
            lines[n] = f"{key} = {toml_value(value)}{comment}"
            return "\n".join(lines)
    if value is None:
        return text
    lines.insert(start, f"{key} = {toml_value(value)}")
    return "\n".join(lines)


def write_variant(base, overrides: dict, path) -> Path:
    """Writes the base case with `overrides` applied to `path` (folders made); returns it."""
    base, path = Path(base), Path(path)
    text = base.read_text()
    folder = base.resolve().parent
    out = []
    for line in text.split("\n"):
        m = re.match(r'^(\s*)(' + "|".join(PATH_KEYS) + r')\s*=\s*"([^"]*)"(.*)$', line)
        if m and m.group(3) and not Path(m.group(3)).is_absolute():
            line = f'{m.group(1)}{m.group(2)} = "{folder / m.group(3)}"{m.group(4)}'
        out.append(line)
    text = "\n".join(out)
    for k, v in overrides.items():
        text = set_key(text, k, v)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
