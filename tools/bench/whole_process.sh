#!/usr/bin/env bash
# Whole-process timings of issue 15's rows, for one or more lipbench binaries side by side in one
# run: each row runs every binary in turn, RUNS times (interleaved, so load drifts hit them
# alike; every other round in reverse order), and prints the median wall time of each
# (milliseconds) and its × real time.
#
#   tools/bench/whole_process.sh [-n RUNS] BIN [BIN…]
#
# Rows: `generate` of the 47.4 s `passage` (method D, timing from the audio) with its default
# outputs and with --no-record; `syllables 你`; `run scenarios/passage.toml` with recordings and
# with --no-record. Also prints each binary's recording.rrd per minute of speech and its size.
# Run from the repository root, with release binaries (`cargo build --release`).
set -euo pipefail
runs=7
if [[ "${1:-}" == "-n" ]]; then runs=$2; shift 2; fi
if [[ $# -lt 1 ]]; then
    echo "usage: $0 [-n RUNS] BIN [BIN…]" >&2
    exit 2
fi
bins=("$@")
for b in "${bins[@]}"; do
    [[ -x "$b" ]] || { echo "$0: $b: not an executable" >&2; exit 2; }
done
speech_s=47.37
text=$(sed -n 's/^text = "\(.*\)"$/\1/p' scenarios/passage.toml)
wav=scenarios/audio/passage.wav
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT

# Median of the numbers on stdin.
median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

row() {
    local name=$1; shift
    local -a times_files=()
    for i in "${!bins[@]}"; do : > "$scratch/t$i"; done
    local -a order
    for ((r = 0; r < runs; r++)); do
        # Every other round runs the binaries in reverse, so none always runs first (the first
        # of a pair met colder caches and another share of the VM's drift).
        order=("${!bins[@]}")
        if ((r % 2 == 1)); then
            order=()
            for ((j = ${#bins[@]} - 1; j >= 0; j--)); do order+=("$j"); done
        fi
        for i in "${order[@]}"; do
            rm -rf "$scratch/out$i"
            local start end
            start=$(date +%s%N)
            "${bins[$i]}" "$@" --out "$scratch/out$i" > /dev/null 2>&1 || true
            end=$(date +%s%N)
            echo $(( (end - start) / 1000 )) >> "$scratch/t$i"
        done
    done
    printf '| %-46s |' "$name"
    for i in "${!bins[@]}"; do
        local us
        us=$(median < "$scratch/t$i")
        awk -v us="$us" -v s="$speech_s" -v rt="$REALTIME" 'BEGIN {
            if (rt == "1") printf " %8.1f ms (%5.0f×) |", us / 1000, s / (us / 1e6);
            else printf " %8.1f ms |", us / 1000 }'
    done
    echo
}

printf '| %-46s |' "work (median of $runs whole processes)"
for b in "${bins[@]}"; do printf ' %-19s |' "$b"; done
echo
printf '|%s|' "$(printf -- '-%.0s' {1..48})"
for b in "${bins[@]}"; do printf -- '%s|' "$(printf -- '-%.0s' {1..21})"; done
echo
REALTIME=1 row "generate passage, D, default outputs" generate --text "$text" --wav "$wav" --method D
REALTIME=1 row "generate passage, D, --no-record" generate --text "$text" --wav "$wav" --method D --no-record
REALTIME=0 row "syllables 你" syllables 你
REALTIME=1 row "run scenarios/passage.toml" run scenarios/passage.toml
rrd_row=$(printf '| %-46s |' "recording.rrd per minute of speech"
    for i in "${!bins[@]}"; do
        bytes=$(stat -c %s "$scratch/out$i/passage/recording.rrd" 2>/dev/null || echo 0)
        awk -v b="$bytes" -v s="$speech_s" 'BEGIN { printf " %11.2f MB/min |", b / 1e6 / (s / 60) }'
    done)
REALTIME=1 row "run scenarios/passage.toml --no-record" run scenarios/passage.toml --no-record
echo "$rrd_row"
printf '| %-46s |' "binary size"
for b in "${bins[@]}"; do
    awk -v b="$(stat -c %s "$b")" 'BEGIN { printf " %14.1f MB |", b / 1e6 }'
done
echo
