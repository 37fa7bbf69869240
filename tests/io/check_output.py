#!/usr/bin/python3
"""Independent reader for the output written by tests/io/test_series.cpp.

  check_output.py xdmf <run_dir>        parse fluid.xdmf, cells.xdmf, run.xdmf as XML (stdlib only)
  check_output.py h5py <run_dir>        open every dataset the indices name with h5py, check values
  check_output.py consistent <run_dir>  every index parses and every file it names exists; prints
                                        "<series> <snapshots>" per index

The expected values are the analytic fields the C++ test writes (see test_series.cpp):
grid nx, ny, nz = 4, 3, 2, dx = 0.5 um, origin (1, -2, 3) um; velocity = RATE * position,
pressure = 1 + i + 10 j + 100 k + step Pa, solid = (j == 0); cells are unit tetrahedra scaled by
1 um, shifted by 5 um * id along x and 1 nm * step along y, force = -K (x - centroid).
Exit 77 means "skipped" (h5py missing)."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

NX, NY, NZ = 4, 3, 2
DX = 0.5e-6
ORIGIN = (1e-6, -2e-6, 3e-6)
RATE = 1e3
K = 1e-6
TIMES = [0.0, 1e-4]
STEPS = [0, 10]
CELL_IDS = [3, 7]
TETRA = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def expect(condition, message):
    if not condition:
        fail(message)


def floats(text):
    return [float(v) for v in text.split()]


def close(a, b, tol=1e-12):
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def temporal(root, name):
    domain = root.find("Domain")
    expect(domain is not None, "no <Domain>")
    grids = [g for g in domain.findall("Grid") if g.get("Name") == name]
    expect(len(grids) == 1, "expected one temporal collection named %s" % name)
    g = grids[0]
    expect(g.get("GridType") == "Collection" and g.get("CollectionType") == "Temporal",
           "%s is not a temporal collection" % name)
    return g


def check_fluid_xdmf(run_dir):
    root = ET.parse(os.path.join(run_dir, "fluid.xdmf")).getroot()
    series = temporal(root, "fluid").findall("Grid")
    expect(len(series) == len(TIMES), "fluid: %d snapshots, expected %d" % (len(series), len(TIMES)))
    for grid, time, step in zip(series, TIMES, STEPS):
        expect(close(float(grid.find("Time").get("Value")), time), "fluid: time %s" % grid.find("Time").get("Value"))
        topo = grid.find("Topology")
        expect(topo.get("TopologyType") == "3DCoRectMesh", "fluid topology " + str(topo.get("TopologyType")))
        expect(topo.get("Dimensions").split() == [str(NZ), str(NY), str(NX)],
               "fluid Dimensions '%s', expected z y x = '%d %d %d'" % (topo.get("Dimensions"), NZ, NY, NX))
        geo = grid.find("Geometry")
        expect(geo.get("GeometryType") == "ORIGIN_DXDYDZ", "fluid geometry " + str(geo.get("GeometryType")))
        items = {d.get("Name"): floats(d.text) for d in geo.findall("DataItem")}
        expect(all(close(a, b) for a, b in zip(items["Origin"], ORIGIN[::-1])) and len(items["Origin"]) == 3,
               "fluid Origin %s, expected z y x %s" % (items["Origin"], ORIGIN[::-1]))
        expect(items["Spacing"] == [DX] * 3, "fluid Spacing %s" % items["Spacing"])
        attrs = {a.get("Name"): a for a in grid.findall("Attribute")}
        expect(sorted(attrs) == ["pressure", "solid", "velocity"], "fluid attributes %s" % sorted(attrs))
        file = "fluid_%08d.h5" % step
        for name, kind, dims, ntype, prec in [("velocity", "Vector", "%d %d %d 3" % (NZ, NY, NX), "Float", "8"),
                                              ("pressure", "Scalar", "%d %d %d" % (NZ, NY, NX), "Float", "8"),
                                              ("solid", "Scalar", "%d %d %d" % (NZ, NY, NX), "UChar", "1")]:
            a = attrs[name]
            item = a.find("DataItem")
            expect(a.get("AttributeType") == kind and a.get("Center") == "Node", "%s: %s" % (name, a.attrib))
            expect(item.get("Dimensions") == dims, "%s Dimensions '%s', expected '%s'" % (name, item.get("Dimensions"), dims))
            expect(item.get("NumberType") == ntype and item.get("Precision") == prec and item.get("Format") == "HDF",
                   "%s DataItem %s" % (name, item.attrib))
            expect(item.text.strip() == file + ":/" + name, "%s path '%s'" % (name, item.text))


def check_cells_xdmf(run_dir):
    root = ET.parse(os.path.join(run_dir, "cells.xdmf")).getroot()
    series = temporal(root, "cells").findall("Grid")
    expect(len(series) == len(TIMES), "cells: %d snapshots" % len(series))
    for snap, time, step in zip(series, TIMES, STEPS):
        expect(snap.get("CollectionType") == "Spatial", "cells snapshot is not a spatial collection")
        expect(close(float(snap.find("Time").get("Value")), time), "cells time")
        cells = snap.findall("Grid")
        expect([c.get("Name") for c in cells] == ["cell_%d" % i for i in CELL_IDS], "cell grids")
        file = "cells_%08d.h5" % step
        for c, cid in zip(cells, CELL_IDS):
            topo = c.find("Topology")
            expect(topo.get("TopologyType") == "Triangle" and topo.get("NumberOfElements") == "4", "cell topology")
            t = topo.find("DataItem")
            expect(t.get("Dimensions") == "4 3" and t.get("NumberType") == "Int" and t.get("Precision") == "4",
                   "triangles DataItem %s" % t.attrib)
            expect(t.text.strip() == "%s:/cell_%d/triangles" % (file, cid), "triangles path " + t.text)
            geo = c.find("Geometry")
            expect(geo.get("GeometryType") == "XYZ", "cell geometry type")
            expect(geo.find("DataItem").get("Dimensions") == "4 3", "positions dims")
            expect(geo.find("DataItem").text.strip() == "%s:/cell_%d/positions" % (file, cid), "positions path")
            force = c.find("Attribute")
            expect(force.get("Name") == "force" and force.get("AttributeType") == "Vector", "force attribute")
            expect(force.find("DataItem").get("Dimensions") == "4 3", "force dims")


def check_run_xdmf(run_dir):
    xi = "{http://www.w3.org/2001/XInclude}include"
    root = ET.parse(os.path.join(run_dir, "run.xdmf")).getroot()
    includes = root.find("Domain").findall(xi)
    expect([i.get("href") for i in includes] == ["fluid.xdmf", "cells.xdmf"], "run.xdmf includes")
    for i, name in zip(includes, ["fluid", "cells"]):
        expect(i.get("xpointer") == "xpointer(//Xdmf/Domain/Grid)", "xpointer " + str(i.get("xpointer")))
        temporal(ET.parse(os.path.join(run_dir, i.get("href"))).getroot(), name)
    # libxml2 (what ParaView's readers use) resolves the includes, when its command-line tool is present.
    if os.path.exists("/usr/bin/xmllint"):
        out = subprocess.run(["/usr/bin/xmllint", "--xinclude", os.path.join(run_dir, "run.xdmf")],
                             capture_output=True, text=True)
        expect(out.returncode == 0, "xmllint --xinclude: " + out.stderr)
        resolved = ET.fromstring(out.stdout)
        temporal(resolved, "fluid")
        temporal(resolved, "cells")


def referenced(run_dir, index):
    """(file, dataset, dims) of every HDF DataItem in an index."""
    root = ET.parse(os.path.join(run_dir, index)).getroot()
    for item in root.iter("DataItem"):
        if item.get("Format") == "HDF":
            file, dataset = item.text.strip().split(":")
            yield file, dataset, tuple(int(d) for d in item.get("Dimensions").split())


def check_h5py(run_dir):
    try:
        import h5py
        import numpy as np
    except ImportError as e:
        print("SKIP: " + str(e))
        sys.exit(77)
    for index in ["fluid.xdmf", "cells.xdmf"]:
        for file, dataset, dims in referenced(run_dir, index):
            with h5py.File(os.path.join(run_dir, file), "r") as f:
                expect(f[dataset].shape == dims, "%s:%s shape %s, XDMF says %s" % (file, dataset, f[dataset].shape, dims))
    # Node positions as a viewer computes them from the index: Origin and Spacing are z y x.
    geometry = ET.parse(os.path.join(run_dir, "fluid.xdmf")).getroot().find(".//Geometry")
    items = {d.get("Name"): floats(d.text) for d in geometry.findall("DataItem")}
    (oz, oy, ox), (dz, dy, dx) = items["Origin"], items["Spacing"]
    k, j, i = np.meshgrid(np.arange(NZ), np.arange(NY), np.arange(NX), indexing="ij")
    position = np.stack([ox + dx * i, oy + dy * j, oz + dz * k], axis=-1)
    for step, time in zip(STEPS, TIMES):
        with h5py.File(os.path.join(run_dir, "fluid_%08d.h5" % step), "r") as f:
            expect(f.attrs["step"] == step and f.attrs["time"] == time, "fluid step/time attributes")
            expect(f.attrs["dx"] == DX and list(f.attrs["origin"]) == list(ORIGIN), "dx/origin attributes")
            expect(f["velocity"].attrs["unit"].decode() == "m/s", "velocity unit")
            expect(f["pressure"].attrs["unit"].decode() == "Pa", "pressure unit")
            expect(np.allclose(f["velocity"][...], RATE * position, rtol=1e-15, atol=0), "velocity != RATE * x")
            expect(f["pressure"].dtype == np.float64, "pressure stored as %s" % f["pressure"].dtype)
            expect(np.array_equal(f["pressure"][...], 1.0 + i + 10 * j + 100 * k + step),
                   "pressure != 1 + i + 10 j + 100 k + step")
            expect(np.array_equal(f["solid"][...], (j == 0).astype(np.uint8)), "solid != (j == 0)")
        with h5py.File(os.path.join(run_dir, "cells_%08d.h5" % step), "r") as f:
            expect(f.attrs["cell_count"] == len(CELL_IDS), "cell_count")
            for cid in CELL_IDS:
                g = f["cell_%d" % cid]
                x = 1e-6 * np.array(TETRA, dtype=float) + np.array([5e-6 * cid, 1e-9 * step, 0])
                expect(np.allclose(g["positions"][...], x, rtol=1e-15, atol=0), "cell %d positions" % cid)
                expect(g["triangles"].dtype == np.int32, "triangles dtype")
                expect(np.array_equal(g["triangles"][...], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]), "triangles")
                expect(np.allclose(g["force"][...], -K * (x - x.mean(axis=0)), rtol=1e-12, atol=1e-30), "force")
                expect(g["force"].attrs["unit"].decode() == "N", "force unit")


def check_consistent(run_dir):
    for index in sorted(n for n in os.listdir(run_dir) if n.endswith(".xdmf") and n != "run.xdmf"):
        root = ET.parse(os.path.join(run_dir, index)).getroot()
        series = root.find("Domain").find("Grid")
        for file, _, _ in referenced(run_dir, index):
            expect(os.path.exists(os.path.join(run_dir, file)), "%s names missing file %s" % (index, file))
        print(series.get("Name"), len(series.findall("Grid")))


if __name__ == "__main__":
    mode, run_dir = sys.argv[1], sys.argv[2]
    if mode == "xdmf":
        check_fluid_xdmf(run_dir)
        check_cells_xdmf(run_dir)
        check_run_xdmf(run_dir)
    elif mode == "h5py":
        check_h5py(run_dir)
    elif mode == "consistent":
        check_consistent(run_dir)
    else:
        fail("unknown mode " + mode)
    print("OK")
