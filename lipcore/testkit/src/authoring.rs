//! The authoring model of lipbench's own viseme library (`visemes/authoring.toml` → 14 CSVs).
//!
//! Shared by the `author_visemes` example, which writes the files, and by the library tests,
//! which check that the committed CSVs are exactly what this produces. Pure: text in, text out.
//!
//! Each channel of each viseme follows
//! `value(τ) = rest + (target − rest) · level(τ)`, where `level` runs through an envelope's
//! `(τ, level)` keys, eased between consecutive keys with the C² smootherstep
//! `6x⁵ − 15x⁴ + 10x³` and held before the first and after the last key.

use std::collections::BTreeMap;

use lipcore::blendshape::{Channel, Pose};
use lipcore::livelink;
use lipcore::trajectory::Trajectory;
use lipcore::viseme::{VISEME_COUNT, VisemeId};
use serde::Deserialize;

/// The whole authoring file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Frames per cycle.
    pub frames: usize,
    /// Rate the frames are stamped at in the CSV, Hz.
    pub frame_rate_hz: f64,
    /// Decimal places written.
    pub decimals: u32,
    /// Share of the left side's deviation that right-side channels reach.
    pub right_scale: f64,
    /// τ shift of the keys of the jaw channels (not of explicit curves).
    pub jaw_delay: f64,
    /// Rest values by channel name (others are 0).
    pub rest: BTreeMap<String, f64>,
    /// Named envelopes: `(τ, level)` keys.
    pub envelopes: BTreeMap<String, Vec<[f64; 2]>>,
    /// The 14 visemes.
    pub viseme: Vec<VisemeSpec>,
}

/// One viseme of the authoring file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisemeSpec {
    /// Which viseme.
    pub id: VisemeId,
    /// What the viseme articulates, for people (also shown in the README).
    pub phonetics: String,
    /// Name of the envelope in `[envelopes]` used by every channel without its own curve.
    pub envelope: String,
    /// Peak values by channel name.
    pub targets: BTreeMap<String, f64>,
    /// Channels with their own `(τ, level)` keys.
    #[serde(default)]
    pub curves: BTreeMap<String, Vec<[f64; 2]>>,
}

/// Resolves an ARKit channel name, or a side-less pair name (`mouthSmile` → Left and Right).
/// The second element of each result says whether the channel is a right-side one.
pub fn resolve(name: &str) -> Result<Vec<(Channel, bool)>, String> {
    if let Some(channel) = Channel::from_name(name) {
        return Ok(vec![(channel, name.ends_with("Right"))]);
    }
    match (
        Channel::from_name(&format!("{name}Left")),
        Channel::from_name(&format!("{name}Right")),
    ) {
        (Some(left), Some(right)) => Ok(vec![(left, false), (right, true)]),
        _ => Err(format!(
            "`{name}` is not an ARKit lip channel or channel pair"
        )),
    }
}

/// C² ease from 0 to 1 over `x` ∈ [0, 1].
pub fn smootherstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (x * (6.0 * x - 15.0) + 10.0)
}

/// The level of an envelope at `tau`.
pub fn level(keys: &[[f64; 2]], tau: f64) -> f64 {
    let (Some(first), Some(last)) = (keys.first(), keys.last()) else {
        return 0.0;
    };
    if tau <= first[0] {
        return first[1];
    }
    for pair in keys.windows(2) {
        let [[t0, l0], [t1, l1]] = [pair[0], pair[1]];
        if tau <= t1 {
            let x = if t1 > t0 { (tau - t0) / (t1 - t0) } else { 1.0 };
            return l0 + (l1 - l0) * smootherstep(x);
        }
    }
    last[1]
}

fn check_keys(what: &str, keys: &[[f64; 2]]) -> Result<(), String> {
    if keys.len() < 2 {
        return Err(format!("{what}: an envelope needs at least 2 keys"));
    }
    for pair in keys.windows(2) {
        if pair[1][0] < pair[0][0] {
            return Err(format!("{what}: key times must not decrease"));
        }
    }
    for [t, l] in keys {
        if !(0.0..=1.0).contains(t) || !l.is_finite() || !(0.0..=1.0).contains(l) {
            return Err(format!("{what}: key ({t}, {l}) is outside [0, 1]"));
        }
    }
    Ok(())
}

