#!/usr/bin/python3
"""python/independent_membrane.py driven through OUTPUT, CHECKPOINT and a restart by a played coupler
(this file's ROUTER, using the participant's own codec), the parts plexus-conform does not exercise:
OUTPUT_DONE / CHECKPOINT_DONE with real files, a restart from the checkpoint (docs/protocol.md 4.3,
4.4: positions restored, the CSV series cut after t_S), reference meshes adopted in file order
(4.1.2), streamed and plain steps. Run: /usr/bin/python3 tests/protocol/test_independent_membrane_run.py
"""
import importlib.util
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import zmq

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PROGRAM = os.path.join(ROOT, "python", "independent_membrane.py")
spec = importlib.util.spec_from_file_location("independent_membrane", PROGRAM)
im = importlib.util.module_from_spec(spec)
spec.loader.exec_module(im)

CONFIG = """[membrane]
law = "skalak"
parameters = "custom"
ks = "1.53 mN/m"

[[cells]]
shape = "sphere"
radius = "3 um"
subdivisions = 1
center = ["6 um", "6 um", "6 um"]

[domain]
dx = "1 um"

[time]
steps = 4
"""
SESSION = 0x5EED
DT = 1e-7


class Coupler:
    def __init__(self, tmp, name):
        self.ctx = zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.ROUTER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.endpoint = f"ipc://{tmp}/{name}.sock"
        self.sock.bind(self.endpoint)
        self.seq = 0
        self.rid = None

    def start(self, *extra):
        self.proc = subprocess.Popen([sys.executable, PROGRAM, "--connect", self.endpoint,
                                      "--connect-timeout", "5", *extra],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT)

    def recv(self):
        if not self.sock.poll(10000):
            raise AssertionError("no message from the membrane within 10 s")
        frames = self.sock.recv_multipart()
        self.rid = frames[0]
        return im.decode(frames[1:])

    def send(self, mtype, entries=(), fields=(), step=0, t=0.0, dt=0.0):
        msg = im.Message(mtype, SESSION, self.seq, step, t, dt, list(fields), im.entries_of(entries))
        self.seq += 1
        self.sock.send_multipart([self.rid] + im.encode(msg))

    def finish(self, test):
        out = self.proc.communicate(timeout=10)[0].decode()
        self.sock.close()
        return self.proc.returncode, out


