//! The lipbench application: the command line's subcommands and the glue they share —
//! configuration, file I/O, the pipeline from text and audio to a simulated mouth, scenario
//! files and suites, plots, and recordings (Rerun and MCAP).
//!
//! The work itself lives in the library crates: `lipcore` (text, visemes, coarticulation,
//! retargeting, metrics; pure) and `sim` (the digital twin). This crate alone knows paths,
//! terminals, threads and exit codes, and alone depends on the Rerun SDK.
//!
//! # Layers
//!
//! Modules depend only on modules of lower layers (a test, `tests/layering.rs`, reads every
//! `crate::` path under `src/` and fails on an import that points up or sideways):
//!
//! | layer | modules | what they are |
//! |---|---|---|
//! | 0 | [`io`], [`plot`], [`suite`] | file primitives (reading, the atomic writer); SVG; finding and sharding suites |
//! | 1 | [`config`], [`record`] | the pipeline configuration; the recording formats (`.rrd`, MCAP) |
//! | 2 | [`pipeline`] | the stages with their file handling |
//! | 3 | [`results`] | what a run produced and its metrics |
//! | 4 | [`load`], [`run_record`], [`check`] | loading inputs; a run → what the recordings draw; checks as data |
//! | 5 | [`run_dir`], [`scenario`], [`summary`] | the output directory (every file name, writer, manifest); scenario files; a suite's summary, its merging and JUnit XML |
//! | 6 | [`report`] | `report.json`, `report.md`, the plots |
//! | 7 | [`job`] | one run, one scenario run: orchestration |
//! | 8 | [`cmd`] | the subcommands (only `main.rs` uses them; they never import each other) |

#![deny(missing_docs)]

pub mod check;
pub mod cmd;
pub mod config;
pub mod io;
pub mod job;
pub mod load;
pub mod pipeline;
pub mod plot;
pub mod record;
pub mod report;
pub mod results;
pub mod run_dir;
pub mod run_record;
pub mod scenario;
pub mod suite;
pub mod summary;
