#!/usr/bin/env bash
# Quick start, step 1: install what is missing, build (Release) and run the default job:
# the Pareto study around the paper baseline (configs/paper_pareto.json). Arguments replace it:
#   ./run.sh configs/atlas_alpha1_alpha2.json --threads 2
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
spm_install_packages
spm_build build
# The default job replaces its own earlier run (out/torque_vs_dexterity/) each time.
if [ $# -eq 0 ]; then set -- configs/paper_pareto.json --force; fi
exec ./build/spmopt run "$@"