class Run(unittest.TestCase):
    def drive(self, c, steps, run, streamed, first=0, output_at=(), checkpoint_at=(), restart=None, mesh=None):
        c.start()
        hello = c.recv()
        self.assertEqual((hello.type, hello.get("role"), hello.session, hello.sequence),
                         ("HELLO", "membrane/0", 0, 0))
        entries = [("config", CONFIG), ("units", "SI"), ("run_directory", run), ("streamed_steps", streamed)]
        if restart:
            entries.append(("restart", restart))
        fields = [im.Field("reference_meshes/cell_0.ply", 3, 1, len(mesh), "", mesh)] if mesh else []
        c.send("WELCOME", entries, fields)
        cfg = c.recv()
        self.assertEqual(cfg.type, "CONFIG")
        n_nodes = cfg.get("node_count")
        self.assertEqual(n_nodes, 42)
        c.send("STEP", step=first, t=first * DT, dt=DT)
        pf = c.recv()
        X0 = pf.field("positions").array()
        for n in range(first, first + steps):
            self.assertEqual((pf.type, pf.step), ("POSITIONS_FORCES", n))
            self.assertAlmostEqual(pf.t, n * DT, delta=DT / 2)
            self.assertEqual(pf.dt, DT)
            u = np.tile([1e-3, 0.0, 0.0], (n_nodes, 1))  # 1 mm/s along x
            c.send("VELOCITIES", [("origin", "membrane/0")], [im.field_of("velocities", u, "m/s")], n, n * DT, DT)
            if streamed:
                pf = c.recv()
            else:
                done = c.recv()
                self.assertEqual((done.type, done.step), ("STEP_DONE", n + 1))
            if n + 1 in output_at:
                c.send("OUTPUT", [("directory", run)], step=n + 1, t=(n + 1) * DT)
                m = c.recv()
                self.assertEqual((m.type, m.step), ("OUTPUT_DONE", n + 1))
                for f in m.get("files").split("\n"):
                    self.assertTrue(os.path.isabs(f) and os.path.exists(f), f)
            if n + 1 in checkpoint_at:
                d = os.path.join(run, "checkpoints", f"step_{n + 1:010d}")
                os.makedirs(d)
                c.send("CHECKPOINT", [("directory", d)], step=n + 1, t=(n + 1) * DT)
                m = c.recv()
                self.assertEqual((m.type, m.step), ("CHECKPOINT_DONE", n + 1))
                for f in m.get("files").split("\n"):
                    self.assertTrue(im.plain_name(f) and os.path.exists(os.path.join(d, f)), f)
            if not streamed and n + 1 < first + steps:
                c.send("STEP", step=n + 1, t=(n + 1) * DT, dt=DT)
                pf = c.recv()
        c.send("BYE")
        bye = c.recv()
        self.assertEqual(bye.type, "BYE")
        code, out = c.finish(self)
        self.assertEqual(code, 0, out)
        return X0

    def test_output_checkpoint_restart(self):
        with tempfile.TemporaryDirectory() as tmp:
            run = os.path.join(tmp, "run")
            os.makedirs(run)
            for streamed in (True, False):
                with self.subTest(streamed=streamed):
                    for f in os.listdir(run):
                        if f.endswith(".csv"):
                            os.remove(os.path.join(run, f))
                    subprocess.run(["rm", "-rf", os.path.join(run, "checkpoints")], check=True)
                    X0 = self.drive(Coupler(tmp, f"a{streamed}"), 4, run, streamed, output_at=(1, 2, 3, 4),
                                    checkpoint_at=(2,))
                    rows = np.genfromtxt(os.path.join(run, "cell_0.csv"), delimiter=",", names=True)
                    self.assertEqual(len(rows), 4)
                    # the centroid moves 1 mm/s x dt a step
                    self.assertAlmostEqual(rows["centroid_x_m"][-1] - X0[:, 0].mean(), 4 * 1e-3 * DT, delta=1e-16)
                    d = os.path.join(run, "checkpoints", "step_0000000002")
                    X2 = self.drive(Coupler(tmp, f"b{streamed}"), 1, run, streamed, first=2, restart=d,
                                    output_at=(3,))
                    self.assertTrue(np.allclose(X2[:, 0], X0[:, 0] + 2 * 1e-3 * DT, rtol=0, atol=1e-18))
                    rows = np.genfromtxt(os.path.join(run, "cell_0.csv"), delimiter=",", names=True)
                    self.assertEqual(len(rows), 3)  # steps 1, 2 kept; 3 written again; 4 dropped

    def test_reference_mesh_order_is_the_wire_order(self):
        X, T = im.icosphere(1)
        X = X * 3e-6 + 6e-6
        perm = np.random.default_rng(1).permutation(len(X))  # another node order than the generator's
        inv = np.argsort(perm)
        Xp, Tp = X[perm], inv[T]
        body = "".join(f"{a!r} {b!r} {c!r}\n" for a, b, c in Xp) + "".join(f"3 {a} {b} {c}\n" for a, b, c in Tp)
        mesh = (im.PLY_HEADER.format(n=len(Xp), m=len(Tp)) + body).encode()
        with tempfile.TemporaryDirectory() as tmp:
            X0 = self.drive(Coupler(tmp, "m"), 1, tmp, True, mesh=mesh)
            self.assertTrue(np.array_equal(X0, Xp))

    def test_membrane_only_scene_answers_step_with_step_done(self):
        config = CONFIG.replace('[domain]\ndx = "1 um"\n', "")
        with tempfile.TemporaryDirectory() as tmp:
            c = Coupler(tmp, "solo")
            c.start()
            self.assertEqual(c.recv().type, "HELLO")
            c.send("WELCOME", [("config", config), ("units", "SI"), ("streamed_steps", True)])
            self.assertEqual(c.recv().type, "CONFIG")
            for n in range(3):  # without a fluid dt is 1 and t = n (docs/protocol.md 4.1.3)
                c.send("STEP", step=n, t=float(n), dt=1.0)
                m = c.recv()
                self.assertEqual((m.type, m.step, m.t), ("STEP_DONE", n + 1, n + 1.0))
            c.send("BYE")
            self.assertEqual(c.recv().type, "BYE")
            code, out = c.finish(self)
            self.assertEqual(code, 0, out)


if __name__ == "__main__":
    unittest.main(verbosity=1)
