#!/usr/bin/env bash
#SBATCH --job-name=off-nac-assemble
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%x-%j.out
# The assembly job after an off-nac job array: writes the summaries and figures once every
# array task is done. Submit it with a dependency on the array, so that it runs only when every
# task succeeded:
#
#   sbatch --dependency=afterok:ARRAY_JOB scripts/slurm/assemble.sbatch XTASK report results
#
# For a sweep the command is the array's own (`XTASK sweep --out DIR ...`): without a share it
# reuses every run and writes sweep/summary.md.
set -euo pipefail
xtask=${1:?usage: sbatch --dependency=afterok:JOB assemble.sbatch XTASK COMMAND [ARGS...]}
shift
if [ ! -x "$xtask" ]; then
    echo "assemble.sbatch: $xtask is not an executable (build it once with cargo build --release -p xtask)" >&2
    exit 2
fi
# The assembly sees every run: it is no share of an array.
unset SLURM_ARRAY_TASK_ID SLURM_ARRAY_TASK_MIN SLURM_ARRAY_TASK_MAX SLURM_ARRAY_TASK_STEP \
    SLURM_ARRAY_TASK_COUNT SLURM_ARRAY_JOB_ID
exec "$xtask" "$@"
