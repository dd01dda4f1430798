#!/usr/bin/env bash
# Every speed figure in one run, beside its target, with the machine (bench/figures.py):
#   scripts/bench.sh [--no-sweep] [--json FILE] [--benchmark-args=--benchmark_repetitions=3]
# Builds (Release, build/) first, like run.sh. Takes about a minute; run it on an idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
spm_install_packages
spm_build build
exec python3 bench/figures.py --build build "$@"
