#!/bin/bash
# A study on a Slurm cluster, resumed after a time limit (README, "Running on a cluster").
#
#   sbatch scripts/slurm_study.sh CONFIG.json OUT_DIR
#
# Runs `spmopt run` on the allocation's tasks (one MPI rank per task, --threads per rank from
# --cpus-per-task). At the time limit Slurm sends SIGTERM to every rank: rank 0 records what is
# done (the study store keeps every finished evaluation) and the job exits 143; this script then
# requeues itself, and the next run continues with --resume until the study completes. A bad
# config (exit 2) or an internal error (1) is not requeued.
#SBATCH --job-name=spmopt
#SBATCH --ntasks=16
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --signal=TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
set -uo pipefail

config=${1:?usage: sbatch scripts/slurm_study.sh CONFIG.json OUT_DIR}
out=${2:?usage: sbatch scripts/slurm_study.sh CONFIG.json OUT_DIR}
spmopt=${SPMOPT:-$(dirname "$0")/../build/spmopt}
threads=${SLURM_CPUS_PER_TASK:-1}

# The first run starts the study; every later one (a requeue) resumes it.
mode=()
if [ -f "$out/study.sqlite" ]; then mode=(--resume); fi

# srun starts the ranks (Open MPI built with Slurm/PMIx support); `mpirun` works as well.
srun --kill-on-bad-exit=1 "$spmopt" run "$config" --out "$out" --threads "$threads" "${mode[@]}" &
wait $!
rc=$?
case $rc in
  0) echo "spmopt: the study in $out is complete" ;;
  3) echo "spmopt: the study completed, some outputs did not (see $out/report.html)" ;;
  130|143)
    echo "spmopt: stopped by the time limit; requeued to resume"
    scontrol requeue "$SLURM_JOB_ID" ;;
  *) echo "spmopt: the study failed (exit $rc); not requeued" ;;
esac
exit $rc
