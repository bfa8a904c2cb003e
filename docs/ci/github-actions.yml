# lipbench's scenario suite on GitHub Actions: one build, a matrix of shards, and a merge job
# that publishes one JUnit report. Copy to .github/workflows/lipbench.yml (docs/ci.md explains
# every step; tests/cli/ci_jobs.rs runs the same lipbench commands locally).
name: lipbench scenarios
on: [push, pull_request]

env:
  SUITE: scenarios/ # scenario files or directories
  SHARDS: 4 # must equal the length of the matrix below

jobs:
  build:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - run: cargo build --release --locked
      - uses: actions/upload-artifact@v4
        with:
          name: lipbench
          path: target/release/lipbench

  shard:
    needs: build
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false # every shard reports, whatever the others do
      matrix:
        shard: [1, 2, 3, 4]
    steps:
      - uses: actions/checkout@v4 # the scenario files and their audio
      - uses: actions/download-artifact@v4
        with:
          name: lipbench
          path: bin
      - run: chmod +x bin/lipbench && echo "$PWD/bin" >> "$GITHUB_PATH"
      # GITHUB_ACTIONS=true: a failed check is annotated on its scenario file in the PR.
      - name: shard ${{ matrix.shard }} of ${{ env.SHARDS }}
        run: lipbench run "$SUITE" --shard ${{ matrix.shard }}/$SHARDS --out shards/shard-${{ matrix.shard }} --junit shards/shard-${{ matrix.shard }}/junit.xml
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: shard-${{ matrix.shard }}
          path: shards/shard-${{ matrix.shard }}

  merge:
    needs: shard
    if: always() # merge and publish even when a shard failed
    runs-on: ubuntu-latest
    permissions:
      contents: read
      checks: write # for the test report
    steps:
      - uses: actions/download-artifact@v4
        with:
          name: lipbench
          path: bin
      - run: chmod +x bin/lipbench && echo "$PWD/bin" >> "$GITHUB_PATH"
      - uses: actions/download-artifact@v4
        with:
          pattern: shard-* # one directory per shard: shards/shard-1, …
          path: shards
      - name: merge the shards
        run: lipbench merge shards/shard-* --out merged
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: lipbench-summary
          path: merged
      - uses: mikepenz/action-junit-report@v4
        if: always()
        with:
          report_paths: merged/junit.xml
