#!/usr/bin/env python3
"""Resolution and run-time study of the seed's case 1 (issue 11, item 6).

The base scene is configs/validation/zebrafish_case1_crop.toml (case 1's cell on a 55 x 21 um crop of
the plexus mask, 5 ms, the shipped default's numerics: dx = 1 um, tau 2, D3Q19 TRT, 162 nodes,
implicit update). Each variant rewrites keys of that scene (dx, tau, lattice, collision, mesh
subdivisions, membrane update, inlet peak speed) and is run with `plexus run` (its own spin-up),
one at a time, OMP_NUM_THREADS=1. The series compared (cell_0.csv and walls.csv of each run, at its
outputs every 0.5 ms) are those that carry information at these speeds:

  travel     centroid displacement |c(t) - c(0)| [um]
  angle      principal-axis angle [deg]
  wall       minimum distance of a node to a wall [um]
  section    cross-section area [um^2] (the seed's metric) and its change A/A0 - 1

Error of a variant against the reference run (the finest, dx = 0.5 um, tau 2, 642 nodes) for a
series s: max over the outputs of |s_v(t) - s_ref(t)| divided by max over the outputs of |s_ref(t)|
(for `wall` by the reference's distance at t = 0; for `section` by the reference's area). The
criterion "within 2 % of the finest" is applied to the largest of the travel, angle and wall errors
at both inlet speeds (the cross-section change is reported, not used: at Ca ~ 3e-4 it is 1e-4 or
less, below what the runs resolve; the area itself agrees to 1e-4 everywhere).

  /usr/bin/python3 bench/resolution_study.py run [VARIANT ...] [--bin build/bin] [--force]
  /usr/bin/python3 bench/resolution_study.py report

`run` runs the named variants (default: all that have no result yet) into runs/study/<variant>,
appending wall time, loop time and load to bench/results/resolution_study_runs.csv; `report` reads the
run directories, prints the table (variant, dx, tau, lattice, mesh, update, wall time, errors), marks
the Pareto front (wall time against the largest error) and writes bench/results/resolution_study.csv
and docs/img/resolution_study.png.
"""
import argparse
import csv
import math
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "configs", "validation", "zebrafish_case1_crop.toml")
IMAGE = os.path.join(ROOT, "configs", "validation", "geometry", "plexus_synthetic_case1_crop.png")
RUNS = os.path.join(ROOT, "runs", "study")
RUNLOG = os.path.join(ROOT, "bench", "results", "resolution_study_runs.csv")
TABLE = os.path.join(ROOT, "bench", "results", "resolution_study.csv")
PLOT = os.path.join(ROOT, "docs", "img", "resolution_study.png")

# name: (dx um, tau, lattice, collision, subdivisions (2: 162 nodes, 3: 642), update)
VARIANTS = {
    "dx1_tau2_q19trt_n162": (1.0, 2.0, "D3Q19", "TRT", 2, "implicit"),      # the shipped default
    "dx1_tau1.8_q19trt_n162_expl": (1.0, 1.8, "D3Q19", "TRT", 2, "explicit"),
    "dx1_tau3_q19trt_n162": (1.0, 3.0, "D3Q19", "TRT", 2, "implicit"),
    "dx1_tau2_q27bgk_n162": (1.0, 2.0, "D3Q27", "BGK", 2, "implicit"),
    "dx1_tau2_q19trt_n642": (1.0, 2.0, "D3Q19", "TRT", 3, "implicit"),
    "dx0.5_tau2_q19trt_n642": (0.5, 2.0, "D3Q19", "TRT", 3, "implicit"),    # the finest: the reference
    "dx0.5_tau2_q19trt_n162": (0.5, 2.0, "D3Q19", "TRT", 2, "implicit"),
    "dx0.5_tau3_q19trt_n642": (0.5, 3.0, "D3Q19", "TRT", 3, "implicit"),
    "dx0.5_tau2_q27bgk_n642": (0.5, 2.0, "D3Q27", "BGK", 3, "implicit"),
}
REFERENCE = "dx0.5_tau2_q19trt_n642"
SPEEDS = {"u60": 60, "u600": 600}  # inlet peak speed [um/s]
NODES = {2: 162, 3: 642}


