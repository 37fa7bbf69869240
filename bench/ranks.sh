#!/usr/bin/env bash
# MPI ranks against OpenMP threads on this machine (docs/fluid.md, "Running the fluid on several
# ranks"): 1 rank x 2 threads and 2 ranks x 1 thread of plexus-bench-lbm-ranks, in alternation
# (the machine's load changes both alike), ROUNDS times; then the ratio of the medians.
#   bench/ranks.sh [BUILD_DIR] [plexus-bench-lbm-ranks options, e.g. --geometry pillars --edge 128]
set -euo pipefail
build=${1:-build}
shift || true
bench=$build/bench/plexus-bench-lbm-ranks
[ -x "$bench" ] || { echo "ranks.sh: no $bench (configure with MPI: PLEXUS_MPI=ON)" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
rounds=${ROUNDS:-3}
threads=() ranks=()
for r in $(seq "$rounds"); do
  line=$(OMP_NUM_THREADS=2 mpirun --bind-to none -np 1 "$bench" "$@" | head -1)
  echo "$line"; threads+=("$(sed -E 's/.*MLUPS median ([0-9.]+).*/\1/' <<<"$line")")
  out=$(OMP_NUM_THREADS=1 mpirun --oversubscribe --bind-to none -np 2 "$bench" "$@")
  echo "$out"; ranks+=("$(head -1 <<<"$out" | sed -E 's/.*MLUPS median ([0-9.]+).*/\1/')")
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
t=$(median "${threads[@]}"); m=$(median "${ranks[@]}")
# Each round's ratio compares runs a few seconds apart; their median is the figure least moved by
# this VM's load swings (docs/fluid.md).
ratios=()
for i in "${!threads[@]}"; do ratios+=("$(awk -v a="${ranks[$i]}" -v b="${threads[$i]}" 'BEGIN {printf "%.3f", a / b}')"); done
echo "median of $rounds rounds: 1 rank x 2 threads $t MLUPS, 2 ranks x 1 thread $m MLUPS, ratio $(awk -v a="$m" -v b="$t" 'BEGIN {printf "%.2f", a / b}'); per-round ratios ${ratios[*]}, median $(median "${ratios[@]}")"
