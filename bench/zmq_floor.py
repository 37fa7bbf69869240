#!/usr/bin/python3
"""The floor under plexus-bench-coupling: ZeroMQ alone moving one streamed step's messages.

Three processes, as in a plexus run: a ROUTER that only forwards frames (no protocol headers,
no checks) and two DEALERs. The membrane sends positions and forces (2 x 2562 x 3 float64 per
cell), the router forwards them to the fluid, the fluid answers with velocities (1 array), the
router forwards them to the membrane: the four hops of docs/protocol.md 4.2.1. Compare the time
per step with the coupling column of plexus-bench-coupling (docs/replace_membrane.md).

    /usr/bin/python3 bench/zmq_floor.py [cells]      (pyzmq and numpy from Debian)
"""
import multiprocessing as mp
import os
import sys
import tempfile
import time

import numpy as np
import zmq

NODES_PER_CELL = 2562


def coupler(endpoint, steps):
    ctx = zmq.Context()
    router = ctx.socket(zmq.ROUTER)
    router.bind(endpoint)
    peers = {}
    while len(peers) < 2:
        identity, role = router.recv_multipart()[:2]
        peers[role] = identity
    for identity in peers.values():
        router.send_multipart([identity, b"go"])
    for _ in range(steps):
        frames = router.recv_multipart(copy=False)  # membrane: positions, forces
        router.send_multipart([peers[b"fluid"]] + frames[1:], copy=False)
        frames = router.recv_multipart(copy=False)  # fluid: velocities
        router.send_multipart([peers[b"membrane"]] + frames[1:], copy=False)


def participant(endpoint, role, values, steps, result):
    ctx = zmq.Context()
    dealer = ctx.socket(zmq.DEALER)
    dealer.connect(endpoint)
    dealer.send(role.encode())
    dealer.recv()
    a, b = np.zeros(values), np.zeros(values)
    if role == "fluid":
        for _ in range(steps):
            dealer.recv_multipart(copy=False)
            dealer.send_multipart([a], copy=False)
        return
    start = time.perf_counter()
    dealer.send_multipart([a, b], copy=False)
    for _ in range(steps - 1):
        dealer.recv_multipart(copy=False)
        dealer.send_multipart([a, b], copy=False)
    dealer.recv_multipart(copy=False)
    result.put((time.perf_counter() - start) / steps)


def main():
    cells = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    values = 3 * NODES_PER_CELL * cells
    steps = max(100, 2000 // cells)
    endpoint = "ipc://" + os.path.join(tempfile.mkdtemp(prefix="plexus-zmq-floor-"), "relay.sock")
    times = []
    for _ in range(5):
        result = mp.Queue()
        procs = [mp.Process(target=coupler, args=(endpoint, steps)),
                 mp.Process(target=participant, args=(endpoint, "fluid", values, steps, result)),
                 mp.Process(target=participant, args=(endpoint, "membrane", values, steps, result))]
        for p in procs:
            p.start()
        times.append(result.get())
        for p in procs:
            p.join()
    times.sort()
    print("%d cell(s) of %d nodes, ipc, %d steps x 5: %.3f ms per step (median; range %.3f-%.3f)"
          % (cells, NODES_PER_CELL, steps, 1e3 * times[2], 1e3 * times[0], 1e3 * times[-1]))


if __name__ == "__main__":
    main()
