"""The plexus coupling wire format (docs/protocol.md) in Python: encode, decode, and
send/receive over a pyzmq DEALER socket.

Needs numpy; the socket helpers need pyzmq. Run with /usr/bin/python3 (Debian's
python3-numpy, python3-zmq). Arrays are numpy float64/int64/uint8, shape (count, components).
"""
import struct
from dataclasses import dataclass, field

import numpy as np

VERSION_MAJOR = 1
VERSION_MINOR = 3
# HELLO capability for streamed steps (docs/protocol.md 4.2.1): a membrane answers VELOCITIES(n) with
# POSITIONS_FORCES(n+1); the coupler confirms with the WELCOME key of the same name.
STREAMED_STEPS = "streamed_steps"
MAGIC = b"PLXS"
HEADER = struct.Struct("<4sHHHHIQQQdd")  # 56 bytes, docs/protocol.md §3.1
assert HEADER.size == 56

TYPES = {
    1: "HELLO", 2: "WELCOME", 3: "CONFIG", 4: "STEP", 5: "POSITIONS_FORCES", 6: "VELOCITIES",
    7: "STEP_DONE", 8: "CHECKPOINT", 9: "CHECKPOINT_DONE", 10: "OUTPUT", 11: "OUTPUT_DONE",
    12: "ERROR", 13: "ABORT", 14: "BYE",
}
CODES = {name: code for code, name in TYPES.items()}
DTYPES = {1: np.dtype("<f8"), 2: np.dtype("<i8"), 3: np.dtype("u1")}
DTYPE_CODES = {np.dtype("<f8"): 1, np.dtype("<i8"): 2, np.dtype("u1"): 3}
# Map value tags (§3.3): integer, real, text, bytes, boolean.
INTEGER, REAL, TEXT, BYTES, BOOLEAN = 1, 2, 3, 4, 5


class DecodeError(Exception):
    """A refused message; fault is one of the names of docs/protocol.md §6."""

    def __init__(self, fault, about, expected, got):
        super().__init__(f"{about} refused ({fault}): expected {expected}, got {got}")
        self.fault, self.about, self.expected, self.got = fault, about, expected, got


@dataclass
class Field:
    name: str
    unit: str
    data: np.ndarray  # shape (count, components); u8 fields: shape (count, 1)


@dataclass
class Message:
    type: str
    session: int = 0
    sequence: int = 0
    step: int = 0
    time: float = 0.0
    dt: float = 0.0
    fields: list = field(default_factory=list)
    map: dict = field(default_factory=dict)  # str -> int | float | str | bytes | bool
    major: int = VERSION_MAJOR
    minor: int = VERSION_MINOR
    flags: int = 0

    def field(self, name):
        for f in self.fields:
            if f.name == name:
                return f
        raise DecodeError("missing_field", self.type, f"field '{name}'",
                          "fields " + ", ".join(f.name for f in self.fields) if self.fields else "no fields")


def _str16(s):
    b = s.encode("utf-8")
    return struct.pack("<H", len(b)) + b


def _encode_map(m):
    out = [struct.pack("<I", len(m))]
    for key, value in m.items():
        out.append(_str16(key))
        if isinstance(value, bool):  # before int: bool is an int in Python
            out.append(struct.pack("<BB", BOOLEAN, int(value)))
        elif isinstance(value, int):
            out.append(struct.pack("<Bq", INTEGER, value))
        elif isinstance(value, float):
            out.append(struct.pack("<Bd", REAL, value))
        elif isinstance(value, str):
            b = value.encode("utf-8")
            out.append(struct.pack("<BI", TEXT, len(b)) + b)
        elif isinstance(value, (bytes, bytearray)):
            out.append(struct.pack("<BI", BYTES, len(value)) + bytes(value))
        else:
            raise TypeError(f"map value for '{key}' must be int, float, str, bytes or bool, not {type(value)}")
    return b"".join(out)


def encode(msg):
    """Frames (list of bytes-like) of a message; arrays are passed as memoryviews, not copied."""
    header = HEADER.pack(MAGIC, msg.major, msg.minor, CODES[msg.type], msg.flags, len(msg.fields),
                         msg.session, msg.sequence, msg.step, msg.time, msg.dt)
    meta, arrays = [], []
    for f in msg.fields:
        data = np.ascontiguousarray(f.data)
        if data.ndim == 1:
            data = data.reshape(-1, 1)
        dtype = data.dtype.newbyteorder("<") if data.dtype.byteorder == ">" else data.dtype
        code = DTYPE_CODES[np.dtype(dtype)]
        meta.append(_str16(f.name) + struct.pack("<BIQ", code, data.shape[1], data.shape[0]) + _str16(f.unit))
        arrays.append(memoryview(data.astype(DTYPES[code], copy=False)).cast("B"))
    return [header, b"".join(meta) + _encode_map(msg.map)] + arrays


