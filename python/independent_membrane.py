#!/usr/bin/python3
"""An independent membrane participant (role membrane/0) of the plexus coupling protocol 1.2.

Written from docs/protocol.md, docs/conformance.md, docs/replace_membrane.md, docs/scenes.md,
docs/output.md and the golden byte files alone: it shares no code with plexus's C++ nor with
python/plexus_protocol.py or python/spring_membrane.py (docs/replace_membrane.md, "An independent
participant"). Its codec (class Message, encode(), decode()) is its own and is checked byte for
byte against tests/protocol/golden/ by tests/protocol/test_independent_codec.py.

Physics (deliberately simple): linear springs along the mesh edges at their reference lengths,
k = 4 Gs/sqrt(3) with Gs = ks/3, explicit update X += u dt. Cells come from the WELCOME's
reference meshes (protocol 1.2, section 4.1.2) or, without them, from [[cells]] shape = "sphere"
(icosphere of 10*4^s + 2 nodes).

Run: /usr/bin/python3 python/independent_membrane.py --connect ENDPOINT [--connect-timeout S]
"""

import argparse
import math
import os
import struct
import sys
import time

import numpy as np
import zmq
import zmq.utils.monitor

try:
    import tomllib
except ImportError:  # pragma: no cover - Debian 12 has Python 3.11
    tomllib = None

VERSION_MAJOR = 1
VERSION_MINOR = 3  # 1.3 adds only the fluid's reference meshes (docs/protocol.md 7): nothing for a membrane
SOFTWARE_VERSION = "independent-membrane 0.1 (python, written from docs/protocol.md)"
MAGIC = b"PLXS"
HEADER = struct.Struct("<4sHHHHIQQQdd")
assert HEADER.size == 56
MAX_FRAME = 1 << 30
MAX_FIELDS = 64

TYPES = {1: "HELLO", 2: "WELCOME", 3: "CONFIG", 4: "STEP", 5: "POSITIONS_FORCES", 6: "VELOCITIES",
         7: "STEP_DONE", 8: "CHECKPOINT", 9: "CHECKPOINT_DONE", 10: "OUTPUT", 11: "OUTPUT_DONE",
         12: "ERROR", 13: "ABORT", 14: "BYE"}
CODES = {v: k for k, v in TYPES.items()}
DTYPES = {1: ("<f8", 8), 2: ("<i8", 8), 3: ("u1", 1)}
TAG_INT, TAG_REAL, TAG_TEXT, TAG_BYTES, TAG_BOOL = 1, 2, 3, 4, 5

# Fields each type must carry (section 4): name -> (dtype, components, unit); None: any (attachments).
REQUIRED_FIELDS = {
    "POSITIONS_FORCES": {"positions": (1, 3, "m"), "forces": (1, 3, "N")},
    "VELOCITIES": {"velocities": (1, 3, "m/s")},
}


# ----------------------------------------------------------------------------------------------
# Codec (sections 3, 5, 6)
# ----------------------------------------------------------------------------------------------

class ProtocolError(Exception):
    """A refused message. trusted: the header could be trusted (advances the expected sequence)."""

    def __init__(self, fault, expected, got, message_type="unknown", trusted=False, header=None):
        super().__init__(f"{fault}: expected {expected}, got {got}")
        self.fault, self.expected, self.got = fault, expected, got
        self.message_type, self.trusted, self.header = message_type, trusted, header


class Field:
    def __init__(self, name, dtype, components, count, unit, data):
        self.name, self.dtype, self.components, self.count, self.unit = name, dtype, components, count, unit
        self.data = data  # bytes (exactly count*components*size)

    def array(self):
        fmt, _ = DTYPES[self.dtype]
        a = np.frombuffer(bytes(self.data), dtype=fmt).copy()  # copy: aligned storage (3.4)
        return a.reshape(self.count, self.components) if self.components > 1 else a


class Message:
    def __init__(self, mtype, session=0, sequence=0, step=0, t=0.0, dt=0.0, fields=None, entries=None,
                 major=VERSION_MAJOR, minor=VERSION_MINOR, flags=0):
        self.type = mtype            # name, e.g. "STEP", or int code for unknown ones
        self.session, self.sequence, self.step, self.t, self.dt = session, sequence, step, t, dt
        self.fields = fields or []   # list of Field
        self.entries = entries or []  # list of (key, tag, value), in the sender's order
        self.major, self.minor, self.flags = major, minor, flags

    # map access
    def get(self, key, default=None):
        for k, _, v in self.entries:
            if k == key:
                return v
        return default

    def tag(self, key):
        for k, tg, _ in self.entries:
            if k == key:
                return tg
        return None

    def field(self, name):
        for f in self.fields:
            if f.name == name:
                return f
        return None

    @property
    def type_name(self):
        return self.type if isinstance(self.type, str) else f"type {self.type}"


def _tag_of(value):
    if isinstance(value, bool):
        return TAG_BOOL
    if isinstance(value, int):
        return TAG_INT
    if isinstance(value, float):
        return TAG_REAL
    if isinstance(value, str):
        return TAG_TEXT
    if isinstance(value, (bytes, bytearray)):
        return TAG_BYTES
    raise TypeError(f"no tag for {type(value)}")


def entries_of(pairs):
    """[(key, value)] -> [(key, tag, value)], the tag from the Python type (bool before int)."""
    return [(k, _tag_of(v), v) for k, v in pairs]


def _str16(s):
    b = s.encode("utf-8")
    return struct.pack("<H", len(b)) + b


