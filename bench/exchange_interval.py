#!/usr/bin/env python3
"""Exchange interval: error against k = 1 and wall time saved (issue 10, item 3; docs/validation.md,
"Exchange interval").

Two scenes, each run with [coupling] exchange_interval = k for several k, the runs of one scene
interleaved over --reps repetitions so that the machine's load falls on every k alike; wall time is the
median over the repetitions of the coupler's own "wall" figure, reported as a ratio to k = 1 of the same
repetitions.

- capsule: configs/capsule_shear.toml (Skalak capsule, Ca = 0.05, explicit Euler, 642 nodes, 24^3 box)
  for 2400 lattice steps (gamma t = 4.8), outputs every 240 lattice steps; the error is that of the
  Taylor deformation D against k = 1 at the same lattice steps (largest over the outputs, and at the end)
  and of the volume.
- main: the main job's scene (configs/zebrafish_case1_rolling.toml: the seed's stiff cell, implicit
  update, 162 nodes, the synthetic plexus) for --main-ms of its 40 ms, from one developed flow
  (--spin-up FILE, made once by `plexus spin-up` if not given); the error is that of the centroid travel
  and of the seed's cross-section metric against k = 1.

  /usr/bin/python3 bench/exchange_interval.py [--bin build/bin] [--reps 3] [--main-ms 4] [--spin-up FILE]
writes bench/results/exchange_interval.csv and prints the table.
"""
import argparse
import csv
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CAPSULE_K = [1, 2, 4, 8, 10, 16]
MAIN_K = [1, 2, 4, 8]


def rows(path):
    with open(path) as f:
        r = list(csv.reader(f))
    return [[float(x) for x in q] for q in r[1:]]


def wall(run):
    with open(os.path.join(run, "coupler.log")) as f:
        m = re.findall(r"wall (\S+) s, coupler waiting", f.read())
    return float(m[-1])


def capsule_scene(tmp, k):
    with open(os.path.join(ROOT, "configs", "capsule_shear.toml")) as f:
        text = f.read()
    text = re.sub(r"(?m)^steps = \d+", "steps = %d" % (2400 // k), text)
    text = re.sub(r"(?m)^every = 100", "every = %d" % (240 // k), text)
    text = text[:text.index("[checkpoint]")]
    text = text.replace('fluid = ["velocity"]', "fluid = []").replace("cells = true", "cells = false")
    text += "\n[coupling]\nexchange_interval = %d\n" % k
    path = os.path.join(tmp, "capsule_%d.toml" % k)
    with open(path, "w") as f:
        f.write(text)
    return path


def main_scene(tmp, k, ms):
    with open(os.path.join(ROOT, "configs", "zebrafish_case1_rolling.toml")) as f:
        text = f.read()
    text = re.sub(r'(?m)^duration = "[^"]*"', 'duration = "%g ms"' % ms, text)
    text = re.sub(r"(?ms)^\[output\].*?(?=^\[|\Z)", '[output]\ninterval = "%g ms"\n\n' % (ms / 4), text)
    if "[coupling]" in text:
        text = text.replace("[coupling]", "[coupling]\nexchange_interval = %d" % k)
    else:
        text += "\n[coupling]\nexchange_interval = %d\n" % k
    path = os.path.join(ROOT, "configs", ".exchange_main_%d.toml" % k)  # beside the scene: its image path
    with open(path, "w") as f:
        f.write(text)
    return path


def run(bin_dir, scene, out, extra=()):
    p = subprocess.run([os.path.join(bin_dir, "plexus"), "run", scene, "--out", out, "--overwrite"] + list(extra),
                       capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("run failed: %s\n%s" % (scene, (p.stdout + p.stderr)[-2000:]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--main-ms", type=float, default=4.0)
    ap.add_argument("--spin-up", default="")
    ap.add_argument("--csv", default=os.path.join(ROOT, "bench", "results", "exchange_interval.csv"))
    ap.add_argument("--skip-main", action="store_true")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="plexus-exchange-")
    results = []

    walls = {k: [] for k in CAPSULE_K}
    series = {}
    for rep in range(args.reps):
        for k in CAPSULE_K:
            out = run(args.bin, capsule_scene(tmp, k), os.path.join(tmp, "capsule_%d" % k))
            walls[k].append(wall(out))
            series[k] = rows(os.path.join(out, "cell_0.csv"))
    ref = series[1]
    for k in CAPSULE_K:
        r = series[k]
        d = max(abs(a[7] - b[7]) for a, b in zip(r, ref))
        ratio = statistics.median(w / w1 for w, w1 in zip(walls[k], walls[1]))
        results.append(dict(scene="capsule", k=k, error="max |dD| %.2e (D %.4f), end %.1e" % (d, ref[2][7], abs(r[-1][7] - ref[-1][7])),
                            volume="%+.2e" % (r[-1][4] / r[0][4] - 1), wall_s="%.2f" % statistics.median(walls[k]),
                            wall_ratio="%.2f" % ratio))

    if not args.skip_main:
        spin = args.spin_up
        if not spin:
            d = os.path.join(tmp, "spin")
            subprocess.run([os.path.join(args.bin, "plexus"), "spin-up",
                            os.path.join(ROOT, "configs", "zebrafish_case1_rolling.toml"), "--out", d], check=True,
                           capture_output=True)
            spin = os.path.join(d, "spin_up.h5")
        walls = {k: [] for k in MAIN_K}
        series = {}
        try:
            for rep in range(args.reps):
                for k in MAIN_K:
                    out = run(args.bin, main_scene(tmp, k, args.main_ms), os.path.join(tmp, "main_%d" % k),
                              ["--spin-up", spin])
                    walls[k].append(wall(out))
                    series[k] = rows(os.path.join(out, "cell_0.csv"))
        finally:
            for k in MAIN_K:
                p = os.path.join(ROOT, "configs", ".exchange_main_%d.toml" % k)
                if os.path.exists(p):
                    os.remove(p)
        ref = series[1]
        travel = ref[-1][1] - ref[0][1]
        for k in MAIN_K:
            r = series[k]
            dx = max(abs((a[1] - a0) - (b[1] - b0)) for a, b, a0, b0 in zip(r, ref, [r[0][1]] * len(r), [ref[0][1]] * len(r)))
            dc = max(abs(a[8] - b[8]) for a, b in zip(r, ref))
            ratio = statistics.median(w / w1 for w, w1 in zip(walls[k], walls[1]))
            results.append(dict(scene="main (%g ms)" % args.main_ms, k=k,
                                error="travel %.2e um of %.3f um, cross-section change %.1e" % (dx * 1e6, travel * 1e6, dc),
                                volume="%+.2e" % (r[-1][4] / r[0][4] - 1), wall_s="%.2f" % statistics.median(walls[k]),
                                wall_ratio="%.2f" % ratio))

    os.makedirs(os.path.dirname(args.csv), exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(results[0].keys()))
        w.writeheader()
        w.writerows(results)
    for r in results:
        print("%-14s k %-3d %-62s volume %s  wall %s s (x %s of k = 1)" %
              (r["scene"], r["k"], r["error"], r["volume"], r["wall_s"], r["wall_ratio"]))
    print("wrote", args.csv)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