fn check_value(what: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() && (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(format!("{what}: value {value} is outside [0, 1]"))
    }
}

/// The 14 CSV texts (`V1_BPM.csv` … in [`VisemeId::ALL`] order), or a message naming what is
/// wrong in the spec.
pub fn author(spec: &Spec) -> Result<Vec<(VisemeId, String)>, String> {
    if spec.frames < 2 {
        return Err("frames: a cycle needs at least 2 frames".into());
    }
    if !(spec.frame_rate_hz > 0.0 && spec.frame_rate_hz.is_finite()) {
        return Err("frame_rate_hz must be positive".into());
    }
    if spec.decimals > 9 {
        return Err("decimals: at most 9".into());
    }
    if !(0.5..=1.0).contains(&spec.right_scale) {
        return Err("right_scale must be in [0.5, 1]".into());
    }
    if !(0.0..=0.2).contains(&spec.jaw_delay) {
        return Err("jaw_delay must be in [0, 0.2]".into());
    }
    for (name, keys) in &spec.envelopes {
        check_keys(&format!("envelopes.{name}"), keys)?;
    }
    let mut rest = Pose::ZERO;
    for (name, &value) in &spec.rest {
        for (channel, _) in resolve(name).map_err(|e| format!("rest: {e}"))? {
            rest.set(channel, check_value(&format!("rest.{name}"), value)?);
        }
    }
    let scale = 10f64.powi(spec.decimals as i32);
    let mut out = Vec::with_capacity(VISEME_COUNT);
    for id in VisemeId::ALL {
        let mut specs = spec.viseme.iter().filter(|v| v.id == id);
        let (Some(v), None) = (specs.next(), specs.next()) else {
            return Err(format!("viseme {id}: must appear exactly once"));
        };
        let envelope = spec
            .envelopes
            .get(&v.envelope)
            .ok_or_else(|| format!("viseme {id}: no envelope named `{}`", v.envelope))?;
        // Per channel: target, keys, right side?
        let mut channels: Vec<(Channel, f64, Vec<[f64; 2]>, bool)> = Vec::new();
        for (name, &target) in &v.targets {
            let target = check_value(&format!("viseme {id}: targets.{name}"), target)?;
            let curve = v.curves.get(name);
            if let Some(curve) = curve {
                check_keys(&format!("viseme {id}: curves.{name}"), curve)?;
            }
            for (channel, right) in resolve(name).map_err(|e| format!("viseme {id}: {e}"))? {
                if channels.iter().any(|(c, ..)| *c == channel) {
                    return Err(format!("viseme {id}: channel {channel} is given twice"));
                }
                let keys = match curve {
                    Some(curve) => curve.clone(),
                    None if channel.is_jaw() => envelope
                        .iter()
                        .map(|[t, l]| [(t + spec.jaw_delay).min(1.0), *l])
                        .collect(),
                    None => envelope.clone(),
                };
                channels.push((channel, target, keys, right));
            }
        }
        for name in v.curves.keys() {
            if !v.targets.contains_key(name) {
                return Err(format!("viseme {id}: curves.{name} has no target"));
            }
        }
        let mut trajectory = Trajectory::new(spec.frame_rate_hz);
        for i in 0..spec.frames {
            let tau = i as f64 / (spec.frames - 1) as f64;
            let mut pose = rest;
            for (channel, target, keys, right) in &channels {
                let r = rest.get(*channel);
                let side = if *right { spec.right_scale } else { 1.0 };
                let value = r + (target - r) * level(keys, tau) * side;
                let rounded = (value.clamp(0.0, 1.0) * scale).round() / scale + 0.0;
                pose.set(*channel, rounded);
            }
            // Rest values are written at the same precision.
            for channel in Channel::ALL {
                if !channels.iter().any(|(c, ..)| *c == channel) {
                    pose.set(channel, (rest.get(channel) * scale).round() / scale + 0.0);
                }
            }
            trajectory.frames.push(pose);
        }
        out.push((id, livelink::write(&trajectory)));
    }
    if spec.viseme.len() != VISEME_COUNT {
        return Err(format!(
            "{} visemes given; the library has exactly {VISEME_COUNT}",
            spec.viseme.len()
        ));
    }
    Ok(out)
}
