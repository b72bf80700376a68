#!/bin/bash
# A swarmcam dataset as a Slurm job array, one shard a task (docs/datasets.md):
#
#   sbatch --array=0-15 scripts/dataset.sbatch            # 16 shards into shards/0 .. shards/15
#   swarmcam dataset merge shards/* --out dataset         # when every task has finished
#
# Each task takes its shard from Slurm (`--shard auto`) and resumes whatever a failed or
# pre-empted run of it left (`--resume`), so re-submitting the array finishes the dataset.
# Set DATASET_COUNT, DATASET_SEED, DATASET_CONFIG (a config file; empty for the built-in one),
# DATASET_FORMATS, DATASET_SHARDS (the folder of the shard folders) and SWARMCAM (the binary)
# in the environment sbatch passes on, or edit the defaults below.
#SBATCH --job-name=swarmcam-dataset
#SBATCH --cpus-per-task=2
set -euo pipefail
count=${DATASET_COUNT:-100000}
seed=${DATASET_SEED:-7}
config=${DATASET_CONFIG:-}
formats=${DATASET_FORMATS:-coco}
shards=${DATASET_SHARDS:-shards}
args=(dataset --out "$shards/$SLURM_ARRAY_TASK_ID" --count "$count" --seed "$seed"
      --formats "$formats" --shard auto --resume --quiet)
if [ -n "$config" ]; then
  args+=(--config "$config")
fi
exec "${SWARMCAM:-swarmcam}" "${args[@]}"
