# lipbench's scenario suite on GitLab CI: one build, `parallel` shards, and a merge job whose
# JUnit report GitLab shows in the merge request. Include it from .gitlab-ci.yml (docs/ci.md
# explains every step; tests/cli/ci_jobs.rs runs the same lipbench commands locally).
variables:
  SUITE: scenarios/ # scenario files or directories

stages: [build, test, report]

lipbench-build:
  stage: build
  image: rust:latest
  script:
    - cargo build --release --locked
    - mkdir -p bin && cp target/release/lipbench bin/
  artifacts:
    paths: [bin/lipbench]

lipbench-shard:
  stage: test
  image: rust:latest
  needs: [lipbench-build]
  parallel: 4 # CI_NODE_INDEX = 1…4, CI_NODE_TOTAL = 4
  script:
    - export PATH="$PWD/bin:$PATH"
    - lipbench run "$SUITE" --shard "$CI_NODE_INDEX/$CI_NODE_TOTAL" --out "shards/shard-$CI_NODE_INDEX" --junit "shards/shard-$CI_NODE_INDEX/junit.xml"
  artifacts:
    when: always
    paths: [shards/]

lipbench-merge:
  stage: report
  image: rust:latest
  when: always # merge and publish even when a shard failed
  needs: [lipbench-build, lipbench-shard]
  script:
    - export PATH="$PWD/bin:$PATH"
    - lipbench merge shards/shard-* --out merged
  artifacts:
    when: always
    paths: [merged/]
    reports:
      junit: merged/junit.xml
