//! Execution: a 60 FPS blendshape trajectory → retargeted commands → the twin at the physics
//! rate → per-frame records, the report and the achieved-blendshape estimate.
//!
//! # Timeline
//! Frame `i` is at `t_i = start_s + i / frame_rate`. Before `start_s` the twin settles for
//! `config.settle_s` on the first frame's commands. Physics step `n` starts at
//! `t_n = start_s + n / step_hz`; the servos act during it on the commands their links deliver
//! at `t_n` (see [`crate::actuator::CommandLink`]). Frame `i` records the state at
//! `t_n` with `n = round((t_i − start_s)·step_hz)`, and its flags are set when the flag was set
//! at any step whose start lies within `[t_i − ½/fps, t_i + ½/fps)`, so no short saturation is
//! lost between frames. Time fractions, peaks, episodes, tracking and lag are computed from every
//! step, not from frames.
//!
//! The host's command signal is the retargeted trajectory in radians, linearly interpolated
//! between frames (`config.interpolate_frames`) or held, and played `command_lead_s` ahead
//! (each actuator's, see [`crate::model::Actuator::command_lead_s`]): at host time `t` it is
//! the trajectory at `t + lead` (the last frame beyond the end). Tracking error and lag
//! compare the output position with this signal at the same instant, so they include the
//! link's rate and latency as well as the servo's dynamics, and not the lead; the achieved
//! blendshapes, on the trajectory's own timeline, show the mouth with the lead.

use lipcore::blendshape::Pose;
use lipcore::retarget::CommandTrajectory;
use lipcore::trajectory::Trajectory;

use crate::actuator::CommandLink;
use crate::config::SimConfig;
use crate::geometry::{MouthGeometry, StaticGeometry};
use crate::model::HeadModel;
use crate::report::{
    ActuatorPeaks, ActuatorReport, CableReport, Episode, EpisodeTracker, JawReport, Limit,
    LimitMap, Peak, REPORT_VERSION, SimReport, Subject, Tracking, lag_samples, longest,
};
use crate::twin::{SimError, Twin};

/// One actuator at one output frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ActuatorFrame {
    /// Retargeted command of this frame, normalised and clamped to [0, 1].
    pub command: f64,
    /// The same before the clamp.
    pub command_unclamped: f64,
    /// The trajectory's command of this frame in radians (the host sends it
    /// `command_lead_s` before the frame's time).
    pub command_rad: f64,
    /// The command in effect at the servo at this instant (after rate and latency), rad.
    pub delivered_command_rad: f64,
    /// Output position, rad.
    pub position_rad: f64,
    /// Motor speed referred to the output, rad/s.
    pub velocity_rad_s: f64,
    /// Motor torque, N·m.
    pub torque_nm: f64,
    /// Torque available at this speed in the direction of the demand, N·m.
    pub torque_limit_nm: f64,
    /// `|τ| / τ_max(ω)`.
    pub utilisation: f64,
    /// The actuator flags: each set when it was set at any step of the frame's window; the
    /// command clamp when the retargeting clamped this frame's command.
    #[serde(flatten)]
    pub flags: LimitMap<bool>,
}

/// One cable at one output frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CableFrame {
    /// Tension, N.
    pub tension_n: f64,
    /// Free length set by the pulley, m.
    pub free_length_m: f64,
    /// Carries at least `config.slack_tension_n`.
    pub taut: bool,
    /// The cable flags (slack beyond its design slack, see `SimConfig::slack_margin_m`; above
    /// its maximum tension), each set when it was set at any step of the frame's window.
    #[serde(flatten)]
    pub flags: LimitMap<bool>,
}

/// Everything at one output frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrameRecord {
    /// Frame time, s.
    pub time_s: f64,
    /// Jaw angle, rad.
    pub jaw_angle_rad: f64,
    /// One per actuator.
    pub actuators: Vec<ActuatorFrame>,
    /// One per cable.
    pub cables: Vec<CableFrame>,
    /// The mouth for drawing.
    pub geometry: MouthGeometry,
}

/// The result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    /// The summary (what `sim.json` holds).
    pub report: SimReport,
    /// Per-frame records.
    pub frames: Vec<FrameRecord>,
    /// The retargeted commands of the input trajectory.
    pub commands: CommandTrajectory,
    /// The achieved-blendshape estimate: the least-squares inverse of W from the achieved
    /// actuator positions, at the input's frame rate and start.
    pub achieved: Trajectory,
    /// Names, topology and fixed geometry the frames refer to.
    pub static_geometry: StaticGeometry,
}

