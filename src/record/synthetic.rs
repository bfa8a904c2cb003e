//! A realistic synthetic run for the recordings' tests and benchmark: the shape and size of a
//! real 14-DOF run (60 FPS, 14 actuators, 13 anchors and cables, ~4.5 syllables/s, a few
//! saturation episodes), made of smooth deterministic signals. Not physics: only the data's
//! structure and volume matter here.

use lipcore::blendshape::{Channel, Pose};
use lipcore::syllable::{SlotRule, Syllable, TimedSyllable};
use lipcore::trajectory::Trajectory;
use lipcore::viseme::VisemeId;

use crate::record::{
    ActuatorSeries, ActuatorTrack, CableInfo, CableState, CaptureMetrics, Episode, FourBar, Limit,
    MetricSet, MouthAnimation, MouthFrame, Point3, RigidTransform, RoutingBody, RunRecord, Scores,
    Series,
};

/// The owned data a [`RunRecord`] borrows.
pub struct SyntheticRun {
    pub name: String,
    pub generated: Trajectory,
    pub achieved: Trajectory,
    pub capture: Trajectory,
    pub syllables: Vec<TimedSyllable>,
    pub energy_times_s: Vec<f64>,
    pub energy: Vec<f64>,
    pub actuator_times_s: Vec<f64>,
    pub actuators: Vec<ActuatorSeries>,
    pub episodes: Vec<Episode>,
    pub mouth: MouthAnimation<'static>,
    pub metrics: CaptureMetrics,
}

impl SyntheticRun {
    /// Everything, capture included.
    pub fn record(&self) -> RunRecord<'_> {
        RunRecord {
            name: &self.name,
            generated: &self.generated,
            achieved: Some(&self.achieved),
            capture: Some(&self.capture),
            syllables: &self.syllables,
            energy: Some(Series {
                times_s: &self.energy_times_s,
                values: &self.energy,
            }),
            actuators: ActuatorTrack {
                times_s: &self.actuator_times_s,
                series: &self.actuators,
            },
            episodes: &self.episodes,
            mouth: Some(&self.mouth),
            metrics: Some(&self.metrics),
        }
    }

    /// A generate-only run: no simulation, no capture.
    pub fn generated_only(&self) -> RunRecord<'_> {
        RunRecord {
            achieved: None,
            capture: None,
            actuators: ActuatorTrack::default(),
            episodes: &[],
            mouth: None,
            metrics: None,
            ..self.record()
        }
    }
}

const FPS: f64 = 60.0;

/// Syllables the run cycles through: text, pinyin, initial, final, visemes.
const SYLLABLES: [(&str, &str, &str, &str, &[VisemeId]); 8] = [
    ("爸", "ba4", "b", "a", &[VisemeId::V1Bpm, VisemeId::V8A]),
    ("买", "mai3", "m", "ai", &[VisemeId::V1Bpm, VisemeId::V14Ai]),
    ("白", "bai2", "b", "ai", &[VisemeId::V1Bpm, VisemeId::V14Ai]),
    ("菜", "cai4", "c", "ai", &[VisemeId::V6Zcs, VisemeId::V14Ai]),
    ("师", "shi1", "sh", "i", &[VisemeId::V7Zh, VisemeId::V11I]),
    ("傅", "fu5", "f", "u", &[VisemeId::V2F, VisemeId::V12U]),
    ("喝", "he1", "h", "e", &[VisemeId::V4Gkh, VisemeId::V10E]),
    ("绿", "lv4", "l", "v", &[VisemeId::V3D, VisemeId::V13V]),
];

const ACTUATORS: [&str; 14] = [
    "jaw",
    "lip_close",
    "upper_lip_raise_left",
    "upper_lip_raise_right",
    "lower_lip_lower_left",
    "lower_lip_lower_right",
    "corner_pull_left",
    "corner_pull_right",
    "corner_depress_left",
    "corner_depress_right",
    "pucker_upper",
    "pucker_lower",
    "spread_left",
    "spread_right",
];

