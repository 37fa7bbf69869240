#!/usr/bin/env python3
"""Stability map of the membrane update, and plexus check's agreement with it (issue 10, item 4).

The capsule in shear of tests/coupler/test_stiff.cpp (24^3 box, walls at -+34.7 mm/s, gamma = 2892 1/s,
Skalak capsule r = 4.5 um, 642 nodes, D3Q19 TRT) over a grid of
  tau (0.55, 0.8, 1, 2, 4) x ka/ks (1, 10, 100) x Ca (1e-3, 1e-2, 0.1; ks = mu gamma r / Ca),
the explicit update at every point, the implicit update where plexus check refuses or warns about the
explicit one (margin < 5; elsewhere the two agree to 4 digits, docs/validation.md), and the kernel
(cosine4 against peskin4) at one point near the limit. Each point: `plexus check` on the scene (refuse =
non-zero exit, warn = "warning:" in its output, else accept), then a short coupled run of STEPS steps
started here directly (plexus-coupler, plexus-fluid, plexus-membrane, as plexus run does; plexus run
itself would refuse the explicit scenes the check refuses, and those are the ones to try).

Steps: 400 by default. The explicit update of a mode with relaxation time m dt multiplies its error by
|1 - 1/m| per step, so a margin below 0.5 grows by >= 1.2 per step at m <= 0.45 (1e16 from round-off in
about 200 steps) and blows up within tens of steps at m <= 0.3; the fluid's own instability (Mach) stops
plexus-fluid at once. 400 steps is 5.7 us to 0.4 ms of flow (gamma t = 0.016 to 1.2; at small tau the
flow has not reached the capsule yet, but there the margins are large), so an instability that needs
longer (m just below 0.5, or slow growth at a warned point) is not seen: the map says "stable over
STEPS steps", no more.

Stable = the run completed, no NaN in cell_0.csv, volume within 5 % of its start at every output.

  /usr/bin/python3 bench/stability_map.py [--bin build/bin] [--steps 400] [--jobs 2]
writes bench/results/stability_map.csv and docs/img/stability_map.png and prints the agreement.
"""
import argparse
import concurrent.futures
import csv
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

MU, RHO, DX, L = 1.2e-3, 1025.0, 1e-6, 24e-6
WALL = 34.7e-3  # m/s, each wall; gamma = 2 WALL / L
RADIUS = 4.5e-6
GAMMA = 2 * WALL / L

TAUS = [0.55, 0.8, 1.0, 2.0, 4.0]
RATIOS = [1, 10, 100]
CAS = [1e-3, 1e-2, 0.1]
KERNEL_POINT = (1.0, 10, 1e-2)  # tau, ka/ks, Ca: explicit margin 0.52, just past the check's limit

SCENE = """[scene]
name = "stability-map"
[domain]
dx = "1 um"
size = ["24 um", "24 um", "24 um"]
[geometry]
shape = "box"
[boundaries]
x = "periodic"
y = "periodic"
z = "moving-walls"
wall_velocity = "{wall_mm_s} mm/s"
[fluid]
lattice = "D3Q19"
collision = "TRT"
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = {tau}
ibm_kernel = "{kernel}"
[membrane]
law = "skalak"
parameters = "custom"
ks = "{ks_mN:.6g} mN/m"
ka = "{ka_mN:.6g} mN/m"
update = "{update}"
[[cells]]
shape = "sphere"
radius = "4.5 um"
subdivisions = 3
center = ["12 um", "12 um", "12 um"]
[time]
steps = {steps}
[output]
every = {every}
"""


# The seed's own cell (issue 11's scenes): the probe channel of tests/coupler/test_stiff_wall.cpp, 40 x 16 x
# 6 um, walls on y and z, inlet peak 60 um/s, the seed's moduli (ka/ks = 100) and cell, 162 nodes, on the axis.
ZEBRAFISH_TAUS = [1.4, 1.6, 1.8, 1.9, 2.0, 2.2, 2.6]
ZEBRAFISH_SCENE = """[scene]
name = "stability-map-zebrafish"
[domain]
dx = "1 um"
size = ["40 um", "16 um", "6 um"]
[geometry]
shape = "box"
[boundaries]
x = "inlet-outlet"
y = "walls"
z = "walls"
peak_velocity = "60 um/s"
[fluid]
lattice = "D3Q19"
collision = "TRT"
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = {tau}
ibm_kernel = "{kernel}"
[membrane]
law = "skalak"
parameters = "seed"
update = "{update}"
[[cells]]
shape = "zebrafish"
subdivisions = 2
center = ["20 um", "8 um", "3 um"]
[time]
steps = {steps}
[output]
every = {every}
"""


