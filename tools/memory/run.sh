#!/usr/bin/env bash
# Peak resident memory of `lipbench run` (with recordings) on the passage scenario repeated to
# about MINUTES minutes of speech, in the profile `.ci/run` builds (dev, optimised physics):
#
#   tools/memory/run.sh 60        # an hour: the README's figure
#
# Needs GNU time (`apt-get install time`). Writes into a temporary directory and removes it.
set -euo pipefail
cd "$(dirname "$0")/../.."
minutes=${1:-10}
reps=$(( (minutes * 60 + 46) / 47 ))
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 tools/memory/long_passage.py "$reps" "$work"
cargo build --quiet
/usr/bin/time -f '%M KiB peak resident, %e s wall' target/debug/lipbench run "$work/long.toml" \
    --out "$work/out" > /dev/null