class _Reader:
    def __init__(self, buf, about):
        self.buf, self.pos, self.about = memoryview(buf), 0, about

    def take(self, n, what):
        if len(self.buf) - self.pos < n:
            raise DecodeError("truncated", self.about, f"{n} more bytes for {what}",
                              f"{len(self.buf) - self.pos} bytes left at offset {self.pos}")
        b = self.buf[self.pos:self.pos + n]
        self.pos += n
        return b

    def unpack(self, fmt, what="a number"):
        s = struct.Struct(fmt)
        return s.unpack(self.take(s.size, what))

    def text(self, fmt, what):
        (n,) = self.unpack(fmt)
        return bytes(self.take(n, what)).decode("utf-8")


def decode(frames, max_frame_bytes=1 << 30, max_fields=64):
    """A Message from received frames; raises DecodeError like the C++ decoder."""
    frames = [bytes(f) if not isinstance(f, (bytes, memoryview)) else f for f in frames]
    if not frames:
        raise DecodeError("frame_count", "message", "at least 2 frames", "0 frames")
    h = bytes(frames[0])
    if h[:4] != MAGIC[:len(h[:4])] or len(h) == 0:
        raise DecodeError("bad_magic", "message", "magic 'PLXS' (50 4c 58 53)", "foreign bytes")
    if len(h) != HEADER.size:
        raise DecodeError("truncated" if len(h) < HEADER.size else "oversized", "message header",
                          f"{HEADER.size} bytes", f"{len(h)} bytes")
    _, major, minor, code, flags, nfields, session, sequence, step, time, dt = HEADER.unpack(h)
    if major != VERSION_MAJOR:
        raise DecodeError("major_mismatch", "message", f"protocol {VERSION_MAJOR}.x", f"protocol {major}.{minor}")
    if code not in TYPES:
        raise DecodeError("unknown_type", f"type {code}", f"a message type 1-{len(TYPES)}",
                          f"unknown message type {code}")
    about = TYPES[code]
    for i, f in enumerate(frames):
        if len(f) > max_frame_bytes:
            raise DecodeError("oversized", about, f"frames of at most {max_frame_bytes} bytes",
                              f"frame {i} of {len(f)} bytes")
    if nfields > max_fields:
        raise DecodeError("oversized", about, f"at most {max_fields} fields", f"{nfields} fields")
    if len(frames) != 2 + nfields:
        raise DecodeError("frame_count", about, f"{2 + nfields} frames", f"{len(frames)} frames")
    r = _Reader(frames[1], about + " descriptors")
    descriptors = []
    for _ in range(nfields):
        name = r.text("<H", "a field name")
        dcode, components, count = r.unpack("<BIQ")
        unit = r.text("<H", "a unit")
        if dcode not in DTYPES:
            raise DecodeError("field_mismatch", f"{about} field '{name}'", "dtype 1, 2 or 3", f"dtype {dcode}")
        if components == 0 or count * components * DTYPES[dcode].itemsize > max_frame_bytes:
            raise DecodeError("oversized", f"{about} field '{name}'", "a payload within the limit",
                              f"{components} x {count}")
        descriptors.append((name, DTYPES[dcode], components, count, unit))
    m = {}
    (nentries,) = r.unpack("<I")
    for _ in range(nentries):
        key = r.text("<H", "a map key")
        (tag,) = r.unpack("<B")
        if tag == INTEGER:
            (m[key],) = r.unpack("<q")
        elif tag == REAL:
            (m[key],) = r.unpack("<d")
        elif tag == TEXT:
            m[key] = r.text("<I", "a text value")
        elif tag == BYTES:
            (n,) = r.unpack("<I")
            m[key] = bytes(r.take(n, "a bytes value"))
        elif tag == BOOLEAN:
            (b,) = r.unpack("<B")
            if b > 1:
                raise DecodeError("bad_map", about + " map", f"boolean 0 or 1 for key '{key}'", str(b))
            m[key] = b == 1
        else:
            raise DecodeError("bad_map", about + " map", f"value type 1-5 for key '{key}'", f"value type {tag}")
    if r.pos != len(r.buf):
        raise DecodeError("bad_map", about + " descriptors", "end of frame 1 after the map",
                          f"{len(r.buf) - r.pos} trailing bytes")
    fields = []
    for i, (name, dtype, components, count, unit) in enumerate(descriptors):
        payload = frames[2 + i]
        expected = count * components * dtype.itemsize
        if len(payload) != expected:
            raise DecodeError("field_mismatch", f"{about} field '{name}'", f"{expected} bytes",
                              f"{len(payload)} bytes in frame {2 + i}")
        # frombuffer + copy: aligned storage owned by numpy, independent of the frame.
        data = np.frombuffer(payload, dtype=dtype).reshape(count, components).copy()
        fields.append(Field(name, unit, data))
    return Message(TYPES[code], session, sequence, step, time, dt, fields, m, major, minor, flags)