/// Runs `trajectory` on `model`.
pub fn simulate(
    model: &HeadModel,
    trajectory: &Trajectory,
    config: &SimConfig,
) -> Result<SimRun, SimError> {
    if trajectory.is_empty() {
        return Err(SimError::EmptyTrajectory);
    }
    if !(trajectory.frame_rate_hz.is_finite() && trajectory.frame_rate_hz > 0.0) {
        return Err(SimError::BadFrameRate(trajectory.frame_rate_hz));
    }
    let commands = model.retargeting().apply_trajectory(trajectory);
    simulate_commands(model, &commands, config)
}

/// Runs already retargeted commands (normalised, one set per frame) on `model`.
pub fn simulate_commands(
    model: &HeadModel,
    commands: &CommandTrajectory,
    config: &SimConfig,
) -> Result<SimRun, SimError> {
    let fps = commands.frame_rate_hz;
    if commands.frames.is_empty() {
        return Err(SimError::EmptyTrajectory);
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(SimError::BadFrameRate(fps));
    }
    let actuators = model.actuators();
    let k = actuators.len();
    for f in &commands.frames {
        if let Some(&found) = [f.values.len(), f.unclamped.len(), f.clamped.len()]
            .iter()
            .find(|&&n| n != k)
        {
            return Err(SimError::CommandCount { expected: k, found });
        }
    }
    let mut twin = Twin::new(model, config)?;
    let start_s = commands.start_s;
    let frame_count = commands.frames.len();
    let duration_s = (frame_count - 1) as f64 / fps;

    // Host command signal, radians, frame by frame.
    let frames_rad: Vec<Vec<f64>> = commands
        .frames
        .iter()
        .map(|c| {
            c.values
                .iter()
                .zip(actuators)
                .map(|(m, a)| a.command_to_rad(*m))
                .collect()
        })
        .collect();
    // Host command signal of each actuator at host time t: the trajectory at t + its lead.
    let leads: Vec<f64> = actuators.iter().map(|a| a.command_lead_s).collect();
    let signal = |t: f64, actuator: usize| -> f64 {
        let lead = leads.get(actuator).copied().unwrap_or(0.0);
        let x = ((t + lead - start_s) * fps).max(0.0);
        let i = x.floor() as usize;
        let at = |j: usize| {
            frames_rad
                .get(j.min(frame_count - 1))
                .and_then(|f| f.get(actuator))
                .copied()
                .unwrap_or(0.0)
        };
        if config.interpolate_frames && i + 1 < frame_count {
            let frac = x - i as f64;
            at(i) * (1.0 - frac) + at(i + 1) * frac
        } else {
            at(i)
        }
    };
    let links: Vec<CommandLink> = actuators.iter().map(CommandLink::of).collect();

    // Settle on the first frame's commands.
    let mut delivered = vec![0.0; k];
    for (d, i) in delivered.iter_mut().zip(0..) {
        *d = signal(start_s, i);
    }
    let settle_steps = (config.settle_s * config.step_hz).round() as u64;
    for _ in 0..settle_steps {
        twin.step(&delivered)?;
    }

    let last_step = ((duration_s) * config.step_hz).round() as u64;
    let total_steps = last_step + 1;
    let frame_step = |i: usize| ((i as f64 / fps) * config.step_hz).round() as u64;
    let window_of = |n: u64| -> usize {
        // The frame whose window [t_i − ½/fps, t_i + ½/fps) contains step n's start.
        let t = n as f64 / config.step_hz;
        ((t * fps + 0.5).floor() as usize).min(frame_count - 1)
    };
    let merge_gap = (config.episode_merge_gap_s * config.step_hz).round() as u64;
    let merge_gap_frames = (config.episode_merge_gap_s * fps).round() as u64;

    let mut act_stats: Vec<ActuatorStats> = (0..k)
        .map(|_| ActuatorStats::new(merge_gap, merge_gap_frames, total_steps as usize))
        .collect();
    let n_cables = model.cables().len();
    let mut cable_stats: Vec<CableStats> =
        (0..n_cables).map(|_| CableStats::new(merge_gap)).collect();
    let mut frames: Vec<FrameRecord> = Vec::with_capacity(frame_count);
    let mut jaw = JawReport {
        min_angle_rad: f64::INFINITY,
        max_angle_rad: f64::NEG_INFINITY,
    };
    let mut next_frame = 0usize;

    for n in 0..total_steps {
        let t = start_s + n as f64 / config.step_hz;
        for ((d, link), i) in delivered.iter_mut().zip(&links).zip(0..) {
            *d = signal(link.sample_time_s(t, start_s), i);
        }
        // State at t_n, for the frame due now (taken before the step changes it).
        let due = next_frame < frame_count && frame_step(next_frame) == n;
        let pending = if due {
            Some((twin.geometry(), twin.cable_states().to_vec()))
        } else {
            None
        };
        let jaw_angle = twin.jaw_angle_rad();
        jaw.min_angle_rad = jaw.min_angle_rad.min(jaw_angle);
        jaw.max_angle_rad = jaw.max_angle_rad.max(jaw_angle);

        twin.step(&delivered)?;

        let window = window_of(n);
        for (i, ((stats, sample), a)) in act_stats
            .iter_mut()
            .zip(twin.actuator_samples())
            .zip(actuators)
            .enumerate()
        {
            let command = signal(t, i);
            stats.record(n, t, command, sample, a);
            stats.window_flags(window, sample, a);
        }
        for (stats, (cable, state)) in cable_stats
            .iter_mut()
            .zip(model.cables().iter().zip(twin.cable_states()))
        {
            let excess = state.free_length_m - state.distance_m - cable.rest_slack_m.max(0.0);
            let flags = LimitMap::from_fn(Subject::Cable, |limit| match limit {
                Limit::CableSlack => (excess >= config.slack_margin_m, excess),
                Limit::CableOverTension => (state.tension_n > cable.max_tension_n, state.tension_n),
                Limit::Torque | Limit::Speed | Limit::Travel | Limit::CommandClamp => (false, 0.0),
            });
            stats.record(n, t, state.tension_n, &flags);
            stats.window(window, &flags);
        }

        if let Some((geometry, cables_now)) = pending {
            let i = next_frame;
            let frame_commands = commands.frames.get(i);
            let actuator_frames = twin
                .actuator_samples()
                .iter()
                .enumerate()
                .map(|(a, s)| ActuatorFrame {
                    command: frame_commands
                        .and_then(|c| c.values.get(a))
                        .copied()
                        .unwrap_or(0.0),
                    command_unclamped: frame_commands
                        .and_then(|c| c.unclamped.get(a))
                        .copied()
                        .unwrap_or(0.0),
                    command_rad: frames_rad
                        .get(i)
                        .and_then(|f| f.get(a))
                        .copied()
                        .unwrap_or(0.0),
                    delivered_command_rad: s.command_rad,
                    position_rad: s.position_rad,
                    velocity_rad_s: s.velocity_rad_s,
                    torque_nm: s.torque_nm,
                    torque_limit_nm: s.torque_limit_nm,
                    utilisation: s.utilisation,
                    flags: LimitMap::from_fn(Subject::Actuator, |_| false),
                })
                .collect();
            let cable_frames = cables_now
                .iter()
                .map(|c| CableFrame {
                    tension_n: c.tension_n,
                    free_length_m: c.free_length_m,
                    taut: c.tension_n >= config.slack_tension_n,
                    flags: LimitMap::from_fn(Subject::Cable, |_| false),
                })
                .collect();
            frames.push(FrameRecord {
                time_s: start_s + i as f64 / fps,
                jaw_angle_rad: geometry.jaw_angle_rad,
                actuators: actuator_frames,
                cables: cable_frames,
                geometry,
            });
            next_frame += 1;
        }
    }

    // Window flags onto frames; the command clamp is the frame's own.
    for (a, stats) in act_stats.iter_mut().enumerate() {
        stats.record_clamps(a, commands);
        for ((frame, flags), clamps) in frames
            .iter_mut()
            .zip(&stats.frame_flags)
            .zip(&commands.frames)
        {
            if let (Some(af), Some(&clamped)) = (frame.actuators.get_mut(a), clamps.clamped.get(a))
            {
                af.flags = *flags;
                af.flags[Limit::CommandClamp] = clamped;
            }
        }
    }
    for (c, stats) in cable_stats.iter().enumerate() {
        for (frame, flags) in frames.iter_mut().zip(&stats.frame_flags) {
            if let Some(cf) = frame.cables.get_mut(c) {
                cf.flags = *flags;
            }
        }
    }

    // Achieved blendshapes from achieved positions.
    let mut achieved = Trajectory::new(fps);
    achieved.start_s = start_s;
    let retargeting = model.retargeting();
    let mut m = vec![0.0; k];
    for frame in &frames {
        for ((slot, af), a) in m.iter_mut().zip(&frame.actuators).zip(actuators) {
            *slot = a.rad_to_command(af.position_rad);
        }
        achieved
            .frames
            .push(retargeting.achieved_from_commands(&m).unwrap_or(Pose::ZERO));
    }

    // Report.
    let steps_f = total_steps as f64;
    let lag_stride = ((config.step_hz / 250.0).round() as usize).max(1);
    let max_lag = (config.max_lag_s * config.step_hz).round() as usize;
    let period = 1.0 / config.step_hz;
    let frame_period = 1.0 / fps;
    let actuator_reports = act_stats
        .into_iter()
        .zip(actuators)
        .map(|(stats, a)| {
            let lag = lag_samples(
                &stats.command_trace,
                &stats.position_trace,
                max_lag,
                lag_stride,
            );
            let range = a.command_max_rad - a.command_min_rad;
            let rms = (stats.sq_error / steps_f).sqrt();
            let (fractions, episodes, longest) = summarise(stats.flags, |limit| {
                if limit.per_frame() {
                    (
                        frame_count as f64,
                        start_s - 0.5 * frame_period,
                        frame_period,
                    )
                } else {
                    (steps_f, start_s, period)
                }
            });
            ActuatorReport {
                name: a.name.clone(),
                command_lead_s: a.command_lead_s,
                fractions,
                peaks: stats.peaks,
                tracking: Tracking {
                    rms_error_rad: rms,
                    rms_error_normalised: rms / range,
                    lag_ms: lag.map(|(l, _)| l * 1000.0 / config.step_hz),
                    lag_correlation: lag.map(|(_, c)| c),
                },
                episodes,
                longest,
            }
        })
        .collect();
    let cable_reports = cable_stats
        .into_iter()
        .zip(model.cables())
        .map(|(stats, c)| {
            let (fractions, episodes, longest) =
                summarise(stats.flags, |_| (steps_f, start_s, period));
            CableReport {
                name: c.name.clone(),
                actuator: actuators
                    .get(c.actuator)
                    .map_or_else(String::new, |a| a.name.clone()),
                anchor: model
                    .anchors()
                    .get(c.anchor)
                    .map_or_else(String::new, |a| a.name.clone()),
                max_tension_n: c.max_tension_n,
                fractions,
                peak_tension: stats.peak,
                mean_tension_n: stats.sum_tension / steps_f,
                episodes,
                longest,
            }
        })
        .collect();
    let report = SimReport {
        version: REPORT_VERSION,
        model: model.name().to_string(),
        step_hz: config.step_hz,
        frame_rate_hz: fps,
        start_s,
        duration_s,
        frames: frame_count,
        steps: total_steps,
        config: config.clone(),
        jaw,
        actuators: actuator_reports,
        cables: cable_reports,
    };
    Ok(SimRun {
        report,
        frames,
        commands: commands.clone(),
        achieved,
        static_geometry: StaticGeometry::of(model),
    })
}

