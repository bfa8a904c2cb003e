//! `lipcore`: the pure core of lipbench.
//!
//! Mandarin text and audio become timed syllables and viseme sequences, visemes become
//! coarticulated 60 FPS ARKit lip trajectories, trajectories become actuator commands, and
//! trajectories are compared on the paper's metrics.
//!
//! **Architecture invariant:** this crate does no I/O beyond parsing the bytes and strings it is
//! given, knows nothing of physics, files, terminals or clocks, and is deterministic: the same
//! inputs give bit-identical outputs.

#![deny(missing_docs)]

pub mod audio;
pub mod blendshape;
pub mod calibration;
pub mod generate;
pub mod library;
pub mod livelink;
pub mod metrics;
pub mod number;
pub mod phonology;
pub mod retarget;
pub mod speech;
pub mod syllable;
pub mod text;
pub mod timing;
pub mod trajectory;
pub mod viseme;
