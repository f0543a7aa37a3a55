"""ZeroMQ transport, twin of coupler/transport/src/transport.cpp: a Hub (cosim's ROUTER, used by tests
and Python cosim-side peers) and a Link (a participant's DEALER with an I/O thread that sends
HEARTBEAT while the solver computes)."""

import math
import os
import threading
import time as _time

import zmq
import zmq.utils.monitor

from .protocol import PROTOCOL_TAG, Limits, Message, ProtocolError, decode, encode

LINGER_MS = 200  # flushes a BYE locally, never holds exit on a dead peer
# From the I/O thread to the caller: the CURVE handshake was refused (no protocol frame starts
# with a NUL byte).
_HANDSHAKE_FAILED = b"\x00handshake-failed"
_IPC_MAX = 107   # sizeof(sockaddr_un::sun_path) - 1 on Linux


class TimeoutError(Exception):  # noqa: A001 (the C++ name; distinct from the builtin)
    """Peer silent past peer_timeout."""


class PeerError(Exception):
    """The peer sent ERROR."""

    def __init__(self, code, text):
        super().__init__(text)
        self.code = code


def check_endpoint(endpoint):
    """ipc://PATH (PATH fits a unix socket) or tcp://HOST:PORT; ValueError otherwise."""
    if endpoint.startswith("ipc://"):
        path = endpoint[6:]
        if not path:
            raise ValueError("endpoint '%s': empty ipc path" % endpoint)
        if len(path.encode()) > _IPC_MAX:
            raise ValueError("endpoint '%s': ipc path of %d bytes is too long for a unix socket "
                             "(at most %d)" % (endpoint, len(path.encode()), _IPC_MAX))
        return
    if endpoint.startswith("tcp://"):
        rest = endpoint[6:]
        host, sep, port = rest.rpartition(":")
        if not sep or not host:
            raise ValueError("endpoint '%s': expected tcp://HOST:PORT" % endpoint)
        if not (port == "*" or (port.isdigit() and port.isascii() and len(port) <= 5
                                and int(port) <= 65535)):
            raise ValueError("endpoint '%s': port '%s' is not 0..65535" % (endpoint, port))
        return
    raise ValueError("endpoint '%s': expected ipc://PATH or tcp://HOST:PORT" % endpoint)


def _set_common(sock, limits):
    sock.setsockopt(zmq.LINGER, LINGER_MS)
    sock.setsockopt(zmq.MAXMSGSIZE, min(limits.max_message_bytes, 2**63 - 1))


def _error_message(sender, code, text):
    e = Message("ERROR", sender)
    e.set("code", code)
    e.set("text", str(text).replace("\n", " "))
    return e


def _is_heartbeat(frames):
    """A well-formed HEARTBEAT. One that only starts like one goes the way of every other
    message, so a malformed one is answered as malformed (PROTOCOL.md §8)."""
    if not (len(frames) == 2 and bytes(frames[0]) == PROTOCOL_TAG
            and bytes(frames[1]).startswith(b"type=HEARTBEAT\n")):
        return False
    try:
        return decode(frames).type == "HEARTBEAT"
    except ProtocolError:
        return False


def _bind_address(endpoint):
    if endpoint.startswith("tcp://") and endpoint.endswith(":0"):
        return endpoint[:-1] + "*"
    return endpoint


