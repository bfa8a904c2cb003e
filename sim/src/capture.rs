//! The virtual face capture: the simulated mouth measured the way ARKit measures a face, from
//! its geometry, as 27 ARKit lip channels per frame. This is what the twin's face *did* — a cable
//! gone slack, an anchor dragged by its neighbours, a jaw pulling the corners down all show —
//! where the servo positions mapped back through W (`SimRun::tracked`) only say how well the
//! servos tracked.
//!
//! # The mapping
//! The constants come from the model's own anatomy and from human-face proportions, never from
//! its retargeting map W:
//!
//! - **Landmarks** from the lip contours (robot's right corner → left corner): the corners are
//!   the ends of the upper contour; each lip's centre is its middle anchor (the mean of the two
//!   middle ones for an even count); its inner points are the anchors a third of the way from
//!   the centre to each corner. Lower-lip landmarks are measured in the jaw frame, so the jaw's
//!   rotation is not read as lip motion; the corners and the upper lip in the skull frame.
//! - **Neutral**: the landmarks of the model settled on the twin with every servo at rest
//!   (0 rad). Every measurement is a displacement from it, divided by the neutral mouth width
//!   (corner to corner), so a larger head reads the same channels for the same proportions.
//! - **jawOpen** is the jaw angle over the jaw's designed full opening: the angle the four-bar
//!   gives at the top of the jaw servo's command range. jawForward, jawLeft and jawRight are 0:
//!   a hinge has no such motion.
//! - **The jaw's passive lip motion**: the landmarks' displacement with the jaw at its full
//!   opening and every cable slack (the skin alone carries the lips), measured on the twin; the
//!   landmarks' motion is read net of `jawOpen` times it, so opening the jaw alone reads as
//!   jawOpen alone.
//! - **The 23 mouth channels** are a bounded least-squares fit (each in [0, 1], a small ridge
//!   toward 0) of the remaining displacement by [`BASIS`]: for each channel, how far each
//!   landmark moves at 1.0 on a human face with a 50 mm mouth (a full smile takes the corner
//!   10 mm up, out and back; a full pucker draws each corner 7 mm in and pushes the lips 5 mm
//!   forward; the upper lip rises 8 mm for mouthUpperUp), scaled to the model's mouth width.
//!   The fit is solved exactly by an active-set method (bounded-variable least squares): the
//!   unique optimum, deterministic, and mirror-symmetric (left and right channels enter it the
//!   same way).

use lipcore::blendshape::{CHANNEL_COUNT, Channel, Pose};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::config::SimConfig;
use crate::geometry::MouthGeometry;
use crate::model::{BodyId, HeadModel};
use crate::twin::{SimError, Twin};

/// Landmark features, in this order (each a displacement over the neutral mouth width; `x` to
/// the robot's left, `y` up, `z` forward; lower-lip entries in the jaw frame):
/// left corner x, y, z; right corner x, y, z; upper centre x, y, z; upper inner left y; upper
/// inner right y; lower centre x, y, z; lower inner left y; lower inner right y.
pub const FEATURES: usize = 16;

/// The human mouth width the basis is written for, m.
pub const REFERENCE_MOUTH_WIDTH_M: f64 = 0.05;

/// The mouth channels the fit solves for (every lip channel but the four jaw ones).
const MOUTH: usize = CHANNEL_COUNT - 4;

/// Ridge toward 0 of the fit, in squared feature units: (0.8 mm on a 50 mm mouth)².
const RIDGE: f64 = 2.5e-4;

// Feature indices.
const CL: usize = 0;
const CR: usize = 3;
const UC: usize = 6;
const UIL: usize = 9;
const UIR: usize = 10;
const LC: usize = 11;
const LIL: usize = 14;
const LIR: usize = 15;

