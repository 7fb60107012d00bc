#!/usr/bin/env bash
# Submits an off-nac reproduction or sweep to Slurm: builds the xtask binary once, copies it to
# target/slurm/xtask-<hash> (so that a later build cannot change it under running tasks),
# submits a job array of TASKS tasks that each run their share of the runs, and an assembly job
# that runs when every task succeeded (`report DIR` for a reproduction, the sweep itself for a
# sweep). Prints `array=<job id>` and `assemble=<job id>`.
#
#   scripts/slurm/submit.sh [--tasks N] [--only K] [--cpus C] [--logs DIR] [SBATCH OPTIONS] -- COMMAND [ARGS...]
#
#   scripts/slurm/submit.sh --tasks 10 -- reproduce all --out results
#   scripts/slurm/submit.sh --tasks 4 --partition=short -- sweep --out sweep-results
#
# --tasks N   array tasks 0..N-1, task k computing share k+1 of N (default 4)
# --only K    resubmit only task K of such an array (after it failed or was cancelled); it gets
#             --shard K+1/N explicitly, so it computes exactly that share
# --cpus C    CPUs (and so threads) per task (default: the scripts' 4)
# --logs DIR  where Slurm writes the jobs' output (default: the repository's root)
# Other options before `--` go to both sbatch calls (--partition, --account, --time, --hold...).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD

tasks=4
only=""
cpus=()
logs=$root
sbatch_options=()
while [ $# -gt 0 ]; do
    case $1 in
        --tasks) tasks=$2; shift 2 ;;
        --only) only=$2; shift 2 ;;
        --cpus) cpus=(--cpus-per-task="$2"); shift 2 ;;
        --logs) logs=$2; shift 2 ;;
        --) shift; break ;;
        -*) sbatch_options+=("$1"); shift ;;
        *) echo "submit.sh: unexpected $1 (the command goes after --)" >&2; exit 2 ;;
    esac
done
if [ $# -eq 0 ]; then
    echo "submit.sh: no command; for example: submit.sh --tasks 4 -- reproduce table1 --out results" >&2
    exit 2
fi
case $1 in
    reproduce | sweep) ;;
    *) echo "submit.sh: the command is reproduce or sweep, not $1" >&2; exit 2 ;;
esac
if ! [[ $tasks =~ ^[1-9][0-9]*$ ]]; then
    echo "submit.sh: --tasks $tasks is not a positive number" >&2
    exit 2
fi
for arg in "$@"; do
    case $arg in
        --shard | --shard=*) echo "submit.sh: the array chooses the shares; leave out --shard" >&2; exit 2 ;;
    esac
done

# The output directory, for the assembly's `report`.
out=results
previous=""
for arg in "$@"; do
    case $arg in --out=*) out=${arg#--out=} ;; esac
    if [ "$previous" = --out ]; then out=$arg; fi
    previous=$arg
done

cargo build --release -p xtask >&2
hash=$(sha256sum target/release/xtask | cut -c1-16)
mkdir -p target/slurm
xtask=$root/target/slurm/xtask-$hash
if [ ! -x "$xtask" ]; then
    cp target/release/xtask "$xtask.tmp-$$"
    mv "$xtask.tmp-$$" "$xtask"
fi
mkdir -p "$logs"

command=("$@")
if [ -n "$only" ]; then
    if ! [[ $only =~ ^[0-9]+$ ]] || [ "$only" -ge "$tasks" ]; then
        echo "submit.sh: --only $only is not a task of 0..$((tasks - 1))" >&2
        exit 2
    fi
    array=$only
    command+=(--shard "$((only + 1))/$tasks")
else
    array=0-$((tasks - 1))
fi
if [ "$1" = reproduce ]; then
    assembly=(report "$out")
else
    assembly=("$@")
fi

array_job=$(sbatch --parsable --chdir="$root" --array="$array" "${cpus[@]}" \
    --output="$logs/slurm-%x-%A_%a.out" "${sbatch_options[@]}" \
    scripts/slurm/array.sbatch "$xtask" "${command[@]}")
array_job=${array_job%%;*}
assemble_job=$(sbatch --parsable --chdir="$root" --dependency=afterok:"$array_job" \
    --output="$logs/slurm-%x-%j.out" "${sbatch_options[@]}" \
    scripts/slurm/assemble.sbatch "$xtask" "${assembly[@]}")
assemble_job=${assemble_job%%;*}
echo "array=$array_job"
echo "assemble=$assemble_job"