/// Per flag: the fraction of its samples that were flagged, its episodes and the longest;
/// `sampling(limit)` gives the flag's sample count, its first sample's start and its sample
/// period, s.
fn summarise(
    mut trackers: LimitMap<EpisodeTracker>,
    sampling: impl Fn(Limit) -> (f64, f64, f64),
) -> (
    LimitMap<f64>,
    LimitMap<Vec<Episode>>,
    LimitMap<Option<Episode>>,
) {
    let fractions = trackers.map(|l, t| t.count() as f64 / sampling(l).0);
    let episodes = LimitMap::from_fn(trackers.subject(), |l| {
        let (_, origin_s, period_s) = sampling(l);
        std::mem::take(&mut trackers[l]).finish(origin_s, period_s)
    });
    let longest = episodes.map(|_, e| longest(e));
    (fractions, episodes, longest)
}

struct ActuatorStats {
    flags: LimitMap<EpisodeTracker>,
    peaks: ActuatorPeaks,
    sq_error: f64,
    command_trace: Vec<f64>,
    position_trace: Vec<f64>,
    /// Per frame: the step flags within its window.
    frame_flags: Vec<LimitMap<bool>>,
}

impl ActuatorStats {
    fn new(merge_gap: u64, merge_gap_frames: u64, steps: usize) -> Self {
        ActuatorStats {
            flags: LimitMap::from_fn(Subject::Actuator, |l| {
                EpisodeTracker::new(if l.per_frame() {
                    merge_gap_frames
                } else {
                    merge_gap
                })
            }),
            peaks: ActuatorPeaks::default(),
            sq_error: 0.0,
            command_trace: Vec::with_capacity(steps),
            position_trace: Vec::with_capacity(steps),
            frame_flags: Vec::new(),
        }
    }