def encode(msg):
    """Message -> list of frames (bytes); deterministic."""
    code = msg.type if isinstance(msg.type, int) else CODES[msg.type]
    h = HEADER.pack(MAGIC, msg.major, msg.minor, code, msg.flags, len(msg.fields), msg.session,
                    msg.sequence, msg.step, float(msg.t), float(msg.dt))
    f1 = bytearray()
    for f in msg.fields:
        f1 += _str16(f.name) + struct.pack("<BIQ", f.dtype, f.components, f.count) + _str16(f.unit)
    f1 += struct.pack("<I", len(msg.entries))
    for key, tag, value in msg.entries:
        f1 += _str16(key) + struct.pack("<B", tag)
        if tag == TAG_INT:
            f1 += struct.pack("<q", value)
        elif tag == TAG_REAL:
            f1 += struct.pack("<d", value)
        elif tag == TAG_TEXT:
            b = value.encode("utf-8")
            f1 += struct.pack("<I", len(b)) + b
        elif tag == TAG_BYTES:
            f1 += struct.pack("<I", len(value)) + bytes(value)
        elif tag == TAG_BOOL:
            f1 += struct.pack("<B", 1 if value else 0)
        else:
            raise ValueError(f"unknown tag {tag}")
    return [h, bytes(f1)] + [bytes(f.data) for f in msg.fields]


def field_of(name, array, unit, dtype=1):
    a = np.ascontiguousarray(array)
    comps = 1 if a.ndim == 1 else a.shape[1]
    fmt, _ = DTYPES[dtype]
    return Field(name, dtype, comps, a.shape[0], unit, a.astype(fmt, copy=False).tobytes())


class _Reader:
    def __init__(self, buf, what):
        self.buf, self.pos, self.what = buf, 0, what

    def take(self, n):
        if self.pos + n > len(self.buf):
            raise ProtocolError("truncated", f"{n} more bytes of {self.what}",
                                f"{len(self.buf) - self.pos} bytes left")
        b = self.buf[self.pos:self.pos + n]
        self.pos += n
        return b

    def unpack(self, fmt):
        s = struct.Struct(fmt)
        return s.unpack(self.take(s.size))

    def str16(self):
        (n,) = self.unpack("<H")
        return bytes(self.take(n)).decode("utf-8", errors="replace")


def decode(frames, limit=MAX_FRAME):
    """list of frames -> Message, or ProtocolError with the fault of section 6."""
    frames = [bytes(f) if not isinstance(f, (bytes, bytearray, memoryview)) else f for f in frames]
    if not frames:
        raise ProtocolError("frame_count", "at least 2 frames", "0 frames")
    for i, f in enumerate(frames):
        if len(f) > limit:
            raise ProtocolError("oversized", f"frames of at most {limit} bytes", f"frame {i} of {len(f)} bytes")
    h = frames[0]
    if len(h) < 4 or bytes(h[:4]) != MAGIC:
        if len(h) >= 4 or bytes(h[:len(h)]) != MAGIC[:len(h)]:
            raise ProtocolError("bad_magic", "PLXS", repr(bytes(h[:4])))
    if len(h) < HEADER.size:
        raise ProtocolError("truncated", "a header of 56 bytes", f"{len(h)} bytes")
    if len(h) > HEADER.size:
        raise ProtocolError("oversized", "a header of 56 bytes", f"{len(h)} bytes")
    _, major, minor, code, flags, nfields, session, seq, step, t, dt = HEADER.unpack(bytes(h))
    hdr = dict(major=major, minor=minor, code=code, session=session, sequence=seq, step=step, t=t, dt=dt)
    if major != VERSION_MAJOR:
        raise ProtocolError("major_mismatch", f"protocol {VERSION_MAJOR}.x (this build speaks "
                            f"{VERSION_MAJOR}.{VERSION_MINOR})", f"protocol {major}.{minor}",
                            TYPES.get(code, f"type {code}"), header=hdr)
    if code not in TYPES:
        raise ProtocolError("unknown_type", "a type code of section 4 (1 to 14)", f"type {code}",
                            f"type {code}", header=hdr)
    name = TYPES[code]
    if nfields > MAX_FIELDS:
        raise ProtocolError("oversized", f"at most {MAX_FIELDS} fields", f"{nfields} fields", name, header=hdr)
    if len(frames) != 2 + nfields:
        raise ProtocolError("frame_count", f"{2 + nfields} frames (field count {nfields})",
                            f"{len(frames)} frames", name, header=hdr)
    r = _Reader(memoryview(bytes(frames[1])), "frame 1")
    fields = []
    try:
        for i in range(nfields):
            fname = r.str16()
            dtype, comps, count = r.unpack("<BIQ")
            unit = r.str16()
            if dtype not in DTYPES:
                raise ProtocolError("field_mismatch", "dtype 1, 2 or 3", f"dtype {dtype} for field {fname}", name)
            if comps < 1:
                raise ProtocolError("field_mismatch", "components >= 1", f"{comps} for field {fname}", name)
            size = count * comps * DTYPES[dtype][1]
            if size > limit:
                raise ProtocolError("oversized", f"payloads of at most {limit} bytes",
                                    f"{size} bytes for field {fname}", name)
            payload = frames[2 + i]
            if len(payload) != size:
                raise ProtocolError("field_mismatch", f"{size} bytes for field {fname} ({count} x {comps})",
                                    f"{len(payload)} bytes", name)
            fields.append(Field(fname, dtype, comps, count, unit, payload))
        (nentries,) = r.unpack("<I")
        entries = []
        for _ in range(nentries):
            key = r.str16()
            (tag,) = r.unpack("<B")
            if tag == TAG_INT:
                (v,) = r.unpack("<q")
            elif tag == TAG_REAL:
                (v,) = r.unpack("<d")
            elif tag == TAG_TEXT:
                (n,) = r.unpack("<I")
                v = bytes(r.take(n)).decode("utf-8", errors="replace")
            elif tag == TAG_BYTES:
                (n,) = r.unpack("<I")
                v = bytes(r.take(n))
            elif tag == TAG_BOOL:
                (b,) = r.unpack("<B")
                if b not in (0, 1):
                    raise ProtocolError("bad_map", "boolean 0 or 1", f"{b} for key {key}", name)
                v = bool(b)
            else:
                raise ProtocolError("bad_map", "value tag 1 to 5", f"tag {tag} for key {key}", name)
            entries.append((key, tag, v))
        if r.pos != len(r.buf):
            raise ProtocolError("bad_map", "frame 1 ending after the map",
                                f"{len(r.buf) - r.pos} bytes after it", name)
    except ProtocolError as e:
        e.message_type, e.header = name, hdr
        raise
    return Message(name, session, seq, step, t, dt, fields, entries, major, minor, flags)