/// A deterministic pseudo-random sequence (64-bit LCG), uniform in [−1, 1].
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A run of `duration_s` seconds.
pub fn run(duration_s: f64) -> SyntheticRun {
    let frames = (duration_s * FPS).round() as usize + 1;
    let times: Vec<f64> = (0..frames).map(|i| i as f64 / FPS).collect();
    let syllables = syllables(duration_s);
    let generated = generated(&syllables, &times);
    let achieved = achieved(&generated);
    let capture = capture(&generated);
    let energy_times_s: Vec<f64> = (0..(duration_s * 100.0) as usize)
        .map(|i| i as f64 / 100.0)
        .collect();
    let energy: Vec<f64> = energy_times_s
        .iter()
        .map(|&t| 0.002 + 0.2 * opening(&syllables, t))
        .collect();
    let actuators = actuators(&generated, &times);
    let mouth = mouth(&times, &actuators);
    let metrics = metrics(&generated, &achieved, &capture);
    SyntheticRun {
        name: "synthetic".to_string(),
        generated,
        achieved,
        capture,
        syllables,
        energy_times_s,
        energy,
        actuator_times_s: times,
        actuators,
        episodes: episodes(),
        mouth,
        metrics,
    }
}

/// Syllables: 0.18 s each with a 0.5 s pause every 12, ~4.5 syllables/s overall.
fn syllables(duration_s: f64) -> Vec<TimedSyllable> {
    let mut syllables = Vec::new();
    let mut t = 0.3;
    let rule = SlotRule::default();
    let mut k = 0;
    while t + 0.18 < duration_s {
        let Some(&(text, pinyin, initial, final_, visemes)) = SYLLABLES.get(k % SYLLABLES.len())
        else {
            break;
        };
        syllables.push(TimedSyllable {
            syllable: Syllable {
                text: text.to_string(),
                position: k,
                pinyin: pinyin.to_string(),
                initial: initial.to_string(),
                final_: final_.to_string(),
                visemes: visemes.to_vec(),
                lang: Default::default(),
            },
            start_s: t,
            end_s: t + 0.18,
            slots: rule.slots(visemes, t, t + 0.18),
            confidence: 1.0,
        });
        t += 0.18;
        k += 1;
        if k % 12 == 0 {
            t += 0.5;
        }
    }
    syllables
}

/// The mouth's opening at `t`: a raised cosine over each syllable.
fn opening(syllables: &[TimedSyllable], t: f64) -> f64 {
    syllables
        .iter()
        .filter(|s| t >= s.start_s && t < s.end_s)
        .map(|s| {
            let x = (t - s.start_s) / (s.end_s - s.start_s);
            0.5 - 0.5 * (2.0 * std::f64::consts::PI * x).cos()
        })
        .sum::<f64>()
}

/// Generated: the opening on jawOpen, other channels as shaped copies.
fn generated(syllables: &[TimedSyllable], times: &[f64]) -> Trajectory {
    let mut generated = Trajectory::new(FPS);
    for &t in times {
        let o = opening(syllables, t);
        let mut pose = Pose::ZERO;
        for (c, channel) in Channel::ALL.into_iter().enumerate() {
            let phase = c as f64 * 0.37;
            let v = match channel {
                Channel::JawOpen => 0.45 * o,
                Channel::MouthClose => 0.2 * (1.0 - o),
                _ => 0.15 * o * (0.5 + 0.5 * (1.3 * t + phase).sin()),
            };
            pose.set(channel, v);
        }
        generated.frames.push(pose);
    }
    generated
}

/// Achieved: a first-order lag of the generated (τ = 40 ms), slightly under-reaching.
fn achieved(generated: &Trajectory) -> Trajectory {
    let mut achieved = Trajectory::new(FPS);
    let alpha = 1.0 - (-1.0 / (FPS * 0.04)).exp();
    let mut state = Pose::ZERO;
    for target in &generated.frames {
        state = state.lerp(target, alpha * 0.95);
        achieved.frames.push(state);
    }
    achieved
}

