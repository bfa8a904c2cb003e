#!/usr/bin/env bash
# Merges the shards of docs/ci/slurm-shards.sh: one summary, one JUnit file, one ablation table.
#SBATCH --job-name=lipbench-merge
#SBATCH --time=00:05:00
#SBATCH --output=lipbench-merge-%j.log
set -euo pipefail
OUT=${OUT:-lipbench-out}
lipbench merge "$OUT"/shard-* --out "$OUT/merged"
