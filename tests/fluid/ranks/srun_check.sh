#!/usr/bin/env bash
# plexus-fluid started by Slurm's srun (README, "The fluid on several MPI ranks"), by hand: not in
# the default suite, as it needs a running Slurm with its PMIx plugin (Debian: slurmctld, slurmd,
# munge; `srun --mpi=list` names pmix; --overcommit lets RANKS exceed the node's CPUs). The capsule in shear for 200 steps through plexus-coupler on
# a loopback TCP endpoint, `srun --mpi=pmix -n 2 plexus-fluid` and plexus-membrane, against the
# one-process `plexus run` of the same scene: every HDF5 dataset and cell_0.csv bit for bit.
#   tests/fluid/ranks/srun_check.sh [BUILD_DIR] [RANKS]
set -euo pipefail
build=$(realpath "${1:-build}")
ranks=${2:-2}
src=$(cd "$(dirname "$0")/../../.." && pwd)
bin=$build/bin
command -v srun >/dev/null || { echo "srun_check: no srun (install and start Slurm)" >&2; exit 2; }
srun --mpi=list 2>&1 | grep -q pmix || { echo "srun_check: this Slurm has no pmix plugin" >&2; exit 2; }
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
cd "$work"
sed -e 's/steps = 1200/steps = 200/' -e 's/every = 600/every = 100/' "$src/configs/capsule_shear.toml" > scene.toml
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE
"$bin/plexus" run scene.toml --out local > local.log 2>&1
port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
cp scene.toml tcp.toml
printf '\n[coupling]\nendpoint = "tcp://127.0.0.1:%s"\n' "$port" >> tcp.toml
"$bin/plexus-coupler" --scene tcp.toml --out srun_run > coupler.out 2>&1 &
coupler=$!
srun --mpi=pmix --overcommit -n "$ranks" -c 1 "$bin/plexus-fluid" --connect "tcp://127.0.0.1:$port" > fluid.out 2>&1 &
fluid=$!
rc=0
"$bin/plexus-membrane" --connect "tcp://127.0.0.1:$port" > membrane.out 2>&1 || rc=$?
wait "$fluid" || rc=$?
wait "$coupler" || rc=$?
[ "$rc" -eq 0 ] || { tail -n 20 coupler.out fluid.out membrane.out >&2; echo "srun_check: failed ($rc), in $work" >&2; exit 1; }
grep -q "fluid: $ranks ranks" fluid.out || { echo "srun_check: the fluid did not run on $ranks ranks" >&2; exit 1; }
/usr/bin/python3 - <<'PY'
import filecmp, pathlib, sys
import h5py, numpy as np
a, b = pathlib.Path("local"), pathlib.Path("srun_run")
n = 0
for f in sorted(a.glob("*.h5")):
    with h5py.File(f) as x, h5py.File(b / f.name) as y:
        names = []
        x.visititems(lambda name, o: names.append(name) if isinstance(o, h5py.Dataset) else None)
        for name in names:
            if not np.array_equal(np.asarray(x[name][()]), np.asarray(y[name][()])):
                sys.exit(f"srun_check: {f.name}:{name} differs")
            n += 1
if not filecmp.cmp(a / "cell_0.csv", b / "cell_0.csv", shallow=False):
    sys.exit("srun_check: cell_0.csv differs")
print(f"srun_check: {n} datasets and cell_0.csv bit for bit equal to the one-process run")
PY
echo "srun_check: $work"
