#!/usr/bin/env bash
# Quick start, step 1: install what is missing, build (Release) and run the default job.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
spm_install_packages
spm_build build
exec ./build/spm-baseline "$@"