def read_golden(path):
    """A golden file: frames, each a u32 little-endian length followed by its bytes (section 9)."""
    with open(path, "rb") as fh:
        data = fh.read()
    frames, pos = [], 0
    while pos < len(data):
        (n,) = struct.unpack_from("<I", data, pos)
        frames.append(data[pos + 4:pos + 4 + n])
        pos += 4 + n
    return frames


def write_golden(frames):
    return b"".join(struct.pack("<I", len(f)) + bytes(f) for f in frames)


# ----------------------------------------------------------------------------------------------
# Configuration (section 4.1.3)
# ----------------------------------------------------------------------------------------------

ROLE_SECTIONS = {"membrane", "cells", "loads", "fluid", "domain", "output", "time", "contact"}
_PREFIX = {"p": 1e-12, "n": 1e-9, "u": 1e-6, "µ": 1e-6, "μ": 1e-6, "m": 1e-3, "c": 1e-2, "k": 1e3}
# symbol -> (factor, dimension (m, kg, s))
_SYMBOL = {"m": (1.0, (1, 0, 0)), "g": (1e-3, (0, 1, 0)), "s": (1.0, (0, 0, 1)),
           "N": (1.0, (1, 1, -2)), "Pa": (1.0, (-1, 1, -2)), "J": (1.0, (2, 1, -2)),
           "Hz": (1.0, (0, 0, -1)), "rad": (1.0, (0, 0, 0)), "deg": (math.pi / 180, (0, 0, 0))}
DIM_LENGTH, DIM_TENSION, DIM_ENERGY = (1, 0, 0), (0, 1, -2), (2, 1, -2)


class ConfigError(Exception):
    pass


def _factor(tok):
    power = 1
    if "^" in tok:
        tok, p = tok.split("^", 1)
        power = int(p)
    if tok == "1":
        return 1.0, (0, 0, 0)
    if tok in _SYMBOL:
        f, d = _SYMBOL[tok]
    elif tok[:1] in _PREFIX and tok[1:] in _SYMBOL:
        f, d = _SYMBOL[tok[1:]]
        f *= _PREFIX[tok[:1]]
    else:
        raise ConfigError(f"unknown unit {tok!r}")
    return f ** power, tuple(x * power for x in d)


