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
import resource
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
    "dx0.75_tau2_q19trt_n162": (0.75, 2.0, "D3Q19", "TRT", 2, "implicit"),   # mean edge 1.33 dx
    "dx0.75_tau2_q19trt_n642": (0.75, 2.0, "D3Q19", "TRT", 3, "implicit"),   # mean edge 0.67 dx (warned)
    "dx0.5_tau2_q19trt_n642": (0.5, 2.0, "D3Q19", "TRT", 3, "implicit"),    # the finest: the reference
    "dx0.5_tau2_q19trt_n162": (0.5, 2.0, "D3Q19", "TRT", 2, "implicit"),
    "dx0.5_tau3_q19trt_n642": (0.5, 3.0, "D3Q19", "TRT", 3, "implicit"),
    "dx0.5_tau1.5_q19trt_n642": (0.5, 1.5, "D3Q19", "TRT", 3, "implicit"),
    "dx0.5_tau4_q19trt_n642": (0.5, 4.0, "D3Q19", "TRT", 3, "implicit"),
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
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([os.path.join(args.bin, "plexus"), "run", scene, "--out", out, "--overwrite"],
                       env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    # CPU time of all the processes of the run (launcher, coupler, fluid, membrane, spin-up): less
    # sensitive than the wall time to the other jobs on a shared machine
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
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
            w.writerow(["tag", "rc", "wall_s", "loop_s", "steps", "load_start", "load_end", "utc", "cpu_s"])
        w.writerow([tag, p.returncode, "%.1f" % wall, "%.1f" % loop, steps, load0, load1,
                    time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "%.1f" % cpu])
    print("%-40s rc %d  wall %7.1f s  loop %7.1f s  cpu %7.1f s  steps %s  load %.1f -> %.1f"
          % (tag, p.returncode, wall, loop, cpu, steps, load0, load1), flush=True)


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
    s["gap"] = mask_gap(d, t)
    return s


_BOUNDARY = None


def mask_gap(d, t):
    """In-plane gap [um] between the membrane and the side walls as drawn in the crop's mask (0.5 um
    pixels), the same yardstick at every dx: the smallest distance from a node to a solid pixel's
    square, from the node positions of the cells_<step>.h5 snapshots (times matched to t). walls.csv
    holds the lattice's own distance field instead, which moves with dx, and includes the slab's
    faces z = 0 and 6 um (1.75 um from the cell's faces at the start)."""
    global _BOUNDARY
    import h5py
    import matplotlib.image as mi
    if _BOUNDARY is None:
        img = mi.imread(IMAGE)
        g = img[..., 0] if img.ndim == 3 else img
        solid = g < 0.5
        nr = solid.shape[0]
        pad = np.pad(solid, 1, constant_values=True)
        fluid_nb = ~pad[:-2, 1:-1] | ~pad[2:, 1:-1] | ~pad[1:-1, :-2] | ~pad[1:-1, 2:]
        r, c = np.nonzero(solid & fluid_nb)
        _BOUNDARY = np.stack([(c + 0.5) * 0.5, (nr - r - 0.5) * 0.5], axis=1)  # pixel centres [um]
    snaps = sorted(f for f in os.listdir(d) if f.startswith("cells_") and f.endswith(".h5"))
    times, gaps = [], []
    for f in snaps:
        with h5py.File(os.path.join(d, f), "r") as h:
            x = h["cell_0/positions"][:, :2] * 1e6
            times.append(float(h.attrs["time"]))
        dxy = np.abs(x[:, None, :] - _BOUNDARY[None, :, :]) - 0.25
        gaps.append(np.sqrt((np.maximum(dxy, 0) ** 2).sum(axis=2)).min())
    return np.interp(t, np.array(times), np.array(gaps))


def errors(v, r):
    n = min(len(v["t"]), len(r["t"]))
    if n < 2 or abs(v["t"][n - 1] - r["t"][n - 1]) > 0.05:
        return None
    e = {}
    for k in ("travel", "angle"):
        e[k] = np.max(np.abs(v[k][:n] - r[k][:n])) / np.max(np.abs(r[k][:n]))
    e["wall"] = np.max(np.abs(v["wall"][:n] - r["wall"][:n])) / r["wall"][0]
    e["gap"] = np.max(np.abs(v["gap"][:n] - r["gap"][:n])) / r["gap"][0]
    e["section"] = np.max(np.abs(v["section"][:n] - r["section"][:n])) / r["section"][0]
    e["change"] = np.max(np.abs(v["change"][:n] - r["change"][:n]))  # absolute, A/A0 - 1
    e["crit"] = max(e["travel"], e["angle"], e["wall"])
    e["end"] = v["t"][n - 1]
    return e


def runlog():
    """The successful runs of each tag: the smallest wall, loop and CPU time over its repeats (the
    other jobs on the machine only ever add time), the number of repeats and the load range."""
    rows = {}
    if os.path.exists(RUNLOG):
        for row in csv.DictReader(open(RUNLOG)):
            if row["rc"] != "0":
                continue
            r = rows.setdefault(row["tag"], {"wall_s": [], "loop_s": [], "cpu_s": [], "load": []})
            for k in ("wall_s", "loop_s", "cpu_s"):
                v = row.get(k) or "nan"
                if v != "nan" and not math.isnan(float(v)):
                    r[k].append(float(v))
            r["load"] += [float(row["load_start"]), float(row["load_end"])]
    for r in rows.values():
        r["n"] = max(len(r["loop_s"]), 1)
        for k in ("wall_s", "loop_s", "cpu_s"):
            r[k] = min(r[k]) if r[k] else float("nan")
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
            row["wall_" + sk] = log[tag]["wall_s"]
            row["loop_" + sk] = log[tag]["loop_s"]
            row["cpu_" + sk] = log[tag]["cpu_s"]
            row["runs_" + sk] = log[tag]["n"]
            row["load_" + sk] = "%.1f-%.1f" % (min(log[tag]["load"]), max(log[tag]["load"]))
            e = errors(read_series(tag), refs[sk])
            if e:
                for k, val in e.items():
                    row["%s_%s" % (k, sk)] = val
        if have:
            rows.append(row)
    if not rows:
        sys.exit("resolution_study: no runs yet (run first)")
    # the cost of a variant: the smallest over its runs at both speeds (the same steps and cells) of the
    # CPU time of all its processes when every variant has it, else of the time loop's wall time
    nan = float("nan")
    for r in rows:
        r["loop"] = min([r.get("loop_" + sk, nan) for sk in SPEEDS if not math.isnan(r.get("loop_" + sk, nan))] or [nan])
        r["cpu"] = min([r.get("cpu_" + sk, nan) for sk in SPEEDS if not math.isnan(r.get("cpu_" + sk, nan))] or [nan])
        if all("crit_" + sk in r for sk in SPEEDS):
            r["crit"] = max(r["crit_" + sk] for sk in SPEEDS)
    costkey = "cpu" if all(not math.isnan(r["cpu"]) for r in rows) else "loop"
    pts = [(r[costkey], r["crit"], r["variant"]) for r in rows if "crit" in r and not math.isnan(r[costkey])]
    front = pareto(pts)
    ref = next((r for r in rows if r["variant"] == REFERENCE), None)
    print("cost: %s time (smallest over the runs of each variant at both speeds)\n"
          % ("CPU" if costkey == "cpu" else "time loop wall"))
    hdr = ("| variant | dx [um] | tau | lattice | nodes | update | steps | time loop wall [s] | CPU [s] | cost / finest "
           "| travel err 60 / 600 | angle err 60 / 600 | wall-distance err 60 / 600 | mask gap err 60 / 600 "
           "| section err 60 / 600 | change diff 60 / 600 | Pareto |")
    print(hdr)
    print("|" + "---|" * 17)

    def pc(r, k):
        v = r.get(k)
        return "-" if v is None else ("%.2g %%" % (100 * v) if v >= 1e-4 else "%.1e" % v)

    out = []
    for r in sorted(rows, key=lambda r: r[costkey] if not math.isnan(r[costkey]) else 1e9):
        rel = r[costkey] / ref[costkey] if ref else nan
        mark = ""
        if r["variant"] in front:
            mark = "front" + (", within 2 %" if r.get("crit", 1) <= 0.02 else "")
        if r["variant"] == REFERENCE:
            mark = "reference (front)"
        dx, tau = r["dx"], r["tau"]
        steps = int(round(5e-3 / ((tau - 0.5) / 3 * (dx * 1e-6) ** 2 / (1.2e-3 / 1025))))
        line = "| %s | %g | %g | %s | %d | %s | %d | %.0f | %s | %.3f | %s / %s | %s / %s | %s / %s | %s / %s | %s / %s | %s / %s | %s |" % (
            r["variant"], r["dx"], r["tau"], r["lattice"], r["nodes"], r["update"], steps, r["loop"],
            "-" if math.isnan(r["cpu"]) else "%.0f" % r["cpu"], rel,
            pc(r, "travel_u60"), pc(r, "travel_u600"), pc(r, "angle_u60"), pc(r, "angle_u600"),
            pc(r, "wall_u60"), pc(r, "wall_u600"), pc(r, "gap_u60"), pc(r, "gap_u600"),
            pc(r, "section_u60"), pc(r, "section_u600"),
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
        best = min(ok, key=lambda r: r[costkey])
        print("\nchoice: %s (the cheapest on the front within 2 %% of the finest: largest error %.2g %%, %.3f of its cost)"
              % (best["variant"], 100 * best["crit"], best[costkey] / ref[costkey]))
    else:
        print("\nchoice: none of the variants but the finest itself is within 2 % of the finest")
    # the finest run's own uncertainty: (a) Richardson for a second-order scheme from the halving of dx at the
    # same mesh edge in dx (162 nodes at dx 1 against 642 at dx 0.5): |s(dx1) - s(dx0.5)| / 3; (b) its
    # sensitivity to the time step at dx 0.5 (tau 3 against tau 2) and to the mesh (162 nodes at dx 0.5)
    print("\nthe finest run (%s): values at its last output, and its uncertainty" % REFERENCE)
    for sk in SPEEDS:
        if sk not in refs:
            continue
        r = refs[sk]
        line = "  %d um/s, t = %.2f ms: travel %.4f um, angle %.3f deg, wall %.3f um, mask gap %.3f um, section %.3f um^2 (change %.2e)" % (
            SPEEDS[sk], r["t"][-1], r["travel"][-1], r["angle"][-1], r["wall"][-1], r["gap"][-1], r["section"][-1], r["change"][-1])
        print(line)
        for other, what in (("dx1_tau2_q19trt_n162", "Richardson (dx 1 -> 0.5) / 3"),
                            ("dx0.5_tau1.5_q19trt_n642", "tau 1.5 against tau 2 at dx 0.5"),
                            ("dx0.5_tau3_q19trt_n642", "tau 3 against tau 2 at dx 0.5"),
                            ("dx0.5_tau2_q19trt_n162", "162 against 642 nodes at dx 0.5")):
            tag = "%s_%s" % (other, sk)
            if tag not in log:
                continue
            e = errors(read_series(tag), r)
            if not e:
                continue
            f = 1 / 3 if other.startswith("dx1") else 1
            print("    %-34s travel %.2g %%, angle %.2g %%, wall %.2g %%, mask gap %.2g %%" % (
                what, 100 * f * e["travel"], 100 * f * e["angle"], 100 * f * e["wall"], 100 * f * e["gap"]))
    # reference series and the two-speed plot
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(2, 4, figsize=(18, 8))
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
            ax[j, 3].plot(s["t"], s["gap"], st, lw=lw)
        ax[j, 0].set_ylabel("inlet %d um/s\ncentroid travel [um]" % SPEEDS[sk])
        ax[j, 1].set_ylabel("principal axis [deg]")
        ax[j, 2].set_ylabel("min wall distance, walls.csv [um]")
        ax[j, 3].set_ylabel("in-plane gap to the mask's walls [um]")
        for a in ax[j]:
            a.set_xlabel("t [ms]")
            a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    # inset-free Pareto panel as a separate figure
    fig.tight_layout()
    fig.savefig(PLOT.replace(".png", "_series.png"), dpi=90)
    fig2, a2 = plt.subplots(figsize=(8, 5.5))

    def short(n):
        dx, tau, lat, col, sub, upd = VARIANTS[n]
        return "dx %g, tau %g, %s, %d%s" % (dx, tau, col if lat == "D3Q19" else "Q27 " + col, NODES[sub],
                                            ", expl." if upd == "explicit" else "")
    byname = {r["variant"]: r for r in rows}
    for k, (c, e, n) in enumerate(sorted(pts)):
        if n == REFERENCE:
            continue
        col = "C3" if n in front else "C0"
        a2.loglog(c, max(e, 1e-4) * 100, "o", color=col)
        e600 = byname[n].get("crit_u600")
        if e600 is not None:
            a2.loglog(c, max(e600, 1e-4) * 100, "s", mfc="none", color=col)
        a2.annotate(short(n), (c, max(e, 1e-4) * 100), fontsize=7, rotation=30,
                    xytext=(2, 4 + 9 * (k % 3)), textcoords="offset points")
    a2.plot([], [], "o", color="gray", label="largest error, both speeds")
    a2.plot([], [], "s", mfc="none", color="gray", label="600 um/s only")
    a2.plot([], [], "o", color="C3", label="Pareto front")
    if ref:
        a2.axvline(ref[costkey], color="k", ls=":", label="finest (%s)" % short(REFERENCE))
    a2.set_ylim(0.3, 400)
    a2.axhline(2, color="gray", ls="--", label="2 %")
    a2.set_xlabel("%s [s] (one thread per process, shared machine)" % ("CPU time" if costkey == "cpu" else "time loop wall time"))
    a2.set_ylabel("largest error of travel, angle, wall distance\nat 60 and 600 um/s [%]")
    a2.legend(fontsize=7, loc="lower left")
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
