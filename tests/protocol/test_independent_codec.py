#!/usr/bin/python3
"""The codec of python/independent_membrane.py against the golden files of docs/protocol.md 9.

Every golden file is decoded and re-encoded byte for byte (the decoded map keeps the sender's order
and each value's tag, so encoding is deterministic); a few are also built from scratch from the
values the spec gives, and malformed variants decode to the faults of section 6.
Run: /usr/bin/python3 tests/protocol/test_independent_codec.py
"""
import importlib.util
import math
import os
import struct
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GOLDEN = os.path.join(HERE, "golden")
spec = importlib.util.spec_from_file_location("independent_membrane",
                                              os.path.join(ROOT, "python", "independent_membrane.py"))
im = importlib.util.module_from_spec(spec)
spec.loader.exec_module(im)

S = 0x0123456789ABCDEF
EXPECTED_TYPES = {"abort": "ABORT", "bye": "BYE", "checkpoint": "CHECKPOINT", "checkpoint_done": "CHECKPOINT_DONE",
                  "config": "CONFIG", "error": "ERROR", "hello": "HELLO", "output": "OUTPUT",
                  "output_done": "OUTPUT_DONE", "positions_forces": "POSITIONS_FORCES", "step": "STEP",
                  "step_done": "STEP_DONE", "velocities": "VELOCITIES", "welcome": "WELCOME"}


def read_bytes(name):
    with open(os.path.join(GOLDEN, name + ".bin"), "rb") as fh:
        return fh.read()


def golden(name):
    return im.read_golden(os.path.join(GOLDEN, name + ".bin"))


