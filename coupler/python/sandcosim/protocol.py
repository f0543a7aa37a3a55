"""Coupling protocol v1: the Message type and its wire codec (ZeroMQ multipart frames).

Frames: b"SCP/1", a UTF-8 header of key=value lines, then one raw little-endian frame per
array. Same checks, same order and the same error codes as coupler/protocol/src/codec.cpp, so both
codecs reject a bad message with the same code (tests/protocol/transcripts/ holds the proof).
"""

import re

import numpy as np

PROTOCOL_TAG = b"SCP/1"
PROTOCOL_VERSION = 1

MESSAGE_TYPES = ("HELLO", "WELCOME", "MESH", "READY", "POROSITY", "PRESSURE", "HEARTBEAT",
                 "ERROR", "BYE")

# Wire dtype name -> numpy dtype (always little-endian).
DTYPES = {"f64": np.dtype("<f8"), "i32": np.dtype("<i4"), "i64": np.dtype("<i8"),
          "u8": np.dtype("u1")}
_DTYPE_NAMES = {v: k for k, v in DTYPES.items()}

RESERVED_KEYS = ("type", "sender", "window", "time", "array")

_KEY = re.compile(r"[A-Za-z0-9_.]+", re.ASCII)
_F64 = re.compile(r"[+-]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|nan)",
                  re.ASCII)
_I64 = re.compile(r"-?[0-9]+", re.ASCII)
_I64_MIN, _I64_MAX = -(2**63), 2**63 - 1


class ProtocolError(Exception):
    """Anything wrong with a message; `code` is the token ERROR carries (PROTOCOL.md §7)."""

    def __init__(self, code, text):
        super().__init__(text)
        self.code = code
        self.text = text


class Limits:
    """What a receiver enforces before it allocates (the C++ defaults)."""

    def __init__(self, max_message_bytes=1 << 30, max_header_bytes=1 << 16, max_arrays=64):
        self.max_message_bytes = max_message_bytes
        self.max_header_bytes = max_header_bytes
        self.max_arrays = max_arrays


def format_f64(v):
    """%.17g: survives text bit for bit; 'inf', '-inf', 'nan' as C prints them."""
    return "%.17g" % float(v)


def parse_f64(s):
    """The strict grammar of PROTOCOL.md (no spaces, '_', hex or 'infinity'); None if not."""
    if not _F64.fullmatch(s):
        return None
    return float(s)


def parse_i64(s):
    if not _I64.fullmatch(s):
        return None
    v = int(s)
    return v if _I64_MIN <= v <= _I64_MAX else None


def is_key(k):
    return bool(_KEY.fullmatch(k))


def fnv1a64(data, seed=14695981039346656037):
    """64-bit FNV-1a over bytes (the mesh hash; same as coupler::fnv1a64)."""
    h = seed
    for b in bytes(data):
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def _quote(v):
    s = "".join("\\n" if c == "\n" else ("?" if ord(c) < 0x20 or ord(c) >= 0x7F else c)
                for c in v[:60])
    return "'" + s + ("..." if len(v) > 60 else "") + "'"


