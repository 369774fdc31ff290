# Shared by scripts/run and scripts/test: install what is missing (Debian 12, as root) and build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${MATPOINT_BUILD_DIR:-$ROOT/build}"

# Debian 12 packages the build and the tests need.
# OpenMPI for distributed runs (mpirun); Debian's python3 with h5py compares their caches in the tests;
# pybind11 and Python's headers build the Python module (build/python).
PACKAGES=(cmake g++ make ninja-build pkg-config libeigen3-dev libtbb-dev libcgal-dev libassimp-dev libhdf5-dev
          catch2 nlohmann-json3-dev libpng-dev libopenvdb-dev libboost-iostreams-dev
          openmpi-bin libopenmpi-dev python3-h5py python3-numpy procps pybind11-dev python3-dev)

install_missing_packages() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  echo "matpoint: installing ${missing[*]}" >&2
  local sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
}

# Configure (once) and build Release into $BUILD_DIR; extra arguments go to cmake's configure.
# BUILD_TARGETS (an array, default: all) limits what is built. Ninja: it compiles a target's files
# while the libraries it links are still being built, where make waits for them (two cores stay
# busy through the library-to-tests boundary); a build folder configured before keeps its generator.
BUILD_TARGETS=()
build_matpoint() {
  install_missing_packages
  if [[ ! -f "$BUILD_DIR/CMakeCache.txt" ]]; then
    cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >&2
  fi
  local targets=()
  for t in "${BUILD_TARGETS[@]}"; do targets+=(--target "$t"); done
  cmake --build "$BUILD_DIR" --parallel "$(nproc)" "${targets[@]}" >&2
}
