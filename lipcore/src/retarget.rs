//! Retargeting: blendshape poses to normalised actuator commands and back (the paper's Eq. 4).
//!
//! For K actuators, a pose `V` (the 27 lip channels, see [`crate::blendshape`]) becomes the
//! command vector
//!
//! ```text
//! M = clamp(W·V + b, 0, 1)        W ∈ R^{K×27}, b ∈ R^K
//! ```
//!
//! in *normalised command units*: 0 and 1 are the two ends of each actuator's commanded travel
//! (the robot model maps them to radians). The clamp is a saturation in its own right — the robot
//! cannot follow a pose that asks for more than its travel — so [`Retargeting::apply`] reports,
//! per actuator, whether it clamped.
//!
//! # The inverse: achieved blendshapes
//! With K = 14 < 27 the map is not invertible. [`Retargeting::achieved_from_commands`] returns
//! the ridge-regularised least-squares pose
//!
//! ```text
//! V̂ = argmin_V ‖W·V + b − M‖² + λ‖V − V_rest‖²  = Wᵀ (W Wᵀ + λ I)⁻¹ (M − b)   (V_rest = 0)
//! ```
//!
//! clamped to `[0, 1]`. `V_rest = 0` is the neutral face, so channels that no actuator can
//! produce (e.g. `jawLeft` on a one-DOF jaw) come back as 0, and channels that share actuators
//! share the explanation (the minimum-norm split). As λ → 0 this is the Moore–Penrose
//! pseudo-inverse; the default λ = [`DEFAULT_INVERSE_RIDGE`] is small against W's singular values
//! (order 1), so it only matters in directions W does not excite — it keeps the inverse finite
//! when an actuator row is zero or two rows are parallel.
//!
//! # Hybrid calibration
//! [`Retargeting::calibrate`] fits W and b to measured pairs `(V_i, M_i)` while staying close to a
//! design prior W₀ (the "hybrid" of hand design and data):
//!
//! ```text
//! (W, b) = argmin Σ_i ‖W·V_i + b − M_i‖² + μ ‖W − W₀‖²_F
//! ```
//!
//! The offset b is not regularised (as in the formula): it is the cheapest thing to measure (a
//! horn mounted a few degrees off) and one sample already determines it. μ → 0 is the plain
//! least-squares fit (which needs ≥ 28 well-spread samples); μ → ∞ returns W₀ with the
//! least-squares offset for W₀. The problem separates per actuator row into one 28×28 system
//! `(Σ x xᵀ + μ D) θ_k = Σ x m_k + μ D θ₀_k` with `x = [V; 1]` and `D = diag(1,…,1, 0)`, solved by
//! Cholesky once for all rows.

use nalgebra::{DMatrix, DVector};

use crate::blendshape::{CHANNEL_COUNT, Channel, Pose};
use crate::trajectory::Trajectory;

/// Ridge λ of the inverse map used when none is given (see the module documentation).
pub const DEFAULT_INVERSE_RIDGE: f64 = 1e-4;

/// What can be wrong with a retargeting map or its inputs. Rows are actuators (0-based, with
/// their names), columns are blendshape channels.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum RetargetError {
    #[error("retargeting has no actuators")]
    NoActuators,
    #[error("retargeting: {names} actuator names for {rows} rows of W")]
    NameCount { names: usize, rows: usize },
    #[error("retargeting: {offsets} offsets for {rows} rows of W")]
    OffsetCount { offsets: usize, rows: usize },
    #[error("retargeting: actuator name `{name}` appears twice")]
    DuplicateName { name: String },
    #[error("retargeting: W[{row}] (`{actuator}`), column {channel}: {value} is not finite")]
    NonFiniteWeight {
        row: usize,
        actuator: String,
        channel: Channel,
        value: f64,
    },
    #[error("retargeting: offset[{row}] (`{actuator}`): {value} is not finite")]
    NonFiniteOffset {
        row: usize,
        actuator: String,
        value: f64,
    },
    #[error("retargeting: ridge {value} must be finite and > 0")]
    BadRidge { value: f64 },
    #[error("retargeting: expected {expected} commands (one per actuator), got {found}")]
    CommandCount { expected: usize, found: usize },
    #[error("calibration: no samples")]
    NoSamples,
    #[error(
        "calibration: sample {sample}: expected {expected} commands (one per actuator), got {found}"
    )]
    SampleCommandCount {
        sample: usize,
        expected: usize,
        found: usize,
    },
    #[error("calibration: sample {sample}: a value is not finite")]
    NonFiniteSample { sample: usize },
    #[error(
        "calibration: the normal equations are singular (μ = {ridge}, {samples} samples); use \
         μ > 0 or at least 28 samples that span the blendshape space"
    )]
    Singular { ridge: f64, samples: usize },
}

