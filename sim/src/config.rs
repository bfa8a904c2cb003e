//! Every tunable of a simulation run, in one serde struct.

use serde::{Deserialize, Serialize};

/// Settings of a simulation run (physics integration and report definitions). The robot itself
/// is the [`crate::model::HeadModel`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics rate, Hz, in [`STEP_HZ_RANGE`] (100 Hz – 100 kHz; a model's own modes may ask
    /// for more than the minimum, see `SimError::StepTooCoarse`). Default 1000: ten times the
    /// servos' 100 Hz command rate and well above the fastest mode of the default model (skin
    /// springs ≈ 260 rad/s, hard stops ≈ 450 rad/s), so the explicit skin forces and servo loops
    /// are accurate to about 1 %. At 100 kHz a second of speech is 10⁵ steps (about 20 s of
    /// computing on one core); beyond that a run takes hours and its per-step traces gigabytes.
    pub step_hz: f64,
    /// Rapier substeps per step (`IntegrationParameters::num_solver_iterations`). Default 1: with
    /// the hinges as multibody joints the loop closes to < 1 µm at one substep, and each extra
    /// substep costs about as much as the first. More substeps do not serve the cables: their
    /// constraints are aligned, and their free lengths set, once per step, and the tension
    /// read from the last substep's impulse; at 2 or 4 substeps the reported mean tension of a
    /// lone cable moved by 2× between 1 and 20 kHz (at one substep by 2 %), and at 1 kHz a lone
    /// cable read 20 % above MuJoCo (`tools/mujoco-check/README.md`).
    pub solver_substeps: usize,
    /// Projected Gauss–Seidel iterations per substep
    /// (`IntegrationParameters::num_internal_pgs_iterations`). Default 8: the cables that pull
    /// one anchor from opposite sides (the corner stretch cables and the corner pulls against
    /// the pucker drawstring) are coupled rows Gauss–Seidel converges on slowly. On the MuJoCo
    /// cross-check's 60 s random-command run one sweep carried half their tension (1.4 N where
    /// MuJoCo carries 2.8 N), let them stretch 3 mm past their free length, put the pucker
    /// servo 4 % of its travel off MuJoCo's and showed 31 slack episodes MuJoCo did not; 8
    /// sweeps carry 2.4–2.6 N (MuJoCo 2.7–2.8) and keep every servo within 1.1 % of travel
    /// (RMS) of MuJoCo's, at 1.15× the cost of one (each sweep ≈ 2.5 % of a step: 15 ms of CPU per
    /// simulated second against 13, where MuJoCo's `mj_step` alone takes 17–22). 16 sweeps
    /// gain another 0.4 % of travel for 1.35× and would tie MuJoCo's speed.
    /// `tools/mujoco-check/README.md` has the convergence study.
    pub pgs_iterations: usize,
    /// Natural frequency of the rod's distance constraint, Hz (rapier joint softness, critically
    /// damped): how fast a violation of the rod length is corrected. Default 500: rapier's
    /// default (1 MHz) corrects f32 round-off in a single step, which showed as ±0.04 rad/s of
    /// velocity noise on the horn; at 500 Hz the loop still closes within 20 µm beyond the rod's
    /// play while the jaw is driven open and shut at 8 Hz, and the holding torque through the
    /// linkage matches virtual work to 0.4 % (`tests/holding_torque.rs`).
    pub rod_constraint_hz: f64,
    /// Gravity in the skull frame, m/s². Default `[0, −9.81, 0]`: the head upright.
    pub gravity_m_s2: [f64; 3],
    /// Time the twin runs on the trajectory's first command before the trajectory starts, s.
    /// Default 0.5: ten times the slowest servo time constant, so the run starts settled.
    pub settle_s: f64,
    /// The host interpolates linearly between trajectory frames when it samples commands (true,
    /// the default, as a streaming controller does), or holds each frame (false).
    pub interpolate_frames: bool,
    /// A servo is speed-saturated at ≥ this fraction of its no-load speed. Default 0.9: at most
    /// 10 % of stall torque is left to accelerate.
    pub speed_saturation_fraction: f64,
    /// A cable with less tension than this is reported not taut (per frame), N. Default 0.005 N:
    /// far below the skin forces (≈ 0.1 N per mm) yet above solver noise.
    pub slack_tension_n: f64,
    /// A cable is flagged slack when its free length exceeds the routing-to-anchor distance by
    /// more than its design rest slack plus this margin, m: it has lost its hold on the anchor
    /// (a servo unwinding faster than the skin pulls the lip back, or an antagonist paying out
    /// too much). Default 0.5 mm: 5 % of a lip's travel.
    pub slack_margin_m: f64,
    /// Flag episodes separated by gaps shorter than this are merged into one, s. Default 0.01:
    /// a saturation that flickers within 10 ms is one event for an engineer.
    pub episode_merge_gap_s: f64,
    /// Largest lag searched by the command-vs-position cross-correlation, s. Default 0.25.
    pub max_lag_s: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            step_hz: 1000.0,
            solver_substeps: 1,
            pgs_iterations: 8,
            rod_constraint_hz: 500.0,
            gravity_m_s2: [0.0, -9.81, 0.0],
            settle_s: 0.5,
            interpolate_frames: true,
            speed_saturation_fraction: 0.9,
            slack_tension_n: 0.005,
            slack_margin_m: 0.5e-3,
            episode_merge_gap_s: 0.01,
            max_lag_s: 0.25,
        }
    }
}