class GoldenRoundTrip(unittest.TestCase):
    def test_every_file_decodes_and_reencodes(self):
        names = sorted(f[:-4] for f in os.listdir(GOLDEN) if f.endswith(".bin"))
        self.assertEqual(set(names), set(EXPECTED_TYPES))
        for name in names:
            with self.subTest(name=name):
                raw = read_bytes(name)
                frames = im.read_golden(os.path.join(GOLDEN, name + ".bin"))
                self.assertEqual(im.write_golden(frames), raw)
                msg = im.decode(frames)
                self.assertEqual(msg.type, EXPECTED_TYPES[name])
                self.assertEqual((msg.major, msg.minor, msg.flags), (1, 3, 0))
                self.assertEqual(msg.session, 0 if name == "hello" else S)
                self.assertEqual(im.encode(msg), [bytes(f) for f in frames])

    def test_step_from_scratch(self):  # section 9, worked example
        msg = im.Message("STEP", S, 3, 12, 1.2e-6, 1.0e-7)
        self.assertEqual(im.write_golden(im.encode(msg)), read_bytes("step"))

    def test_hello_from_scratch(self):
        m = im.decode(golden("hello"))
        self.assertEqual([k for k, _, _ in m.entries],
                         ["role", "protocol_major", "protocol_minor", "software_version", "capabilities"])
        self.assertEqual(m.get("capabilities").split("\n"), ["checkpoint", "output", "streamed_steps"])
        built = im.Message("HELLO", 0, 0, entries=im.entries_of([(k, v) for k, _, v in m.entries]))
        self.assertEqual(im.encode(built), [bytes(f) for f in golden("hello")])
        self.assertEqual(len(golden("hello")[1]), 161)

    def test_positions_forces(self):
        m = im.decode(golden("positions_forces"))
        self.assertEqual([(f.name, f.dtype, f.components, f.count, f.unit) for f in m.fields],
                         [("positions", 1, 3, 2, "m"), ("forces", 1, 3, 2, "N")])
        self.assertEqual(m.get("origin"), "membrane/0")
        self.assertIs(m.get("then_step"), True)
        built = im.Message("POSITIONS_FORCES", m.session, m.sequence, m.step, m.t, m.dt,
                           [im.field_of("positions", m.field("positions").array(), "m"),
                            im.field_of("forces", m.field("forces").array(), "N")],
                           im.entries_of([("origin", "membrane/0"), ("then_step", True)]))
        self.assertEqual(im.encode(built), [bytes(f) for f in golden("positions_forces")])

    def test_welcome_reference_mesh(self):
        m = im.decode(golden("welcome"))
        self.assertEqual([f.name for f in m.fields], ["geometry", "reference_meshes/cell_0.ply"])
        self.assertIs(m.get("streamed_steps"), True)
        self.assertEqual(m.get("units"), "SI")
        X, T = im.parse_ply(m.field("reference_meshes/cell_0.ply").data)
        self.assertEqual(X.shape, (4, 3))
        self.assertEqual(T.tolist(), [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
        self.assertAlmostEqual(im.signed_volume(X, T), 1e-18 / 6, delta=1e-30)
        self.assertEqual(X[1, 0], 1e-06)

    def test_config_and_error(self):
        c = im.decode(golden("config"))
        self.assertEqual((c.get("node_count"), c.tag("node_count")), (642, im.TAG_INT))
        self.assertEqual((c.get("dt_max"), c.tag("dt_max")), (1e-7, im.TAG_REAL))
        e = im.decode(golden("error"))
        self.assertEqual(e.get("fault"), "major_mismatch")
        for key in ("origin", "peer", "fault", "message_type", "expected", "got", "reason"):
            self.assertEqual(e.tag(key), im.TAG_TEXT, key)

    def test_done_steps(self):
        self.assertEqual(im.decode(golden("checkpoint_done")).get("files"), "membrane_0.h5")
        self.assertEqual(im.decode(golden("checkpoint")).get("directory"), "/runs/channel/checkpoints/step_0000000100")
        for name in ("output_done", "checkpoint_done", "output", "checkpoint"):
            self.assertEqual(im.decode(golden(name)).step, 100, name)


class Faults(unittest.TestCase):
    def fault(self, frames):
        with self.assertRaises(im.ProtocolError) as cm:
            im.decode(frames)
        return cm.exception.fault

    def test_faults(self):
        step = [bytes(f) for f in golden("step")]
        self.assertEqual(self.fault([b"XXXX" + step[0][4:], step[1]]), "bad_magic")
        self.assertEqual(self.fault([step[0][:40], step[1]]), "truncated")
        self.assertEqual(self.fault([step[0] + b"\0" * 8, step[1]]), "oversized")
        self.assertEqual(self.fault([step[0]]), "frame_count")
        self.assertEqual(self.fault([step[0][:4] + struct.pack("<H", 2) + step[0][6:], step[1]]), "major_mismatch")
        self.assertEqual(self.fault([step[0][:8] + struct.pack("<H", 99) + step[0][10:], step[1]]), "unknown_type")
        self.assertEqual(self.fault([step[0], step[1] + b"\0"]), "bad_map")
        self.assertEqual(self.fault([step[0], step[1][:2]]), "truncated")
        v = [bytes(f) for f in golden("velocities")]
        self.assertEqual(self.fault(v[:2] + [v[2][:-8]]), "field_mismatch")
        bad_bool = im.encode(im.Message("BYE", S, 1))
        bad_bool[1] = struct.pack("<I", 1) + struct.pack("<H", 1) + b"x" + bytes([5, 2])
        self.assertEqual(self.fault(bad_bool), "bad_map")
        bad_tag = [bad_bool[0], struct.pack("<I", 1) + struct.pack("<H", 1) + b"x" + bytes([9])]
        self.assertEqual(self.fault(bad_tag), "bad_map")

    def test_quantities(self):
        self.assertAlmostEqual(im.quantity("0.5 um", im.DIM_LENGTH, "k"), 5e-7)
        self.assertAlmostEqual(im.quantity("1.53 mN/m", im.DIM_TENSION, "k"), 1.53e-3)
        self.assertAlmostEqual(im.quantity("15.9 uN/m", im.DIM_TENSION, "k"), 15.9e-6)
        self.assertAlmostEqual(im.quantity("2e-19 J", im.DIM_ENERGY, "k"), 2e-19)
        self.assertAlmostEqual(im.quantity("1025 kg/m^3", (-3, 1, 0), "k"), 1025)
        self.assertAlmostEqual(im.quantity("1.2 mPa*s", (-1, 1, -1), "k"), 1.2e-3)
        self.assertAlmostEqual(im.quantity("1 N/m*s", (0, 1, -1), "k"), 1.0)
        self.assertAlmostEqual(im.quantity("30 deg", (0, 0, 0), "k"), math.pi / 6)
        with self.assertRaises(im.ConfigError):
            im.quantity("3 s", im.DIM_LENGTH, "k")

    def test_icosphere(self):
        for s, n in ((1, 42), (2, 162), (3, 642)):
            X, T = im.icosphere(s)
            self.assertEqual(X.shape[0], n)
            im.parse_ply(ply_text(X, T))  # closed, outward


def ply_text(X, T):
    body = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in X) + "".join(f"3 {a} {b} {c}\n" for a, b, c in T)
    return (im.PLY_HEADER.format(n=len(X), m=len(T)) + body).encode()


if __name__ == "__main__":
    unittest.main(verbosity=1)
