#!/bin/bash
# A cellagg scan as a Slurm job array: 36 tasks (9 grid points x 4 blocks of
# up to 4 replicas; tasks.csv lists them). Written by cellagg 0.1.0
# (fe7d23eeb3e676294800ec7cf700c983db0ddbcd).
#
# Submit it from the scan folder, and merge once every task has finished:
#   cd '/path/to/cellagg/scans/paper' && sbatch scan.sbatch
#   cellagg scan '/path/to/cellagg/scans/paper' --merge
#
# Array task i runs task i into tasks/task-<i>/. A finished task is skipped;
# an interrupted one (time limit, preemption, scancel: SIGTERM) keeps its
# finished replicas and checkpoints the others, and continues when submitted
# again, e.g. `sbatch --array=3,7 scan.sbatch` for tasks 3 and 7.
# time 0-00:06:00: measured; the slowest point, n0 = 2000, beta = 0.05, ran
# 4000 of 4000 sweeps in 0.12 s, so about 0.1 s per replica and 0.5 s per task
# (4 replicas on 1 CPU); limit = 2 x that + 5 minutes.
# memory 256M: measured, 2 x the measuring process's peak of 8 MiB per CPU, at
# least 256 MiB.
#SBATCH --job-name=cellagg-scan
#SBATCH --array=0-35%32
#SBATCH --cpus-per-task=1
#SBATCH --time=0-00:06:00
#SBATCH --mem=256M
#SBATCH --output=logs/task-%a.log
#SBATCH --open-mode=append
set -euo pipefail
CELLAGG="${CELLAGG:-/path/to/cellagg/target/release/cellagg}"
# No task flag: the task is SLURM_ARRAY_TASK_ID.
exec "$CELLAGG" scan . --threads "${SLURM_CPUS_PER_TASK:-1}"