class Message:
    """One protocol message: type, sender, window (-1 outside the loop), time (s), scalar
    fields (text) and named arrays (numpy, in wire order)."""

    def __init__(self, type, sender, window=-1, time=0.0, fields=None, arrays=None):
        self.type = type
        self.sender = sender
        self.window = int(window)
        self.time = float(time)
        self.fields = dict(fields or {})
        self.arrays = []  # [(name, numpy array)], the order of the frames
        for name, value in (arrays or []):
            self.add(name, value)

    def __repr__(self):
        arrays = ", ".join("%s:%s[%d]" % (n, _DTYPE_NAMES[a.dtype], a.size)
                           for n, a in self.arrays)
        return "Message(%s from %s, window %d, time %s, %r, [%s])" % (
            self.type, self.sender, self.window, format_f64(self.time), self.fields, arrays)

    def set(self, key, value):
        if isinstance(value, bool):
            raise TypeError("field %r: booleans have no wire form; use 0/1" % key)
        if isinstance(value, (int, np.integer)):
            self.fields[key] = str(int(value))
        elif isinstance(value, (float, np.floating)):
            self.fields[key] = format_f64(value)
        else:
            self.fields[key] = str(value)

    def has(self, key):
        return key in self.fields

    def get(self, key):
        if key not in self.fields:
            raise ProtocolError("malformed", "%s from '%s': missing field '%s'"
                                % (self.type, self.sender, key))
        return self.fields[key]

    def get_f64(self, key):
        v = parse_f64(self.get(key))
        if v is None:
            raise ProtocolError("malformed", "%s from '%s': field '%s' = %s is not a number"
                                % (self.type, self.sender, key, _quote(self.fields[key])))
        return v

    def get_i64(self, key):
        v = parse_i64(self.get(key))
        if v is None:
            raise ProtocolError("malformed", "%s from '%s': field '%s' = %s is not an integer"
                                % (self.type, self.sender, key, _quote(self.fields[key])))
        return v

    def add(self, name, value, dtype=None):
        """Adds an array; dtype is a wire name (f64|i32|i64|u8) or taken from the value."""
        a = np.asarray(value)
        if dtype is not None:
            a = a.astype(DTYPES[dtype])
        elif a.dtype.newbyteorder("<") in _DTYPE_NAMES:
            a = a.astype(a.dtype.newbyteorder("<"))
        else:
            raise ProtocolError("bad_array", "array '%s': dtype %s has no wire form" % (name, a.dtype))
        self.arrays.append((name, np.ascontiguousarray(a.reshape(-1))))

    def find_array(self, name):
        for n, a in self.arrays:
            if n == name:
                return a
        return None

    def array(self, name, dtype=None):
        """The array `name`; ProtocolError(bad_array) when absent or (with dtype) of another
        dtype."""
        a = self.find_array(name)
        if a is None:
            raise ProtocolError("bad_array", "%s from '%s': no array '%s'"
                                % (self.type, self.sender, name))
        if dtype is not None and a.dtype != DTYPES[dtype]:
            raise ProtocolError("bad_array", "array '%s' is %s, expected %s"
                                % (name, _DTYPE_NAMES[a.dtype], dtype))
        return a


def _check_value(key, value):
    if not is_key(key):
        raise ProtocolError("malformed", "header key %s is not [A-Za-z0-9_.]+" % _quote(key))
    if "\n" in value:
        raise ProtocolError("malformed", "header value of '%s' contains a newline" % key)


def encode(m):
    """Frames (list of bytes) in wire order, canonical: type, sender, window, time, the array
    lines, then the fields sorted by key."""
    if not m.sender or "\n" in m.sender:
        raise ProtocolError("malformed", "sender %s is empty or not one line" % _quote(m.sender))
    if m.type not in MESSAGE_TYPES:
        raise ProtocolError("malformed", "unknown message type %s" % _quote(str(m.type)))
    if not np.isfinite(m.time):
        raise ProtocolError("non_finite", "message time %s is not finite" % format_f64(m.time))
    if m.window < -1:
        raise ProtocolError("out_of_range", "window %d is below -1" % m.window)
    lines = ["type=" + m.type, "sender=" + m.sender, "window=%d" % m.window,
             "time=" + format_f64(m.time)]
    names = set()
    for name, a in m.arrays:
        if not is_key(name):
            raise ProtocolError("bad_array", "array name %s is not [A-Za-z0-9_.]+" % _quote(name))
        if name in names:
            raise ProtocolError("bad_array", "array '%s' appears twice" % name)
        names.add(name)
        lines.append("array=%s %s %d" % (name, _DTYPE_NAMES[a.dtype], a.size))
    for key in sorted(m.fields):
        if key in RESERVED_KEYS:
            raise ProtocolError("malformed", "field '%s' is a reserved header key" % key)
        _check_value(key, m.fields[key])
        lines.append(key + "=" + m.fields[key])
    header = ("\n".join(lines) + "\n").encode("utf-8")
    return [PROTOCOL_TAG, header] + [a.tobytes() for _, a in m.arrays]


