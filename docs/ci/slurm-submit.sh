#!/usr/bin/env bash
# Queues the shard array and, after every task has ended (whatever its exit code), the merge.
set -euo pipefail
here=$(dirname "$0")
array=$(sbatch --parsable "$here/slurm-shards.sh")
sbatch --dependency="afterany:${array%%;*}" "$here/slurm-merge.sh"
