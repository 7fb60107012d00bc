#!/usr/bin/env bash
#SBATCH --job-name=off-nac
#SBATCH --cpus-per-task=4
#SBATCH --output=slurm-%x-%A_%a.out
# One task of an off-nac job array: runs a prebuilt xtask binary, which takes its share of the
# runs from the array task's variables (and its threads from SLURM_CPUS_PER_TASK). It never
# compiles: build once (`cargo build --release -p xtask`) and pass the binary's path.
#
#   sbatch --array=0-3 scripts/slurm/array.sbatch XTASK reproduce table1 --runs 20 --out results
#   sbatch --array=0-3 scripts/slurm/array.sbatch XTASK sweep --out sweep-results
#
# Submit from the repository's root (the runs record its git revision) and keep the checkout
# unchanged until the array is done. scripts/slurm/submit.sh does all of this.
set -euo pipefail
xtask=${1:?usage: sbatch --array=0-N array.sbatch XTASK COMMAND [ARGS...]}
shift
if [ ! -x "$xtask" ]; then
    echo "array.sbatch: $xtask is not an executable (build it once with cargo build --release -p xtask)" >&2
    exit 2
fi
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "array.sbatch: not an array task; submit with sbatch --array=0-N" >&2
    exit 2
fi
exec "$xtask" "$@"