def quantity(text, dim, key):
    """'0.5 um' -> 5e-7, checking the dimension (section 4.1.3, "Quantities")."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        if dim == (0, 0, 0):
            return float(text)
        raise ConfigError(f"{key}: a quantity is a string with a unit, got {text!r}")
    if not isinstance(text, str):
        raise ConfigError(f"{key}: expected a quantity string, got {text!r}")
    s = text.strip()
    parts = s.split(None, 1)
    if not parts:
        raise ConfigError(f"{key}: empty quantity")
    try:
        if parts[0].startswith("+"):
            raise ValueError
        value = float(parts[0])
    except ValueError:
        raise ConfigError(f"{key}: {text!r} does not start with a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"{key}: {text!r} is not finite")
    scale, d = 1.0, [0, 0, 0]
    if len(parts) == 2:
        unit = parts[1].strip()
        toks, ops, cur = [], [], ""
        op = "*"
        for ch in unit:
            if ch in "*/ ":
                if cur:
                    toks.append(cur)
                    ops.append(op)
                    cur = ""
                    op = "*"
                if ch == "/":
                    op = "/"
            else:
                cur += ch
        if cur:
            toks.append(cur)
            ops.append(op)
        for tok, o in zip(toks, ops):
            f, fd = _factor(tok)
            sign = 1 if o == "*" else -1
            scale *= f if sign > 0 else 1.0 / f
            for i in range(3):
                d[i] += sign * fd[i]
    if tuple(d) != dim:
        raise ConfigError(f"{key}: {text!r} has not the dimension {dim} (m, kg, s)")
    return value * scale


def parse_config(text):
    if tomllib is None:
        raise ConfigError("no TOML reader (Python >= 3.11 needed)")
    try:
        cfg = tomllib.loads(text)
    except Exception as e:  # noqa: BLE001 - any parse failure is "not TOML"
        raise ValueError(f"not TOML: {e}") from None
    return cfg


# ----------------------------------------------------------------------------------------------
# Meshes
# ----------------------------------------------------------------------------------------------

def icosphere(subdivisions):
    """Unit icosphere of 10*4^s + 2 nodes, triangles counter-clockwise seen from outside."""
    p = (1 + 5 ** 0.5) / 2
    v = [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p), (0, -1, -p), (0, 1, -p),
         (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)]
    verts = [np.array(x, float) / np.linalg.norm(x) for x in v]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
             (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache, new = {}, []

        def mid(a, b):
            k = (min(a, b), max(a, b))
            if k not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[k] = len(verts) - 1
            return cache[k]
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    X = np.array(verts)
    T = np.array(faces, dtype=np.int64)
    # orient outward
    for i, (a, b, c) in enumerate(T):
        n = np.cross(X[b] - X[a], X[c] - X[a])
        if np.dot(n, X[a] + X[b] + X[c]) < 0:
            T[i] = (a, c, b)
    return X, T


PLY_HEADER = ("ply\nformat ascii 1.0\n"
              "comment plexus membrane mesh: lengths in metres, triangles counter-clockwise seen from outside\n"
              "element vertex {n}\nproperty double x\nproperty double y\nproperty double z\n"
              "element face {m}\nproperty list uchar int vertex_indices\nend_header\n")


def parse_ply(data):
    """The ASCII PLY of section 4.1.2 -> (X, T); ValueError naming what is wrong."""
    try:
        text = bytes(data).decode("ascii")
    except UnicodeDecodeError:
        raise ValueError("not ASCII PLY") from None
    lines = text.split("\n")
    if not lines or lines[0] != "ply":
        raise ValueError("not PLY (first line is not 'ply')")
    try:
        end = lines.index("end_header")
    except ValueError:
        raise ValueError("truncated: no end_header") from None
    n = m = None
    for ln in lines[1:end]:
        w = ln.split()
        if len(w) == 3 and w[:2] == ["element", "vertex"]:
            n = int(w[2])
        if len(w) == 3 and w[:2] == ["element", "face"]:
            m = int(w[2])
    if n is None or m is None or n < 4 or m < 4:
        raise ValueError("header without element vertex/face counts")
    expected = PLY_HEADER.format(n=n, m=m).split("\n")[:-1]
    if lines[:end + 1] != expected:
        raise ValueError("header differs from docs/protocol.md 4.1.2")
    body = [ln for ln in lines[end + 1:]]
    if body and body[-1] == "":
        body = body[:-1]
    if len(body) < n + m:
        raise ValueError(f"truncated: {len(body)} lines after the header, {n + m} expected")
    if len(body) > n + m:
        raise ValueError(f"{len(body) - n - m} lines after the last triangle")
    X = np.empty((n, 3))
    for i in range(n):
        w = body[i].split()
        if len(w) != 3:
            raise ValueError(f"node {i}: expected 3 numbers, got {body[i]!r}")
        X[i] = [float(x) for x in w]
    if not np.all(np.isfinite(X)):
        raise ValueError("a non-finite node")
    T = np.empty((m, 3), dtype=np.int64)
    for j in range(m):
        w = body[n + j].split()
        if len(w) != 4 or w[0] != "3":
            raise ValueError(f"triangle {j}: expected '3 a b c', got {body[n + j]!r}")
        T[j] = [int(x) for x in w[1:]]
    if T.min() < 0 or T.max() >= n:
        raise ValueError("an index out of range")
    # closed two-manifold: every directed edge once, its reverse once
    edges = {}
    for a, b, c in T:
        for e in ((a, b), (b, c), (c, a)):
            edges[e] = edges.get(e, 0) + 1
    for (a, b), k in edges.items():
        if k != 1 or edges.get((b, a)) != 1:
            raise ValueError(f"open or not two-manifold at edge ({a}, {b})")
    if signed_volume(X, T) <= 0:
        raise ValueError("inward (negative volume)")
    return X, T


def signed_volume(X, T):
    a, b, c = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def surface_area(X, T):
    a, b, c = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def edges_of(T):
    e = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


class Cell:
    def __init__(self, cid, X, T, k):
        self.id, self.X, self.T, self.k = cid, X.copy(), T, k
        self.E = edges_of(T)
        self.L0 = np.linalg.norm(X[self.E[:, 1]] - X[self.E[:, 0]], axis=1)

    def forces(self, X):
        d = X[self.E[:, 1]] - X[self.E[:, 0]]
        L = np.linalg.norm(d, axis=1)
        f = (self.k * (L - self.L0) / L)[:, None] * d  # pulls node 0 towards node 1 when stretched
        F = np.zeros_like(X)
        np.add.at(F, self.E[:, 0], f)
        np.add.at(F, self.E[:, 1], -f)
        return F


# ----------------------------------------------------------------------------------------------
# The participant
# ----------------------------------------------------------------------------------------------

class Exit(Exception):
    def __init__(self, code, text):
        super().__init__(text)
        self.code, self.text = code, text


def log(text):
    print(f"[independent membrane] {text}", file=sys.stderr, flush=True)


def plain_name(name):
    return (name not in ("", ".", "..") and "/" not in name and "\\" not in name
            and not any(ord(ch) < 0x20 or ord(ch) == 0x7f for ch in name))


def attachment_name_ok(name):
    return name != "" and not name.startswith("/") and all(plain_name(p) for p in name.split("/"))


def normal_positive(x):
    return math.isfinite(x) and x >= sys.float_info.min


class Participant:
    def __init__(self, args):
        self.args = args
        self.role = args.role
        self.ctx = zmq.Context()
        self.sock = self.ctx.socket(zmq.DEALER)
        self.sock.setsockopt(zmq.ROUTING_ID, self.role.encode())
        hb = int(args.heartbeat * 1000)
        self.sock.setsockopt(zmq.HEARTBEAT_IVL, hb)
        self.sock.setsockopt(zmq.HEARTBEAT_TIMEOUT, 3 * hb)
        self.sock.setsockopt(zmq.HEARTBEAT_TTL, 3 * hb)
        self.sock.setsockopt(zmq.LINGER, 1000)
        if args.server_key:
            # CURVE (section 8): the coupler's public key, and our secret key (--curve-key, a key
            # file of one Z85 line, as plexus-conform passes it); the public key follows from it.
            if args.curve_key:
                sec = read_key(args.curve_key)
                pub = zmq.curve_public(sec)
            else:
                pub, sec = zmq.curve_keypair()
                log("no --curve-key: using a fresh CURVE key pair")
            self.sock.setsockopt(zmq.CURVE_SERVERKEY, read_key(args.server_key))
            self.sock.setsockopt(zmq.CURVE_PUBLICKEY, pub)
            self.sock.setsockopt(zmq.CURVE_SECRETKEY, sec)
        self.monitor = self.sock.get_monitor_socket(zmq.EVENT_DISCONNECTED | zmq.EVENT_HANDSHAKE_FAILED_AUTH
                                                    | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL)
        self.sock.connect(args.connect)
        self.poller = zmq.Poller()
        self.poller.register(self.sock, zmq.POLLIN)
        self.poller.register(self.monitor, zmq.POLLIN)
        self.session = 0
        self.tx_seq = 0
        self.rx_expected = 0
        self.last_step = 0
        self.received_any = False
        self.errored = False       # sent or received an ERROR: wait for ABORT
        self.streamed = False
        self.cells = []
        self.X = None
        self.dx = None
        self.step_state = None     # (n, t, dt) of the STEP in progress awaiting VELOCITIES
        self.t0 = None
        self.compute = 0.0
        self.restart_dir = None
        self.run_directory = None
        self.restart_pending = False
        self.output_cells = False
        self.membrane_only = False

    # --- sending ---
    def send(self, mtype, entries=(), fields=(), step=0, t=0.0, dt=0.0):
        msg = Message(mtype, self.session, self.tx_seq, step, t, dt, list(fields), entries_of(entries))
        self.tx_seq += 1
        self.sock.send_multipart(encode(msg), copy=False)

    def send_error(self, fault, message_type, expected, got, reason=None):
        reason = reason or (f"{self.role} refused {message_type} from coupler ({fault}): "
                            f"expected {expected}, got {got}")
        log(f"sending ERROR: {reason}")
        self.send("ERROR", [("origin", self.role), ("peer", "coupler"), ("fault", fault),
                            ("message_type", message_type), ("expected", expected), ("got", got),
                            ("reason", reason)])
        self.errored = True
        return reason

    def abort(self, reason):
        log(f"sending ABORT: {reason}")
        self.send("ABORT", [("origin", self.role), ("reason", reason)])
        raise Exit(1, f"{self.role} aborted: {reason}")

    # --- receiving ---
    def receive(self, timeout_s, what):
        """Next decoded, sequence-checked message; None for a refused one (ERROR already sent)."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise Exit(1, f"coupler lost: no {what} within {timeout_s:g} s "
                              f"(last seen at step {self.last_step})")
            events = dict(self.poller.poll(min(left, 0.5) * 1000))
            if self.monitor in events:
                ev = zmq.utils.monitor.recv_monitor_message(self.monitor)
                if ev["event"] == zmq.EVENT_HANDSHAKE_FAILED_AUTH:
                    raise Exit(1, "coupler refused the CURVE handshake (authentication refused)")
                if ev["event"] == zmq.EVENT_DISCONNECTED and self.received_any:
                    raise Exit(1, f"peer lost: coupler (last seen at step {self.last_step}): disconnected "
                                  "or its heartbeats stopped")
            if self.sock in events:
                frames = self.sock.recv_multipart(copy=True)
                self.received_any = True
                msg = self.check(frames)
                if msg is not None or self.errored:
                    return msg

    def check(self, frames):
        try:
            msg = decode(frames)
        except ProtocolError as e:
            hdr = e.header or {}
            if e.fault == "major_mismatch" and self.session == 0:
                # a WELCOME of another major: refuse and exit (4.1)
                self.send_error(e.fault, e.message_type, e.expected, e.got)
                raise Exit(1, f"coupler speaks another major: {e.expected}, got {e.got}")
            if self.errored:
                return None
            self.send_error(e.fault, e.message_type, e.expected, e.got)
            _ = hdr
            return None
        if self.session == 0:
            # before WELCOME: only WELCOME, ERROR, ABORT make sense
            if msg.type in ("ERROR", "ABORT"):
                return msg
            if msg.type == "WELCOME":
                if msg.session == 0:
                    self.send_error("wrong_session", "WELCOME", "a session id other than 0",
                                    "session 0",
                                    f"{self.role} refused WELCOME from coupler (wrong_session): "
                                    "session 0 (the session of a HELLO) would turn the session checks off")
                    raise Exit(1, "refused a WELCOME of session 0")
                if msg.sequence != self.rx_expected:
                    log(f"WELCOME has sequence {msg.sequence}, expected {self.rx_expected}; accepted")
                self.rx_expected = msg.sequence + 1
                return msg
            self.send_error("unexpected_type", msg.type_name, "WELCOME", msg.type_name)
            return None
        if msg.session != self.session:
            if self.errored:
                return None
            self.send_error("wrong_session", msg.type_name, f"session {self.session:#x}",
                            f"session {msg.session:#x}")
            return None
        if msg.type == "ABORT":  # whatever its sequence number (5)
            self.rx_expected = msg.sequence + 1
            return msg
        if msg.sequence != self.rx_expected:
            exp = self.rx_expected
            self.rx_expected = msg.sequence + 1
            if self.errored:
                return None
            self.send_error("out_of_order", msg.type_name, f"sequence {exp}", f"sequence {msg.sequence}")
            return None
        self.rx_expected += 1
        return msg

    # --- handshake ---
    def run(self):
        caps = "checkpoint\noutput\nstreamed_steps"
        self.send("HELLO", [("role", self.role), ("protocol_major", VERSION_MAJOR),
                            ("protocol_minor", VERSION_MINOR), ("software_version", SOFTWARE_VERSION),
                            ("capabilities", caps)])
        while True:
            msg = self.receive(self.args.connect_timeout, "WELCOME")
            if msg is None:
                continue
            if msg.type == "ERROR":
                raise Exit(1, f"coupler refused the HELLO: {msg.get('reason', '(no reason)')}")
            if msg.type == "ABORT":
                raise Exit(1, f"ABORT from {msg.get('origin', 'coupler')} before WELCOME: {msg.get('reason')}")
            break
        self.welcome(msg)
        self.loop()

    def refuse_welcome(self, fault, expected, got, reason):
        self.send_error(fault, "WELCOME", expected, got, f"{self.role} refused WELCOME from coupler ({fault}): {reason}")
        raise Exit(1, f"refused WELCOME ({fault}): {reason}")

    def welcome(self, msg):
        self.session = msg.session
        log(f"WELCOME: session {self.session:#x}, protocol {msg.major}.{msg.minor}")
        for key in ("config",):
            if msg.get(key) is None or msg.tag(key) != TAG_TEXT:
                self.refuse_welcome("missing_key", "the key config (text)", "none", "no config")
        # attachments: names, then reference meshes
        meshes = {}
        for f in msg.fields:
            if not attachment_name_ok(f.name):
                self.refuse_welcome("bad_value", "a relative path of plain names", repr(f.name),
                                    f"the attachment {f.name!r} is not a relative path of plain names")
            if f.dtype != 3 or f.components != 1 or f.unit != "":
                self.refuse_welcome("field_mismatch", "attachments of u8, 1 component, unit \"\"",
                                    f"dtype {f.dtype}, {f.components} components, unit {f.unit!r}",
                                    f"the attachment {f.name} is not bytes")
            if f.name.startswith("reference_meshes/"):
                meshes[f.name] = f
        try:
            cfg = parse_config(msg.get("config"))
        except ValueError as e:
            self.refuse_welcome("bad_config", "a TOML config", "text that is not TOML",
                                f"the WELCOME config is not TOML: {e}")
        for section in cfg:
            if section not in ROLE_SECTIONS:
                self.refuse_welcome("bad_config", "sections [membrane], [[cells]], [loads], [fluid], [domain], "
                                    "[output], [time], [contact]", f"[{section}]",
                                    f"the WELCOME config has a section [{section}] outside the sections of {self.role}")
        ei = msg.get("exchange_interval")
        if ei is not None and not (msg.tag("exchange_interval") == TAG_INT and ei == 1):
            self.refuse_welcome("bad_value", "no exchange_interval (a membrane does not list the capability)",
                                f"exchange_interval = {ei}",
                                f"exchange_interval = {ei} granted, but {self.role} did not list the capability")
        self.streamed = msg.get("streamed_steps") is True
        if msg.get("restart") is not None:
            self.restart_dir = msg.get("restart")
        self.run_directory = msg.get("run_directory") if msg.tag("run_directory") == TAG_TEXT else None
        try:
            self.configure(cfg, meshes)
        except ConfigError as e:
            self.abort(f"cannot accept the configuration: {e}")
        # restore before CONFIG (4.4)
        if self.restart_dir:
            self.restore()
        n = int(self.X.shape[0])
        summary = f"{len(self.cells)} cell(s), {n} nodes, linear springs (independent Python membrane)"
        self.send("CONFIG", [("node_count", n), ("dt_max", 0.0), ("summary", summary)])
        self.t0 = time.monotonic()
        log(f"CONFIG sent: {summary}; streamed steps {'on' if self.streamed else 'off'}")

    def configure(self, cfg, meshes):
        mem = cfg.get("membrane", {})
        params = mem.get("parameters", "human")
        ks = {"human": 15.9e-6, "seed": 750e-6, "custom": None}.get(params, "bad")
        if ks == "bad":
            raise ConfigError(f"[membrane] parameters = {params!r}: expected human, seed or custom")
        if "ks" in mem:
            ks = quantity(mem["ks"], DIM_TENSION, "[membrane] ks")
        if ks is None or not (ks > 0 and math.isfinite(ks)):
            raise ConfigError("[membrane] ks must be given and > 0 (parameters = \"custom\")")
        update = mem.get("update", "explicit")
        if update != "explicit":
            raise ConfigError(f"[membrane] update = {update!r}: only \"explicit\" is supported; remove the key")
        if "loads" in cfg:
            raise ConfigError("[loads] (membrane-only tweezers scenes) is not supported by this membrane")
        k = 4.0 * (ks / 3.0) / math.sqrt(3.0)
        # A membrane-only scene has neither [fluid] nor [domain] (4.1.3): STEP is answered with
        # STEP_DONE (4.2); without [loads] the cells stay at rest.
        self.membrane_only = "fluid" not in cfg and "domain" not in cfg
        dom = cfg.get("domain", {})
        self.dx = quantity(dom["dx"], DIM_LENGTH, "[domain] dx") if "dx" in dom else None
        self.output_cells = bool(cfg.get("output", {}).get("cells", False))
        cells = cfg.get("cells", [])
        if not isinstance(cells, list) or not cells:
            raise ConfigError("no [[cells]]: a membrane needs at least one")
        names = [f"reference_meshes/cell_{i}.ply" for i in range(len(cells))]
        have = [nm for nm in names if nm in meshes]
        if have and len(have) != len(names):
            missing = [nm for nm in names if nm not in meshes][0]
            self.refuse_welcome("bad_value", f"one reference mesh per cell ({len(names)})",
                                f"{len(have)}", f"the attachment {missing} is missing (meshes for only some cells)")
        for i, c in enumerate(cells):
            built = self.build_from_config(i, c, required=not have)
            if have:
                nm = names[i]
                try:
                    X, T = parse_ply(meshes[nm].data)
                except ValueError as e:
                    self.refuse_welcome("bad_value", "a reference mesh of docs/protocol.md 4.1.2", str(e),
                                        f"the attachment {nm}: {e}")
                if built is not None:
                    ok, why = self.same_cell(built, X, T, c)
                    if not ok:
                        self.refuse_welcome("bad_value", f"the mesh of [[cells]] {i}", why,
                                            f"the attachment {nm} is not the config's cell {i}: {why}")
            else:
                X, T = built
            self.cells.append(Cell(i, X, T, k))
        self.X = np.concatenate([c.X for c in self.cells])

    def build_from_config(self, i, c, required):
        shape = c.get("shape")
        if shape != "sphere":
            if required:
                raise ConfigError(f"[[cells]] {i} shape = {shape!r}: without reference meshes only "
                                  "\"sphere\" is built (start the run with plexus run)")
            return None
        s = c.get("subdivisions", 3)
        if not isinstance(s, int) or not 1 <= s <= 6:
            raise ConfigError(f"[[cells]] {i} subdivisions = {s!r}: an integer 1 to 6")
        if "radius" not in c:
            raise ConfigError(f"[[cells]] {i} radius is required for a sphere")
        r = quantity(c["radius"], DIM_LENGTH, f"[[cells]] {i} radius")
        center = c.get("center")
        if not isinstance(center, list) or len(center) != 3:
            raise ConfigError(f"[[cells]] {i} center: 3 lengths required")
        ctr = np.array([quantity(x, DIM_LENGTH, f"[[cells]] {i} center") for x in center])
        X, T = icosphere(s)
        return X * r + ctr, T

    @staticmethod
    def same_cell(built, X, T, c):
        bX, bT = built
        if X.shape[0] != bX.shape[0] or T.shape[0] != bT.shape[0]:
            return False, f"{X.shape[0]} nodes and {T.shape[0]} triangles, expected {bX.shape[0]} and {bT.shape[0]}"
        # Node order is plexus's own (not documented); check the shape: every node on the sphere.
        ctr = bX.mean(axis=0)
        r = float(np.linalg.norm(bX[0] - ctr))
        dev = np.abs(np.linalg.norm(X - ctr, axis=1) - r).max()
        if dev > 1e-9:
            return False, f"a node {dev:.3g} m off the sphere of the config"
        return True, ""

    # --- restart ---
    def ckpt_name(self):
        return self.role.replace("/", "_") + ".npz"

    def restore(self):
        path = os.path.join(self.restart_dir, self.ckpt_name())
        try:
            with np.load(path) as z:
                X = np.array(z["positions"], dtype=float)
        except Exception as e:  # noqa: BLE001
            self.abort(f"cannot restore from {path}: {e}")
        if X.shape != self.X.shape:
            self.abort(f"cannot restore from {path}: {X.shape[0]} nodes, the config has {self.X.shape[0]}")
        bad = np.argwhere(~np.isfinite(X))
        if bad.size:
            j = int(bad[0][0] * 3 + bad[0][1])
            self.abort(f"cannot restore from {path}: positions[{j}] = {X.flat[j]} is not finite")
        self.X = X
        self.restart_pending = True
        log(f"restored {X.shape[0]} nodes from {path}")

    # --- the run ---
    def all_forces(self):
        out, o = [], 0
        for c in self.cells:
            n = c.X.shape[0]
            out.append(c.forces(self.X[o:o + n]))
            o += n
        return np.concatenate(out)

    def send_positions_forces(self, n, t, dt):
        c0 = time.monotonic()
        F = self.all_forces()
        self.compute += time.monotonic() - c0
        self.send("POSITIONS_FORCES", [("compute_s", self.compute)],
                  [field_of("positions", self.X, "m"), field_of("forces", F, "N")], n, t, dt)
        self.step_state = (n, t, dt)

    def loop(self):
        while True:
            msg = self.receive(self.args.step_timeout, "message from the coupler")
            if msg is None:
                continue
            self.last_step = msg.step if msg.type not in ("ERROR", "ABORT", "BYE") else self.last_step
            if msg.type == "ABORT":
                origin = msg.get("origin") if msg.tag("origin") == TAG_TEXT else None
                raise Exit(1, f"ABORT from {origin or 'coupler'}: {msg.get('reason', '(no reason)')}")
            if msg.type == "BYE":
                self.send("BYE", [("reason", "answering BYE")])
                raise Exit(1 if self.errored else 0, "BYE")
            if msg.type == "ERROR":
                log(f"the coupler refused a message: {msg.get('reason', '(no reason)')}; waiting for ABORT")
                self.errored = True
                continue
            if self.errored:
                continue  # after an ERROR only ABORT (or BYE) matters
            handler = {"STEP": self.on_step, "VELOCITIES": self.on_velocities, "OUTPUT": self.on_output,
                       "CHECKPOINT": self.on_checkpoint}.get(msg.type)
            if handler is None:
                self.send_error("unexpected_type", msg.type_name,
                                "STEP, VELOCITIES, OUTPUT, CHECKPOINT, ERROR, ABORT or BYE", msg.type_name)
                continue
            handler(msg)

    def check_time(self, msg):
        if not normal_positive(msg.dt):
            self.send_error("bad_value", msg.type_name, "dt finite, positive and normal",
                            f"dt = {msg.dt!r}", f"{self.role} refused {msg.type_name} from coupler (bad_value): "
                            f"step {msg.step}: header dt = {msg.dt!r} is not finite, positive and normal")
            return False
        if not math.isfinite(msg.t):
            self.send_error("bad_value", msg.type_name, "t finite", f"t = {msg.t!r}",
                            f"{self.role} refused {msg.type_name} from coupler (bad_value): "
                            f"step {msg.step}: header time t = {msg.t!r} is not finite")
            return False
        return True

    def on_step(self, msg):
        if self.step_state is not None:
            self.send_error("unexpected_type", "STEP", f"VELOCITIES of step {self.step_state[0]}",
                            f"STEP {msg.step}")
            return
        if not self.check_time(msg):
            return
        if self.restart_pending:
            self.restart_pending = False
            self.resume_series(msg.t)
        if self.membrane_only:
            self.send("STEP_DONE", [("compute_s", self.compute)], step=msg.step + 1, t=msg.t + msg.dt)
            return
        self.send_positions_forces(msg.step, msg.t, msg.dt)

    def on_velocities(self, msg):
        if self.step_state is None:
            self.send_error("unexpected_type", "VELOCITIES", "STEP, OUTPUT or CHECKPOINT", "VELOCITIES")
            return
        n, t, dt = self.step_state
        if msg.step != n:
            self.send_error("bad_value", "VELOCITIES", f"step {n}", f"step {msg.step}")
            return
        if not self.check_time(msg):
            return
        f = msg.field("velocities")
        if f is None:
            self.send_error("missing_field", "VELOCITIES", "a field velocities", "none")
            return
        if (f.dtype, f.components, f.unit) != (1, 3, "m/s"):
            self.send_error("field_mismatch", "VELOCITIES", "velocities f64 x 3 \"m/s\"",
                            f"dtype {f.dtype} x {f.components} {f.unit!r}")
            return
        N = self.X.shape[0]
        if f.count != N:
            self.send_error("field_mismatch", "VELOCITIES", f"{N} velocities (the nodes sent)",
                            f"{f.count}", f"{self.role} refused VELOCITIES from coupler (field_mismatch): "
                            f"step {n}: {f.count} velocities, expected {N} (one per node sent)")
            return
        u = f.array()
        bad = ~np.isfinite(u)
        limit = None
        if not bad.any() and self.dx is not None:
            # |u| without overflow: the largest component times the norm of the scaled vector
            amax = np.abs(u).max(axis=1)
            scale = np.where(amax > 0, amax, 1.0)
            speed = amax * np.linalg.norm(u / scale[:, None], axis=1)
            over = speed * msg.dt > self.dx
            if over.any():
                i = int(np.argmax(over))
                limit = (i, speed[i], int(np.argmax(np.abs(u[i]))))
        if bad.any():
            j = int(np.flatnonzero(bad.ravel())[0])
            got = f"velocities[{j}] (node {j // 3}, {'xyz'[j % 3]}) = {u.flat[j]!r}"
            self.send_error("bad_value", "VELOCITIES", "finite velocities", got,
                            f"{self.role} refused VELOCITIES from coupler (bad_value): step {n}: {got}")
            return
        if limit is not None:
            i, s, c = limit
            j = 3 * i + c
            got = (f"velocities[{j}] (node {i}, {'xyz'[c]}) = {u.flat[j]!r}: |u| dt = {s * msg.dt!r} m "
                   f"with |u| = {s!r} m/s")
            self.send_error("bad_value", "VELOCITIES", f"|u| dt <= dx = {self.dx!r} m", got,
                            f"{self.role} refused VELOCITIES from coupler (bad_value): step {n}: {got}, "
                            f"beyond one lattice spacing dx = {self.dx!r} m per step")
            return
        c0 = time.monotonic()
        self.X = self.X + u * dt
        self.compute += time.monotonic() - c0
        if not np.all(np.isfinite(self.X)):
            self.abort("node positions became non-finite")
        self.step_state = None
        if self.streamed:
            self.send_positions_forces(n + 1, t + dt, dt)
            self.step_state = (n + 1, t + dt, dt)
        else:
            self.send("STEP_DONE", [("compute_s", self.compute)], step=n + 1, t=t + dt)

    def directory_of(self, msg):
        d = msg.get("directory")
        if d is None or msg.tag("directory") != TAG_TEXT:
            self.send_error("missing_key", msg.type_name, "directory (text)", "none")
            return None
        if not os.path.isabs(d):
            self.send_error("bad_value", msg.type_name, "an absolute directory", repr(d))
            return None
        return d

    def cell_rows(self):
        o = 0
        for c in self.cells:
            n = c.X.shape[0]
            X = self.X[o:o + n]
            o += n
            yield c, X

    def on_output(self, msg):
        d = self.directory_of(msg)
        if d is None:
            return
        files = []
        try:
            os.makedirs(d, exist_ok=True)
            for c, X in self.cell_rows():
                path = os.path.join(d, f"cell_{c.id}.csv")
                new = not os.path.exists(path)
                with open(path, "a") as fh:
                    if new:
                        fh.write("time [s],centroid_x [m],centroid_y [m],centroid_z [m],volume [m^3],area [m^2]\n")
                    ctr = X.mean(axis=0)
                    vals = [msg.t, *ctr, signed_volume(X, c.T), surface_area(X, c.T)]
                    fh.write(",".join(f"{v:.17g}" for v in vals) + "\n")
                    fh.flush()
                    os.fsync(fh.fileno())
                files.append(os.path.abspath(path))
        except OSError as e:
            self.abort(f"OUTPUT {msg.step}: cannot write into {d}: {e}")
        self.send("OUTPUT_DONE", [("files", "\n".join(files))], step=msg.step)

    def on_checkpoint(self, msg):
        d = self.directory_of(msg)
        if d is None:
            return
        name = self.ckpt_name()
        path = os.path.join(d, name)
        try:
            os.makedirs(d, exist_ok=True)
            tmp = path + ".tmp"
            with open(tmp, "wb") as fh:
                np.savez(fh, positions=self.X, step=np.int64(msg.step), time=np.float64(msg.t))
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except OSError as e:
            self.abort(f"CHECKPOINT {msg.step}: cannot write {path}: {e}")
        self.send("CHECKPOINT_DONE", [("files", name)], step=msg.step)

    def resume_series(self, t_s):
        """After a restart at step S: CSV series keep their rows with time <= t_S (4.4)."""
        # the run directory: WELCOME run_directory, else <run> of <run>/checkpoints/step_<S>
        run = self.run_directory or os.path.dirname(os.path.dirname(os.path.abspath(self.restart_dir)))
        for c in self.cells:
            path = os.path.join(run, f"cell_{c.id}.csv")
            if not os.path.exists(path):
                continue
            with open(path) as fh:
                lines = fh.readlines()
            keep = lines[:1]
            for ln in lines[1:]:
                try:
                    if float(ln.split(",")[0]) <= t_s * (1 + 1e-12):
                        keep.append(ln)
                except ValueError:
                    pass
            with open(path + ".tmp", "w") as fh:
                fh.writelines(keep)
            os.replace(path + ".tmp", path)

    def close(self):
        try:
            self.sock.disable_monitor()
        except zmq.ZMQError:
            pass
        self.monitor.close(0)
        self.sock.close()  # LINGER 1000 ms: an ERROR or BYE just sent still leaves
        self.ctx.term()