def check(bin_dir, scene):
    p = subprocess.run([os.path.join(bin_dir, "plexus"), "check", scene], capture_output=True, text=True)
    text = p.stdout + p.stderr
    verdict = "refuse" if p.returncode != 0 else ("warn" if "warning:" in text else "accept")
    m = re.search(r"relaxation time / dt: shear (\S+), area (\S+), bending (\S+).*smallest ([^;)\s]+)", text)
    mach = re.search(r"Ma = (\S+)", text)
    dt = re.search(r"dt = (\S+) s", text)
    step_number = re.search(r"explicit step number S = (\S+)", text)
    ca = re.search(r"Ca = (\S+) \(mu gamma", text)
    return dict(ca=float(ca.group(1)), verdict=verdict, margin_shear=float(m.group(1)), margin_area=float(m.group(2)),
                margin=float(m.group(4)), mach=float(mach.group(1)), dt=float(dt.group(1)),
                step_number=float(step_number.group(1)), check_text=text)


def run(bin_dir, scene_text, work, timeout):
    os.makedirs(work)
    scene = os.path.join(work, "scene.toml")
    with open(scene, "w") as f:
        f.write(scene_text)
    endpoint = "ipc://" + os.path.join(work, "coupler.sock")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    procs, logs = [], []
    start = time.time()
    for name, args in (("coupler", ["plexus-coupler", "--scene", scene, "--out", work, "--endpoint", endpoint]),
                       ("fluid", ["plexus-fluid", "--connect", endpoint]),
                       ("membrane", ["plexus-membrane", "--connect", endpoint])):
        log = open(os.path.join(work, name + ".log"), "w")
        logs.append(log)
        procs.append(subprocess.Popen([os.path.join(bin_dir, args[0])] + args[1:], stdout=log, stderr=subprocess.STDOUT,
                                      env=env))
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=max(1, timeout - (time.time() - start))))
        except subprocess.TimeoutExpired:
            for q in procs:
                if q.poll() is None:
                    q.kill()
            codes.append("timeout")
    for log in logs:
        log.close()
    # A participant that fails leaves the others waiting; the coupler gives up on its own.
    return codes, time.time() - start


def analyse(work, dt, steps, codes):
    rows = []
    path = os.path.join(work, "cell_0.csv")
    if os.path.exists(path):
        with open(path) as f:
            reader = csv.reader(f)
            next(reader, None)
            for r in reader:
                rows.append([float(x) for x in r])
    logs = ""
    for name in ("coupler", "fluid", "membrane"):
        with open(os.path.join(work, name + ".log"), errors="replace") as f:
            logs += f.read()
    fail_step, reason = None, ""
    v0 = rows[0][4] if rows else float("nan")
    a0 = rows[0][5] if rows else float("nan")
    max_d = max_dv = max_da = 0.0
    last_step = 0
    for r in rows:
        step = int(round(r[0] / dt))
        bad = any(math.isnan(x) or math.isinf(x) for x in r)
        dv = abs(r[4] / v0 - 1) if not bad else float("inf")
        if bad or dv > 0.05:
            if fail_step is None:
                fail_step, reason = step, "NaN" if bad else "volume %+.1f %%" % (100 * (r[4] / v0 - 1))
            break
        last_step = step
        max_d = max(max_d, r[7])
        max_dv = max(max_dv, dv)
        max_da = max(max_da, abs(r[5] / a0 - 1))
    m = re.search(r"fluid unstable at step (\d+)", logs)
    if m and (fail_step is None or int(m.group(1)) < fail_step):
        fail_step, reason = int(m.group(1)), "fluid unstable"
    # Steps from t / dt with the check's 4-digit dt: off by one in 2000.
    completed = all(c == 0 for c in codes) and last_step >= steps - 1 - steps // 500
    if fail_step is None and not completed:
        fail_step = last_step
        err = re.search(r"error: ([^\n]*)", logs)
        reason = "run failed (exit %s)%s" % (codes, ": " + err.group(1)[:80] if err else "")
    stable = completed and fail_step is None
    return dict(stable=stable, reason=reason, fail_step=fail_step if fail_step is not None else "",
                steps_done=last_step, max_D=max_d, max_volume_drift=max_dv, max_area_drift=max_da)