class Hub:
    """cosim's side: binds one ROUTER. Peers are named by the `name` field of their HELLO."""

    def __init__(self, endpoint, heartbeat_interval=0.5, peer_timeout=30.0, limits=None,
                 name="cosim"):
        check_endpoint(endpoint)
        self.heartbeat_interval = heartbeat_interval
        self.peer_timeout = peer_timeout
        self.limits = limits or Limits()
        self.name = name
        self._ctx = zmq.Context()
        self._sock = self._ctx.socket(zmq.ROUTER)
        _set_common(self._sock, self.limits)
        self._sock.bind(_bind_address(endpoint))
        self.endpoint = self._sock.getsockopt(zmq.LAST_ENDPOINT).decode()
        self._peers = {}        # identity -> {"name", "heard", "sent"}
        self._identity_of = {}  # name -> identity

    def close(self):
        self._sock.close()
        self._ctx.term()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _label(self, identity):
        p = self._peers.get(identity)
        return p["name"] if p and p["name"] else "#" + identity.hex()

    def _resolve(self, peer):
        if peer in self._identity_of:
            return self._identity_of[peer]
        for identity in self._peers:
            if "#" + identity.hex() == peer:
                return identity
        return None

    def _send_to(self, identity, m):
        self._sock.send_multipart([identity] + encode(m), copy=False)
        self._peers.setdefault(identity, {"name": "", "heard": None, "sent": None})
        self._peers[identity]["sent"] = _time.monotonic()

    def send(self, peer, m):
        identity = self._resolve(peer)
        if identity is None:
            raise ValueError("Hub: no peer named '%s'" % peer)
        self._send_to(identity, m)

    def send_heartbeats(self):
        now = _time.monotonic()
        for identity, p in list(self._peers.items()):
            if p["name"] and (p["sent"] is None or now - p["sent"] >= self.heartbeat_interval):
                self._send_to(identity, Message("HEARTBEAT", self.name))

    def receive(self, timeout):
        """(peer, Message) for the next non-heartbeat message, or None after timeout (s).
        Malformed input is answered with ERROR and returned as an ERROR with source=hub."""
        deadline = _time.monotonic() + timeout
        while True:
            self.send_heartbeats()
            remaining = deadline - _time.monotonic()
            if remaining <= 0 and timeout > 0:
                return None
            wait = max(0.0, min(remaining, self.heartbeat_interval / 2))
            if not self._sock.poll(int(math.ceil(wait * 1000)), zmq.POLLIN):
                if timeout <= 0:
                    return None
                continue
            parts = self._sock.recv_multipart(copy=False)
            identity = bytes(parts[0])
            p = self._peers.setdefault(identity, {"name": "", "heard": None, "sent": None})
            p["heard"] = _time.monotonic()
            frames = [f.buffer for f in parts[1:]]
            if _is_heartbeat(frames):
                continue
            try:
                m = decode(frames, self.limits)
            except ProtocolError as e:
                self._send_to(identity, _error_message(self.name, e.code, e.text))
                report = _error_message(self._label(identity), e.code, e.text)
                report.set("source", "hub")
                return self._label(identity), report
            if m.type == "HEARTBEAT":
                continue
            if m.type == "HELLO" and not p["name"]:
                name = m.fields.get("name", m.sender)
                if name not in self._identity_of:
                    p["name"] = name
                    self._identity_of[name] = identity
            return self._label(identity), m

    def silence(self, peer):
        identity = self._resolve(peer)
        if identity is None or self._peers[identity]["heard"] is None:
            return math.inf
        return _time.monotonic() - self._peers[identity]["heard"]

    def knows(self, peer):
        return peer in self._identity_of

    def peers(self):
        return sorted(self._identity_of)


