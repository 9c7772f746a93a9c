#!/bin/bash
# One benchmark run split over a SLURM array: task K of N runs `python -m bench run --shard K/N`
# into its own folder; a dependent job merges the N folders into one results folder and its report.
#
#   jobs=$(sbatch --parsable docs/sharding/slurm_array.sbatch)
#   sbatch --dependency=afterok:$jobs --wrap "python -m bench merge shards/part* --out results/merged"
#
# Every task computes the same assignment of cells from the command line alone (bench/shard.py),
# so the tasks need nothing from each other. Give every task the same options (profile, robots,
# libraries, seed): merge refuses shards of different runs. Timings want a quiet core: one task
# per node or --exclusive, as your cluster allows.
#SBATCH --job-name=kinematics-bench
#SBATCH --array=1-4
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=shards/slurm-%A_%a.out

set -euo pipefail
N=${SLURM_ARRAY_TASK_COUNT}
K=${SLURM_ARRAY_TASK_ID}
python -m bench run --profile quick --shard "${K}/${N}" --out "shards/part${K}"
