"""Two plexus run directories hold the same results, bit for bit (tests/fluid/mpi.cmake).

  same_outputs.py REFERENCE OTHER
Every fluid_*.h5 and cells_*.h5 of REFERENCE: the same datasets with the same bytes in OTHER
(HDF5 files themselves differ in their time stamps); every *.csv the same bytes. Exits 1 naming
the first difference.
"""
import pathlib
import sys

import h5py
import numpy as np


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, np.asarray(obj[()])) if isinstance(obj, h5py.Dataset) else None)
    return out


def main(reference, other):
    reference, other = pathlib.Path(reference), pathlib.Path(other)
    files = sorted(reference.glob("fluid_*.h5")) + sorted(reference.glob("cells_*.h5"))
    if not files:
        print(f"no fluid_*.h5 in {reference}")
        return 1
    for a in files:
        b = other / a.name
        if not b.exists():
            print(f"{b} is missing")
            return 1
        x, y = datasets(a), datasets(b)
        if x.keys() != y.keys():
            print(f"{a.name}: datasets {sorted(x)} against {sorted(y)}")
            return 1
        for k in x:
            if x[k].dtype != y[k].dtype or x[k].shape != y[k].shape or x[k].tobytes() != y[k].tobytes():
                print(f"{a.name}: {k} differs")
                return 1
    for a in sorted(reference.glob("*.csv")):
        if a.read_bytes() != (other / a.name).read_bytes():
            print(f"{a.name} differs")
            return 1
    print(f"{other}: {len(files)} field files and the CSV files equal to {reference}'s")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