/// Capture: the generated with noise and a different amplitude.
fn capture(generated: &Trajectory) -> Trajectory {
    let mut rng = Lcg(7);
    let mut capture = Trajectory::new(FPS);
    for pose in &generated.frames {
        let mut p = Pose::ZERO;
        for channel in Channel::ALL {
            p.set(
                channel,
                (pose.get(channel) * 1.1 + 0.02 * rng.next()).max(0.0),
            );
        }
        capture.frames.push(p);
    }
    capture
}

/// Actuators: command from the pose, a lagging position, torque and its limit.
fn actuators(generated: &Trajectory, times: &[f64]) -> Vec<ActuatorSeries> {
    let mut actuators = Vec::new();
    for (k, name) in ACTUATORS.iter().enumerate() {
        let channel = Channel::ALL
            .get((k * 2 + 3) % Channel::ALL.len())
            .copied()
            .unwrap_or(Channel::JawOpen);
        let gain = if k == 0 { 0.6 } else { 0.9 };
        let command: Vec<f64> = generated
            .frames
            .iter()
            .map(|p| gain * p.get(channel))
            .collect();
        let mut position = Vec::with_capacity(times.len());
        let mut q = 0.0;
        for &c in &command {
            q += (c - q) * 0.35;
            position.push(q);
        }
        let velocity = crate::record::ros2::rate(times, &position);
        let torque: Vec<f64> = command
            .iter()
            .zip(&position)
            .map(|(c, q)| 2.5 * (c - q) + if k == 0 { 0.08 } else { 0.01 })
            .collect();
        let limit: Vec<f64> = velocity
            .iter()
            .map(|w| 0.5 * (1.0 - (w.abs() / 10.0)).max(0.0))
            .collect();
        let utilisation = torque
            .iter()
            .zip(&limit)
            .map(|(t, l)| if *l > 0.0 { t.abs() / l } else { 1.0 })
            .collect();
        actuators.push(ActuatorSeries {
            name: (*name).to_string(),
            command_rad: command,
            position_rad: position,
            velocity_rad_s: velocity,
            torque_nm: torque,
            torque_limit_nm: limit,
            utilisation,
        });
    }
    actuators
}

/// A few saturation episodes at fixed times.
fn episodes() -> Vec<Episode> {
    vec![
        Episode {
            start_s: 2.1,
            end_s: 2.25,
            subject: "jaw".to_string(),
            limit: Limit::Torque,
            peak: 0.51,
        },
        Episode {
            start_s: 7.4,
            end_s: 7.45,
            subject: "jaw".to_string(),
            limit: Limit::Speed,
            peak: 10.2,
        },
        Episode {
            start_s: 11.0,
            end_s: 11.3,
            subject: "cable_upper_3".to_string(),
            limit: Limit::CableSlack,
            peak: 0.0012,
        },
        Episode {
            start_s: 19.5,
            end_s: 19.6,
            subject: "corner_pull_left".to_string(),
            limit: Limit::CommandClamp,
            peak: 1.9,
        },
    ]
}

/// Point `j` of the jaw's outline in the skull frame with the jaw closed.
fn jaw_world_point_closed(j: usize) -> Point3 {
    let x = j as f32 / 19.0;
    [0.07 * x - 0.06, 0.04 * (x * 3.0).sin(), -0.03 - 0.01 * x]
}

/// Point `j` of the jaw's outline in the jaw frame (origin at the hinge, axes of the skull's).
fn jaw_point(j: usize, hinge: Point3) -> Point3 {
    let p = jaw_world_point_closed(j);
    [p[0] - hinge[0], p[1] - hinge[1], p[2] - hinge[2]]
}

