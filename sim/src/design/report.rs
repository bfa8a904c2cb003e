//! What a derived design asks of each servo and how the derived model holds the library: the
//! report `lipbench model design` prints. Pure data with a [`std::fmt::Display`] rendering.

use std::fmt;

use lipcore::blendshape::Pose;
use lipcore::library::VisemeLibrary;
use lipcore::viseme::VisemeId;

use super::{Design, PoseCheck, check_pose};
use crate::model::HeadModel;
use crate::twin::SimError;

/// The window of the sizing check, s: the fastest change the library asks of a servo is taken
/// between any two of its viseme peaks in this long — half a syllable at 5 syllables/s.
pub const SIZING_WINDOW_S: f64 = 0.1;

/// How far one servo is asked to go and how fast.
#[derive(Debug, Clone, PartialEq)]
pub struct SizingRow {
    /// Actuator name.
    pub name: String,
    /// The angles the library's envelope asks for, `[min, max]`, rad.
    pub envelope_rad: [f64; 2],
    /// The derived command range, `[min, max]`, rad.
    pub command_rad: [f64; 2],
    /// The host's lead, s.
    pub command_lead_s: f64,
    /// The largest angle between the rest pose and the viseme peaks, covered in
    /// [`SIZING_WINDOW_S`], rad/s.
    pub speed_rad_s: f64,
    /// The servo's no-load speed, rad/s.
    pub no_load_speed_rad_s: f64,
    /// The radius of the pulley winding the servo's first cable, m (`None`: the jaw servo).
    pub pulley_radius_m: Option<f64>,
}

/// One viseme's peak held on the derived model.
#[derive(Debug, Clone, PartialEq)]
pub struct VisemeHold {
    /// The viseme.
    pub id: VisemeId,
    /// Its worst cable and lip servo while held.
    pub check: PoseCheck,
}

/// The whole report of a design.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignReport {
    /// The largest energy gain the envelope and the peaks are taken at.
    pub gain_max: f64,
    /// Per actuator, model order.
    pub sizing: Vec<SizingRow>,
    /// The `[[retargeting.rows]]` written.
    pub rows_toml: String,
    /// Frames of the library (every frame of every viseme at `gain_max`) the derived map clamps,
    /// and the frames looked at.
    pub clamped_frames: (usize, usize),
    /// Every viseme's peak, held.
    pub holds: Vec<VisemeHold>,
}

/// `frame` with its deviation from `rest` scaled by `gain`, each channel in [0, 1]: what method
/// D's energy gain makes of a library pose at its largest.
pub fn gained(rest: &Pose, frame: &Pose, gain: f64) -> Pose {
    let mut pose = *rest;
    for (o, (r, x)) in pose.0.iter_mut().zip(rest.0.iter().zip(frame.0)) {
        *o = (r + gain * (x - r)).clamp(0.0, 1.0);
    }
    pose
}

/// Every frame of every viseme of `library` at `gain` ([`gained`]): the poses the robot will be
/// asked for, at their largest.
pub fn library_frames(library: &VisemeLibrary, gain: f64) -> Vec<Pose> {
    let rest = library.rest();
    library
        .visemes()
        .iter()
        .flat_map(|v| v.frames().iter().map(|f| gained(&rest, f, gain)))
        .collect()
}

/// Each viseme's peak at `gain`, library order.
pub fn peaks(library: &VisemeLibrary, gain: f64) -> Vec<(VisemeId, Pose)> {
    let rest = library.rest();
    library
        .visemes()
        .iter()
        .map(|v| (v.id(), gained(&rest, &v.peak(), gain)))
        .collect()
}

/// The report of `design`, derived for `model` over `library` at `gain_max`; `derived` is the
/// model with the design written in (what the viseme peaks are held on).
pub fn report(
    model: &HeadModel,
    design: &Design,
    derived: &HeadModel,
    library: &VisemeLibrary,
    gain_max: f64,
) -> Result<DesignReport, SimError> {
    let rest = library.rest();
    let peaks = peaks(library, gain_max);
    let sizing = design
        .actuators
        .iter()
        .zip(model.actuators())
        .enumerate()
        .map(|(a, (d, actuator))| {
            let angles = std::iter::once(&rest)
                .chain(peaks.iter().map(|(_, p)| p))
                .map(|p| {
                    d.weights_rad
                        .iter()
                        .zip(p.0.iter())
                        .map(|(w, v)| w * v)
                        .sum::<f64>()
                });
            let (lo, hi) = angles.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
            SizingRow {
                name: d.name.clone(),
                envelope_rad: d.envelope_rad,
                command_rad: [d.command_min_rad, d.command_max_rad],
                command_lead_s: d.command_lead_s,
                speed_rad_s: (hi - lo) / SIZING_WINDOW_S,
                no_load_speed_rad_s: actuator.no_load_speed_rad_s,
                pulley_radius_m: model.cables_of(a).next().map(|(_, c)| c.pulley_radius_m),
            }
        })
        .collect();
    let all = library_frames(library, gain_max);
    let frames = all.len();
    let clamped = all
        .iter()
        .filter(|p| derived.retargeting().apply(p).clamped.iter().any(|&c| c))
        .count();
    let holds = peaks
        .iter()
        .map(|(id, pose)| {
            Ok(VisemeHold {
                id: *id,
                check: check_pose(derived, pose, 1.0, 0.3)?,
            })
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    Ok(DesignReport {
        gain_max,
        sizing,
        rows_toml: design.rows_toml(),
        clamped_frames: (clamped, frames),
        holds,
    })
}

impl fmt::Display for DesignReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<22} {:>17} {:>17} {:>9} | sizing: Δθ in {:.0} ms between viseme peaks",
            "actuator",
            "envelope rad",
            "command rad",
            "lead ms",
            SIZING_WINDOW_S * 1e3
        )?;
        for s in &self.sizing {
            let cable = s.pulley_radius_m.map_or_else(String::new, |r| {
                format!(
                    ", {:.0} mm/s of cable on r = {:.0} mm",
                    s.speed_rad_s * r * 1e3,
                    r * 1e3
                )
            });
            writeln!(
                f,
                "{:<22} [{:+.3}, {:+.3}] [{:+.3}, {:+.3}] {:>9.1} | {:.2} rad/s = {:.0} % of no-load{cable}",
                s.name,
                s.envelope_rad[0],
                s.envelope_rad[1],
                s.command_rad[0],
                s.command_rad[1],
                s.command_lead_s * 1e3,
                s.speed_rad_s,
                100.0 * s.speed_rad_s / s.no_load_speed_rad_s,
            )?;
        }
        writeln!(f)?;
        write!(f, "{}", self.rows_toml)?;
        let (clamped, frames) = self.clamped_frames;
        writeln!(
            f,
            "Library frames at gain {} clamped by the derived map: {clamped} of {frames}",
            self.gain_max
        )?;
        writeln!(
            f,
            "Each viseme's peak (gain {}) held on the twin with the derived map:",
            self.gain_max
        )?;
        for h in &self.holds {
            let c = &h.check;
            writeln!(
                f,
                "  {:<8} max tension {:5.2} N ({:<20}) max slack {:5.2} mm ({:<20}) max lip torque {:.3} N·m ({})",
                h.id.file_name().trim_end_matches(".csv"),
                c.max_tension_n.0,
                c.max_tension_n.1,
                c.max_slack_m.0 * 1e3,
                c.max_slack_m.1,
                c.max_lip_torque_nm.0,
                c.max_lip_torque_nm.1,
            )?;
        }
        Ok(())
    }
}
