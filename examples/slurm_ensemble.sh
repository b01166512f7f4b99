#!/usr/bin/env bash
# An ensemble of crackle samples as a Slurm array job: task I of K runs every K-th sample
# (crackle ensemble --shard I/K), each sample on one core; the tasks share one directory, and
# any task can be resubmitted: finished samples are skipped, a half-finished one is redone.
#
#   sbatch --array=0-15 examples/slurm_ensemble.sh        # 16 tasks × 8 cores
#   crackle aggregate runs/paper-600 --preset paper        # once every task has finished
#
# Adjust SAMPLES, PRESET and OUT (a directory on a shared file system), and the resources.
#SBATCH --job-name=crackle-ensemble
#SBATCH --cpus-per-task=8
#SBATCH --mem=8G
#SBATCH --time=12:00:00
#SBATCH --output=crackle-%A_%a.log
set -euo pipefail

SAMPLES="${SAMPLES:-600}"
PRESET="${PRESET:-paper}"
OUT="${OUT:-runs/paper-600}"
TASKS="${SLURM_ARRAY_TASK_COUNT:-1}"
TASK="${SLURM_ARRAY_TASK_ID:-0}"
CORES="${SLURM_CPUS_PER_TASK:-1}"

crackle ensemble --preset "$PRESET" --samples "$SAMPLES" --first-seed 1 \
    --shard "$TASK/$TASKS" --jobs "$CORES" --out "$OUT"