/// What one channel at 1.0 does to the landmarks on a human face with a 50 mm mouth, mm:
/// `(feature index, displacement)` pairs, the rest 0. Left is the subject's (= the robot's)
/// left, +x.
pub const BASIS: [(Channel, &[(usize, f64)]); MOUTH] = [
    (
        Channel::MouthClose,
        &[
            (UC + 1, -2.0),
            (UIL, -1.5),
            (UIR, -1.5),
            (LC + 1, 6.0),
            (LIL, 4.5),
            (LIR, 4.5),
        ],
    ),
    (
        Channel::MouthFunnel,
        &[
            (CL, -4.0),
            (CL + 2, 1.0),
            (CR, 4.0),
            (CR + 2, 1.0),
            (UC + 1, 3.0),
            (UC + 2, 5.0),
            (UIL, 2.0),
            (UIR, 2.0),
            (LC + 1, -3.0),
            (LC + 2, 5.0),
            (LIL, -2.0),
            (LIR, -2.0),
        ],
    ),
    (
        Channel::MouthPucker,
        &[
            (CL, -7.0),
            (CL + 2, 2.0),
            (CR, 7.0),
            (CR + 2, 2.0),
            (UC + 2, 5.0),
            (LC + 2, 5.0),
        ],
    ),
    (
        Channel::MouthLeft,
        &[(CL, 6.0), (CR, 6.0), (UC, 6.0), (LC, 6.0)],
    ),
    (
        Channel::MouthRight,
        &[(CL, -6.0), (CR, -6.0), (UC, -6.0), (LC, -6.0)],
    ),
    (
        Channel::MouthSmileLeft,
        &[(CL, 5.5), (CL + 1, 6.7), (CL + 2, -4.8), (UIL, 1.0)],
    ),
    (
        Channel::MouthSmileRight,
        &[(CR, -5.5), (CR + 1, 6.7), (CR + 2, -4.8), (UIR, 1.0)],
    ),
    (
        Channel::MouthFrownLeft,
        &[(CL, 3.0), (CL + 1, -7.0), (CL + 2, -2.4)],
    ),
    (
        Channel::MouthFrownRight,
        &[(CR, -3.0), (CR + 1, -7.0), (CR + 2, -2.4)],
    ),
    (Channel::MouthDimpleLeft, &[(CL, 1.0), (CL + 2, -4.0)]),
    (Channel::MouthDimpleRight, &[(CR, -1.0), (CR + 2, -4.0)]),
    (
        Channel::MouthStretchLeft,
        &[(CL, 8.7), (CL + 1, -1.0), (CL + 2, -4.7)],
    ),
    (
        Channel::MouthStretchRight,
        &[(CR, -8.7), (CR + 1, -1.0), (CR + 2, -4.7)],
    ),
    (
        Channel::MouthRollLower,
        &[(LC + 1, 3.0), (LC + 2, -4.0), (LIL, 2.0), (LIR, 2.0)],
    ),
    (
        Channel::MouthRollUpper,
        &[(UC + 1, -3.0), (UC + 2, -4.0), (UIL, -2.0), (UIR, -2.0)],
    ),
    (
        Channel::MouthShrugLower,
        &[(LC + 1, 5.0), (LC + 2, 2.0), (LIL, 4.0), (LIR, 4.0)],
    ),
    (
        Channel::MouthShrugUpper,
        &[(UC + 1, 4.0), (UC + 2, 2.0), (UIL, 3.0), (UIR, 3.0)],
    ),
    (
        Channel::MouthPressLeft,
        &[(UIL, -2.0), (LIL, 2.0), (CL + 2, -1.0)],
    ),
    (
        Channel::MouthPressRight,
        &[(UIR, -2.0), (LIR, 2.0), (CR + 2, -1.0)],
    ),
    (
        Channel::MouthLowerDownLeft,
        &[(LIL, -8.0), (LC + 1, -3.0), (CL + 1, -1.0)],
    ),
    (
        Channel::MouthLowerDownRight,
        &[(LIR, -8.0), (LC + 1, -3.0), (CR + 1, -1.0)],
    ),
    (
        Channel::MouthUpperUpLeft,
        &[(UIL, 8.0), (UC + 1, 3.0), (CL + 1, 1.0)],
    ),
    (
        Channel::MouthUpperUpRight,
        &[(UIR, 8.0), (UC + 1, 3.0), (CR + 1, 1.0)],
    ),
];

