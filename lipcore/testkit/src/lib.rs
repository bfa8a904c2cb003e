//! `lipcore-testkit`: what `lipcore`'s integration tests, benchmarks and examples share, as a
//! crate of its own instead of source files compiled into each of them through `#[path]`.
//! Unpublished, and a dev-dependency only: nothing in `lipcore` depends on it, so `lipcore`
//! stays pure while this crate may read files and panic on bad fixtures (it is test support).
//!
//! - [`material`]: the paper's four sentences as timed utterances, the espeak-ng speech test
//!   set and its manifest, transcripts from it, the `../shared` reference directory.
//! - [`noise`]: seeded white and pink noise and mixing at a given SNR, for degrading test
//!   audio (the degraded-speech sweep and the real-speech development evaluation).
//! - [`onsets`]: scoring audio-only syllable timing against reference boundaries (the
//!   chao1922 test and the real-speech development evaluation).
//! - [`rng`]: the seeded random generator they all draw from.
//! - [`synthetic`]: synthetic Live Link Face captures of repeated pronunciations, made from a
//!   viseme library, for the library builder.
//! - [`authoring`]: the authoring model of our viseme library (`visemes/authoring.toml` → the
//!   14 CSVs), used by the `author_visemes` example that writes them and by the test that
//!   checks the committed CSVs are its output.

#![deny(missing_docs)]

pub mod authoring;
pub mod material;
pub mod noise;
pub mod onsets;
pub mod rng;
pub mod synthetic;
