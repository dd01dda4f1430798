# Shared set-up for run.sh and test.sh: install the missing Debian packages, configure and
# build (Release) into build/. Sourced, not executed. (GCC's sanitizer runtimes, libasan8,
# libubsan1 and libtsan2, come with g++; clang and its runtimes are for the fuzz run.)
set -euo pipefail

SPM_PACKAGES=(
  cmake g++ make pkg-config
  libeigen3-dev libxsimd-dev
  libgtest-dev
  libbenchmark-dev
  nlohmann-json3-dev
  libcli11-dev
  libtbb-dev
  gnuplot-nox
  libnlopt-cxx-dev
  coinor-libipopt-dev
  libpagmo-dev
  libsqlite3-dev
  openmpi-bin libopenmpi-dev
  clang libclang-rt-14-dev
  python3
  python3-dev pybind11-dev python3-pybind11 python3-numpy python3-pandas python3-pytest
  libjs-chart.js chromium chromium-driver python3-selenium
)

spm_missing_packages() {
  local missing=() p
  for p in "${SPM_PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^ii'; then
      missing+=("$p")
    fi
  done
  echo "${missing[@]:-}"
}

spm_install_packages() {
  local missing
  missing=$(spm_missing_packages)
  [ -z "$missing" ] && return 0
  echo "setup: installing missing Debian packages: $missing"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
      echo "setup: not root and no sudo; install these packages first: $missing" >&2
      return 1
    fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  # shellcheck disable=SC2086
  $sudo apt-get install -y -qq --no-install-recommends $missing
}

# spm_build DIR [cmake configure args] [--target T...]: configures DIR once (Release unless
# the arguments say otherwise), then builds everything or only the targets given.
spm_build() {
  local dir=${1:-build}
  shift || true
  local config=() targets=()
  while [ $# -gt 0 ]; do
    if [ "$1" = --target ]; then
      shift
      targets=("$@")
      break
    fi
    config+=("$1")
    shift
  done
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release "${config[@]}"
  fi
  cmake --build "$dir" --parallel "$(nproc)" ${targets[@]:+--target "${targets[@]}"}
}
