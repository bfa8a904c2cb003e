//! The adapter from a run ([`JobResult`], or a simulated trajectory) to what the recorders
//! draw ([`RunRecord`]):
//! actuator series, saturation episodes, the mouth's geometry in the recordings' frame, the
//! energy envelope and the capture metrics, owned here so the record can borrow them.
//!
//! **Frames.** The simulator's skull frame is ARKit's (x to the robot's left, y up, z forward);
//! the recordings use ROS REP 103 (x forward, y left, z up), so a point `(x, y, z)` of the
//! simulator is `(z, x, y)` in the recordings — a rotation (a cyclic permutation of axes), not
//! a mirror. A transform changes with it by conjugation: `world_from_jaw` = (t, R) becomes
//! (P·t, P·R·Pᵀ), and since P is a proper rotation, the quaternion's vector part permutes like
//! a point while its scalar part stays (see [`to_recording_transform`]).

use lipcore::metrics::Comparison;
use sim::geometry::{Isometry, StaticGeometry};
use sim::model::BodyId;
use sim::report::Episode as SimEpisode;
use sim::run::SimRun;

use lipcore::syllable::TimedSyllable;
use lipcore::trajectory::Trajectory;

use crate::record::{
    ActuatorSeries, ActuatorTrack, CableInfo, CableState, CaptureMetrics, Episode, FourBar, Limit,
    MakeFrame, MetricSet, MouthAnimation, MouthFrame, Point3, RigidTransform, RoutingBody,
    RunRecord, Scores, Series,
};
use crate::results::{CaptureTrack, JobResult, RunMetrics};

/// What a recording is made from, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct Sources<'a> {
    /// Run name.
    pub name: &'a str,
    /// The generated (commanded) blendshape trajectory.
    pub generated: &'a Trajectory,
    /// Timed syllables (empty when the trajectory came from a file).
    pub syllables: &'a [TimedSyllable],
    /// The audio's RMS envelope on the trajectory's frame grid.
    pub energy: Option<&'a [f64]>,
    /// The twin's run.
    pub sim: Option<&'a SimRun>,
    /// The capture.
    pub capture: Option<&'a CaptureTrack>,
    /// The metrics (their capture comparisons are recorded).
    pub metrics: &'a RunMetrics,
}

impl<'a> Sources<'a> {
    /// The sources of the recordings of a pipeline run named `name`.
    pub fn of_job(result: &'a JobResult, name: &'a str) -> Sources<'a> {
        Sources {
            name,
            generated: &result.generated.trajectory,
            syllables: &result.front.utterance.syllables,
            energy: result.energy.as_deref(),
            sim: result.sim.as_ref(),
            capture: result.capture.as_ref(),
            metrics: &result.metrics,
        }
    }
}

/// The owned parts of a [`RunRecord`].
#[derive(Debug, Clone)]
pub struct RecordData<'a> {
    sources: Sources<'a>,
    energy_times_s: Vec<f64>,
    energy: Vec<f64>,
    actuator_times_s: Vec<f64>,
    actuators: Vec<ActuatorSeries>,
    episodes: Vec<Episode>,
    mouth: Option<MouthAnimation<'a>>,
    metrics: Option<CaptureMetrics>,
}

/// A simulator point in the recordings' frame (see the module documentation).
fn to_recording_frame(p: [f64; 3]) -> Point3 {
    let [x, y, z] = p;
    [z as f32, x as f32, y as f32]
}

/// A simulator transform in the recordings' frame: with `P` the axis permutation of
/// [`to_recording_frame`], `P·(R·p + t) = (P·R·Pᵀ)·(P·p) + P·t`. `P·R·Pᵀ` is the rotation by the
/// same angle about the permuted axis, so the quaternion `(u, w)` becomes `(P·u, w)`.
fn to_recording_transform(iso: &Isometry) -> RigidTransform {
    let [x, y, z, w] = iso.rotation_xyzw;
    let [px, py, pz] = to_recording_frame([x, y, z]);
    RigidTransform {
        translation_m: to_recording_frame(iso.translation_m),
        rotation_xyzw: [px, py, pz, w as f32],
    }
}