def scene_text(dx, tau, lattice, collision, subdiv, update, speed):
    text = open(BASE).read()

    def sub(key, value):
        nonlocal text
        pattern = re.compile(r"^(%s\s*=\s*).*$" % re.escape(key), re.M)
        text, n = pattern.subn(lambda m: m.group(1) + value, text, count=1)
        if n != 1:
            sys.exit("resolution_study: key %s not found in %s" % (key, BASE))

    sub("dx", '"%g um"' % dx)
    sub("tau", "%g" % tau)
    sub("lattice", '"%s"' % lattice)
    sub("collision", '"%s"' % collision)
    sub("subdivisions", "%d" % subdiv)
    sub("update", '"%s"' % update)
    sub("peak_velocity", '"%g um/s"' % speed)
    return text


def loadavg():
    with open("/proc/loadavg") as f:
        return float(f.read().split()[0])


def run_one(name, speed_key, args):
    dx, tau, lat, col, sub, upd = VARIANTS[name]
    tag = "%s_%s" % (name, speed_key)
    out = os.path.join(RUNS, tag)
    scenes = os.path.join(RUNS, "scenes")
    os.makedirs(os.path.join(scenes, "geometry"), exist_ok=True)
    shutil.copy(IMAGE, os.path.join(scenes, "geometry"))  # the scene's image must lie in its folder
    scene = os.path.join(scenes, tag + ".toml")
    with open(scene, "w") as f:
        f.write(scene_text(dx, tau, lat, col, sub, upd, SPEEDS[speed_key]))
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE")
    load0 = loadavg()
    t0 = time.monotonic()
    p = subprocess.run([os.path.join(args.bin, "plexus"), "run", scene, "--out", out, "--overwrite"],
                       env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    load1 = loadavg()
    with open(os.path.join(RUNS, tag + ".out"), "w") as f:
        f.write(p.stdout)
    loop = steps = float("nan")
    summary = os.path.join(out, "summary.txt")
    if os.path.exists(summary):
        m = re.search(r"steps 0 to (\d+).*?wall ([0-9.e+-]+) s", open(summary).read())
        if m:
            steps, loop = int(m.group(1)), float(m.group(2))
    new = not os.path.exists(RUNLOG)
    with open(RUNLOG, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(["tag", "rc", "wall_s", "loop_s", "steps", "load_start", "load_end", "utc"])
        w.writerow([tag, p.returncode, "%.1f" % wall, "%.1f" % loop, steps, load0, load1,
                    time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())])
    print("%-40s rc %d  wall %7.1f s  loop %7.1f s  steps %s  load %.1f -> %.1f"
          % (tag, p.returncode, wall, loop, steps, load0, load1), flush=True)


def read_series(tag):
    d = os.path.join(RUNS, tag)
    c = np.genfromtxt(os.path.join(d, "cell_0.csv"), delimiter=",", skip_header=1)
    w = np.genfromtxt(os.path.join(d, "walls.csv"), delimiter=",", skip_header=1)
    c, w = np.atleast_2d(c), np.atleast_2d(w)
    t = c[:, 0]
    travel = np.hypot(c[:, 1] - c[0, 1], c[:, 2] - c[0, 2]) * 1e6
    s = {"t": t * 1e3, "travel": travel, "angle": c[:, 9], "section": c[:, 6] * 1e12,
         "change": c[:, 8]}
    # walls.csv rows at the same outputs; match by time
    wd = np.interp(t, w[:, 0], w[:, 1]) * 1e6
    s["wall"] = wd
    return s


def errors(v, r):
    n = min(len(v["t"]), len(r["t"]))
    if n < 2 or abs(v["t"][n - 1] - r["t"][n - 1]) > 0.05:
        return None
    e = {}
    for k in ("travel", "angle"):
        e[k] = np.max(np.abs(v[k][:n] - r[k][:n])) / np.max(np.abs(r[k][:n]))
    e["wall"] = np.max(np.abs(v["wall"][:n] - r["wall"][:n])) / r["wall"][0]
    e["section"] = np.max(np.abs(v["section"][:n] - r["section"][:n])) / r["section"][0]
    e["change"] = np.max(np.abs(v["change"][:n] - r["change"][:n]))  # absolute, A/A0 - 1
    e["crit"] = max(e["travel"], e["angle"], e["wall"])
    e["end"] = v["t"][n - 1]
    return e


def runlog():
    rows = {}
    if os.path.exists(RUNLOG):
        for row in csv.DictReader(open(RUNLOG)):
            if row["rc"] == "0":
                rows[row["tag"]] = row  # the last successful run of each tag
    return rows


def pareto(points):
    """points: list of (cost, error, name); returns the names on the lower-left front."""
    front = []
    for c, e, n in points:
        if not any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for c2, e2, _ in points):
            front.append(n)
    return front


