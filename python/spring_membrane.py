#!/usr/bin/python3
"""spring_membrane.py: a membrane participant of plexus written from docs/protocol.md alone.

    /usr/bin/python3 python/spring_membrane.py --connect ipc:///tmp/run/coupler.sock [--role membrane/0]

A replacement for plexus-membrane (docs/replace_membrane.md): spherical cells as icospheres,
linear springs on the mesh edges plus a global volume penalty, moved by explicit Euler.

  spring force on node i of edge (i, j):  F_i = k (|x_j - x_i| - l_ij) (x_j - x_i) / |x_j - x_i|
      with the rest lengths l_ij of the initial mesh and k = 4 Gs / sqrt(3): the small-strain
      shear modulus of a triangular network of linear springs is Gs = sqrt(3) k / 4
      (Dao, Li and Suresh, J. Mech. Phys. Solids 54, 2006, eq. 9 at zero persistence length).
  volume penalty:  E_V = kV A0 / 2 ((V - V0) / V0)^2   (as membrane/src/dupin.cpp; Dupin et al.,
      Phys. Rev. E 75, 2007), V = sum_t x0 . (x1 x x2) / 6 over the outward triangles.
  motion:  X_{n+1} = X_n + u(X_n) dt   (seed eq. 17, no inertia).

Reads [membrane] (parameters = "human" | "seed", ks = 3 Gs and volume = kV in N/m override the
set, as for plexus-membrane) and [[cells]] (shape = "sphere", radius, subdivisions, center) of the
WELCOME config; any key it cannot honour is refused with an ABORT naming it and the fix.
Needs Debian's /usr/bin/python3 (>= 3.11 for tomllib) with python3-numpy and python3-zmq.
"""
import argparse
import math
import os
import re
import sys
import time
import tomllib

import numpy as np
import zmq
from zmq.utils.monitor import recv_monitor_message

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plexus_protocol as pp  # noqa: E402

SOFTWARE_VERSION = (f"spring_membrane.py 1.0 (Python {sys.version.split()[0]}, numpy {np.__version__}, "
                    f"pyzmq {zmq.__version__})")

# Moduli sets of membrane/src/moduli.cpp: Gs (N/m) and kV (N/m).
PARAMETER_SETS = {"human": (5.3e-6, 50 * 5.3e-6),  # Mills et al. 2004
                  "seed": (0.75e-3 / 3, 50e-6)}


class Refusal(Exception):
    """The run cannot go on; the reason names the cause and the fix."""


class Aborted(Exception):
    """The coupler (or another participant) aborted the run."""


# --- quantities: "4 um", "15.9 uN/m" (docs/scenes.md) ------------------------------------------

PREFIXES = {"p": 1e-12, "n": 1e-9, "u": 1e-6, "µ": 1e-6, "m": 1e-3, "c": 1e-2, "k": 1e3}
UNITS = {  # factor to SI, exponents of (kg, m, s)
    "m": (1.0, (0, 1, 0)), "g": (1e-3, (1, 0, 0)), "s": (1.0, (0, 0, 1)), "N": (1.0, (1, 1, -2)),
    "Pa": (1.0, (1, -1, -2)), "J": (1.0, (1, 2, -2)), "Hz": (1.0, (0, 0, -1)),
}
LENGTH, TENSION = (0, 1, 0), (1, 0, -2)
DIMENSION_NAMES = {LENGTH: "a length (um, m)", TENSION: "a tension (N/m, uN/m)"}


def _unit(word):
    name, _, power = word.partition("^")
    exponent = int(power) if power else 1
    if name in UNITS:
        factor, dims = UNITS[name]
    elif name[:1] in PREFIXES and name[1:] in UNITS:
        factor, dims = UNITS[name[1:]]
        factor *= PREFIXES[name[:1]]
    else:
        raise ValueError(f"unknown unit '{name}'")
    return factor ** exponent, tuple(d * exponent for d in dims)


