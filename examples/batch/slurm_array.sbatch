#!/bin/bash
# A Slurm array job: K tasks, each takes its deterministic slice of the dataset (`--shard I/K`);
# all of them write into one shared output folder. Resubmitting the same script resumes: every task
# skips the meshes whose done.json marker is complete.
#   sbatch --array=0-15 examples/batch/slurm_array.sbatch /shared/meshes /shared/gim
#SBATCH --job-name=uvbrush-batch
#SBATCH --cpus-per-task=4
#SBATCH --mem=16G
#SBATCH --time=04:00:00
set -euo pipefail
data=${1:?dataset folder or manifest}
out=${2:?output folder}
K=${SLURM_ARRAY_TASK_COUNT:?run with sbatch --array=0-(K-1)}
uvbrush batch "$data" --out "$out" --shard "$SLURM_ARRAY_TASK_ID/$K" \
  --jobs "$SLURM_CPUS_PER_TASK" --time-limit 600 --resume --quiet