def decode(frames, limits=None):
    """Parses and checks frames (a list of bytes-like); raises ProtocolError with the code of
    the first problem, in the order coupler/PROTOCOL.md §7 gives."""
    limits = limits or Limits()
    frames = [bytes(f) for f in frames]
    # 1. Envelope.
    if len(frames) < 2:
        raise ProtocolError("malformed", "a message has at least 2 frames (tag, header), got %d"
                            % len(frames))
    total = sum(len(f) for f in frames)
    if total > limits.max_message_bytes:
        raise ProtocolError("oversize", "message of %d bytes exceeds the limit of %d"
                            % (total, limits.max_message_bytes))
    if frames[0] != PROTOCOL_TAG:
        raise ProtocolError("bad_version", "protocol tag %s, expected 'SCP/1'"
                            % _quote(frames[0].decode("latin-1")))
    raw = frames[1]
    if len(raw) > limits.max_header_bytes:
        raise ProtocolError("oversize", "header of %d bytes exceeds the limit of %d"
                            % (len(raw), limits.max_header_bytes))
    # 2. Header lines.
    try:
        header = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ProtocolError("malformed", "header is not UTF-8") from None
    if not header.endswith("\n"):
        raise ProtocolError("malformed", "header does not end with a newline")
    m = Message("HEARTBEAT", "?")
    seen = set()
    specs = []
    names = set()
    for n, line in enumerate(header[:-1].split("\n")):
        where = "header line %d" % (n + 1)
        if "=" not in line:
            raise ProtocolError("malformed", "%s %s is not key=value" % (where, _quote(line)))
        key, value = line.split("=", 1)
        if not is_key(key):
            raise ProtocolError("malformed", "%s: key %s is not [A-Za-z0-9_.]+"
                                % (where, _quote(key)))
        if key in ("type", "sender", "window", "time"):
            if key in seen:
                raise ProtocolError("malformed", "%s: '%s' appears twice" % (where, key))
            seen.add(key)
        if key == "type":
            if value not in MESSAGE_TYPES:
                raise ProtocolError("malformed", "%s: unknown message type %s"
                                    % (where, _quote(value)))
            m.type = value
        elif key == "sender":
            if not value:
                raise ProtocolError("malformed", "%s: empty sender" % where)
            m.sender = value
        elif key == "window":
            w = parse_i64(value)
            if w is None:
                raise ProtocolError("malformed", "%s: window %s is not an integer"
                                    % (where, _quote(value)))
            if w < -1:
                raise ProtocolError("out_of_range", "%s: window %s is below -1" % (where, value))
            m.window = w
        elif key == "time":
            t = parse_f64(value)
            if t is None:
                raise ProtocolError("malformed", "%s: time %s is not a number"
                                    % (where, _quote(value)))
            if not np.isfinite(t):
                raise ProtocolError("non_finite", "%s: time %s is not finite" % (where, value))
            m.time = t
        elif key == "array":
            parts = value.split(" ")
            if len(parts) != 3:
                raise ProtocolError("malformed", "%s: array %s is not 'NAME DTYPE COUNT'"
                                    % (where, _quote(value)))
            name, dtype, count = parts
            if not is_key(name):
                raise ProtocolError("malformed", "%s: array name %s is not [A-Za-z0-9_.]+"
                                    % (where, _quote(name)))
            if dtype not in DTYPES:
                raise ProtocolError("bad_array", "%s: array '%s' has unknown dtype %s "
                                    "(f64|i32|i64|u8)" % (where, name, _quote(dtype)))
            c = parse_i64(count)
            if c is None or c < 0 or count.startswith("-"):
                raise ProtocolError("malformed", "%s: array '%s' count %s is not a "
                                    "non-negative integer" % (where, name, _quote(count)))
            if name in names:
                raise ProtocolError("bad_array", "%s: array '%s' appears twice" % (where, name))
            names.add(name)
            if len(specs) + 1 > limits.max_arrays:
                raise ProtocolError("oversize", "more than %d arrays in one message"
                                    % limits.max_arrays)
            size = DTYPES[dtype].itemsize
            if c > limits.max_message_bytes // size:
                raise ProtocolError("oversize", "%s: array '%s' of %s elements exceeds the "
                                    "limit of %d bytes" % (where, name, count,
                                                           limits.max_message_bytes))
            specs.append((name, dtype, c))
        else:
            if key in m.fields:
                raise ProtocolError("malformed", "%s: '%s' appears twice" % (where, key))
            m.fields[key] = value
    for key in ("type", "sender", "window", "time"):
        if key not in seen:
            raise ProtocolError("malformed", "header has no '%s' line" % key)
    # 3. Array frames against the header.
    if len(frames) - 2 != len(specs):
        raise ProtocolError("bad_array", "%s from '%s': header lists %d arrays, message has %d "
                            "array frames" % (m.type, m.sender, len(specs), len(frames) - 2))
    for (name, dtype, count), f in zip(specs, frames[2:]):
        want = count * DTYPES[dtype].itemsize
        if len(f) != want:
            raise ProtocolError("length_mismatch", "%s from '%s': array '%s' declares %d %s "
                                "(%d bytes), frame has %d bytes"
                                % (m.type, m.sender, name, count, dtype, want, len(f)))
    for (name, dtype, count), f in zip(specs, frames[2:]):
        m.arrays.append((name, np.frombuffer(f, dtype=DTYPES[dtype]).copy()))
    return m