/// Where the landmarks are in a model's anchor list.
#[derive(Debug, Clone, PartialEq)]
struct Landmarks {
    corner_left: usize,
    corner_right: usize,
    /// One or two anchors (their mean).
    upper_centre: Vec<usize>,
    upper_inner_left: usize,
    upper_inner_right: usize,
    lower_centre: Vec<usize>,
    lower_inner_left: usize,
    lower_inner_right: usize,
}

/// The centre anchors and the inner ones (a third of the way to each end) of a contour, right
/// to left; `None` for fewer than three anchors.
fn centre_and_inner(contour: &[usize]) -> Option<(Vec<usize>, usize, usize)> {
    let n = contour.len();
    if n < 3 {
        return None;
    }
    let half = (n - 1) as f64 / 2.0;
    let centre = if n % 2 == 1 {
        vec![*contour.get(n / 2)?]
    } else {
        vec![*contour.get(n / 2 - 1)?, *contour.get(n / 2)?]
    };
    let third = half / 3.0;
    let right = (half - third).round() as usize;
    let left = (half + third).round() as usize;
    Some((centre, *contour.get(right)?, *contour.get(left)?))
}

impl Landmarks {
    fn of(model: &HeadModel) -> Option<Landmarks> {
        let upper = &model.upper_contour().anchors;
        let lower = &model.lower_contour().anchors;
        let (upper_centre, upper_inner_right, upper_inner_left) = centre_and_inner(upper)?;
        let (lower_centre, lower_inner_right, lower_inner_left) = centre_and_inner(lower)?;
        Some(Landmarks {
            corner_right: *upper.first()?,
            corner_left: *upper.last()?,
            upper_centre,
            upper_inner_left,
            upper_inner_right,
            lower_centre,
            lower_inner_left,
            lower_inner_right,
        })
    }
}

/// Landmark positions of one geometry: upper ones in the skull frame, lower ones in the jaw
/// frame, m, in [`FEATURES`] order but not yet differenced.
fn positions(landmarks: &Landmarks, bodies: &[BodyId], g: &MouthGeometry) -> [f64; FEATURES] {
    let t = Vector3::from(g.world_from_jaw.translation_m);
    let [qx, qy, qz, qw] = g.world_from_jaw.rotation_xyzw;
    let jaw_from_world = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)).inverse();
    // An anchor in the frame its landmark is read in: skull, or jaw for a lower-lip one.
    let at = |i: usize, in_jaw: bool| -> Vector3<f64> {
        let p = g
            .anchors_m
            .get(i)
            .map_or(Vector3::zeros(), |p| Vector3::from(*p));
        let on_jaw = in_jaw && bodies.get(i) == Some(&BodyId::Jaw);
        if on_jaw { jaw_from_world * (p - t) } else { p }
    };
    let mean = |ids: &[usize], in_jaw: bool| -> Vector3<f64> {
        ids.iter().map(|&i| at(i, in_jaw)).sum::<Vector3<f64>>() / ids.len().max(1) as f64
    };
    let (cl, cr) = (
        at(landmarks.corner_left, false),
        at(landmarks.corner_right, false),
    );
    let uc = mean(&landmarks.upper_centre, false);
    let lc = mean(&landmarks.lower_centre, true);
    [
        cl.x,
        cl.y,
        cl.z,
        cr.x,
        cr.y,
        cr.z,
        uc.x,
        uc.y,
        uc.z,
        at(landmarks.upper_inner_left, false).y,
        at(landmarks.upper_inner_right, false).y,
        lc.x,
        lc.y,
        lc.z,
        at(landmarks.lower_inner_left, true).y,
        at(landmarks.lower_inner_right, true).y,
    ]
}

