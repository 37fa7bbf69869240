#!/usr/bin/env bash
# Coupling overhead in real runs: `plexus run` of a periodic box (walls in z) of n^3 cells,
# dx = 0.5 um, with 1 or 10 spheres of 2562 nodes (r = 3.9 um, human RBC moduli) on a row
# along x, for a number of steps, over ipc (the default) and tcp. From the coupler's closing
# lines: wall time per step, what the fluid and the membrane computed per step, and
#   fluid idle = share of the wall time the fluid waited (for the exchange and the membrane),
#   overhead   = wall / (fluid + membrane compute) - 1: what three processes cost over one
#                doing the same work one after the other (docs/replace_membrane.md).
#   bench/coupled_runs.sh <build-dir> [steps=200] [repetitions=3]   (PLEXUS_BENCH_SIZES="46 100": the n)
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: bench/coupled_runs.sh <build-dir> [steps] [repetitions]" >&2
  exit 2
fi
plexus="$1/bin/plexus"
steps="${2:-200}"
reps="${3:-3}"
[ -x "$plexus" ] || { echo "coupled_runs: no $plexus (build first)" >&2; exit 2; }
work=$(mktemp -d /tmp/plexus-coupled-runs.XXXXXX)
trap 'rm -rf "$work"' EXIT

scene() {  # n cells steps -> scene file on stdout
  local n=$1 cells=$2 size
  size=$(awk -v n="$n" 'BEGIN { printf "%g um", n * 0.5 }')
  cat <<TOML
[scene]
name = "coupled-bench"
[domain]
dx = "0.5 um"
size = ["$size", "$size", "$size"]
[geometry]
shape = "box"
[boundaries]
x = "periodic"
y = "periodic"
z = "walls"
[fluid]
lattice = "D3Q19"
collision = "TRT"
density = "1025 kg/m^3"
viscosity = "1.2 mPa*s"
tau = 1.0
[membrane]
law = "skalak"
parameters = "human"
TOML
  for ((k = 0; k < cells; ++k)); do
    awk -v n="$n" -v k="$k" -v c="$cells" 'BEGIN {
      printf "[[cells]]\nshape = \"sphere\"\nradius = \"3.9 um\"\nsubdivisions = 4\n"
      printf "center = [\"%g um\", \"%g um\", \"%g um\"]\n", (k + 0.5) * n / c * 0.5, n * 0.25, n * 0.25 }'
  done
  printf '[time]\nsteps = %d\n' "$3"
}

# One run: prints "wall fluid_compute membrane_compute fluid_wait" in seconds.
run_once() {
  local file=$1 endpoint=$2 out="$work/run"
  rm -rf "$out"
  local args=(run "$file" --out "$out")
  [ -n "$endpoint" ] && args+=(--endpoint "$endpoint")
  "$plexus" "${args[@]}" > "$work/log" 2>&1 || { cat "$work/log" >&2; exit 1; }
  awk '/^coupler: steps/ { for (i = 1; i <= NF; ++i) if ($i == "wall") wall = $(i + 1) }
       /^fluid computing/ { fc = $3; fw = $6 }
       /^membrane\/0 computing/ { mc = $3 }
       END { gsub(/,/, "", wall); gsub(/,/, "", fc); gsub(/,/, "", mc); gsub(/,/, "", fw); print wall, fc, mc, fw }' \
    "$out/coupler.log"
}

# The medians of `reps` runs of `steps` and of 2 x `steps` steps; their difference over `steps`
# is per step, without the start-up (geometry, handshake) that both runs share.
per_step() {  # file endpoint -> "wall fluid membrane wait" per step, seconds
  local file=$1 endpoint=$2 k
  for k in 1 2; do
    sed -i "s/^steps = .*/steps = $((k * steps))/" "$file"
    for ((r = 0; r < reps; ++r)); do run_once "$file" "$endpoint"; done | sort -n -k1,1 |
      awk -v reps="$reps" 'NR == int((reps + 1) / 2)'
  done | awk -v s="$steps" 'NR == 1 { split($0, a) } NR == 2 { printf "%g %g %g %g\n", ($1 - a[1]) / s, ($2 - a[2]) / s, ($3 - a[3]) / s, ($4 - a[4]) / s }'
}

printf "plexus run, %d and %d steps, medians of %d runs each, per step from their difference; %s cores\n\n" \
  "$steps" "$((2 * steps))" "$reps" "$(nproc)"
printf "%9s %6s %5s %12s %12s %12s %11s %10s\n" fluid cells link "wall ms/st" "fluid ms/st" "membr ms/st" "fluid idle" overhead
for n in ${PLEXUS_BENCH_SIZES:-46 100}; do
  for cells in 1 10; do
    file="$work/scene_${n}_${cells}.toml"
    scene "$n" "$cells" "$steps" > "$file"
    for link in ipc tcp; do
      endpoint=""
      [ "$link" = tcp ] && endpoint="tcp://127.0.0.1:$((20000 + RANDOM % 20000))"
      per_step "$file" "$endpoint" | awk -v n="$n" -v c="$cells" -v l="$link" '
        { printf "%9d %6d %5s %12.3f %12.3f %12.3f %10.1f %% %9.1f %%\n", n * n * n, c, l, 1e3 * $1, 1e3 * $2,
                 1e3 * $3, 100 * $4 / $1, 100 * ($1 / ($2 + $3) - 1) }'
    done
  done
done
