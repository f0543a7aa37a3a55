"""Where things are in a case file's text (tomllib gives no positions): the line of each table,
array element and key, by toml++'s rules, for the reader's messages."""

from __future__ import annotations

import re
import tomllib

from .case_text import quote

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
