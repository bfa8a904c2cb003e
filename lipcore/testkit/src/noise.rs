//! Seeded noise for degrading test audio: the same bytes every run, on every machine.
//!
//! Shared by the degraded-speech sweep (`lipcore/tests/timing_robustness.rs`) and the
//! real-speech development evaluation (`lipcore/examples/timing_real.rs --noise`), so that
//! "white noise at 10 dB SNR" means the same thing in both.

use crate::rng::Rng;

/// The mean square of `x` (0 when empty).
pub fn mean_square(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64
}

/// `n` samples of unit-variance white Gaussian noise.
pub fn white(n: usize, rng: &mut Rng) -> Vec<f64> {
    (0..n).map(|_| rng.normal()).collect()
}

/// `n` samples of pink (1/f) noise: Paul Kellet's refined filter over white noise.
pub fn pink(n: usize, rng: &mut Rng) -> Vec<f64> {
    let mut b = [0.0f64; 7];
    (0..n)
        .map(|_| {
            let w = rng.normal();
            b[0] = 0.99886 * b[0] + w * 0.0555179;
            b[1] = 0.99332 * b[1] + w * 0.0750759;
            b[2] = 0.96900 * b[2] + w * 0.1538520;
            b[3] = 0.86650 * b[3] + w * 0.3104856;
            b[4] = 0.55000 * b[4] + w * 0.5329522;
            b[5] = -0.7616 * b[5] - w * 0.0168980;
            let y = b.iter().sum::<f64>() + w * 0.5362;
            b[6] = w * 0.115926;
            y
        })
        .collect()
}

/// Adds `noise` to `x` scaled so that `speech_power` (the mean square of the speech, measured
/// by the caller over the speech's own span) stands `snr_db` over the noise's mean square.
pub fn add_at_snr(x: &mut [f64], noise: &[f64], speech_power: f64, snr_db: f64) {
    let gain = (speech_power / mean_square(noise).max(1e-30) / 10f64.powf(snr_db / 10.0)).sqrt();
    for (v, n) in x.iter_mut().zip(noise) {
        *v += gain * n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_is_seeded_and_the_snr_is_the_one_asked_for() {
        let a: Vec<u64> = {
            let mut r = Rng(7);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = Rng(7);
            (0..4).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        let mut rng = Rng(1);
        for noise in [white(48_000, &mut rng), pink(48_000, &mut rng)] {
            let mut x = vec![0.0; noise.len()];
            add_at_snr(&mut x, &noise, 0.25, 10.0);
            let snr = 10.0 * (0.25 / mean_square(&x)).log10();
            assert!((snr - 10.0).abs() < 1e-9, "{snr}");
        }
    }
}