def read_key(value):
    """A Z85 key given directly or as a key file (one key line, '#' comments)."""
    if os.path.exists(value):
        for ln in open(value):
            ln = ln.strip()
            if ln and not ln.startswith("#"):
                return ln.encode()
    return value.encode()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--connect", required=True, help="the coupler's endpoint")
    ap.add_argument("--connect-timeout", type=float, default=30.0, help="seconds to wait for WELCOME")
    ap.add_argument("--heartbeat", type=float, default=1.0, help="ZeroMQ heartbeat interval [s]")
    ap.add_argument("--step-timeout", type=float, default=120.0, help="seconds to wait for any message")
    ap.add_argument("--role", default="membrane/0")
    ap.add_argument("--server-key", help="the coupler's CURVE public key (Z85 or key file)")
    ap.add_argument("--curve-key", help="this participant's CURVE secret key (Z85 or key file)")
    args, unknown = ap.parse_known_args(argv)
    if unknown:
        log(f"ignoring unknown arguments {unknown}")
    p = Participant(args)
    code = 1
    try:
        p.run()
    except Exit as e:
        code = e.code
        log(("exit 0: " if code == 0 else "exit non-zero: ") + e.text)
    except KeyboardInterrupt:
        log("interrupted")
    finally:
        p.close()
    return code


if __name__ == "__main__":
    sys.exit(main())
