//! Helpers shared by the integration tests.
#![allow(dead_code)]

use lipcore::blendshape::{Channel, Pose};
use lipcore::trajectory::Trajectory;
use sim::config::SimConfig;
use sim::model::{EMBEDDED_DEFAULT_TOML, HeadModel};
use sim::twin::Twin;

/// The default model.
pub fn head14() -> HeadModel {
    HeadModel::embedded_default().unwrap()
}

/// The head14 jaw alone (tests/models/jaw_only.toml).
pub fn jaw_only_toml() -> &'static str {
    include_str!("../models/jaw_only.toml")
}

/// A model from `text` with each `(from, to)` replacement applied (each must match).
pub fn edited(text: &str, edits: &[(&str, &str)]) -> String {
    let mut out = text.to_string();
    for (from, to) in edits {
        assert!(out.contains(from), "edit target `{from}` not found");
        out = out.replacen(from, to, 1);
    }
    out
}

/// head14 with edits.
pub fn head14_with(edits: &[(&str, &str)]) -> HeadModel {
    HeadModel::from_toml_str("edited.toml", &edited(EMBEDDED_DEFAULT_TOML, edits)).unwrap()
}

/// The jaw rig with edits.
pub fn jaw_only_with(edits: &[(&str, &str)]) -> HeadModel {
    HeadModel::from_toml_str("jaw_only.toml", &edited(jaw_only_toml(), edits)).unwrap()
}

/// Steps `twin` for `seconds` on constant commands (radians).
pub fn hold(twin: &mut Twin, commands: &[f64], seconds: f64) {
    let steps = (seconds / twin.dt_s()).round() as usize;
    for _ in 0..steps {
        twin.step(commands).unwrap();
    }
}

/// A 60 FPS trajectory of `seconds` whose jawOpen is `f(t)`.
pub fn jaw_trajectory(seconds: f64, f: impl Fn(f64) -> f64) -> Trajectory {
    let mut t = Trajectory::new(60.0);
    let frames = (seconds * 60.0).round() as usize + 1;
    for i in 0..frames {
        let mut p = Pose::ZERO;
        p.set(Channel::JawOpen, f(i as f64 / 60.0));
        t.frames.push(p);
    }
    t
}

/// Default settings with gravity off.
pub fn no_gravity() -> SimConfig {
    SimConfig {
        gravity_m_s2: [0.0; 3],
        ..SimConfig::default()
    }
}