/// The virtual camera of one model (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualCapture {
    /// `None` when the model has no lip contours to measure (every mouth channel reads 0).
    landmarks: Option<Landmarks>,
    bodies: Vec<BodyId>,
    neutral: [f64; FEATURES],
    mouth_width_m: f64,
    jaw_full_rad: f64,
    /// The landmarks' passive displacement per unit jawOpen, feature units.
    jaw_lips: [f64; FEATURES],
    /// The basis in feature units, by mouth-channel slot.
    basis: [[f64; FEATURES]; MOUTH],
    /// `BᵀB + ridge·I`.
    gram: [[f64; MOUTH]; MOUTH],
}

/// Settles `model` for `settle_s` with every servo at `commands` (ramped in over 0.3 s).
fn settled(model: &HeadModel, commands: &[f64], settle_s: f64) -> Result<MouthGeometry, SimError> {
    let config = SimConfig::default();
    let mut twin = Twin::new(model, &config)?;
    let steps = (settle_s * config.step_hz).round() as usize;
    let ramp = 0.3 * config.step_hz;
    let mut now = vec![0.0; commands.len()];
    for i in 0..steps {
        let w = (i as f64 / ramp).min(1.0);
        for (n, c) in now.iter_mut().zip(commands) {
            *n = w * c;
        }
        twin.step(&now)?;
    }
    Ok(twin.geometry())
}

/// How long the reference poses settle, s (the servo loops settle in 0.3 s, the skin in 0.05 s).
const SETTLE_S: f64 = 1.0;

impl VirtualCapture {
    /// The camera of `model`: measures its neutral and its jaw's passive lip motion on the twin.
    pub fn of(model: &HeadModel) -> Result<VirtualCapture, SimError> {
        let k = model.actuators().len();
        let jaw = model.jaw_actuator();
        let jaw_servo_max = model
            .actuators()
            .get(jaw)
            .map_or(0.0, |a| a.command_max_rad);
        let jaw_full_rad = model
            .four_bar()
            .kinematics
            .jaw_angle(jaw_servo_max)
            .filter(|a| *a > 1e-6)
            .ok_or(SimError::Capture(
                "the four-bar gives no jaw opening at the top of the jaw servo's command range"
                    .into(),
            ))?;
        let bodies: Vec<BodyId> = model.anchors().iter().map(|a| a.body).collect();
        let landmarks = Landmarks::of(model);
        let mut camera = VirtualCapture {
            landmarks,
            bodies,
            neutral: [0.0; FEATURES],
            mouth_width_m: REFERENCE_MOUTH_WIDTH_M,
            jaw_full_rad,
            jaw_lips: [0.0; FEATURES],
            basis: [[0.0; FEATURES]; MOUTH],
            gram: [[0.0; MOUTH]; MOUTH],
        };
        let Some(landmarks) = camera.landmarks.clone() else {
            return Ok(camera);
        };
        let neutral = settled(model, &vec![0.0; k], SETTLE_S)?;
        camera.neutral = positions(&landmarks, &camera.bodies, &neutral);
        let width = Vector3::new(
            camera.neutral[CL] - camera.neutral[CR],
            camera.neutral[CL + 1] - camera.neutral[CR + 1],
            camera.neutral[CL + 2] - camera.neutral[CR + 2],
        )
        .norm();
        if !(width.is_finite() && width > 1e-4) {
            return Err(SimError::Capture(format!(
                "the mouth corners are {width} m apart at rest: no mouth to measure"
            )));
        }
        camera.mouth_width_m = width;
        // The jaw's passive lip motion: every cable slack, closed and at full opening.
        let slack = model.with_rest_slack(|_, _| Some(0.02));
        let mut open = vec![0.0; k];
        if let Some(j) = open.get_mut(jaw) {
            *j = jaw_servo_max;
        }
        let closed = positions(
            &landmarks,
            &camera.bodies,
            &settled(&slack, &vec![0.0; k], SETTLE_S)?,
        );
        let opened_geometry = settled(&slack, &open, SETTLE_S)?;
        let opened = positions(&landmarks, &camera.bodies, &opened_geometry);
        let jaw_open = opened_geometry.jaw_angle_rad / jaw_full_rad;
        if jaw_open > 0.1 {
            for ((j, o), c) in camera.jaw_lips.iter_mut().zip(opened).zip(closed) {
                *j = (o - c) / width / jaw_open;
            }
        }
        camera.set_basis();
        Ok(camera)
    }

