"""The Python codec against the golden files: decodes each to the values of
coupler/protocol/tools/golden_examples.hpp and re-encodes it byte for byte.
Exit 77 (CTest: skipped) when numpy or pyzmq is missing."""
import os
import sys

try:
    import numpy as np
    import zmq  # noqa: F401  (the participant helpers need it)
except ImportError as missing:
    print(f"SKIPPED: {missing}; install python3-numpy and python3-zmq for /usr/bin/python3")
    sys.exit(77)

import plexus_protocol as pp

golden = sys.argv[1]
SESSION = 0x0123456789ABCDEF
failures = 0
passes = 0


def check(condition, what):
    global failures, passes
    passes += 1 if condition else 0
    if not condition:
        failures += 1
        print("FAIL:", what)


def frames_of(name):
    with open(os.path.join(golden, name + ".bin"), "rb") as f:
        return pp.read_container(f.read())


def container(frames):
    return b"".join(len(bytes(f)).to_bytes(4, "little") + bytes(f) for f in frames)


names = ["hello", "welcome", "config", "step", "positions_forces", "velocities", "step_done", "checkpoint",
         "checkpoint_done", "output", "output_done", "error", "abort", "bye"]
for name in names:
    frames = frames_of(name)
    msg = pp.decode(frames)
    check(msg.type == name.upper(), f"{name}: type {msg.type}")
    check(container(pp.encode(msg)) == container(frames), f"{name}: re-encoding differs from the golden bytes")

hello = pp.decode(frames_of("hello"))
check(hello.session == 0 and hello.sequence == 0, "hello: session 0, sequence 0")
check(hello.map == {"role": "membrane/0", "protocol_major": 1, "protocol_minor": 3,
                    "software_version": "plexus 0.1.0", "capabilities": "checkpoint\noutput\nstreamed_steps"},
      f"hello map {hello.map}")
check(container(pp.encode(pp.hello("membrane/0", "plexus 0.1.0", ["checkpoint", "output", pp.STREAMED_STEPS]))) ==
      container(frames_of("hello")), "hello built in Python differs from the golden bytes")

welcome = pp.decode(frames_of("welcome"))
check(welcome.session == SESSION, "welcome session")
check(welcome.map["config"] == "[cells]\ncount = 1\n", "welcome config")
check(welcome.map["streamed_steps"] is True, "welcome confirms streamed steps")
check(bytes(welcome.field("geometry").data.ravel()) == b"\x00\x01\xff\x7f", "welcome geometry attachment")
mesh = bytes(welcome.field("reference_meshes/cell_0.ply").data.ravel()).decode()
check(mesh.startswith("ply\nformat ascii 1.0\n") and mesh.endswith("3 1 2 3\n"), "welcome reference mesh attachment")
check(pp.decode(frames_of("step")).minor == pp.VERSION_MINOR == 3, "the golden files are of protocol 1.3")
# The spring membrane's reader of reference meshes (docs/protocol.md 4.1.2) on the golden tetrahedron.
import spring_membrane as sm  # noqa: E402
x, t = sm.read_reference_mesh(mesh.encode(), "reference_meshes/cell_0.ply")
check(np.array_equal(x, [[0, 0, 0], [1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]]), "reference mesh nodes")
check(np.array_equal(t, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]), "reference mesh triangles")
for broken in [mesh[:len(mesh) // 2], mesh.replace("3 1 2 3", "3 1 2 9"), "hello\n"]:
    try:
        sm.read_reference_mesh(broken.encode(), "reference_meshes/cell_0.ply")
        check(False, f"a malformed reference mesh was read: {broken[-30:]!r}")
    except ValueError as e:
        check("reference_meshes/cell_0.ply" in str(e), f"the refusal names the attachment: {e}")

pf = pp.decode(frames_of("positions_forces"))
check((pf.step, pf.time, pf.dt, pf.sequence) == (12, 1.2e-6, 1.0e-7, 4), "positions_forces header")
check(np.array_equal(pf.field("positions").data, np.array([[1e-6, 2e-6, 3e-6], [4e-6, 5e-6, 6e-6]])), "positions")
check(np.array_equal(pf.field("forces").data, np.array([[1e-12, -2e-12, 0.5e-12], [0, 0, -1e-12]])), "forces")
check(pf.field("positions").unit == "m" and pf.field("forces").unit == "N", "SI units")
check(pf.map == {"origin": "membrane/0", "then_step": True}, f"positions_forces map {pf.map}")
built = pp.positions_forces(12, 1.2e-6, 1.0e-7, pf.field("positions").data, pf.field("forces").data, "membrane/0",
                            then_step=True)
built.session, built.sequence = SESSION, 4
check(container(pp.encode(built)) == container(frames_of("positions_forces")), "positions_forces built in Python")

u = pp.decode(frames_of("velocities")).field("velocities")
check(u.unit == "m/s" and np.array_equal(u.data, [[1e-4, 0, -2.5e-5], [3e-4, 1e-5, 0]]), "velocities")

err = pp.decode(frames_of("error"))
check(err.map["fault"] == "major_mismatch" and err.map["peer"] == "membrane/0", f"error map {err.map}")

# Refusals, as in the C++ decoder.
bad = [b"GET / HTTP/1.1"] + frames_of("step")[1:]
for frames, fault in [(bad, "bad_magic"), ([frames_of("step")[0][:30]] + frames_of("step")[1:], "truncated"),
                      (frames_of("positions_forces")[:-1], "frame_count"),
                      (frames_of("positions_forces")[:3] + [frames_of("positions_forces")[3][:-8]], "field_mismatch")]:
    try:
        pp.decode(frames)
        check(False, f"{fault} accepted")
    except pp.DecodeError as e:
        check(e.fault == fault, f"expected {fault}, got {e.fault}")
major2 = bytearray(frames_of("step")[0])
major2[4], major2[6] = 2, 0  # protocol 2.0
try:
    pp.decode([bytes(major2)] + frames_of("step")[1:])
    check(False, "major 2 accepted")
except pp.DecodeError as e:
    check(e.fault == "major_mismatch" and e.got == "protocol 2.0", f"major mismatch: {e}")

print(f"{passes} passed, {failures} failed")
sys.exit(1 if failures else 0)
