//! Method D's amplitude modulation: per-frame RMS energy → gain → scaled deviation from rest.
//! The mapping is documented on [`EnergyConfig`].

use crate::blendshape::Pose;

use super::config::EnergyConfig;

/// Energy below this is treated as this (20·log10 of it is −400 dB), so silence maps to the
/// floor instead of −∞.
const TINY: f64 = 1e-20;

/// The `p`-th percentile (0 < p ≤ 100) of `values`, by linear interpolation between the order
/// statistics (rank `(p / 100) · (n − 1)`). `None` for no values.
pub fn percentile(values: &[f64], p: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let rank = (p / 100.0).clamp(0.0, 1.0) * (n - 1) as f64;
    let lo = rank.floor() as usize;
    let frac = rank - lo as f64;
    match (sorted.get(lo), sorted.get(lo + 1)) {
        (Some(a), Some(b)) => Some(a + (b - a) * frac),
        (Some(a), None) => Some(*a),
        _ => None,
    }
}

/// The speech level: the configured percentile of the energy over the frames inside syllables
/// (over all frames when no frame is inside one); 0 for an empty envelope (no frames: nothing
/// is modulated).
pub fn speech_level(energy: &[f64], in_speech: &[bool], config: &EnergyConfig) -> f64 {
    let speech: Vec<f64> = energy
        .iter()
        .zip(in_speech)
        .filter(|(_, s)| **s)
        .map(|(e, _)| *e)
        .collect();
    let pool = if speech.is_empty() { energy } else { &speech };
    percentile(pool, config.reference_percentile).unwrap_or(0.0)
}

/// The gain of one frame of energy `e` against the speech level `level` (> 0).
pub fn gain(e: f64, level: f64, config: &EnergyConfig) -> f64 {
    let db = 20.0 * (e.max(TINY) / level).log10();
    let x = ((db - config.floor_db) / -config.floor_db).clamp(0.0, 1.0);
    // (The default exponent is 1; skipping `powf` then makes this the cheapest step of D.)
    let shaped = if config.exponent == 1.0 {
        x
    } else {
        x.powf(config.exponent)
    };
    config.gain_min + (config.gain_max - config.gain_min) * shaped
}

/// Scales the deviation from `rest` of the configured channels of `pose` by `gain`.
pub fn apply(pose: &mut Pose, rest: &Pose, gain: f64, config: &EnergyConfig) {
    for &channel in &config.channels {
        let r = rest.get(channel);
        pose.set(channel, r + gain * (pose.get(channel) - r));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_mapping_has_the_documented_points() {
        let c = EnergyConfig::default();
        let at_db = |db: f64| gain(10f64.powf(db / 20.0), 1.0, &c);
        assert!((at_db(0.0) - 1.1).abs() < 1e-12);
        assert!(
            (at_db(6.0) - 1.1).abs() < 1e-12,
            "above the level: gain_max"
        );
        assert!(
            (at_db(-5.0) - 1.0).abs() < 1e-12,
            "a typical vowel plays as recorded"
        );
        assert!((at_db(-30.0) - 0.5).abs() < 1e-12);
        assert!(
            (gain(0.0, 1.0, &c) - 0.5).abs() < 1e-12,
            "silence: the floor"
        );
    }

    #[test]
    fn percentiles_interpolate() {
        assert_eq!(percentile(&[3.0, 1.0, 2.0], 50.0), Some(2.0));
        assert_eq!(percentile(&[1.0, 2.0], 95.0), Some(1.95));
        assert_eq!(percentile(&[4.0], 95.0), Some(4.0));
        assert_eq!(percentile(&[], 95.0), None);
    }
}
