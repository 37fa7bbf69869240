"""Run by pvbatch from test_paraview.cpp: ParaView's XDMF reader opens the example run
(see example_run.hpp) and sees both series, both times and the grid where it was placed.
Usage: pvbatch open_in_paraview.py <run_dir>"""
import sys
from paraview.simple import XDMFReader

run_dir = sys.argv[1]


def check(condition, message):
    if not condition:
        print("FAIL: " + message)
        sys.exit(1)


def close(a, b):
    return abs(a - b) <= 1e-12 * max(abs(a), abs(b), 1e-6)


fluid = XDMFReader(FileNames=[run_dir + "/fluid.xdmf"])
check(list(fluid.TimestepValues) == [0.0, 1e-4], "fluid times %s" % list(fluid.TimestepValues))
fluid.UpdatePipeline(1e-4)
info = fluid.GetDataInformation()
check(info.GetNumberOfPoints() == 4 * 3 * 2, "fluid points %d" % info.GetNumberOfPoints())
# Nodes span x in [1, 2.5] um, y in [-2, -1] um, z in [3, 3.5] um when origin and spacing are read z y x.
bounds = info.GetBounds()
expected = [1e-6, 2.5e-6, -2e-6, -1e-6, 3e-6, 3.5e-6]
check(all(close(a, b) for a, b in zip(bounds, expected)), "fluid bounds %s, expected %s" % (bounds, expected))
names = [fluid.PointData[i].Name for i in range(len(fluid.PointData))]
check(sorted(names) == ["pressure", "solid", "velocity"], "fluid arrays %s" % names)
vx = fluid.PointData["velocity"].GetRange(0)
check(close(vx[0], 1e3 * 1e-6) and close(vx[1], 1e3 * 2.5e-6), "velocity x range %s" % (vx,))

run = XDMFReader(FileNames=[run_dir + "/run.xdmf"])
check(list(run.TimestepValues) == [0.0, 1e-4], "run times %s" % list(run.TimestepValues))
run.UpdatePipeline(1e-4)
points = run.GetDataInformation().GetNumberOfPoints()
check(points == 4 * 3 * 2 + 2 * 4, "run.xdmf points %d, expected fluid 24 + cells 8" % points)
print("OK")