    /// Whether `limit` is set at this step and the value its episode's peak is taken of (see
    /// [`Limit`]); `None` for a flag not evaluated per step.
    fn step_flag(
        limit: Limit,
        s: &crate::actuator::ServoSample,
        a: &crate::model::Actuator,
    ) -> Option<(bool, f64)> {
        let f = s.flags;
        match limit {
            Limit::Torque => Some((f.torque_saturated, s.torque_demand_nm.abs())),
            Limit::Speed => Some((f.speed_saturated, s.velocity_rad_s.abs())),
            Limit::Travel => {
                let overtravel = (s.position_rad - a.travel_max_rad)
                    .max(a.travel_min_rad - s.position_rad)
                    .max(0.0);
                Some((f.travel_limit, overtravel))
            }
            Limit::CommandClamp | Limit::CableSlack | Limit::CableOverTension => None,
        }
    }

    fn record(
        &mut self,
        n: u64,
        t: f64,
        command_rad: f64,
        s: &crate::actuator::ServoSample,
        a: &crate::model::Actuator,
    ) {
        for (limit, stats) in self.flags.iter_mut() {
            if let Some((set, value)) = Self::step_flag(limit, s, a) {
                stats.record(n, set, value);
            }
        }
        let bump = |p: &mut Peak, v: f64| {
            if v > p.value {
                *p = Peak {
                    value: v,
                    time_s: t,
                };
            }
        };
        bump(&mut self.peaks.torque_nm, s.torque_nm.abs());
        bump(&mut self.peaks.utilisation, s.utilisation);
        bump(&mut self.peaks.speed_rad_s, s.velocity_rad_s.abs());
        let error = command_rad - s.position_rad;
        bump(&mut self.peaks.tracking_error_rad, error.abs());
        self.sq_error += error * error;
        self.command_trace.push(command_rad);
        self.position_trace.push(s.position_rad);
    }