impl<'a> RecordData<'a> {
    /// Gathers what the recorders need from `sources`.
    pub fn of(sources: Sources<'a>) -> RecordData<'a> {
        let trajectory = sources.generated;
        let energy = sources.energy.map(<[f64]>::to_vec).unwrap_or_default();
        let energy_times_s = (0..energy.len()).map(|i| trajectory.time_s(i)).collect();
        let (actuator_times_s, actuators, episodes, mouth) = match sources.sim {
            Some(run) => (
                run.frames.iter().map(|f| f.time_s).collect(),
                actuator_series(run),
                episodes(run),
                Some(mouth(run)),
            ),
            None => (Vec::new(), Vec::new(), Vec::new(), None),
        };
        let metrics = sources.capture.and_then(|capture| {
            let generated = sources.metrics.generated_vs_capture.as_ref()?;
            Some(CaptureMetrics {
                capture_source: capture.source.display().to_string(),
                generated: metric_set(generated),
                achieved: sources.metrics.achieved_vs_capture.as_ref().map(metric_set),
            })
        });
        RecordData {
            sources,
            energy_times_s,
            energy,
            actuator_times_s,
            actuators,
            episodes,
            mouth,
            metrics,
        }
    }

    /// The record, borrowing from `self`.
    pub fn record(&self) -> RunRecord<'_> {
        let s = &self.sources;
        RunRecord {
            name: s.name,
            generated: s.generated,
            achieved: s.sim.map(|run| &run.achieved),
            capture: s.capture.map(|c| &c.trajectory),
            syllables: s.syllables,
            energy: (!self.energy.is_empty()).then_some(Series {
                times_s: &self.energy_times_s,
                values: &self.energy,
            }),
            actuators: ActuatorTrack {
                times_s: &self.actuator_times_s,
                series: &self.actuators,
            },
            episodes: &self.episodes,
            mouth: self.mouth.as_ref(),
            metrics: self.metrics.as_ref(),
        }
    }
}

/// One series per actuator, transposed from the run's frames (every frame has every actuator,
/// in model order: the simulator's invariant; a shorter frame would leave a shorter series,
/// which the recorders' validation refuses).
fn actuator_series(run: &SimRun) -> Vec<ActuatorSeries> {
    let n = run.frames.len();
    let mut out: Vec<ActuatorSeries> = run
        .static_geometry
        .actuator_names
        .iter()
        .map(|name| ActuatorSeries {
            name: name.clone(),
            command_rad: Vec::with_capacity(n),
            position_rad: Vec::with_capacity(n),
            velocity_rad_s: Vec::with_capacity(n),
            torque_nm: Vec::with_capacity(n),
            torque_limit_nm: Vec::with_capacity(n),
            utilisation: Vec::with_capacity(n),
        })
        .collect();
    for (i, frame) in run.frames.iter().enumerate() {
        debug_assert_eq!(frame.actuators.len(), out.len(), "actuators in a frame");
        for (k, (series, a)) in out.iter_mut().zip(&frame.actuators).enumerate() {
            let command = run.frame_command(i, k);
            series
                .command_rad
                .push(command.map_or(f64::NAN, |c| c.command_rad));
            series.position_rad.push(a.position_rad);
            series.velocity_rad_s.push(a.velocity_rad_s);
            series.torque_nm.push(a.torque_nm);
            series.torque_limit_nm.push(a.torque_limit_nm);
            series.utilisation.push(a.utilisation);
        }
    }
    out
}

/// Every saturation episode of the run, in time order.
pub fn episodes(run: &SimRun) -> Vec<Episode> {
    let mut out = Vec::new();
    let mut push = |subject: &str, limit: Limit, list: &[SimEpisode]| {
        out.extend(list.iter().map(|e| Episode {
            start_s: e.start_s,
            end_s: e.end_s,
            subject: subject.to_string(),
            limit,
            peak: e.peak,
        }));
    };
    for a in &run.report.actuators {
        for (limit, list) in a.episodes.iter() {
            push(&a.name, limit, list);
        }
    }
    for c in &run.report.cables {
        for (limit, list) in c.episodes.iter() {
            push(&c.name, limit, list);
        }
    }
    out.sort_by(|a, b| {
        a.start_s
            .total_cmp(&b.start_s)
            .then_with(|| a.subject.cmp(&b.subject))
    });
    out
}

/// Frame `frame` of `run` as the recordings draw it (see the module documentation).
fn mouth_frame(run: &SimRun, frame: &sim::run::FrameRecord) -> MouthFrame {
    let g: &StaticGeometry = &run.static_geometry;
    let m = &frame.geometry;
    MouthFrame {
        time_s: frame.time_s,
        world_from_jaw: to_recording_transform(&m.world_from_jaw),
        anchors_m: m.anchors_m.iter().map(|p| to_recording_frame(*p)).collect(),
        cables: m
            .cables
            .iter()
            .zip(&frame.cables)
            .map(|(geometry, state)| CableState {
                routing_m: to_recording_frame(geometry.routing_point_m),
                tension_n: state.tension_n as f32,
                slack: state.flags[Limit::CableSlack],
            })
            .collect(),
        four_bar: Some(FourBar {
            horn_pivot_m: to_recording_frame(m.servo_position_m),
            horn_tip_m: to_recording_frame(m.horn_tip_m),
            rod_jaw_end_m: to_recording_frame(m.rod_jaw_end_m),
            jaw_hinge_m: to_recording_frame(g.hinge_position_m),
        }),
    }
}

