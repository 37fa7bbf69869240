"""Reads back every output a (possibly interrupted) plexus run left in its run directory.

    /usr/bin/python3 test_faults_outputs.py RUN_DIR

Every *.h5 under RUN_DIR must open and each of its datasets must read in full. Every *.xdmf
must parse as XML; each xi:include must name an existing XDMF file, and each HDF DataItem
"file.h5:/dataset" must name an existing file holding that dataset with the DataItem's
Dimensions. Prints one line per problem and "outputs: N h5, M xdmf readable"; exits 1 on any
problem or when there is no output at all.
"""
import pathlib
import sys
import xml.etree.ElementTree as ET

import h5py

XINCLUDE = "{http://www.w3.org/2001/XInclude}include"


def read_h5(path, problems):
    try:
        with h5py.File(path, "r") as f:
            datasets = []
            f.visititems(lambda name, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset) else None)
            for d in datasets:
                d[()]
    except Exception as e:  # noqa: BLE001 - any failure to read is the finding
        problems.append(f"{path}: {e}")


def check_dataitem(xdmf, item, problems):
    text = (item.text or "").strip()
    if item.get("Format") != "HDF":
        return
    file_name, _, dataset = text.partition(":")
    target = xdmf.parent / file_name
    if not target.exists():
        problems.append(f"{xdmf}: references {file_name}, which does not exist")
        return
    dims = tuple(int(n) for n in item.get("Dimensions", "").split())
    try:
        with h5py.File(target, "r") as f:
            shape = f[dataset].shape
    except Exception as e:  # noqa: BLE001
        problems.append(f"{xdmf}: {text}: {e}")
        return
    if shape != dims:
        problems.append(f"{xdmf}: {text} has shape {shape}, the index says {dims}")


def check_xdmf(path, problems):
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        problems.append(f"{path}: not well-formed XML: {e}")
        return
    for inc in root.iter(XINCLUDE):
        if not (path.parent / inc.get("href", "")).exists():
            problems.append(f"{path}: includes {inc.get('href')}, which does not exist")
    for item in root.iter("DataItem"):
        check_dataitem(path, item, problems)


def main():
    run = pathlib.Path(sys.argv[1])
    problems = []
    h5 = sorted(run.rglob("*.h5"))
    xdmf = sorted(run.rglob("*.xdmf"))
    for p in h5:
        read_h5(p, problems)
    for p in xdmf:
        check_xdmf(p, problems)
    if not h5 or not xdmf:
        problems.append(f"{run}: {len(h5)} h5 and {len(xdmf)} xdmf files; expected output written before the fault")
    for p in problems:
        print(p)
    print(f"outputs: {len(h5)} h5, {len(xdmf)} xdmf readable" if not problems else f"{len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