    fn window_flags(
        &mut self,
        window: usize,
        s: &crate::actuator::ServoSample,
        a: &crate::model::Actuator,
    ) {
        while self.frame_flags.len() <= window {
            self.frame_flags
                .push(LimitMap::from_fn(Subject::Actuator, |_| false));
        }
        if let Some(slot) = self.frame_flags.get_mut(window) {
            for (limit, flag) in slot.iter_mut() {
                if let Some((set, _)) = Self::step_flag(limit, s, a) {
                    *flag |= set;
                }
            }
        }
    }

    /// The per-frame flags of actuator `a`: the command clamp of every frame.
    fn record_clamps(&mut self, a: usize, commands: &CommandTrajectory) {
        let tracker = &mut self.flags[Limit::CommandClamp];
        for (f, frame) in commands.frames.iter().enumerate() {
            let (clamped, excess) = match (
                frame.clamped.get(a),
                frame.unclamped.get(a),
                frame.values.get(a),
            ) {
                (Some(&c), Some(u), Some(v)) => (c, (u - v).abs()),
                _ => (false, 0.0),
            };
            tracker.record(f as u64, clamped, excess);
        }
    }
}

struct CableStats {
    flags: LimitMap<EpisodeTracker>,
    peak: Peak,
    sum_tension: f64,
    frame_flags: Vec<LimitMap<bool>>,
}

impl CableStats {
    fn new(merge_gap: u64) -> Self {
        CableStats {
            flags: LimitMap::from_fn(Subject::Cable, |_| EpisodeTracker::new(merge_gap)),
            peak: Peak::default(),
            sum_tension: 0.0,
            frame_flags: Vec::new(),
        }
    }

    /// Records step `n` at time `t`: `flags` holds each flag with its peak value.
    fn record(&mut self, n: u64, t: f64, tension: f64, flags: &LimitMap<(bool, f64)>) {
        for ((_, stats), (_, &(set, value))) in self.flags.iter_mut().zip(flags.iter()) {
            stats.record(n, set, value);
        }
        self.sum_tension += tension;
        if tension > self.peak.value {
            self.peak = Peak {
                value: tension,
                time_s: t,
            };
        }
    }

    fn window(&mut self, window: usize, flags: &LimitMap<(bool, f64)>) {
        while self.frame_flags.len() <= window {
            self.frame_flags
                .push(LimitMap::from_fn(Subject::Cable, |_| false));
        }
        if let Some(slot) = self.frame_flags.get_mut(window) {
            for ((_, flag), (_, &(set, _))) in slot.iter_mut().zip(flags.iter()) {
                *flag |= set;
            }
        }
    }
}
