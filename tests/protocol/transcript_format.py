"""Reading and writing SCP transcripts (format in tests/protocol/transcripts/README.md)."""

import numpy as np


def escape_text(b):
    out = []
    for c in b:
        if c == 0x5C:
            out.append("\\\\")
        elif c == 0x0A:
            out.append("\\n")
        elif 0x20 <= c < 0x7F:
            out.append(chr(c))
        else:
            out.append("\\x%02x" % c)
    return "".join(out)


def unescape_text(s):
    out = bytearray()
    i = 0
    while i < len(s):
        c = s[i]
        if c == "\\":
            nxt = s[i + 1]
            if nxt == "n":
                out.append(0x0A)
                i += 2
            elif nxt == "\\":
                out.append(0x5C)
                i += 2
            elif nxt == "x":
                out.append(int(s[i + 2:i + 4], 16))
                i += 4
            else:
                raise ValueError("bad escape in %r" % s)
        else:
            out.extend(c.encode("ascii"))
            i += 1
    return bytes(out)


class Entry:
    def __init__(self, name):
        self.name = name
        self.comment = []
        self.expect = "ok"        # or an error code
        self.limits = None        # (max_message_bytes, max_header_bytes, max_arrays)
        self.read = None          # (TYPE, n_nodes, n_triangles, n_tags)
        self.frames = []          # bytes
        self.checks = []          # lists of tokens


def write(path, entries, preamble):
    with open(path, "w") as f:
        for line in preamble:
            f.write("# " + line + "\n" if line else "#\n")
        for e in entries:
            f.write("\n")
            for c in e.comment:
                f.write("# " + c + "\n")
            f.write("message " + e.name + "\n")
            f.write("expect " + ("ok" if e.expect == "ok" else "error " + e.expect) + "\n")
            if e.limits:
                f.write("limits %d %d %d\n" % e.limits)
            if e.read:
                f.write("read %s %d %d %d\n" % e.read)
            for i, fr in enumerate(e.frames):
                # Tag and header are text; arrays are hex (a header that is not text is hex too).
                if i < 2 and all(0x20 <= c < 0x7F or c == 0x0A for c in fr):
                    f.write("frame text " + escape_text(fr) + "\n")
                else:
                    f.write("frame hex " + fr.hex() + "\n")
            for c in e.checks:
                f.write("check " + " ".join(c) + "\n")
            f.write("end\n")


def read(path):
    entries = []
    e = None
    with open(path) as f:
        for n, raw in enumerate(f, 1):
            line = raw.rstrip("\n")
            if not line or line.startswith("#"):
                continue
            word, _, rest = line.partition(" ")
            if word == "message":
                e = Entry(rest)
            elif e is None:
                raise ValueError("%s:%d: '%s' outside a message" % (path, n, word))
            elif word == "expect":
                e.expect = "ok" if rest == "ok" else rest.split(" ", 1)[1]
            elif word == "limits":
                e.limits = tuple(int(x) for x in rest.split())
            elif word == "read":
                t, *sizes = rest.split()
                e.read = (t,) + tuple(int(x) for x in sizes)
            elif word == "frame":
                kind, _, data = rest.partition(" ")
                e.frames.append(bytes.fromhex(data) if kind == "hex" else unescape_text(data))
            elif word == "check":
                # "field KEY VALUE": the value is the rest of the line and may hold spaces.
                head = rest.split(" ", 2) if rest.startswith("field ") else rest.split(" ")
                e.checks.append(head)
            elif word == "end":
                entries.append(e)
                e = None
            else:
                raise ValueError("%s:%d: unknown line '%s'" % (path, n, word))
    return entries


def array_tokens(a):
    if a.dtype.kind == "f":
        return ["%.17g" % v for v in a]
    return [str(int(v)) for v in a]


def same_bits(a, tokens):
    """The decoded array against the check's printed values, bit for bit (NaN as NaN)."""
    if a.size != len(tokens):
        return False
    if a.dtype.kind == "f":
        want = np.array([float(t) for t in tokens], dtype=a.dtype)
        return bool(np.array_equal(a.view(np.uint64), want.view(np.uint64)) or
                    all((np.isnan(x) and np.isnan(y)) or x == y and
                        np.signbit(x) == np.signbit(y) for x, y in zip(a, want)))
    return [int(v) for v in a] == [int(t) for t in tokens]