/// Where point `j` of the jaw's outline is at frame `frame` of `run`, computed the way the
/// synthetic motion is defined (a turn about the hinge), for tests of the pose's use.
pub fn jaw_outline_world(run: &SyntheticRun, frame: usize) -> Vec<Point3> {
    let hinge = HINGE_M;
    let angle = run
        .actuators
        .first()
        .and_then(|a| a.position_rad.get(frame))
        .copied()
        .unwrap_or(0.0) as f32
        * 0.5;
    (0..run.mouth.jaw_outline_m.len())
        .map(|j| rotate_about_y(jaw_world_point_closed(j), hinge, angle))
        .collect()
}

/// The jaw's hinge in the skull frame.
const HINGE_M: Point3 = [-0.06, 0.0, 0.0];

fn rotate_about_y(p: Point3, pivot: Point3, angle_rad: f32) -> Point3 {
    let (s, c) = angle_rad.sin_cos();
    let (dx, dz) = (p[0] - pivot[0], p[2] - pivot[2]);
    [pivot[0] + c * dx + s * dz, p[1], pivot[2] - s * dx + c * dz]
}

/// Cable `anchor`'s routing point, in the skull frame or (`on_jaw`) the jaw frame (origin at
/// the hinge): behind and beside its anchor's rest position.
fn synthetic_routing(anchor: usize, on_jaw: bool) -> Point3 {
    let y = 0.03 * (anchor as f32 - 6.0) / 6.0;
    if on_jaw {
        [0.10, y * 1.5, -0.02]
    } else {
        [0.03, y * 1.5, 0.01]
    }
}

fn mouth(times: &[f64], actuators: &[ActuatorSeries]) -> MouthAnimation<'static> {
    // Skull profile: an ellipse in the sagittal (x–z) plane, 40 points, closed.
    let skull_outline_m: Vec<Point3> = (0..=40)
        .map(|i| {
            let a = i as f32 / 40.0 * std::f32::consts::TAU;
            [0.09 * a.cos() - 0.02, 0.0, 0.11 * a.sin() + 0.06]
        })
        .collect();
    let hinge = HINGE_M;
    // The jaw's outline in the jaw frame (origin at the hinge), 20 points.
    let jaw_outline_m: Vec<Point3> = (0..20).map(|j| jaw_point(j, hinge)).collect();
    // 13 anchors: 2 corners, 6 upper, 5 lower.
    let upper_y = [-0.02, -0.012, -0.004, 0.004, 0.012, 0.02];
    let lower_y = [-0.016, -0.008, 0.0, 0.008, 0.016];
    let mut anchor_names = vec!["corner_left".to_string(), "corner_right".to_string()];
    anchor_names.extend((0..6).map(|i| format!("upper_{i}")));
    anchor_names.extend((0..5).map(|i| format!("lower_{i}")));
    // One cable per anchor; the lips run corner to corner through the upper (2…7) and the
    // lower (8…12) anchors.
    let cables: Vec<CableInfo> = anchor_names
        .iter()
        .enumerate()
        .map(|(anchor, n)| {
            // Cables of the lower lip leave a sheath on the jaw; the others one on the skull.
            let on_jaw = anchor >= 8;
            CableInfo {
                name: format!("cable_{n}"),
                max_tension_n: 20.0,
                anchor,
                routing_body: if on_jaw {
                    RoutingBody::Jaw
                } else {
                    RoutingBody::Skull
                },
                routing_point_m: synthetic_routing(anchor, on_jaw),
            }
        })
        .collect();
    let upper_contour: Vec<usize> = [0].into_iter().chain(2..8).chain([1]).collect();
    let lower_contour: Vec<usize> = [0].into_iter().chain(8..13).chain([1]).collect();
    let jaw = actuators
        .first()
        .map(|a| a.position_rad.as_slice())
        .unwrap_or(&[]);
    let frames = times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let angle = jaw.get(i).copied().unwrap_or(0.0) as f32 * 0.5;
            // The jaw frame: origin at the hinge, turned by `angle` about y.
            let (s, c) = (0.5 * angle).sin_cos();
            let world_from_jaw = RigidTransform {
                translation_m: hinge,
                rotation_xyzw: [0.0, s, 0.0, c],
            };
            let open = angle * 0.05;
            let corner_l: Point3 = [0.075, -0.025, -0.005 - open * 0.5];
            let corner_r: Point3 = [0.075, 0.025, -0.005 - open * 0.5];
            let upper: Vec<Point3> = upper_y.iter().map(|&y| [0.08, y, 0.0]).collect();
            let lower: Vec<Point3> = lower_y.iter().map(|&y| [0.08, y, -0.01 - open]).collect();
            let mut anchors_m = vec![corner_l, corner_r];
            anchors_m.extend(&upper);
            anchors_m.extend(&lower);
            let cable_states = cables
                .iter()
                .enumerate()
                .map(|(c, info)| {
                    let tension = (8.0 + 14.0 * ((t as f32) * 1.7 + c as f32).sin()).max(0.0);
                    CableState {
                        routing_m: match info.routing_body {
                            RoutingBody::Skull => info.routing_point_m,
                            RoutingBody::Jaw => world_from_jaw.apply(info.routing_point_m),
                        },
                        tension_n: tension,
                        slack: tension < 0.05,
                    }
                })
                .collect();
            let horn_pivot_m: Point3 = [-0.03, 0.03, -0.05];
            let horn = angle * 2.0;
            let horn_tip_m = [
                horn_pivot_m[0] + 0.015 * horn.cos(),
                0.03,
                horn_pivot_m[2] + 0.015 * horn.sin(),
            ];
            let rod_jaw_end_m = rotate_about_y([-0.01, 0.03, -0.035], hinge, angle);
            MouthFrame {
                time_s: t,
                world_from_jaw,
                anchors_m,
                cables: cable_states,
                four_bar: Some(FourBar {
                    horn_pivot_m,
                    horn_tip_m,
                    rod_jaw_end_m,
                    jaw_hinge_m: hinge,
                }),
            }
        })
        .collect();
    MouthAnimation {
        skull_outline_m,
        jaw_outline_m,
        anchor_names,
        upper_contour,
        lower_contour,
        cables,
        frames,
        made: None,
    }
}