    fn set_basis(&mut self) {
        let scale = 1e-3 / REFERENCE_MOUTH_WIDTH_M;
        for (column, (_, entries)) in self.basis.iter_mut().zip(BASIS.iter()) {
            for &(f, mm) in entries.iter() {
                if let Some(v) = column.get_mut(f) {
                    *v = mm * scale;
                }
            }
        }
        for (a, row) in self.gram.iter_mut().enumerate() {
            for (b, g) in row.iter_mut().enumerate() {
                let dot: f64 = self.basis[a]
                    .iter()
                    .zip(&self.basis[b])
                    .map(|(x, y)| x * y)
                    .sum();
                *g = dot + if a == b { RIDGE } else { 0.0 };
            }
        }
    }

    /// The jaw's designed full opening (jawOpen 1), rad.
    pub fn jaw_full_rad(&self) -> f64 {
        self.jaw_full_rad
    }

    /// The neutral mouth width (corner to corner), m.
    pub fn mouth_width_m(&self) -> f64 {
        self.mouth_width_m
    }

    /// Whether the model has lip contours to measure (otherwise only jawOpen is read).
    pub fn measures_lips(&self) -> bool {
        self.landmarks.is_some()
    }

    /// The 27 channels the camera reads from `geometry`.
    pub fn capture(&self, geometry: &MouthGeometry) -> Pose {
        let mut pose = Pose::default();
        let jaw_open = (geometry.jaw_angle_rad / self.jaw_full_rad).clamp(0.0, 1.0);
        pose.set(Channel::JawOpen, jaw_open);
        let Some(landmarks) = &self.landmarks else {
            return pose;
        };
        let now = positions(landmarks, &self.bodies, geometry);
        let mut feature = [0.0; FEATURES];
        for (((f, n), r), j) in feature
            .iter_mut()
            .zip(now)
            .zip(self.neutral)
            .zip(self.jaw_lips)
        {
            *f = (n - r) / self.mouth_width_m - jaw_open * j;
        }
        let values = self.fit(&feature);
        for ((channel, _), v) in BASIS.iter().zip(values) {
            pose.set(*channel, v);
        }
        pose
    }

    /// The bounded least-squares fit of `feature` by the basis, each value in [0, 1].
    fn fit(&self, feature: &[f64; FEATURES]) -> [f64; MOUTH] {
        let mut rhs = [0.0; MOUTH];
        for (r, column) in rhs.iter_mut().zip(&self.basis) {
            *r = column.iter().zip(feature).map(|(b, f)| b * f).sum();
        }
        bounded_least_squares(&self.gram, &rhs)
    }
}