/// The mouth of `run`, its frames made from the run's as the recorders read them (not copied).
fn mouth(run: &SimRun) -> MouthAnimation<'_> {
    let g: &StaticGeometry = &run.static_geometry;
    let make: MakeFrame<'_> = std::sync::Arc::new(move |i| {
        // `i` is below the count given with this maker; an empty frame otherwise.
        run.frames
            .get(i)
            .map_or_else(MouthFrame::default, |frame| mouth_frame(run, frame))
    });
    MouthAnimation {
        skull_outline_m: g
            .skull_outline_m
            .iter()
            .map(|p| to_recording_frame(*p))
            .collect(),
        jaw_outline_m: g
            .jaw_outline_m
            .iter()
            .map(|p| to_recording_frame(*p))
            .collect(),
        anchor_names: g.anchor_names.clone(),
        // Contours and cables index the anchors (validated with the model, and again by the
        // recorders).
        upper_contour: g.upper_contour.clone(),
        lower_contour: g.lower_contour.clone(),
        cables: g
            .cable_names
            .iter()
            .zip(&g.cable_max_tension_n)
            .zip(&g.cable_anchors)
            .zip(g.cable_routing_bodies.iter().zip(&g.cable_routing_points_m))
            .map(|(((name, max), &anchor), (body, point))| CableInfo {
                name: name.clone(),
                max_tension_n: *max as f32,
                anchor,
                routing_body: match body {
                    BodyId::Skull => RoutingBody::Skull,
                    BodyId::Jaw => RoutingBody::Jaw,
                },
                routing_point_m: to_recording_frame(*point),
            })
            .collect(),
        frames: Vec::new(),
        made: Some((run.frames.len(), make)),
    }
}

fn metric_set(c: &Comparison) -> MetricSet {
    let scores = |pcc: Option<f64>, rmse: f64, maj: f64| Scores {
        pcc: pcc.unwrap_or(f64::NAN),
        rmse,
        maj,
    };
    MetricSet {
        channels: c
            .active
            .channels
            .iter()
            .filter_map(|ch| c.channels.iter().find(|m| m.channel == *ch))
            .map(|m| {
                (
                    m.channel.arkit_name().to_string(),
                    scores(m.pcc, m.rmse, m.candidate_maj_per_s3),
                )
            })
            .collect(),
        mean: scores(
            c.active.mean_pcc,
            c.active.mean_rmse,
            c.active.candidate_maj_per_s3,
        ),
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// `iso · p` through the rotation matrix of the quaternion: a reference independent of
    /// the quaternion-product form the recordings use.
    fn transform(iso: &Isometry, p: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = iso.rotation_xyzw;
        let r = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        let row =
            |k: usize| r[k][0] * p[0] + r[k][1] * p[1] + r[k][2] * p[2] + iso.translation_m[k];
        [row(0), row(1), row(2)]
    }

    #[test]
    fn transform_rotates_then_translates() {
        // A quarter turn about z: x → y.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let iso = Isometry {
            translation_m: [1.0, 2.0, 3.0],
            rotation_xyzw: [0.0, 0.0, h, h],
        };
        let p = transform(&iso, [1.0, 0.0, 0.0]);
        for (a, b) in p.iter().zip([1.0, 3.0, 3.0]) {
            assert!((a - b).abs() < 1e-12, "{p:?}");
        }
        assert_eq!(
            transform(&Isometry::IDENTITY, [4.0, 5.0, 6.0]),
            [4.0, 5.0, 6.0]
        );
    }

    /// A unit quaternion from any non-zero vector of four (normalised here).
    fn unit(q: [f64; 4]) -> [f64; 4] {
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        q.map(|c| c / n)
    }

    proptest! {
        /// The jaw drawn by the recordings — the static outline in the recordings' frame, placed
        /// by the converted pose — is where the simulator has it, converted point by point.
        #[test]
        fn a_converted_pose_places_converted_points_where_the_simulator_has_them(
            q in prop::array::uniform4(-1.0f64..1.0)
                .prop_filter("a rotation", |q| q.iter().map(|c| c * c).sum::<f64>() > 1e-3),
            t in prop::array::uniform3(-0.2f64..0.2),
            p in prop::array::uniform3(-0.1f64..0.1),
        ) {
            let iso = Isometry { translation_m: t, rotation_xyzw: unit(q) };
            let expected = to_recording_frame(transform(&iso, p));
            let got = to_recording_transform(&iso).apply(to_recording_frame(p));
            for (g, e) in got.iter().zip(expected) {
                // f32 arithmetic on coordinates below 0.4 m: well under a micrometre.
                prop_assert!((g - e).abs() < 1e-6, "{got:?} vs {expected:?}");
            }
        }
    }

    #[test]
    fn the_frame_change_is_a_rotation() {
        // x left, y up, z forward → x forward, y left, z up.
        assert_eq!(to_recording_frame([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]);
        assert_eq!(to_recording_frame([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(to_recording_frame([0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]);
    }
}
