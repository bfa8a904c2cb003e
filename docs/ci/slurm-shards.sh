#!/usr/bin/env bash
# lipbench's scenario suite as a Slurm job array: task K of N runs shard K/N. Submit with
# docs/ci/slurm-submit.sh, which queues the merge (slurm-merge.sh) after every task.
# tests/cli/ci_jobs.rs runs this script locally with the variables Slurm sets.
#SBATCH --job-name=lipbench-shard
#SBATCH --array=1-4
#SBATCH --cpus-per-task=2
#SBATCH --time=00:30:00
#SBATCH --output=lipbench-shard-%A_%a.log
set -euo pipefail
SUITE=${SUITE:-scenarios/}
OUT=${OUT:-lipbench-out}
# Array ids start at 1 (--array=1-N), as shards do.
lipbench run "$SUITE" --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
  --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" --junit "$OUT/shard-$SLURM_ARRAY_TASK_ID/junit.xml" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}"