def quantity(value, dims, key):
    """SI value of a quantity string such as "4 um"; refuses numbers without units and wrong dimensions."""
    expected = DIMENSION_NAMES[dims]
    fix = f"give {key} as a string with a unit of {expected}, e.g. \"{'4 um' if dims == LENGTH else '5.3 uN/m'}\""
    if not isinstance(value, str):
        raise Refusal(f"{key}: expected {expected} as a string with a unit, got {value!r}; fix: {fix}")
    match = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(.*?)\s*", value)
    try:
        number = float(match.group(1))
        factor, got = 1.0, (0, 0, 0)
        parts = match.group(2).split("/")
        for i, part in enumerate(parts):
            for word in part.replace("*", " ").split():
                f, d = _unit(word)
                sign = 1 if i == 0 else -1
                factor *= f ** sign
                got = tuple(a + sign * b for a, b in zip(got, d))
    except (AttributeError, ValueError) as e:
        raise Refusal(f"{key}: cannot read '{value}' ({e}); fix: {fix}") from None
    if got != dims:
        raise Refusal(f"{key}: wrong unit in '{value}': expected {expected}; fix: {fix}")
    return number * factor


# --- meshes ---------------------------------------------------------------------------------------

def icosphere(subdivisions, radius):
    """Nodes (N, 3) and outward triangles (T, 3) of an icosahedron refined `subdivisions` times,
    nodes projected onto the sphere: N = 10 4^s + 2 (642 for s = 3, 2562 for s = 4)."""
    g = (1 + math.sqrt(5)) / 2
    nodes = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g), (0, -1, -g), (0, 1, -g),
             (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    nodes = [np.array(p) / np.linalg.norm(p) for p in nodes]
    triangles = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
                 (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
                 (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        midpoints, refined = {}, []

        def midpoint(a, b):
            key = (min(a, b), max(a, b))
            if key not in midpoints:
                p = nodes[a] + nodes[b]
                nodes.append(p / np.linalg.norm(p))
                midpoints[key] = len(nodes) - 1
            return midpoints[key]

        for a, b, c in triangles:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            refined += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        triangles = refined
    return radius * np.array(nodes), np.array(triangles, dtype=np.int64)


REFERENCE_MESH = re.compile(r"reference_meshes/cell_(0|[1-9][0-9]*)\.ply")


def read_reference_mesh(data, name):
    """A reference mesh attached to WELCOME (docs/protocol.md 4.1.2): ASCII PLY, N lines "x y z" in m
    and M lines "3 a b c" (0-based, counter-clockwise seen from outside). Nodes (N, 3) and triangles
    (M, 3); ValueError naming what is wrong."""
    try:
        lines = bytes(data).decode("ascii").split("\n")
    except UnicodeDecodeError:
        raise ValueError(f"the attachment {name} is not ASCII text") from None
    if lines[:2] != ["ply", "format ascii 1.0"] or "end_header" not in lines:
        raise ValueError(f"the attachment {name} is not an ASCII PLY file with an end_header line")
    end = lines.index("end_header")
    counts = {w[1]: w[2] for w in (line.split() for line in lines[2:end]) if len(w) == 3 and w[0] == "element"}
    try:
        n, m = int(counts["vertex"]), int(counts["face"])
        body = lines[end + 1:]
        x = np.array([[float(v) for v in body[i].split()] for i in range(n)], dtype=float).reshape(n, 3)
        faces = np.array([[int(v) for v in body[n + i].split()] for i in range(m)], dtype=np.int64).reshape(m, 4)
    except (KeyError, ValueError, IndexError) as e:
        raise ValueError(f"the attachment {name} is truncated or malformed ({e})") from None
    t = faces[:, 1:]
    if np.any(faces[:, 0] != 3) or not np.all(np.isfinite(x)) or t.min(initial=0) < 0 or t.max(initial=0) >= n:
        raise ValueError(f"the attachment {name} has a face that is not a triangle of its nodes, or a node "
                         "that is not finite")
    return x, t


def edges_of(triangles):
    """Each undirected edge once, (E, 2)."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


# --- the spring network ---------------------------------------------------------------------------

class SpringNetwork:
    """All cells in flat arrays: nodes X (N, 3), edges (E, 2) with rest lengths, triangles (T, 3),
    the cell of each node and triangle, and per cell the reference volume and area."""

    def __init__(self, cells, shear_modulus, volume_modulus):
        xs, tris, node_cell, offset = [], [], [], 0
        for c, (x, t) in enumerate(cells):
            xs.append(x)
            tris.append(t + offset)
            node_cell.append(np.full(len(x), c))
            offset += len(x)
        self.x = np.concatenate(xs)
        self.triangles = np.concatenate(tris)
        self.node_cell = np.concatenate(node_cell)
        self.triangle_cell = self.node_cell[self.triangles[:, 0]]
        self.cell_count = len(cells)
        self.edges = edges_of(self.triangles)
        self.rest_length = np.linalg.norm(self.x[self.edges[:, 1]] - self.x[self.edges[:, 0]], axis=1)
        self.k = 4 * shear_modulus / math.sqrt(3)
        self.kv = volume_modulus
        self.volume0 = self.volumes()
        self.area0 = self.areas()

    def _per_cell(self, values):
        return np.bincount(self.triangle_cell, weights=values, minlength=self.cell_count)

    def _corners(self):
        t = self.triangles
        return self.x[t[:, 0]], self.x[t[:, 1]], self.x[t[:, 2]]

    def volumes(self):
        x0, x1, x2 = self._corners()
        return self._per_cell(np.einsum("ij,ij->i", x0, np.cross(x1, x2)) / 6)

    def areas(self):
        x0, x1, x2 = self._corners()
        return self._per_cell(0.5 * np.linalg.norm(np.cross(x1 - x0, x2 - x0), axis=1))

    def centroids(self):
        """Volume centroids: sum_t V_t (x0 + x1 + x2) / 4 / V (the tetrahedra with the origin)."""
        x0, x1, x2 = self._corners()
        v = np.einsum("ij,ij->i", x0, np.cross(x1, x2)) / 6
        c = np.stack([self._per_cell(v * (x0 + x1 + x2)[:, k] / 4) for k in range(3)], axis=1)
        return c / self.volumes()[:, None]

    def _scatter(self, nodes, vectors, out):
        for k in range(3):
            out[:, k] += np.bincount(nodes, weights=vectors[:, k], minlength=len(out))

    def forces(self):
        """F = -dE/dX of the springs and the volume penalty, (N, 3) in N."""
        f = np.zeros_like(self.x)
        i, j = self.edges[:, 0], self.edges[:, 1]
        d = self.x[j] - self.x[i]
        length = np.linalg.norm(d, axis=1)
        pull = (self.k * (length - self.rest_length) / length)[:, None] * d  # on i, towards j when stretched
        self._scatter(i, pull, f)
        self._scatter(j, -pull, f)
        # dE_V/dV = kV A0 (V - V0) / V0^2; dV/dx0 = x1 x x2 / 6 and cyclically.
        x0, x1, x2 = self._corners()
        v0 = self.volume0
        pressure = (self.kv * self.area0 * (self.volumes() - v0) / v0 ** 2)[self.triangle_cell][:, None]
        for corner, (a, b) in enumerate([(x1, x2), (x2, x0), (x0, x1)]):
            self._scatter(self.triangles[:, corner], -pressure * np.cross(a, b) / 6, f)
        return f


def read_cells(config, meshes=None):
    """The spring network of the WELCOME config ([membrane] and [[cells]] of the scene). `meshes`:
    the reference meshes of the WELCOME by cell index, which replace the cells' shapes (any shape
    then runs: docs/protocol.md 4.1.2)."""
    meshes = meshes or {}
    membrane = dict(config.get("membrane", {}))
    parameter_set = membrane.pop("parameters", "human")
    if parameter_set not in PARAMETER_SETS:
        raise Refusal(f"membrane.parameters: unknown set '{parameter_set}'; fix: choose \"human\" or \"seed\" "
                      "(or give ks and volume)")
    gs, kv = PARAMETER_SETS[parameter_set]
    if "ks" in membrane:
        gs = quantity(membrane.pop("ks"), TENSION, "membrane.ks") / 3
    if "volume" in membrane:
        kv = quantity(membrane.pop("volume"), TENSION, "membrane.volume")
    if membrane:
        key = next(iter(membrane))
        raise Refusal(f"membrane.{key}: the spring membrane has only ks (= 3 Gs) and volume; fix: remove "
                      f"{key}, or run this scene with plexus-membrane (FEM: law, ka, area and bending terms)")
    if gs <= 0 or kv < 0:
        raise Refusal(f"membrane: ks = {3 * gs} N/m and volume = {kv} N/m; fix: give ks > 0 and volume >= 0")
    cells = []
    for n, cell in enumerate(config.get("cells", [])):
        if n in meshes:
            cells.append(meshes[n])
            continue
        where = f"cells[{n}]"
        cell = dict(cell)
        shape = cell.pop("shape", None)
        if shape != "sphere":
            raise Refusal(f"{where}.shape: the spring membrane generates only spheres, got {shape!r}; fix: "
                          "shape = \"sphere\" with a radius, or run this scene with plexus-membrane")
        radius = quantity(cell.pop("radius", None), LENGTH, where + ".radius")
        subdivisions = cell.pop("subdivisions", 3)
        if not isinstance(subdivisions, int) or not 1 <= subdivisions <= 6:
            raise Refusal(f"{where}.subdivisions: {subdivisions!r} is not in 1..6; fix: use 3 (642 nodes) or "
                          "4 (2562 nodes)")
        center = cell.pop("center", None)
        if not isinstance(center, list) or len(center) != 3:
            raise Refusal(f"{where}.center: expected three lengths, got {center!r}; fix: "
                          "center = [\"20 um\", \"30 um\", \"5 um\"]")
        center = np.array([quantity(c, LENGTH, f"{where}.center[{k}]") for k, c in enumerate(center)])
        if cell:
            key = next(iter(cell))
            raise Refusal(f"{where}.{key}: not a key of a spring-membrane cell; fix: remove it (keys: shape, "
                          "radius, subdivisions, center)")
        x, t = icosphere(subdivisions, radius)
        cells.append((x + center, t))
    if not cells:
        raise Refusal("cells: the scene has no [[cells]]; fix: add at least one [[cells]] table")
    return SpringNetwork(cells, gs, kv), parameter_set


# --- the participant ------------------------------------------------------------------------------

class Link:
    """The DEALER socket, its monitor and the sequence rules; every wait is a bounded poll."""

    def __init__(self, endpoint, role, heartbeat_ms):
        self.role, self.last_step = role, 0
        self.context = zmq.Context()
        self.sock = pp.connect(self.context, endpoint, role, heartbeat_ms, 3 * heartbeat_ms)
        self.monitor = self.sock.get_monitor_socket(zmq.EVENT_DISCONNECTED)
        self.poller = zmq.Poller()
        self.poller.register(self.sock, zmq.POLLIN)
        self.poller.register(self.monitor, zmq.POLLIN)
        self.channel = pp.Channel()

    def send(self, msg):
        pp.send(self.sock, self.channel, msg)

    def receive(self, timeout_s, waiting_for, refusal_ends=False):
        """The next valid message of the coupler. Refused messages are answered with ERROR and
        skipped (or end the run, if refusal_ends: in the handshake); an ABORT raises Aborted even
        when its sequence number is off (the refused message before it took one); a lost coupler
        or timeout_s of silence raises Refusal."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise Refusal(f"no {waiting_for} from the coupler within {timeout_s:g} s; fix: start "
                              "plexus-coupler first, check the endpoint and its log, or raise the timeout")
            events = dict(self.poller.poll(min(left, 0.5) * 1000))
            if self.monitor in events:
                event = recv_monitor_message(self.monitor)
                if event["event"] == zmq.EVENT_DISCONNECTED:
                    raise Refusal(f"peer lost: coupler (last seen at step {self.last_step}); fix: see the "
                                  "coupler's log; the run stops")
            if self.sock not in events:
                continue
            msg = None
            try:
                msg = pp.decode(self.sock.recv_multipart())
                self.channel.check(msg)
            except pp.DecodeError as e:
                print(f"{self.role}: refused a message from the coupler: {e}", file=sys.stderr, flush=True)
                self.send(pp.error(self.role, "coupler", e))
                if refusal_ends:
                    raise Refusal(f"the coupler's {waiting_for} was refused: {e}; fix: use a plexus-coupler "
                                  f"of protocol {pp.VERSION_MAJOR}.x") from None
                if msg is None or msg.type != "ABORT":
                    continue
            self.last_step = msg.step
            if msg.type == "ABORT":
                raise Aborted(f"run aborted by {msg.map.get('origin', 'coupler')}: {msg.map.get('reason', '')}")
            return msg

    def close(self):
        self.sock.disable_monitor()
        self.monitor.close()
        self.sock.close()  # ZMQ_LINGER is finite (pp.connect)
        self.context.term()


class SpringMembrane:
    def __init__(self, link, connect_timeout, idle_timeout):
        self.link, self.idle_timeout = link, idle_timeout
        self.started, self.waiting = time.monotonic(), 0.0
        self.series = {}  # cell -> open CSV file
        welcome = link.receive(connect_timeout, "WELCOME", refusal_ends=True)
        if welcome.type == "ERROR":
            raise Refusal(f"the coupler refused the HELLO: {welcome.map.get('reason', '')}; fix: use a coupler "
                          f"of protocol {pp.VERSION_MAJOR}.x and a role of the scene")
        if welcome.type != "WELCOME":
            raise Refusal(f"expected WELCOME after HELLO, got {welcome.type}; fix: connect to a plexus-coupler")
        self.restart = welcome.map.get("restart")
        self.streamed = welcome.map.get(pp.STREAMED_STEPS) is True
        try:
            config = tomllib.loads(welcome.map["config"])
        except (KeyError, tomllib.TOMLDecodeError) as e:
            raise Refusal(f"the WELCOME config is not TOML ({e}); fix: use a plexus-coupler of the same version")
        self.net, parameter_set = read_cells(config, self.reference_meshes(welcome, len(config.get("cells", []))))
        if self.restart:
            self.restore(self.restart)
        summary = (f"{link.role} ready: {self.net.cell_count} cells, {len(self.net.x)} nodes, spring network "
                   f"(k = {self.net.k:.3g} N/m, kV = {self.net.kv:.3g} N/m, parameters \"{parameter_set}\")")
        print(summary, flush=True)
        link.send(pp.Message("CONFIG", map={"node_count": len(self.net.x), "dt_max": 0.0, "summary": summary}))
        # compute_s counts from CONFIG, as the coupler's wall clock does from the first STEP
        # (docs/protocol.md 4.2): the setup and a restore before it are not part of the run.
        self.started, self.waiting = time.monotonic(), 0.0

    def reference_meshes(self, welcome, cell_count):
        """The WELCOME's reference meshes (docs/protocol.md 4.1.2), by cell: all cells or none. A
        malformed one is refused with ERROR bad_value naming the attachment."""
        meshes, why = {}, None
        for f in welcome.fields:
            match = REFERENCE_MESH.fullmatch(f.name)
            if not match:
                continue
            try:
                meshes[int(match.group(1))] = read_reference_mesh(f.data.ravel(), f.name)
            except ValueError as e:
                why = str(e)
                break
        if why is None and meshes and set(meshes) != set(range(cell_count)):
            why = f"the WELCOME attaches reference meshes for the cells {sorted(meshes)} of {cell_count}"
        if why is not None:
            self.link.send(pp.error(self.link.role, "coupler", pp.DecodeError(
                "bad_value", "WELCOME", "one reference mesh per cell (docs/protocol.md 4.1.2)", why)))
            raise Refusal(f"{self.link.role} refused WELCOME from coupler (bad_value): {why}; fix: send each "
                          "cell's reference mesh as plexus run writes it, or none")
        if meshes:
            print(f"{self.link.role}: {len(meshes)} cells from the WELCOME's reference meshes", flush=True)
        return meshes

    def file_role(self):
        return self.link.role.replace("/", "_")

    def serve(self):
        handlers = {"STEP": self.send_forces, "VELOCITIES": self.move, "OUTPUT": self.output,
                    "CHECKPOINT": self.checkpoint}
        while True:
            since = time.monotonic()
            msg = self.link.receive(self.idle_timeout, "request")
            self.waiting += time.monotonic() - since
            if msg.type == "BYE":
                self.link.send(pp.bye("done"))
                return
            if msg.type == "ERROR":  # docs/protocol.md 6: logged, never answered; the ABORT follows
                print(f"{self.link.role}: the coupler refused a message: {msg.map.get('reason', '')}",
                      file=sys.stderr, flush=True)
                continue
            if msg.type not in handlers:
                self.link.send(pp.error(self.link.role, "coupler", pp.DecodeError(
                    "unexpected_type", msg.type, "STEP, VELOCITIES, OUTPUT, CHECKPOINT or BYE", msg.type)))
                continue
            handlers[msg.type](msg)

    # STEP n: F(X_n), sent with X_n.
    def send_forces(self, msg):
        self.link.send(pp.positions_forces(msg.step, msg.time, msg.dt, self.net.x, self.net.forces()))

    # VELOCITIES n: X_{n+1} = X_n + u dt, answered with STEP_DONE(n+1), or with streamed steps by
    # POSITIONS_FORCES(n+1) (docs/protocol.md 4.2.1). A new array: the one sent is not copied.
    def move(self, msg):
        u = msg.field("velocities").data
        if u.shape != self.net.x.shape:
            raise Refusal(f"VELOCITIES of step {msg.step} carry {len(u)} nodes, expected {len(self.net.x)}; fix: "
                          "the fluid must answer with one velocity per node sent in POSITIONS_FORCES")
        x = self.net.x + u * msg.dt
        if not np.isfinite(x).all():
            raise Refusal(f"non-finite node positions after step {msg.step}; fix: lower dt (fluid tau or dx) "
                          "or the moduli")
        self.net.x = x
        if self.streamed:
            done = pp.positions_forces(msg.step + 1, msg.time + msg.dt, msg.dt, self.net.x, self.net.forces())
        else:
            done = pp.step_done(msg.step + 1, msg.time + msg.dt)
        done.map["compute_s"] = time.monotonic() - self.started - self.waiting
        self.link.send(done)

    # OUTPUT: one row per cell in <directory>/cell_<id>.csv (the leading columns of plexus-membrane's).
    def output(self, msg):
        directory = msg.map["directory"]
        centroids, volumes, areas = self.net.centroids(), self.net.volumes(), self.net.areas()
        files = []
        for c in range(self.net.cell_count):
            name = f"cell_{c}.csv"
            if c not in self.series:
                path = os.path.join(directory, name)
                resume = self.restart is not None and os.path.exists(path)
                self.series[c] = open(path, "a" if resume else "w", encoding="utf-8")
                if not resume:
                    self.series[c].write("time [s],centroid_x [m],centroid_y [m],centroid_z [m],volume [m^3],"
                                         "area [m^2]\n")
            row = [msg.time, *centroids[c], volumes[c], areas[c]]
            self.series[c].write(",".join(f"{v:.17g}" for v in row) + "\n")
            self.series[c].flush()
            files.append(name)
        self.link.send(pp.Message("OUTPUT_DONE", step=msg.step, time=msg.time, map={"files": "\n".join(files)}))

    # CHECKPOINT: the node positions, written to a temporary name and renamed (crash safe).
    def checkpoint(self, msg):
        name = self.file_role() + ".npy"
        path = os.path.join(msg.map["directory"], name)
        with open(path + ".tmp", "wb") as f:
            np.save(f, self.net.x)
            f.flush()
            os.fsync(f.fileno())
        os.replace(path + ".tmp", path)
        self.link.send(pp.Message("CHECKPOINT_DONE", step=msg.step, time=msg.time, map={"files": name}))

    def restore(self, directory):
        path = os.path.join(directory, self.file_role() + ".npy")
        try:
            x = np.load(path)
        except OSError as e:
            raise Refusal(f"cannot read the checkpoint {path} ({e}); fix: restart from a checkpoint this "
                          "membrane wrote") from None
        if x.shape != self.net.x.shape:
            raise Refusal(f"the checkpoint {path} holds {len(x)} nodes, the scene {len(self.net.x)}; fix: "
                          "restart with the scene of the checkpointed run")
        self.net.x = x

    def close(self):
        for f in self.series.values():
            f.close()


def main():
    parser = argparse.ArgumentParser(description="spring-network membrane participant of plexus")
    parser.add_argument("--connect", required=True, help="the coupler's endpoint, e.g. ipc:///tmp/run/coupler.sock")
    parser.add_argument("--role", default="membrane/0", help="routing id: membrane/<index>")
    parser.add_argument("--heartbeat", type=float, default=1.0, help="s; a peer silent for 3 is lost")
    parser.add_argument("--connect-timeout", type=float, default=30.0, help="s to wait for the coupler's WELCOME")
    parser.add_argument("--idle-timeout", type=float, default=600.0, help="s to wait for each request of the coupler")
    args = parser.parse_args()
    if not re.fullmatch(r"membrane/\d+", args.role):
        parser.error(f"--role {args.role}: a membrane role is membrane/<index>, e.g. membrane/0")
    link = Link(args.connect, args.role, int(args.heartbeat * 1000))
    link.send(pp.hello(args.role, SOFTWARE_VERSION, ["checkpoint", "output", pp.STREAMED_STEPS]))
    membrane = None
    try:
        membrane = SpringMembrane(link, args.connect_timeout, args.idle_timeout)
        membrane.serve()
        return 0
    except Aborted as e:
        print(f"{args.role}: {e}", file=sys.stderr)
        return 1
    except Refusal as e:
        print(f"{args.role}: error: {e}", file=sys.stderr)
        link.send(pp.abort(args.role, str(e)))
        return 1
    finally:
        if membrane:
            membrane.close()
        link.close()


if __name__ == "__main__":
    sys.exit(main())
