#!/usr/bin/env bash
# The sweep's overlap with the halo exchange (docs/fluid.md, "Overlapping the exchange with the
# sweep"): 2 ranks x 1 thread of plexus-bench-lbm-ranks without overlap, with it, and with it and
# MPI_Testall every PROGRESS interior bricks, in alternation, ROUNDS times; then the medians of
# the per-round ratios against the baseline (the machine's load changes a round's runs alike).
#   ROUNDS=5 PROGRESS=64 bench/overlap.sh [BUILD_DIR] [plexus-bench-lbm-ranks options, e.g. --geometry pillars]
set -euo pipefail
build=${1:-build}
shift || true
bench=$build/bench/plexus-bench-lbm-ranks
[ -x "$bench" ] || { echo "overlap.sh: no $bench (configure with MPI: PLEXUS_MPI=ON)" >&2; exit 2; }
export OMP_WAIT_POLICY=PASSIVE OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
rounds=${ROUNDS:-5} progress=${PROGRESS:-64}
run() { mpirun --oversubscribe --bind-to none -np 2 "$bench" "$@"; }
mlups() { sed -nE '1s/.*MLUPS median ([0-9.]+).*/\1/p' <<<"$1"; }
share() { sed -nE '1s/.*exchange ([0-9.]+) %.*/\1/p' <<<"$1"; }
overlap=() progressed=() s0=() s1=() s2=()
for r in $(seq "$rounds"); do
  a=$(run "$@"); echo "$a"
  b=$(run "$@" --overlap); echo "$b"
  c=$(run "$@" --overlap --progress "$progress"); echo "$c"
  overlap+=("$(awk -v a="$(mlups "$b")" -v b="$(mlups "$a")" 'BEGIN {print a / b}')")
  progressed+=("$(awk -v a="$(mlups "$c")" -v b="$(mlups "$a")" 'BEGIN {print a / b}')")
  s0+=("$(share "$a")") s1+=("$(share "$b")") s2+=("$(share "$c")")
  echo "round $r: overlap / none ${overlap[-1]}, overlap + progress / none ${progressed[-1]}"
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
echo "median of $rounds rounds: MLUPS ratio overlap/none $(median "${overlap[@]}"), overlap+progress($progress)/none" \
  "$(median "${progressed[@]}"); exchange share none $(median "${s0[@]}") %, overlap $(median "${s1[@]}") %," \
  "overlap+progress $(median "${s2[@]}") %"
