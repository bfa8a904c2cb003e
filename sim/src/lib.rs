//! `sim`: the digital twin of a robot mouth.
//!
//! A generated blendshape trajectory is retargeted to servo commands and executed on a physics
//! model of the mouth — a rapier3d jaw on a four-bar linkage and cable-driven lip anchors in
//! silicone skin, driven by servo models with their limits — so that an engineer sees, before a
//! hardware trial, which actuators saturate, where cables go slack, and how closely the mechanism
//! follows the command.
//!
//! # Code map
//! - [`model`]: the robot description (`models/*.toml`) read into a validated [`model::HeadModel`].
//! - [`fourbar`]: closed-form kinematics of the jaw's four-bar (validation, virtual work).
//! - [`actuator`]: the servo model — command link, position loop, torque–speed envelope, hard
//!   stops, deadband, backlash.
//! - [`twin`]: the rapier world and its fixed step ([`twin::Twin`]).
//! - [`run`]: a trajectory through the twin ([`run::simulate`]) into per-frame records, the
//!   report and the achieved-blendshape estimate.
//! - [`report`]: the report's types (`sim.json`; schema in `sim/REPORT.md`), among them the
//!   limit flags ([`report::Limit`], defined once in `limit.rs`) and the per-flag map
//!   ([`report::LimitMap`]) every summary of them iterates over.
//! - [`geometry`]: the mouth's geometry per frame for drawing.
//! - [`capture`]: the virtual face capture — the simulated mouth measured from its geometry as
//!   ARKit lip channels ([`capture::VirtualCapture`]), the run's achieved blendshapes.
//! - [`csv`]: CSV renderings of a run.
//! - [`config`]: every tunable of a run ([`config::SimConfig`]).
//! - [`design`]: derives a model's retargeting map (followers, command scaling, command lead)
//!   on the twin from its prime movers.
//! - [`mjcf`]: the model as an MJCF file for MuJoCo ([`mjcf::to_mjcf`]), for cross-checks.
//! - [`synthetic`]: seeded speech-like trajectories for benchmarks and tests.
//!
//! **Architecture invariant:** `sim` depends on `lipcore`'s types, never the reverse; it does no
//! file or terminal I/O of its own (model descriptions arrive as strings), and runs are
//! deterministic: the same inputs give bit-identical outputs.

#![deny(missing_docs)]

pub mod actuator;
pub mod capture;
pub mod config;
pub mod csv;
pub mod design;
pub mod fourbar;
pub mod geometry;
mod limit;
pub mod mjcf;
pub mod model;
pub mod report;
pub mod run;
pub mod synthetic;
pub mod twin;
