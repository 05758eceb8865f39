#!/usr/bin/env bash
# flightbench nightly campaign as a Slurm job array: one array task per shard.
#
#   sbatch deploy/slurm-campaign.sh            # the embedded default campaign
#   sbatch deploy/slurm-campaign.sh my.toml    # a campaign spec file
#
# Each task reads its shard from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (minus
# SLURM_ARRAY_TASK_MIN). When the array is done, merge the shards (e.g. from a dependent job,
# `sbatch --dependency=afterok:<jobid> --wrap "flightbench campaign merge ..."`):
#
#   flightbench campaign merge results/nightly/shard-* --out results/nightly/merged
#
#SBATCH --job-name=flightbench-nightly
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=512M
#SBATCH --time=00:30:00
#SBATCH --output=results/nightly/slurm-%A_%a.log
set -euo pipefail

SPEC=${1:-}
OUT=results/nightly/shard-${SLURM_ARRAY_TASK_ID}
mkdir -p results/nightly

# --resume: a requeued task continues its shard.
flightbench campaign run ${SPEC:+"$SPEC"} \
    --threads "${SLURM_CPUS_PER_TASK:-2}" \
    --out "$OUT" \
    --resume