/// Normalised commands of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Commands {
    /// `W·V + b` clamped to `[0, 1]`, one per actuator.
    pub values: Vec<f64>,
    /// `W·V + b` before the clamp.
    pub unclamped: Vec<f64>,
    /// True where the clamp changed the value (the command asked for more than the travel).
    pub clamped: Vec<bool>,
}

/// Commands for every frame of a trajectory, on the trajectory's timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandTrajectory {
    /// Frame rate of the source trajectory, in Hz.
    pub frame_rate_hz: f64,
    /// Time of frame 0, in seconds.
    pub start_s: f64,
    /// One set of commands per frame.
    pub frames: Vec<Commands>,
}

/// A measured pair for [`Retargeting::calibrate`]: the pose the robot's face showed (captured,
/// e.g., with Live Link Face) while it held `commands`.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSample {
    /// The observed blendshape pose.
    pub pose: Pose,
    /// The normalised commands the robot held, one per actuator.
    pub commands: Vec<f64>,
}

/// The retargeting map `M = clamp(W·V + b, 0, 1)` with its precomputed inverse.
#[derive(Debug, Clone, PartialEq)]
pub struct Retargeting {
    actuator_names: Vec<String>,
    w: Vec<[f64; CHANNEL_COUNT]>,
    offset: Vec<f64>,
    inverse_ridge: f64,
    /// `Wᵀ (W Wᵀ + λ I)⁻¹`, row-major, `CHANNEL_COUNT` rows of K.
    inverse: Vec<f64>,
}

impl Retargeting {
    /// A map with one row of W and one offset per named actuator, with the default inverse ridge.
    pub fn new(
        actuator_names: Vec<String>,
        w: Vec<[f64; CHANNEL_COUNT]>,
        offset: Vec<f64>,
    ) -> Result<Self, RetargetError> {
        Self::with_inverse_ridge(actuator_names, w, offset, DEFAULT_INVERSE_RIDGE)
    }

    /// Like [`Retargeting::new`], with the ridge λ of the inverse map given.
    pub fn with_inverse_ridge(
        actuator_names: Vec<String>,
        w: Vec<[f64; CHANNEL_COUNT]>,
        offset: Vec<f64>,
        inverse_ridge: f64,
    ) -> Result<Self, RetargetError> {
        if w.is_empty() {
            return Err(RetargetError::NoActuators);
        }
        if actuator_names.len() != w.len() {
            return Err(RetargetError::NameCount {
                names: actuator_names.len(),
                rows: w.len(),
            });
        }
        if offset.len() != w.len() {
            return Err(RetargetError::OffsetCount {
                offsets: offset.len(),
                rows: w.len(),
            });
        }
        for (i, name) in actuator_names.iter().enumerate() {
            if actuator_names.iter().skip(i + 1).any(|other| other == name) {
                return Err(RetargetError::DuplicateName { name: name.clone() });
            }
        }
        for (row, (weights, name)) in w.iter().zip(&actuator_names).enumerate() {
            if let Some((channel, &value)) = Channel::ALL
                .iter()
                .zip(weights.iter())
                .find(|(_, v)| !v.is_finite())
            {
                return Err(RetargetError::NonFiniteWeight {
                    row,
                    actuator: name.clone(),
                    channel: *channel,
                    value,
                });
            }
        }
        for (row, (&value, name)) in offset.iter().zip(&actuator_names).enumerate() {
            if !value.is_finite() {
                return Err(RetargetError::NonFiniteOffset {
                    row,
                    actuator: name.clone(),
                    value,
                });
            }
        }
        if !(inverse_ridge.is_finite() && inverse_ridge > 0.0) {
            return Err(RetargetError::BadRidge {
                value: inverse_ridge,
            });
        }
        let inverse = ridge_inverse(&w, inverse_ridge);
        Ok(Retargeting {
            actuator_names,
            w,
            offset,
            inverse_ridge,
            inverse,
        })
    }

