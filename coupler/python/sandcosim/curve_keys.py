"""CURVE key folders (`cosim keys DIR`), twin of coupler/transport/src/curve_keys.cpp: a participant reads
its own NAME.key and cosim's cosim.pub (PROTOCOL.md §12)."""

import os
import re

import zmq
import zmq.utils.z85

_LINE = re.compile(r'^\s*([A-Za-z-]+)\s*=\s*"([^"]*)"\s*$')


def _is_key(text):
    if len(text) != 40:
        return False
    try:
        return len(zmq.utils.z85.decode(text.encode("ascii"))) == 32
    except Exception:  # noqa: BLE001 (z85 raises several kinds for a bad character)
        return False


def read_key_file(path):
    """{'public': ..., 'secret': ... or None}; ValueError naming the file and line."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise ValueError("%s: cannot read (make a key folder with `cosim keys DIR`): %s"
                         % (path, e.strerror)) from None
    keys = {"public-key": None, "secret-key": None}
    for number, line in enumerate(lines, 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = _LINE.match(line)
        where = "%s:%d: " % (path, number)
        if not m:
            raise ValueError(where + 'expected public-key = "..." or secret-key = "..."')
        if m.group(1) not in keys:
            raise ValueError(where + "unknown key '%s' (expected public-key or secret-key)"
                             % m.group(1))
        if not _is_key(m.group(2)):
            raise ValueError(where + "%s is not a CURVE key (40 Z85 characters), got %d "
                             "characters" % (m.group(1), len(m.group(2))))
        keys[m.group(1)] = m.group(2)
    if keys["public-key"] is None:
        raise ValueError("%s: no public-key line" % path)
    if keys["secret-key"] is not None and \
            zmq.curve_public(keys["secret-key"].encode()).decode() != keys["public-key"]:
        raise ValueError("%s: its public-key is not the one of its secret-key" % path)
    return {"public": keys["public-key"], "secret": keys["secret-key"]}


def link_curve_settings(folder, name):
    """What participant `name` needs: its pair and cosim's public key."""
    own = read_key_file(os.path.join(folder, name + ".key"))
    if own["secret"] is None:
        raise ValueError("%s: no secret-key line" % os.path.join(folder, name + ".key"))
    server = read_key_file(os.path.join(folder, "cosim.pub"))
    return {"public": own["public"], "secret": own["secret"], "server": server["public"]}
