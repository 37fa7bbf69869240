#!/usr/bin/env bash
# Runs every benchmark executable that exists in <build-dir>/bench (plexus-bench-*), one after
# the other, and reports the ones that failed. Benchmarks not built are skipped.
#   bench/run_all.sh <build-dir> [extra arguments passed to every benchmark]
set -uo pipefail
if [ $# -lt 1 ]; then
  echo "usage: bench/run_all.sh <build-dir> [args...]" >&2
  exit 2
fi
dir="$1/bench"
shift
if [ ! -d "$dir" ]; then
  echo "run_all: no directory $dir (build with -DPLEXUS_BUILD_BENCH=ON first)" >&2
  exit 2
fi
shopt -s nullglob
ran=0
failed=()
for exe in "$dir"/plexus-bench-*; do
  [ -f "$exe" ] && [ -x "$exe" ] || continue
  echo "=== $(basename "$exe") ==="
  ran=$((ran + 1))
  "$exe" "$@" || failed+=("$(basename "$exe")")
done
if [ "$ran" -eq 0 ]; then
  echo "run_all: no benchmark executables in $dir" >&2
  exit 1
fi
if [ ${#failed[@]} -gt 0 ]; then
  echo "run_all: failed: ${failed[*]}" >&2
  exit 1
fi
echo "run_all: $ran benchmark(s) done"