fn scores(a: &Trajectory, b: &Trajectory, channel: Channel) -> Scores {
    let x = a.channel(channel);
    let y = b.channel(channel);
    let n = x.len().min(y.len()) as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let (mx, my) = (mean(&x), mean(&y));
    let (mut sxy, mut sxx, mut syy, mut se) = (0.0, 0.0, 0.0, 0.0);
    for (p, q) in x.iter().zip(&y) {
        sxy += (p - mx) * (q - my);
        sxx += (p - mx).powi(2);
        syy += (q - my).powi(2);
        se += (p - q).powi(2);
    }
    Scores {
        pcc: sxy / (sxx * syy).sqrt(),
        rmse: (se / n).sqrt(),
        maj: 1.0,
    }
}

fn metric_set(a: &Trajectory, capture: &Trajectory) -> MetricSet {
    let channels: Vec<(String, Scores)> = Channel::ALL
        .iter()
        .map(|&c| (c.arkit_name().to_string(), scores(a, capture, c)))
        .collect();
    let n = channels.len() as f64;
    let mean = Scores {
        pcc: channels.iter().map(|(_, s)| s.pcc).sum::<f64>() / n,
        rmse: channels.iter().map(|(_, s)| s.rmse).sum::<f64>() / n,
        maj: 1.0,
    };
    MetricSet { channels, mean }
}

fn metrics(generated: &Trajectory, achieved: &Trajectory, capture: &Trajectory) -> CaptureMetrics {
    CaptureMetrics {
        capture_source: "synthetic-capture.csv".to_string(),
        generated: metric_set(generated, capture),
        achieved: Some(metric_set(achieved, capture)),
    }
}