class Link:
    """A participant's connection to cosim. An I/O thread owns the DEALER; the caller talks to
    it through an inproc pipe. Heartbeats go out whenever nothing was sent for
    heartbeat_interval, from the first message on; receive() raises TimeoutError after
    peer_timeout of silence from cosim."""

    def __init__(self, endpoint, name, role, heartbeat_interval=0.5, peer_timeout=30.0,
                 limits=None, curve=None):
        """curve: {'public', 'secret', 'server'} Z85 keys (curve_keys.link_curve_settings)
        for CurveZMQ, or None."""
        check_endpoint(endpoint)
        self.curve = curve
        self.endpoint = endpoint
        self.name = name
        self.role = role
        self.heartbeat_interval = heartbeat_interval
        self.peer_timeout = peer_timeout
        self.limits = limits or Limits()
        self._ctx = zmq.Context()
        self._pipe = self._ctx.socket(zmq.PAIR)
        self._pipe.setsockopt(zmq.LINGER, 0)
        address = "inproc://scp-link-%x" % id(self)
        self._pipe.bind(address)
        self._last_heard = _time.monotonic()
        self._thread = threading.Thread(target=self._run, args=(address,), daemon=True)
        self._thread.start()
        self._closed = False

    def _run(self, address):
        pipe = self._ctx.socket(zmq.PAIR)
        pipe.setsockopt(zmq.LINGER, 0)
        pipe.connect(address)
        dealer = self._ctx.socket(zmq.DEALER)
        _set_common(dealer, self.limits)
        monitor = None
        if self.curve:
            dealer.curve_serverkey = self.curve["server"].encode()
            dealer.curve_publickey = self.curve["public"].encode()
            dealer.curve_secretkey = self.curve["secret"].encode()
            # A refused handshake otherwise looks like a silent cosim until the peer timeout.
            monitor = dealer.get_monitor_socket(zmq.EVENT_HANDSHAKE_FAILED_AUTH
                                                | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
                                                | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)
        dealer.connect(self.endpoint)
        heartbeat = encode(Message("HEARTBEAT", self.name))
        heartbeats_on = False
        last_sent = _time.monotonic()
        poller = zmq.Poller()
        poller.register(pipe, zmq.POLLIN)
        poller.register(dealer, zmq.POLLIN)
        if monitor is not None:
            poller.register(monitor, zmq.POLLIN)
        while True:
            wait = 0.1
            if heartbeats_on:
                wait = min(wait, max(0.0, last_sent + self.heartbeat_interval - _time.monotonic()))
            events = dict(poller.poll(int(math.ceil(wait * 1000))))
            if pipe in events:
                parts = pipe.recv_multipart(copy=False)
                if bytes(parts[0]) == b"Q":
                    break
                dealer.send_multipart(parts[1:], copy=False)
                last_sent = _time.monotonic()
                heartbeats_on = True
            if monitor is not None and monitor in events:
                event = zmq.utils.monitor.recv_monitor_message(monitor)
                if event["event"] == zmq.EVENT_HANDSHAKE_FAILED_AUTH:
                    text = ("cosim at %s refused the CURVE key of '%s' (status %d): its key "
                            "folder holds no %s.pub of this %s.key"
                            % (self.endpoint, self.name, event["value"], self.name, self.name))
                else:
                    text = ("the CURVE handshake with cosim at %s failed: is cosim.pub the key "
                            "of this cosim, and does it run with coupling.keys?" % self.endpoint)
                pipe.send_multipart([_HANDSHAKE_FAILED, text.encode()])
            if dealer in events:
                parts = dealer.recv_multipart(copy=False)
                self._last_heard = _time.monotonic()
                if not _is_heartbeat([p.buffer for p in parts]):
                    pipe.send_multipart(parts, copy=False)
            if heartbeats_on and _time.monotonic() - last_sent >= self.heartbeat_interval:
                dealer.send_multipart(heartbeat)
                last_sent = _time.monotonic()
        if monitor is not None:
            dealer.disable_monitor()
            monitor.close()
        dealer.close()
        pipe.close()

    def close(self):
        if self._closed:
            return
        self._closed = True
        self._pipe.send(b"Q")
        self._thread.join()
        self._pipe.close()
        self._ctx.term()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def silence(self):
        return _time.monotonic() - self._last_heard

    def send(self, m):
        self.send_frames(encode(m))

    def send_frames(self, frames):
        """Frames as they are, unchecked: for test doubles that send garbage on purpose."""
        self._pipe.send_multipart([b"S"] + list(frames), copy=False)

    def send_error(self, code, text):
        self.send(_error_message(self.name, code, text))

    def receive_for(self, timeout):
        """The next non-heartbeat Message, or None after timeout (s). Raises TimeoutError,
        PeerError (cosim sent ERROR) or ProtocolError (after answering it with ERROR)."""
        deadline = _time.monotonic() + timeout
        while True:
            wait = max(0.0, min(deadline - _time.monotonic(), 0.05))
            if self._pipe.poll(int(math.ceil(wait * 1000)), zmq.POLLIN):
                parts = self._pipe.recv_multipart(copy=False)
                if bytes(parts[0]) == _HANDSHAKE_FAILED:
                    raise PeerError("unauthorised", bytes(parts[1]).decode())
                try:
                    m = decode([p.buffer for p in parts], self.limits)
                except ProtocolError as e:
                    self.send_error(e.code, e.text)
                    raise
                if m.type == "HEARTBEAT":
                    continue
                if m.type == "ERROR":
                    code = m.fields.get("code", "unknown")
                    raise PeerError(code, "'%s' sent ERROR %s: %s"
                                    % (m.sender, code, m.fields.get("text", "")))
                return m
            quiet = self.silence()
            if quiet > self.peer_timeout:
                raise TimeoutError("no message from cosim at %s for %.3f s (peer_timeout %.3f s)%s"
                                   % (self.endpoint, quiet, self.peer_timeout,
                                      ": with CURVE keys, a cosim.pub that is not this cosim's "
                                      "key looks like this" if self.curve else ""))
            if _time.monotonic() >= deadline:
                return None

    def receive(self):
        while True:
            m = self.receive_for(3600.0)
            if m is not None:
                return m

    def handshake(self, capabilities=None):
        """HELLO -> WELCOME (returned); adopts its heartbeat_interval and peer_timeout."""
        hello = Message("HELLO", self.name)
        hello.set("name", self.name)
        hello.set("role", self.role)
        hello.set("protocol", 1)
        hello.set("pid", os.getpid())
        caps = capabilities or {}
        for key in sorted(caps):
            hello.set("capability." + key, str(caps[key]))
        hello.set("capabilities", ",".join(sorted(caps)))
        self.send(hello)
        welcome = self.receive()
        if welcome.type != "WELCOME":
            raise ProtocolError("unexpected", "%s from '%s' where WELCOME was expected"
                                % (welcome.type, welcome.sender))
        if welcome.has("heartbeat_interval"):
            self.heartbeat_interval = welcome.get_f64("heartbeat_interval")
        if welcome.has("peer_timeout"):
            self.peer_timeout = welcome.get_f64("peer_timeout")
        return welcome
