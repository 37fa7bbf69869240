#!/usr/bin/python3
"""Write configs/geometry/plexus_synthetic.png: a SYNTHETIC, plexus-like vessel mask.

This is NOT the microscopy image of the seed paper (a caudal vein plexus of a zebrafish embryo
32 h post fertilisation), which is not available here. It is a stand-in with the same character:
a honeycomb of vessels 100 um wide overall, some vessels split by round intussusceptive pillars,
blood entering on the left edge and leaving on the right edge.

Geometry (all in um; pixel size 0.5 um, so 800 x 200 pixels for 400 x 100 um):
  - vessels of width 12 um along the edges of a hexagonal tiling whose cells are 40 um apart;
  - the network is clipped to 5 < y < 95 um (solid margin = the plexus' outer walls);
  - every third vessel segment carries a pillar of radius 2.5 um at its midpoint;
  - white (255) is fluid, black (0) is solid: read it with threshold 0.5, fluid colour Light.

Usage: /usr/bin/python3 scripts/make_plexus_mask.py [output.png]
Needs only numpy; the PNG is written with zlib and struct.
"""
import struct
import sys
import zlib
from pathlib import Path

import numpy as np

PIXEL = 0.5                 # um per pixel
LENGTH, WIDTH = 400.0, 100.0
SPACING = 40.0              # distance between hexagon centres
VESSEL = 12.0               # vessel width
MARGIN = 5.0                # solid band along the top and bottom edges
PILLAR_RADIUS = 2.5
PILLAR_EVERY = 3


def honeycomb_edges():
    """Unique edges (pairs of vertices) of the hexagons covering the domain and a ring around it."""
    radius = SPACING / np.sqrt(3.0)          # centre-to-vertex distance of the hexagon
    edges = set()
    rows = int(WIDTH / (SPACING * np.sqrt(3) / 2)) + 3
    cols = int(LENGTH / SPACING) + 3
    for j in range(-1, rows):
        for i in range(-1, cols):
            cx = i * SPACING + (0.5 * SPACING if j % 2 else 0.0)
            cy = j * SPACING * np.sqrt(3) / 2
            # Pointy-topped hexagon: vertices at 30 + 60 k degrees.
            angles = np.deg2rad(30.0 + 60.0 * np.arange(6))
            vx = np.round(cx + radius * np.cos(angles), 6)
            vy = np.round(cy + radius * np.sin(angles), 6)
            for k in range(6):
                a = (vx[k], vy[k])
                b = (vx[(k + 1) % 6], vy[(k + 1) % 6])
                edges.add((min(a, b), max(a, b)))
    return sorted(edges)


def segment_distance(px, py, a, b):
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def mask():
    nx, ny = int(round(LENGTH / PIXEL)), int(round(WIDTH / PIXEL))
    x = (np.arange(nx) + 0.5) * PIXEL
    y = (np.arange(ny) + 0.5) * PIXEL
    px, py = np.meshgrid(x, y)               # py: distance from the bottom edge
    fluid = np.zeros((ny, nx), dtype=bool)
    pillars = []
    for n, (a, b) in enumerate(honeycomb_edges()):
        fluid |= segment_distance(px, py, a, b) <= 0.5 * VESSEL
        if n % PILLAR_EVERY == 0:
            pillars.append((0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])))
    for cx, cy in pillars:
        fluid &= np.hypot(px - cx, py - cy) > PILLAR_RADIUS
    fluid &= (py > MARGIN) & (py < WIDTH - MARGIN)
    return np.flipud(fluid)                  # image row 0 is the top (largest y)


def write_png(path, gray):
    height, width = gray.shape
    raw = b"".join(b"\x00" + gray[r].astype(np.uint8).tobytes() for r in range(height))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)  # 8-bit gray
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9))
                           + chunk(b"IEND", b""))


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "configs/geometry/plexus_synthetic.png"
    fluid = mask()
    write_png(out, np.where(fluid, 255, 0))
    print(f"{out}: {fluid.shape[1]} x {fluid.shape[0]} px at {PIXEL} um/px "
          f"({LENGTH:g} x {WIDTH:g} um), fluid fraction {fluid.mean():.3f}")


if __name__ == "__main__":
    main()
