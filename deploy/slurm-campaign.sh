#!/usr/bin/env bash
# flightbench nightly campaign as a Slurm job array: one array task per shard.
#
#   mkdir -p results/nightly                         # Slurm opens --output before the script runs
#   sbatch deploy/slurm-campaign.sh                  # the embedded default campaign
#   sbatch deploy/slurm-campaign.sh my.toml          # a campaign spec file
#   sbatch deploy/slurm-campaign.sh my.toml --runs 2000   # more arguments go to `campaign run`
#
# Each task reads its shard from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (minus
# SLURM_ARRAY_TASK_MIN, over SLURM_ARRAY_TASK_STEP): the shard count is the array's task count,
# and options on the sbatch command line override the #SBATCH lines below, e.g.
#
#   sbatch --array=0-3 --output=/scratch/nightly/slurm-%A_%a.log deploy/slurm-campaign.sh
#
# Environment (sbatch hands the submitting shell's environment to the job):
#   FLIGHTBENCH   the binary (default: `flightbench` on PATH)
#   OUT_ROOT      where the shard-<task id> directories go (default: results/nightly, relative to
#                 the directory sbatch was run in); set --output to match
#
# Preemption, the time limit and `scancel` send SIGTERM: flightbench (exec'd below, so it is the
# batch step's process and receives the signal itself) finishes the runs in flight, marks its
# manifest `interrupted` and exits 143. Running the task again continues its shard (--resume):
#
#   scontrol requeue <jobid>_<task>       # in place, with the array's environment (Slurm
#                                         # starts a requeued job about two minutes later)
#   sbatch --array=<task> deploy/slurm-campaign.sh [SPEC] --shard <I>/<N>
#
# The second form is a new one-task array, whose own task count is 1: name the shard, I being the
# task's index in the first array ((task - min) / step) and N its task count.
#
# When the array is done, merge the shards (e.g. from a dependent job,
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

FLIGHTBENCH=${FLIGHTBENCH:-flightbench}
OUT_ROOT=${OUT_ROOT:-results/nightly}
TASK=${SLURM_ARRAY_TASK_ID:?"not an array task: submit with sbatch (the script's --array, or --array=0-N)"}
mkdir -p "$OUT_ROOT"

# --resume: a requeued or resubmitted task continues its shard.
exec "$FLIGHTBENCH" campaign run \
    --threads "${SLURM_CPUS_PER_TASK:-2}" \
    --out "$OUT_ROOT/shard-$TASK" \
    --resume \
    "$@"