class Channel:
    """Session and sequence rules of docs/protocol.md §5, participant side."""

    def __init__(self, session=0):
        self.session, self.next_out, self.next_in = session, 0, 0

    def stamp(self, msg):
        msg.session, msg.sequence = self.session, self.next_out
        self.next_out += 1

    def check(self, msg):
        if self.session != 0:
            expected = 0 if msg.type == "HELLO" else self.session
            if msg.session != expected:
                raise DecodeError("wrong_session", msg.type, f"session {expected}", f"session {msg.session}")
        elif msg.type == "WELCOME":
            self.session = msg.session
        if msg.sequence != self.next_in:
            expected, self.next_in = self.next_in, msg.sequence + 1
            raise DecodeError("out_of_order", msg.type, f"sequence number {expected}",
                              f"sequence number {msg.sequence}")
        self.next_in += 1


def connect(context, endpoint, role, heartbeat_ms=1000, timeout_ms=10000, linger_ms=1000):
    """A DEALER socket with routing id `role`, heartbeats and finite linger (pyzmq)."""
    import zmq
    sock = context.socket(zmq.DEALER)
    sock.setsockopt(zmq.ROUTING_ID, role.encode())
    sock.setsockopt(zmq.HEARTBEAT_IVL, heartbeat_ms)
    sock.setsockopt(zmq.HEARTBEAT_TIMEOUT, timeout_ms)
    sock.setsockopt(zmq.HEARTBEAT_TTL, timeout_ms)
    sock.setsockopt(zmq.LINGER, linger_ms)
    sock.connect(endpoint)
    return sock


def send(sock, channel, msg):
    """Stamps and sends without copying the arrays (pyzmq copy=False)."""
    channel.stamp(msg)
    sock.send_multipart(encode(msg), copy=False)


def receive(sock, channel, timeout_ms):
    """The next message, or None after timeout_ms; never blocks longer. Raises DecodeError."""
    if not sock.poll(timeout_ms):
        return None
    msg = decode(sock.recv_multipart())
    channel.check(msg)
    return msg


def hello(role, software_version, capabilities=()):
    return Message("HELLO", map={"role": role, "protocol_major": VERSION_MAJOR, "protocol_minor": VERSION_MINOR,
                                 "software_version": software_version, "capabilities": "\n".join(capabilities)})


def positions_forces(step, time, dt, positions, forces, origin="", then_step=False):
    m = Message("POSITIONS_FORCES", step=step, time=time, dt=dt,
                fields=[Field("positions", "m", np.asarray(positions, "<f8").reshape(-1, 3)),
                        Field("forces", "N", np.asarray(forces, "<f8").reshape(-1, 3))])
    if origin:
        m.map["origin"] = origin
    if then_step:
        m.map["then_step"] = True
    return m


def step_done(step, time):
    return Message("STEP_DONE", step=step, time=time)


def error(origin, peer, err):
    return Message("ERROR", map={"origin": origin, "peer": peer, "fault": err.fault, "message_type": err.about,
                                 "expected": err.expected, "got": err.got,
                                 "reason": f"{origin} refused {err.about} from {peer} ({err.fault}): "
                                           f"expected {err.expected}, got {err.got}"})


def abort(origin, reason):
    return Message("ABORT", map={"origin": origin, "reason": reason})


def bye(reason):
    return Message("BYE", map={"reason": reason})


def read_container(data):
    """Frames of a golden file: per frame a u32 little-endian length, then the bytes."""
    frames, pos = [], 0
    while pos < len(data):
        (n,) = struct.unpack_from("<I", data, pos)
        frames.append(data[pos + 4:pos + 4 + n])
        pos += 4 + n
    return frames