def point(bin_dir, tmp, cell, tau, ratio, ca, update, kernel, steps, timeout):
    if cell == "capsule":
        ks = MU * GAMMA * RADIUS / ca
        text = SCENE.format(wall_mm_s=WALL * 1e3, tau=tau, kernel=kernel, ks_mN=ks * 1e3, ka_mN=ratio * ks * 1e3,
                            update=update, steps=steps, every=max(1, steps // 40))
    else:  # the seed's zebrafish cell and moduli: ks = 0.75 mN/m, ka = 75 mN/m
        ks = 0.75e-3
        text = ZEBRAFISH_SCENE.format(tau=tau, kernel=kernel, update=update, steps=steps, every=max(1, steps // 40))
    name = "%s_tau%g_ratio%g_ca%g_%s_%s" % (cell, tau, ratio, ca, update, kernel)
    work = os.path.join(tmp, name)
    os.makedirs(work + "-check")
    scene = os.path.join(work + "-check", "scene.toml")
    with open(scene, "w") as f:
        f.write(text)
    c = check(bin_dir, scene)
    codes, wall = run(bin_dir, text, work, timeout)
    a = analyse(work, c["dt"], steps, codes)
    row = dict(cell=cell, update=update, kernel=kernel, tau=tau, ka_over_ks=ratio, Ca=c["ca"], ks_mN_m=ks * 1e3,
               ka_mN_m=ratio * ks * 1e3, dt_s=c["dt"], mach=c["mach"], margin_shear=c["margin_shear"],
               margin_area=c["margin_area"], margin=c["margin"], step_number=c["step_number"], verdict=c["verdict"],
               steps=steps, wall_s=round(wall, 1))
    row.update(a)
    if not a["stable"]:  # keep the scene and logs of every failure
        keep = os.path.join(tmp, "failed")
        os.makedirs(keep, exist_ok=True)
        shutil.copytree(work, os.path.join(keep, name), ignore=shutil.ignore_patterns("*.h5", "*.sock"))
    shutil.rmtree(work, ignore_errors=True)
    print("%-9s %-8s %-7s tau %-4g ka/ks %-3g Ca %-7.3g S %8.3g  check %-6s  %s%s  (%.0f s)" %
          (cell, update, kernel, tau, ratio, c["ca"], c["step_number"], c["verdict"], "stable" if a["stable"] else "UNSTABLE",
           "" if a["stable"] else " at step %s: %s" % (a["fail_step"], a["reason"]), wall), flush=True)
    return row


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    colour = {"accept": "tab:green", "warn": "tab:orange", "refuse": "tab:red"}
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), sharex=True, sharey=True)
    for i, update in enumerate(["explicit", "implicit"]):
        for j, ratio in enumerate(RATIOS):
            ax = axes[i][j]
            for r in rows:
                if r["update"] != update or r["ka_over_ks"] != ratio:
                    continue
                x = r["tau"] * (1.06 if r["kernel"] == "peskin4" else 1.0)
                zf = r["cell"] == "zebrafish"
                ax.scatter(x, r["step_number"], marker=("D" if zf else "o") if r["stable"] else "X",
                           s=(45 if zf else 70) if r["stable"] else 110,
                           facecolors=colour[r["verdict"]] if r["kernel"] == "cosine4" else "none",
                           edgecolors=colour[r["verdict"]] if r["kernel"] == "peskin4" else ("b" if zf else "k"),
                           linewidths=1.2)
            for y, ls in ((2, "-"), (1, "--")):
                ax.axhline(y, color="grey", ls=ls, lw=0.8)
            ax.set_xscale("log")
            ax.set_xticks(TAUS, ["%g" % t for t in TAUS])
            ax.minorticks_off()
            ax.set_yscale("log")
            ax.set_title("%s, ka/ks = %d" % (update, ratio))
            if i == 1:
                ax.set_xlabel("tau")
            if j == 0:
                ax.set_ylabel("explicit step number S")
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], marker="o", ls="", color=c, label="check: " + v) for v, c in colour.items()]
    handles += [Line2D([], [], marker="o", ls="", mfc="w", mec="k", label="stable over the run"),
                Line2D([], [], marker="X", ls="", mfc="w", mec="k", label="blew up"),
                Line2D([], [], marker="D", ls="", mfc="w", mec="b", label="seed's zebrafish cell"),
                Line2D([], [], marker="o", ls="", mfc="none", mec="tab:red", label="peskin4 (one point)")]
    fig.legend(handles=handles, loc="lower center", ncol=7)
    fig.suptitle("Capsule in shear (circles) and the seed's cell in a channel (diamonds), %d steps per point: "
                 "grey lines at S = 2 (check refuses explicit Euler) and 1 (warns); the implicit update runs at any S"
                 % rows[0]["steps"], fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (each about one core)")
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--csv", default=os.path.join(ROOT, "bench", "results", "stability_map.csv"))
    ap.add_argument("--png", default=os.path.join(ROOT, "docs", "img", "stability_map.png"))
    ap.add_argument("--from-csv", action="store_true", help="no runs: redraw and summarise the CSV")
    args = ap.parse_args()
    if args.from_csv:
        with open(args.csv) as f:
            rows = list(csv.DictReader(f))
        for r in rows:
            for k in ("tau", "Ca", "ka_mN_m", "dt_s", "mach", "margin", "step_number"):
                r[k] = float(r[k])
            r["ka_over_ks"], r["steps"] = int(r["ka_over_ks"]), int(r["steps"])
            r["stable"] = r["stable"] == "True"
        return summarise(rows, args)
    tmp = tempfile.mkdtemp(prefix="plexus-stability-")
    print("runs in %s (failed runs' logs kept in %s/failed); wall speed %g mm/s, gamma = %.0f 1/s, %d steps per run"
          % (tmp, tmp, WALL * 1e3, GAMMA, args.steps))
    # Both updates at every capsule point, and the kernel at one point near the limit; the seed's cell with
    # both updates over tau across its limit (S = 2 between tau 1.8 and 1.9).
    points = [("capsule", t, r, c, u, "cosine4") for u in ("explicit", "implicit") for t in TAUS for r in RATIOS
              for c in CAS]
    points += [("capsule",) + KERNEL_POINT + (u, "peskin4") for u in ("explicit", "implicit")]
    points += [("zebrafish", t, 100, 0, u, "cosine4") for u in ("explicit", "implicit") for t in ZEBRAFISH_TAUS]
    start = time.time()
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(lambda p: point(args.bin, tmp, *p, args.steps, args.timeout), points))
    print("%d runs in %.0f s wall" % (len(rows), time.time() - start))
    return summarise(rows, args)