    /// Number of actuators K.
    pub fn actuator_count(&self) -> usize {
        self.w.len()
    }

    /// Actuator names, in row order.
    pub fn actuator_names(&self) -> &[String] {
        &self.actuator_names
    }

    /// The rows of W, one per actuator, each indexed by [`Channel::index`].
    pub fn w(&self) -> &[[f64; CHANNEL_COUNT]] {
        &self.w
    }

    /// The offset b, one per actuator.
    pub fn offset(&self) -> &[f64] {
        &self.offset
    }

    /// The channels the map produces: those whose column of W is not all zero, in ARKit
    /// order.
    pub fn produced_channels(&self) -> Vec<Channel> {
        Channel::ALL
            .iter()
            .copied()
            .filter(|c| self.w.iter().any(|row| row[c.index()] != 0.0))
            .collect()
    }

    /// The ridge λ of the inverse map.
    pub fn inverse_ridge(&self) -> f64 {
        self.inverse_ridge
    }

    /// Row index of the actuator called `name`.
    pub fn actuator_index(&self, name: &str) -> Option<usize> {
        self.actuator_names.iter().position(|n| n == name)
    }

    /// Commands for one pose: `clamp(W·V + b, 0, 1)` with the clamp reported per actuator.
    pub fn apply(&self, pose: &Pose) -> Commands {
        let mut values = Vec::with_capacity(self.w.len());
        let mut unclamped = Vec::with_capacity(self.w.len());
        let mut clamped = Vec::with_capacity(self.w.len());
        for (row, b) in self.w.iter().zip(&self.offset) {
            let m = row
                .iter()
                .zip(pose.0.iter())
                .map(|(w, v)| w * v)
                .sum::<f64>()
                + b;
            let c = m.clamp(0.0, 1.0);
            values.push(c);
            unclamped.push(m);
            clamped.push(c != m);
        }
        Commands {
            values,
            unclamped,
            clamped,
        }
    }

    /// Commands for every frame of `trajectory`.
    pub fn apply_trajectory(&self, trajectory: &Trajectory) -> CommandTrajectory {
        CommandTrajectory {
            frame_rate_hz: trajectory.frame_rate_hz,
            start_s: trajectory.start_s,
            frames: trajectory.frames.iter().map(|p| self.apply(p)).collect(),
        }
    }

    /// The pose that best explains `commands` (see the module documentation), clamped to
    /// `[0, 1]`.
    pub fn achieved_from_commands(&self, commands: &[f64]) -> Result<Pose, RetargetError> {
        Ok(Pose(
            self.least_squares_pose(commands)?
                .map(|v| v.clamp(0.0, 1.0)),
        ))
    }

    /// `Wᵀ (W Wᵀ + λ I)⁻¹ (M − b)` before the clamp.
    fn least_squares_pose(&self, commands: &[f64]) -> Result<[f64; CHANNEL_COUNT], RetargetError> {
        let k = self.w.len();
        if commands.len() != k {
            return Err(RetargetError::CommandCount {
                expected: k,
                found: commands.len(),
            });
        }
        let mut pose = [0.0; CHANNEL_COUNT];
        for (value, inverse_row) in pose.iter_mut().zip(self.inverse.chunks_exact(k)) {
            *value = inverse_row
                .iter()
                .zip(commands.iter().zip(&self.offset))
                .map(|(p, (m, b))| p * (m - b))
                .sum();
        }
        Ok(pose)
    }

