#!/usr/bin/env bash
# plexus set-up: installs the Debian packages it needs, configures and builds, then does one job.
#   ./setup.sh run     build, then run the main scene (the seed's case 1) into runs/main and draw its
#                      pictures into runs/main/frames (PLEXUS_SCENE=... to choose another scene)
#   ./setup.sh test    build, then run the default test suite (labels unit + integration)
#   ./setup.sh long    build, then run the long validations (label long)
#   ./setup.sh bench   build, then run the benchmarks in bench/ (bench --capsule: also bench/capsule_pareto.py, about an hour; --stability: bench/stability_map.py, about 5 min)
#   ./setup.sh build   install and build only
# Idempotent: packages already present are not reinstalled; the build directory is reused.
set -euo pipefail
cd "$(dirname "$0")"
job=${1:-build}
shift || true
BUILD_DIR=${PLEXUS_BUILD_DIR:-build}
JOBS=${PLEXUS_JOBS:-$(nproc)}

packages=(build-essential cmake pkg-config libeigen3-dev libzmq3-dev cppzmq-dev libsodium-dev libhdf5-dev
          libgtest-dev libgmock-dev libtomlplusplus-dev libcli11-dev libpng-dev
          python3 python3-zmq python3-numpy python3-h5py python3-matplotlib iproute2 openmpi-bin libopenmpi-dev
          libhdf5-openmpi-dev)
# libhdf5-openmpi-dev: the fluid's output on several ranks (docs/fluid.md). It points Debian's hdf5.pc
# alternative at the MPI build; CMake does not read it (FindHDF5 asks the serial h5cc, the fluid's
# parallel HDF5 is found by its own paths), and -DPLEXUS_MPI=OFF builds use neither MPI nor it.
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"

case "$job" in
  build) ;;
  test)  ctest --test-dir "$BUILD_DIR" -L 'unit|integration' --output-on-failure -j "$JOBS" "$@" ;;
  long)  ctest --test-dir "$BUILD_DIR" -L long --output-on-failure "$@" ;;
  bench) bench/run_all.sh "$BUILD_DIR" "$@" ;;
  run)   "$BUILD_DIR"/bin/plexus run "${PLEXUS_SCENE:-configs/zebrafish_case1_rolling.toml}" --out runs/main --overwrite "$@"
         /usr/bin/python3 scripts/plot_frames.py runs/main ;;
  *) echo "usage: ./setup.sh run|test|long|bench|build" >&2; exit 2 ;;
esac