def summarise(rows, args):
    # The membrane's area stiffness against the fluid's inertia within one step (lattice units).
    for r in rows:
        r["inertia_number"] = r["ka_mN_m"] * 1e-3 * r["dt_s"] ** 2 / (RHO * DX ** 3)
    fields = ["cell", "update", "kernel", "tau", "ka_over_ks", "Ca", "ks_mN_m", "ka_mN_m", "dt_s", "mach", "margin_shear",
              "margin_area", "margin", "step_number", "inertia_number", "verdict", "steps", "stable", "reason", "fail_step", "steps_done", "max_D",
              "max_volume_drift", "max_area_drift", "wall_s"]
    os.makedirs(os.path.dirname(args.csv), exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("%.4g" % r[k] if isinstance(r[k], float) else r[k]) for k in fields})
    plot(rows, args.png)
    print("Mach (wall speed / cs): %.3g to %.3g" % (min(r["mach"] for r in rows), max(r["mach"] for r in rows)))

    blew = [r for r in rows if not r["stable"]]
    ran = [r for r in rows if r["stable"]]
    refused = [r for r in blew if r["verdict"] == "refuse"]
    accepted = [r for r in ran if r["verdict"] != "refuse"]
    print("\nagreement: of %d points that blew up, plexus check refused %d" % (len(blew), len(refused)))
    for r in blew:
        if r["verdict"] != "refuse":
            print("  NOT refused: %s %s %s tau %g ka/ks %g Ca %.3g S %.3g (check %s), failed at step %s: %s"
                  % (r["cell"], r["update"], r["kernel"], r["tau"], r["ka_over_ks"], r["Ca"], r["step_number"], r["verdict"],
                     r["fail_step"], r["reason"]))
    print("of %d points that ran stably, plexus check accepted %d (%.0f %%; warnings count as accepted)"
          % (len(ran), len(accepted), 100.0 * len(accepted) / max(1, len(ran))))
    ex_ran = [r for r in ran if r["update"] == "explicit"]
    print("  explicit update alone: %d of %d accepted (%.0f %%)" % (
        sum(r["verdict"] != "refuse" for r in ex_ran), len(ex_ran),
        100.0 * sum(r["verdict"] != "refuse" for r in ex_ran) / max(1, len(ex_ran))))
    for r in ran:
        if r["verdict"] == "refuse":
            print("  refused but stable: %s %s %s tau %g ka/ks %g Ca %.3g S %.3g" %
                  (r["cell"], r["update"], r["kernel"], r["tau"], r["ka_over_ks"], r["Ca"], r["step_number"]))
    ex = [r for r in rows if r["update"] == "explicit"]
    for cell in ("capsule", "zebrafish"):
        s = [r["step_number"] for r in ex if r["cell"] == cell and r["stable"]]
        u = [r["step_number"] for r in ex if r["cell"] == cell and not r["stable"]]
        m = [r["margin"] for r in ex if r["cell"] == cell and r["stable"]]
        print("explicit, %s: step number S largest stable %s, smallest unstable %s; smallest stable margin %s" %
              (cell, "%.3g" % max(s) if s else "-", "%.3g" % min(u) if u else "-", "%.3g" % min(m) if m else "-"))
    imp = [r for r in rows if r["update"] == "implicit"]
    print("implicit update: %d of %d points stable" % (sum(r["stable"] for r in imp), len(imp)))
    print("wrote %s and %s" % (args.csv, args.png))
    return 0


if __name__ == "__main__":
    sys.exit(main())