    /// Hybrid calibration (see the module documentation): W and b fitted to `samples`, pulled
    /// toward `prior`'s W with weight `ridge` (μ ≥ 0). The result keeps `prior`'s actuator names
    /// and inverse ridge.
    pub fn calibrate(
        prior: &Retargeting,
        samples: &[CalibrationSample],
        ridge: f64,
    ) -> Result<Retargeting, RetargetError> {
        const N: usize = CHANNEL_COUNT + 1;
        let k = prior.actuator_count();
        if !(ridge.is_finite() && ridge >= 0.0) {
            return Err(RetargetError::BadRidge { value: ridge });
        }
        if samples.is_empty() {
            return Err(RetargetError::NoSamples);
        }
        let mut a = DMatrix::<f64>::zeros(N, N);
        let mut rhs = DMatrix::<f64>::zeros(N, k);
        for (index, sample) in samples.iter().enumerate() {
            if sample.commands.len() != k {
                return Err(RetargetError::SampleCommandCount {
                    sample: index,
                    expected: k,
                    found: sample.commands.len(),
                });
            }
            if !(sample.pose.0.iter().all(|v| v.is_finite())
                && sample.commands.iter().all(|v| v.is_finite()))
            {
                return Err(RetargetError::NonFiniteSample { sample: index });
            }
            // x = [V; 1]
            let x = DVector::<f64>::from_iterator(
                N,
                sample.pose.0.iter().copied().chain(std::iter::once(1.0)),
            );
            a.ger(1.0, &x, &x, 1.0);
            for (col, m) in sample.commands.iter().enumerate() {
                let mut column = rhs.column_mut(col);
                column.axpy(*m, &x, 1.0);
            }
        }
        for i in 0..CHANNEL_COUNT {
            if let Some(d) = a.get_mut((i, i)) {
                *d += ridge;
            }
        }
        for (col, row) in prior.w.iter().enumerate() {
            for (i, w0) in row.iter().enumerate() {
                if let Some(r) = rhs.get_mut((i, col)) {
                    *r += ridge * w0;
                }
            }
        }
        let Some(cholesky) = a.cholesky() else {
            return Err(RetargetError::Singular {
                ridge,
                samples: samples.len(),
            });
        };
        // One column per actuator: its 27 weights, then its offset.
        let theta = cholesky.solve(&rhs);
        debug_assert_eq!(theta.shape(), (CHANNEL_COUNT + 1, k));
        let mut w = Vec::with_capacity(k);
        let mut offset = Vec::with_capacity(k);
        for column in theta.column_iter() {
            let mut values = column.iter().copied();
            let mut row = [0.0; CHANNEL_COUNT];
            for (value, theta) in row.iter_mut().zip(values.by_ref()) {
                *value = theta;
            }
            w.push(row);
            offset.extend(values.next());
        }
        Retargeting::with_inverse_ridge(
            prior.actuator_names.clone(),
            w,
            offset,
            prior.inverse_ridge,
        )
    }
}

