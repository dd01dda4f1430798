#!/usr/bin/env bash
# Quick start, step 2: the same set-up, then the whole test suite with ctest.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
spm_install_packages
spm_build build
ctest --test-dir build --output-on-failure --parallel "$(nproc)"
