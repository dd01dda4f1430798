# Shared set-up for run.sh and test.sh: install the missing Debian packages, configure and
# build (Release) into build/. Sourced, not executed.
set -euo pipefail

SPM_PACKAGES=(
  cmake g++ make pkg-config
  libeigen3-dev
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

spm_build() {
  local dir=${1:-build}
  shift || true
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@"
  fi
  cmake --build "$dir" --parallel "$(nproc)"
}