/// `Wᵀ (W Wᵀ + λ I)⁻¹` as a row-major `CHANNEL_COUNT × K` matrix. λ > 0 makes `W Wᵀ + λ I`
/// positive definite, so the Cholesky factorisation exists.
fn ridge_inverse(w: &[[f64; CHANNEL_COUNT]], ridge: f64) -> Vec<f64> {
    let k = w.len();
    let wm = DMatrix::<f64>::from_row_iterator(k, CHANNEL_COUNT, w.iter().flatten().copied());
    let mut gram = &wm * wm.transpose();
    for i in 0..k {
        if let Some(d) = gram.get_mut((i, i)) {
            *d += ridge;
        }
    }
    let inverse = match gram.cholesky() {
        Some(ch) => wm.transpose() * ch.inverse(),
        // Unreachable for finite W and λ > 0; a zero map is the honest fallback.
        None => DMatrix::zeros(CHANNEL_COUNT, k),
    };
    // Row-major: the transpose's column-major storage.
    inverse.transpose().iter().copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn names(k: usize) -> Vec<String> {
        (0..k).map(|i| format!("a{i}")).collect()
    }

    /// A deterministic pseudo-random number in [0, 1) (splitmix64), so tests need no RNG crate.
    fn rand01(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_w(k: usize, seed: u64) -> Vec<[f64; CHANNEL_COUNT]> {
        let mut s = seed;
        (0..k)
            .map(|_| std::array::from_fn(|_| rand01(&mut s) - 0.5))
            .collect()
    }

    /// One check per layer: apply `pose`, compare the clamped commands and flags.
    fn check_apply(r: &Retargeting, pose: &Pose, expected: &[f64], expected_clamped: &[bool]) {
        let c = r.apply(pose);
        assert_eq!(c.values.len(), expected.len());
        for (got, want) in c.values.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert_eq!(c.clamped, expected_clamped);
    }

    #[test]
    fn apply_is_w_v_plus_b_with_reported_clamp() {
        let mut w = vec![[0.0; CHANNEL_COUNT]; 3];
        w[0][Channel::JawOpen.index()] = 1.0;
        w[1][Channel::MouthSmileLeft.index()] = 2.0;
        w[2][Channel::MouthPucker.index()] = -1.0;
        let r = Retargeting::new(names(3), w, vec![0.0, 0.0, 0.2]).unwrap();
        let mut pose = Pose::ZERO;
        pose.set(Channel::JawOpen, 0.4);
        pose.set(Channel::MouthSmileLeft, 0.7);
        pose.set(Channel::MouthPucker, 0.5);
        check_apply(&r, &pose, &[0.4, 1.0, 0.0], &[false, true, true]);
        check_apply(&r, &Pose::ZERO, &[0.0, 0.0, 0.2], &[false, false, false]);
    }

    #[test]
    fn shape_and_value_errors_name_the_row() {
        let w = vec![[0.0; CHANNEL_COUNT]; 2];
        assert_eq!(
            Retargeting::new(names(3), w.clone(), vec![0.0; 2]),
            Err(RetargetError::NameCount { names: 3, rows: 2 })
        );
        assert_eq!(
            Retargeting::new(names(2), w.clone(), vec![0.0; 1]),
            Err(RetargetError::OffsetCount {
                offsets: 1,
                rows: 2
            })
        );
        let mut bad = w.clone();
        bad[1][Channel::MouthClose.index()] = f64::NAN;
        let err = Retargeting::new(names(2), bad, vec![0.0; 2]).unwrap_err();
        assert!(
            err.to_string().contains("W[1] (`a1`), column mouthClose"),
            "{err}"
        );
        assert_eq!(
            Retargeting::new(vec!["x".into(), "x".into()], w, vec![0.0; 2]),
            Err(RetargetError::DuplicateName { name: "x".into() })
        );
        assert_eq!(
            Retargeting::new(vec![], vec![], vec![]),
            Err(RetargetError::NoActuators)
        );
    }

    #[test]
    fn inverse_recovers_poses_in_the_row_space() {
        // A one-to-one map on 3 channels: the inverse returns exactly those channels.
        let mut w = vec![[0.0; CHANNEL_COUNT]; 3];
        w[0][Channel::JawOpen.index()] = 1.0;
        w[1][Channel::MouthSmileLeft.index()] = 0.8;
        w[2][Channel::MouthPucker.index()] = 0.5;
        let r = Retargeting::new(names(3), w, vec![0.1, 0.0, 0.0]).unwrap();
        let mut pose = Pose::ZERO;
        pose.set(Channel::JawOpen, 0.3);
        pose.set(Channel::MouthSmileLeft, 0.6);
        pose.set(Channel::MouthPucker, 0.9);
        let back = r.achieved_from_commands(&r.apply(&pose).values).unwrap();
        for (a, b) in back.0.iter().zip(pose.0.iter()) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        assert_eq!(
            r.achieved_from_commands(&[0.0]),
            Err(RetargetError::CommandCount {
                expected: 3,
                found: 1
            })
        );
    }

    #[test]
    fn inverse_splits_shared_actuators_by_minimum_norm() {
        // Two channels drive one actuator equally: the minimum-norm explanation splits evenly.
        let mut w = vec![[0.0; CHANNEL_COUNT]; 1];
        w[0][Channel::MouthSmileLeft.index()] = 1.0;
        w[0][Channel::MouthDimpleLeft.index()] = 1.0;
        let r = Retargeting::new(names(1), w, vec![0.0]).unwrap();
        let pose = r.achieved_from_commands(&[0.8]).unwrap();
        assert!((pose.get(Channel::MouthSmileLeft) - 0.4).abs() < 1e-3);
        assert!((pose.get(Channel::MouthDimpleLeft) - 0.4).abs() < 1e-3);
        assert_eq!(pose.get(Channel::JawOpen), 0.0);
    }

    fn samples_for(
        w: &[[f64; CHANNEL_COUNT]],
        b: &[f64],
        n: usize,
        noise: f64,
    ) -> Vec<CalibrationSample> {
        let mut s = 7u64;
        (0..n)
            .map(|_| {
                let pose = Pose(std::array::from_fn(|_| rand01(&mut s)));
                let commands = w
                    .iter()
                    .zip(b)
                    .map(|(row, bk)| {
                        row.iter()
                            .zip(pose.0.iter())
                            .map(|(a, v)| a * v)
                            .sum::<f64>()
                            + bk
                            + noise * (rand01(&mut s) - 0.5)
                    })
                    .collect();
                CalibrationSample { pose, commands }
            })
            .collect()
    }

    #[test]
    fn calibration_recovers_a_known_map_from_noisy_samples() {
        let truth = random_w(4, 1);
        let b = vec![0.1, -0.2, 0.3, 0.0];
        let prior = Retargeting::new(names(4), random_w(4, 99), vec![0.0; 4]).unwrap();
        let samples = samples_for(&truth, &b, 400, 0.01);
        let fit = Retargeting::calibrate(&prior, &samples, 1e-3).unwrap();
        for (row, want) in fit.w().iter().zip(&truth) {
            for (a, t) in row.iter().zip(want) {
                assert!((a - t).abs() < 0.01, "{a} vs {t}");
            }
        }
        for (a, t) in fit.offset().iter().zip(&b) {
            assert!((a - t).abs() < 0.01, "{a} vs {t}");
        }
    }

    #[test]
    fn calibration_returns_the_prior_as_ridge_grows() {
        let truth = random_w(3, 5);
        let prior_w = random_w(3, 6);
        let prior = Retargeting::new(names(3), prior_w.clone(), vec![0.0; 3]).unwrap();
        let samples = samples_for(&truth, &[0.0; 3], 50, 0.0);
        let fit = Retargeting::calibrate(&prior, &samples, 1e9).unwrap();
        for (row, want) in fit.w().iter().zip(&prior_w) {
            for (a, t) in row.iter().zip(want) {
                assert!((a - t).abs() < 1e-5, "{a} vs {t}");
            }
        }
        // Without regularisation and too few samples the fit is undetermined.
        assert!(matches!(
            Retargeting::calibrate(&prior, &samples[..5], 0.0),
            Err(RetargetError::Singular { .. })
        ));
        assert_eq!(
            Retargeting::calibrate(&prior, &[], 1.0),
            Err(RetargetError::NoSamples)
        );
    }

    proptest! {
        #[test]
        fn commands_are_in_unit_range(values in proptest::collection::vec(0.0f64..=1.0, CHANNEL_COUNT), seed in 0u64..1000) {
            let w = random_w(5, seed);
            let r = Retargeting::new(names(5), w, vec![0.3; 5]).unwrap();
            let mut pose = Pose::ZERO;
            for (p, v) in pose.0.iter_mut().zip(&values) { *p = *v; }
            let c = r.apply(&pose);
            for ((v, u), cl) in c.values.iter().zip(&c.unclamped).zip(&c.clamped) {
                prop_assert!((0.0..=1.0).contains(v));
                prop_assert_eq!(*cl, v != u);
            }
            let back = r.achieved_from_commands(&c.values).unwrap();
            prop_assert!(back.0.iter().all(|v| (0.0..=1.0).contains(v)));
        }

        #[test]
        fn inverse_is_a_right_inverse_before_the_clamp(seed in 0u64..1000, m in proptest::collection::vec(0.0f64..=1.0, 4)) {
            // W has full row rank, so W·V̂ + b = M up to the ridge's shrinkage.
            let w = random_w(4, seed);
            let r = Retargeting::new(names(4), w.clone(), vec![0.5; 4]).unwrap();
            let v = r.least_squares_pose(&m).unwrap();
            for ((row, b), want) in w.iter().zip(r.offset()).zip(&m) {
                let got = row.iter().zip(v.iter()).map(|(a, x)| a * x).sum::<f64>() + b;
                prop_assert!((got - want).abs() < 1e-2 * (1.0 + (want - b).abs()), "{} vs {}", got, want);
            }
        }
    }
}