/// The accepted physics rates, Hz (see [`SimConfig::step_hz`]).
pub const STEP_HZ_RANGE: (f64, f64) = (100.0, 100_000.0);

/// The accepted solver substeps and PGS iterations per step (each costs about one step).
pub const ITERATIONS_RANGE: (usize, usize) = (1, 16);

/// The longest settling time and the largest lag searched and episode merge gap, s.
pub const MAX_TIME_SETTING_S: f64 = 60.0;

/// A setting outside its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("simulation setting `{field}`: {message}")]
pub struct ConfigError {
    /// The field.
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

impl SimConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |field: &'static str, message: String| Err(ConfigError { field, message });
        let positive = |field: &'static str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                err(field, format!("must be > 0, got {v}"))
            }
        };
        let non_negative = |field: &'static str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                err(field, format!("must be ≥ 0, got {v}"))
            }
        };
        let (lo, hi) = STEP_HZ_RANGE;
        if !(self.step_hz >= lo && self.step_hz <= hi) {
            return err(
                "step_hz",
                format!("must be in [{lo}, {hi}] Hz, got {}", self.step_hz),
            );
        }
        let (lo, hi) = ITERATIONS_RANGE;
        for (field, n) in [
            ("solver_substeps", self.solver_substeps),
            ("pgs_iterations", self.pgs_iterations),
        ] {
            if !(lo..=hi).contains(&n) {
                return err(field, format!("must be in [{lo}, {hi}], got {n}"));
            }
        }
        positive("rod_constraint_hz", self.rod_constraint_hz)?;
        for (field, v) in [
            ("settle_s", self.settle_s),
            ("episode_merge_gap_s", self.episode_merge_gap_s),
            ("max_lag_s", self.max_lag_s),
        ] {
            if v > MAX_TIME_SETTING_S {
                return err(field, format!("must be ≤ {MAX_TIME_SETTING_S} s, got {v}"));
            }
        }
        if !self.gravity_m_s2.iter().all(|g| g.is_finite()) {
            return err(
                "gravity_m_s2",
                format!("must be finite, got {:?}", self.gravity_m_s2),
            );
        }
        non_negative("settle_s", self.settle_s)?;
        if !(self.speed_saturation_fraction > 0.0 && self.speed_saturation_fraction <= 1.0) {
            return err(
                "speed_saturation_fraction",
                format!("must be in (0, 1], got {}", self.speed_saturation_fraction),
            );
        }
        non_negative("slack_tension_n", self.slack_tension_n)?;
        non_negative("slack_margin_m", self.slack_margin_m)?;
        non_negative("episode_merge_gap_s", self.episode_merge_gap_s)?;
        positive("max_lag_s", self.max_lag_s)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 16: `--step-hz 1e7` and `simulation.step_hz = 1e12` ran for minutes; the rate has a
    /// documented range, checked with an error naming the field and the range.
    #[test]
    fn settings_outside_their_range_name_the_field_and_the_range() {
        let with = |f: &dyn Fn(&mut SimConfig)| {
            let mut c = SimConfig::default();
            f(&mut c);
            c.validate().map_err(|e| e.to_string())
        };
        assert_eq!(with(&|_| {}), Ok(()));
        for hz in [1e7, 1e12, 50.0, f64::NAN, f64::INFINITY] {
            let e = with(&|c| c.step_hz = hz).unwrap_err();
            assert!(
                e.starts_with("simulation setting `step_hz`: must be in [100, 100000] Hz"),
                "{e}"
            );
        }
        assert!(with(&|c| c.step_hz = 100_000.0).is_ok());
        let e = with(&|c| c.solver_substeps = 1000).unwrap_err();
        assert!(e.contains("`solver_substeps`: must be in [1, 16]"), "{e}");
        let e = with(&|c| c.settle_s = 1e9).unwrap_err();
        assert!(e.contains("`settle_s`: must be ≤ 60 s"), "{e}");
    }
}