def report(args):
    log = runlog()
    refs = {}
    for sk in SPEEDS:
        tag = "%s_%s" % (REFERENCE, sk)
        if tag in log:
            refs[sk] = read_series(tag)
    rows = []
    for name, (dx, tau, lat, col, sub, upd) in VARIANTS.items():
        row = {"variant": name, "dx": dx, "tau": tau, "lattice": "%s %s" % (lat, col),
               "nodes": NODES[sub], "update": upd}
        have = False
        for sk in SPEEDS:
            tag = "%s_%s" % (name, sk)
            if tag not in log or sk not in refs:
                continue
            have = True
            row["wall_" + sk] = float(log[tag]["wall_s"])
            row["loop_" + sk] = float(log[tag]["loop_s"])
            row["load_" + sk] = "%s-%s" % (log[tag]["load_start"], log[tag]["load_end"])
            e = errors(read_series(tag), refs[sk])
            if e:
                for k, val in e.items():
                    row["%s_%s" % (k, sk)] = val
        if have:
            rows.append(row)
    if not rows:
        sys.exit("resolution_study: no runs yet (run first)")
    # the cost: the time loop's wall time at 60 um/s (the two speeds cost the same steps)
    pts = []
    for r in rows:
        if "loop_u60" in r and "crit_u60" in r:
            crit = max(r.get("crit_u60", 0), r.get("crit_u600", 0))
            r["crit"] = crit
            pts.append((r["loop_u60"], crit, r["variant"]))
    front = pareto([p for p in pts if p[2] != REFERENCE]) + [REFERENCE]
    ref_loop = next((r["loop_u60"] for r in rows if r["variant"] == REFERENCE and "loop_u60" in r), None)
    hdr = ("| variant | dx [um] | tau | lattice | nodes | update | loop wall 60 / 600 um/s [s] | / finest "
           "| travel err 60 / 600 | angle err 60 / 600 | wall-distance err 60 / 600 | section err 60 / 600 "
           "| change diff 60 / 600 | Pareto |")
    print(hdr)
    print("|" + "---|" * 14)

    def pc(r, k):
        v = r.get(k)
        return "-" if v is None else ("%.2g %%" % (100 * v) if v >= 1e-4 else "%.1e" % v)

    out = []
    for r in sorted(rows, key=lambda r: r.get("loop_u60", 1e9)):
        rel = r.get("loop_u60", float("nan")) / ref_loop if ref_loop else float("nan")
        mark = ""
        if r["variant"] == REFERENCE:
            mark = "reference"
        elif r["variant"] in front:
            mark = "front" + (", within 2 %" if r.get("crit", 1) <= 0.02 else "")
        line = "| %s | %g | %g | %s | %d | %s | %s / %s | %.3f | %s / %s | %s / %s | %s / %s | %s / %s | %s / %s | %s |" % (
            r["variant"], r["dx"], r["tau"], r["lattice"], r["nodes"], r["update"],
            "%.0f" % r["loop_u60"] if "loop_u60" in r else "-",
            "%.0f" % r["loop_u600"] if "loop_u600" in r else "-", rel,
            pc(r, "travel_u60"), pc(r, "travel_u600"), pc(r, "angle_u60"), pc(r, "angle_u600"),
            pc(r, "wall_u60"), pc(r, "wall_u600"), pc(r, "section_u60"), pc(r, "section_u600"),
            "%.1e" % r["change_u60"] if "change_u60" in r else "-",
            "%.1e" % r["change_u600"] if "change_u600" in r else "-", mark)
        print(line)
        out.append(r)
    keys = sorted({k for r in out for k in r})
    with open(TABLE, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in out:
            w.writerow(r)
    ok = [r for r in out if r["variant"] != REFERENCE and r["variant"] in front and r.get("crit", 1) <= 0.02]
    if ok:
        best = min(ok, key=lambda r: r["loop_u60"])
        print("\nchoice: %s (the cheapest on the front within 2 %% of the finest: largest error %.2g %%, %.3f of its wall time)"
              % (best["variant"], 100 * best["crit"], best["loop_u60"] / ref_loop))
    else:
        print("\nchoice: none of the variants is within 2 % of the finest")
    # reference series and the two-speed plot
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(2, 3, figsize=(14, 8))
    for j, sk in enumerate(SPEEDS):
        for name in VARIANTS:
            tag = "%s_%s" % (name, sk)
            if tag not in log:
                continue
            s = read_series(tag)
            lw, st = (2.5, "-") if name == REFERENCE else (1.2, "--" if VARIANTS[name][0] == 1.0 else "-")
            ax[j, 0].plot(s["t"], s["travel"], st, lw=lw, label=name)
            ax[j, 1].plot(s["t"], s["angle"], st, lw=lw)
            ax[j, 2].plot(s["t"], s["wall"], st, lw=lw)
        ax[j, 0].set_ylabel("inlet %d um/s\ncentroid travel [um]" % SPEEDS[sk])
        ax[j, 1].set_ylabel("principal axis [deg]")
        ax[j, 2].set_ylabel("min wall distance [um]")
        for a in ax[j]:
            a.set_xlabel("t [ms]")
            a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    # inset-free Pareto panel as a separate figure
    fig.tight_layout()
    fig.savefig(PLOT.replace(".png", "_series.png"), dpi=90)
    fig2, a2 = plt.subplots(figsize=(6.5, 4.5))
    for c, e, n in pts:
        if n == REFERENCE:
            continue
        a2.loglog(c, max(e, 1e-4) * 100, "o", color="C3" if n in front else "C0")
        a2.annotate(n, (c, max(e, 1e-4) * 100), fontsize=7, xytext=(3, 3), textcoords="offset points")
    if ref_loop:
        a2.axvline(ref_loop, color="k", ls=":", label="finest (%s)" % REFERENCE)
    a2.axhline(2, color="gray", ls="--", label="2 %")
    a2.set_xlabel("time loop wall time at 60 um/s [s] (one core, shared machine)")
    a2.set_ylabel("largest error of travel, angle, wall distance [%]")
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3, which="both")
    fig2.tight_layout()
    fig2.savefig(PLOT, dpi=90)
    print("wrote %s, %s, %s" % (TABLE, PLOT, PLOT.replace(".png", "_series.png")))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["run", "report"])
    ap.add_argument("variants", nargs="*", help="VARIANT or VARIANT_u60 / VARIANT_u600")
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--force", action="store_true", help="rerun variants that have a result")
    args = ap.parse_args()
    if args.what == "report":
        report(args)
        return
    todo = []
    names = args.variants or [n + "_" + s for n in VARIANTS for s in SPEEDS]
    for n in names:
        if n in VARIANTS:
            todo += [(n, s) for s in SPEEDS]
        else:
            base, _, sk = n.rpartition("_")
            if base not in VARIANTS or sk not in SPEEDS:
                sys.exit("resolution_study: unknown variant %s (known: %s)" % (n, ", ".join(VARIANTS)))
            todo.append((base, sk))
    done = runlog()
    for n, s in todo:
        if not args.force and "%s_%s" % (n, s) in done:
            continue
        run_one(n, s, args)


if __name__ == "__main__":
    main()
