#!/bin/sh
# Runs every target in turn, one job and one worker each (see README.md). Usage:
#   fuzz/run_all.sh [seconds per target] [targets...]
# Logs go to fuzz/logs/<target>.log, findings to fuzz/artifacts/<target>/.
set -u
cd "$(dirname "$0")"
secs=${1:-600}
shift 2>/dev/null || true
targets=${*:-"wav livelink_csv timing_json timing_textgrid text model_toml library_csv"}
mkdir -p logs
for t in $targets; do
  echo "== $t $(date -u +%H:%M:%S)"
  cargo +nightly fuzz run -O -a ${FUZZ_TARGET_DIR:+--target-dir "$FUZZ_TARGET_DIR"} "$t" "corpus/$t" -- \
    -max_total_time="$secs" -rss_limit_mb=2048 -max_len=65536 -timeout=10 \
    -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 -print_final_stats=1 \
    > "logs/$t.log" 2>&1
  echo "   rc=$? $(grep -E '^#[0-9]+' "logs/$t.log" | tail -1)"
done
