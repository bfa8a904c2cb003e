//! End-to-end tests: the `lipbench` binary, run as a user runs it, on the committed scenario
//! audio. One test binary (so the Rerun SDK is linked once), one module per command.

mod calibrate;
mod ci_jobs;
mod common;
mod generate;
mod library;
mod model;
mod run;
mod simulate;
mod syllables;