/// `argmin ½ xᵀ G x − rᵀ x` over `x ∈ [0, 1]ⁿ` for a positive definite `G`: an active-set
/// method (Lawson–Hanson's, with the upper bound as a second active set). Every value starts at
/// 0; the free value whose gradient most wants to grow is freed, the free set is solved exactly
/// (Cholesky), a step that would cross a bound stops at it and fixes the value there; it ends
/// when no fixed value wants to move — the unique optimum of a strictly convex problem, whatever
/// the order of the steps, so a mirrored pose reads exactly mirrored channels.
fn bounded_least_squares(g: &[[f64; MOUTH]; MOUTH], r: &[f64; MOUTH]) -> [f64; MOUTH] {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        Lower,
        Free,
        Upper,
    }
    const TOL: f64 = 1e-12;
    let mut x = [0.0f64; MOUTH];
    let mut state = [State::Lower; MOUTH];
    // Each outer step frees one value; each inner step fixes at least one: bounded in all.
    for _ in 0..4 * MOUTH {
        // The gradient of the objective's negative: r − G x.
        let mut w = [0.0; MOUTH];
        for ((wi, row), ri) in w.iter_mut().zip(g).zip(r) {
            *wi = ri - row.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>();
        }
        let wants = |i: usize| match state[i] {
            State::Lower => w[i],
            State::Upper => -w[i],
            State::Free => f64::NEG_INFINITY,
        };
        let Some(j) = (0..MOUTH)
            .filter(|&i| wants(i) > TOL)
            .max_by(|&a, &b| wants(a).total_cmp(&wants(b)))
        else {
            break;
        };
        state[j] = State::Free;
        for _ in 0..=MOUTH {
            let Some(s) = solve_free(
                g,
                r,
                &state.map(|s| s == State::Free),
                &state.map(|s| s == State::Upper),
            ) else {
                return x;
            };
            // The longest step from x toward s that keeps every free value in [0, 1].
            let mut alpha = 1.0f64;
            let mut hit = None;
            for i in (0..MOUTH).filter(|&i| state[i] == State::Free) {
                let (xi, si) = (x[i], s[i]);
                let a = if si < 0.0 {
                    xi / (xi - si)
                } else if si > 1.0 {
                    (1.0 - xi) / (si - xi)
                } else {
                    continue;
                };
                if a < alpha {
                    alpha = a;
                    hit = Some(i);
                }
            }
            for i in (0..MOUTH).filter(|&i| state[i] == State::Free) {
                x[i] += alpha * (s[i] - x[i]);
            }
            let Some(_) = hit else {
                break;
            };
            for i in 0..MOUTH {
                if state[i] == State::Free {
                    if x[i] <= TOL {
                        x[i] = 0.0;
                        state[i] = State::Lower;
                    } else if x[i] >= 1.0 - TOL {
                        x[i] = 1.0;
                        state[i] = State::Upper;
                    }
                }
            }
        }
    }
    x
}

/// The free values' exact solution with the others at their bounds: `G_ff s_f = r_f − G_fu·1`
/// (Cholesky); `None` when `G_ff` is not positive definite.
fn solve_free(
    g: &[[f64; MOUTH]; MOUTH],
    r: &[f64; MOUTH],
    free: &[bool; MOUTH],
    upper: &[bool; MOUTH],
) -> Option<[f64; MOUTH]> {
    let idx: Vec<usize> = (0..MOUTH).filter(|&i| free[i]).collect();
    let n = idx.len();
    let mut l = vec![0.0f64; n * n];
    let mut b = vec![0.0f64; n];
    for (a, &i) in idx.iter().enumerate() {
        b[a] = r[i]
            - (0..MOUTH)
                .filter(|&k| upper[k])
                .map(|k| g[i][k])
                .sum::<f64>();
        for (c, &k) in idx.iter().enumerate().take(a + 1) {
            l[a * n + c] = g[i][k];
        }
    }
    // In-place Cholesky, lower triangle.
    for a in 0..n {
        for c in 0..=a {
            let mut sum = l[a * n + c];
            for m in 0..c {
                sum -= l[a * n + m] * l[c * n + m];
            }
            if a == c {
                if sum <= 0.0 {
                    return None;
                }
                l[a * n + a] = sum.sqrt();
            } else {
                l[a * n + c] = sum / l[c * n + c];
            }
        }
    }
    // Forward and back substitution.
    let mut y = b;
    for a in 0..n {
        let mut sum = y[a];
        for m in 0..a {
            sum -= l[a * n + m] * y[m];
        }
        y[a] = sum / l[a * n + a];
    }
    for a in (0..n).rev() {
        let mut sum = y[a];
        for m in a + 1..n {
            sum -= l[m * n + a] * y[m];
        }
        y[a] = sum / l[a * n + a];
    }
    let mut s = [0.0; MOUTH];
    for (a, &i) in idx.iter().enumerate() {
        s[i] = y[a];
    }
    for i in 0..MOUTH {
        if upper[i] {
            s[i] = 1.0;
        }
    }
    Some(s)
}
