#!/usr/bin/env bash
# A fluid rank killed mid-run (tests/fluid/mpi.cmake): plexus run with the capsule in shear on 2
# fluid ranks; once the coupler logs progress, rank KILL_RANK (default 1) gets SIGKILL. Within
# 10 s every process of the run must be gone, plexus run must exit non-zero, mpirun's log
# (fluid.log) must name the rank and the coupler's log the step at which the fluid was lost.
#   kill_rank.sh PLEXUS SCENE WORK
# Mutation that makes it fail (tried): kill rank 1 with SIGSTOP instead of SIGKILL -> nothing
# exits within 10 s (a frozen rank is the coupler's per-step timeout's business, minutes).
set -uo pipefail
plexus=$1 scene=$2 work=$3
signal=${KILL_SIGNAL:-KILL}
victim_rank=${KILL_RANK:-1}
rm -rf "$work/run"  # a log left from an earlier run would be read as this one's
mkdir -p "$work"
sed 's/^steps = 1200/steps = 100000/; s/^every = 600/every = 100000/' "$scene" > "$work/scene.toml"
"$plexus" run "$work/scene.toml" --out "$work/run" --overwrite --fluid-ranks 2 > "$work/plexus.out" 2>&1 &
run=$!
# The processes of the run, and among them fluid rank $1 (OpenMPI puts the rank in its environment).
descendants() { for c in $(cat /proc/"$1"/task/*/children 2>/dev/null); do echo "$c"; descendants "$c"; done; }
rank_pid() {
  for p in $(descendants "$run"); do
    if tr '\0' '\n' < /proc/"$p"/environ 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=$1"; then echo "$p"; return; fi
  done
}
for _ in $(seq 600); do  # until the coupler has logged progress (steps run on both ranks)
  grep -q "progress: step" "$work/run/coupler.log" 2>/dev/null && break
  kill -0 "$run" 2>/dev/null || { echo "plexus run ended before the kill:"; cat "$work/plexus.out"; exit 1; }
  sleep 0.1
done
victim=$(rank_pid "$victim_rank")
[ -n "$victim" ] || { echo "no fluid rank $victim_rank among the run's processes"; kill "$run"; exit 1; }
all=$(descendants "$run")
echo "killing fluid rank $victim_rank (pid $victim) with SIG$signal"
start=$(date +%s.%N)
kill -"$signal" "$victim"
for _ in $(seq 100); do kill -0 "$run" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$run" 2>/dev/null; then
  echo "plexus run still running 10 s after the kill"
  kill -CONT "$victim" 2>/dev/null
  kill "$run"
  sleep 3
  exit 1
fi
wait "$run"
code=$?
elapsed=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN {printf "%.1f", b - a}')
# Every process of the run gone within 10 s of the kill (mpirun's ranks may outlive plexus run
# by a moment).
while :; do
  left=""
  for p in $all; do kill -0 "$p" 2>/dev/null && left="$left $p"; done
  [ -z "$left" ] && break
  awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN {exit !(b - a > 10)}' && break
  sleep 0.1
done
gone=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN {printf "%.1f", b - a}')
status=0
[ "$code" -ne 0 ] || { echo "plexus run exited 0 after a fluid rank was killed"; status=1; }
[ -z "$left" ] || { echo "processes left after the run:$left"; status=1; }
grep -q "process rank $victim_rank .* exited on signal" "$work/run/fluid.log" || { echo "fluid.log does not name rank $victim_rank"; status=1; }
grep -Eq "aborted: fluid at step [0-9]+" "$work/run/coupler.log" || { echo "coupler.log does not name the fluid's step"; status=1; }
echo "plexus run exited $code ${elapsed} s after the kill, its last process ${gone} s after it; $(grep -o "process rank $victim_rank .* exited on signal [0-9]*" "$work/run/fluid.log" | head -1); $(grep -Eo 'aborted: fluid at step [0-9]+' "$work/run/coupler.log" | head -1)"
exit $status
