//! Execution: a 60 FPS blendshape trajectory → retargeted commands → the twin at the physics
//! rate → per-frame records, the report and the achieved blendshapes (the virtual face
//! capture of every frame, [`crate::capture`]).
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
use lipcore::retarget::{CommandTrajectory, Retargeting};
use lipcore::trajectory::Trajectory;

use crate::actuator::CommandLink;
use crate::capture::VirtualCapture;
use crate::config::SimConfig;
use crate::geometry::{MouthGeometry, StaticGeometry};
use crate::model::HeadModel;
use crate::report::{
    ActuatorPeaks, ActuatorReport, CableReport, Episode, EpisodeTracker, JawReport, Limit,
    LimitMap, Peak, REPORT_VERSION, SimReport, Subject, Tracking, lag_samples, longest,
};
use crate::twin::{SimError, Twin};

/// One actuator at one output frame: what the twin did. What it was asked is the run's
/// ([`SimRun::frame_command`]: kept once, in the commands, not in every frame).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ActuatorFrame {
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
    /// The cable flags (slack beyond its design slack, see `SimConfig::slack_margin_m`; above
    /// its maximum tension), each set when it was set at any step of the frame's window.
    #[serde(flatten)]
    pub flags: LimitMap<bool>,
}

impl CableFrame {
    /// Whether the cable carries at least `slack_tension_n` (the run's
    /// `config.slack_tension_n`): a bool per cable and frame is not worth its padding in a
    /// run's frames.
    pub fn taut(&self, slack_tension_n: f64) -> bool {
        self.tension_n >= slack_tension_n
    }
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
    /// The achieved blendshapes: what the virtual face capture ([`crate::capture`]) reads
    /// from the mouth's geometry at every frame, at the input's frame rate and start. (How well
    /// the servos tracked, W⁺ of their positions, is [`SimRun::tracked`].)
    pub achieved: Trajectory,
    /// Names, topology and fixed geometry the frames refer to.
    pub static_geometry: StaticGeometry,
    /// Each actuator's command range `[min, max]`, rad, model order: normalised command 0 and 1
    /// (see [`crate::model::Actuator::command_to_rad`]).
    pub command_ranges_rad: Vec<[f64; 2]>,
    /// The model's retargeting map, for [`SimRun::tracked`].
    pub retargeting: Retargeting,
}

/// What the trajectory asked of one actuator at one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameCommand {
    /// Retargeted command of this frame, normalised and clamped to [0, 1].
    pub command: f64,
    /// The same before the clamp.
    pub command_unclamped: f64,
    /// The command in radians (the host sends it `command_lead_s` before the frame's time).
    pub command_rad: f64,
}

impl SimRun {
    /// How well the servos tracked, in blendshapes: the least-squares inverse of W (the
    /// model's `inverse_ridge`) applied to every frame's achieved servo positions, at the run's
    /// frame rate and start (`tracked.csv`). It sees the servos only — a slack cable or an
    /// anchor dragged by its neighbours does not reach it; [`SimRun::achieved`], the virtual
    /// capture, is what the face did. Computed on demand, so a run does not hold it.
    pub fn tracked(&self) -> Result<Trajectory, SimError> {
        let mut tracked = Trajectory::new(self.achieved.frame_rate_hz);
        tracked.start_s = self.achieved.start_s;
        tracked.frames = (0..self.frames.len())
            .map(|i| self.tracked_pose(i))
            .collect::<Result<_, _>>()?;
        Ok(tracked)
    }

    /// Frame `i` of [`SimRun::tracked`] (a pose per frame, for a writer that streams it); the
    /// rest pose past the frames.
    pub fn tracked_pose(&self, i: usize) -> Result<Pose, SimError> {
        let Some(frame) = self.frames.get(i) else {
            return Ok(Pose::default());
        };
        let m: Vec<f64> = frame
            .actuators
            .iter()
            .zip(&self.command_ranges_rad)
            .map(|(af, [min, max])| (af.position_rad - min) / (max - min))
            .collect();
        Ok(self.retargeting.achieved_from_commands(&m)?)
    }

    /// Actuator `k`'s command at frame `i`; `None` past the frames or the actuators.
    pub fn frame_command(&self, i: usize, k: usize) -> Option<FrameCommand> {
        let frame = self.commands.frames.get(i)?;
        let &command = frame.values.get(k)?;
        let &range = self.command_ranges_rad.get(k)?;
        Some(FrameCommand {
            command,
            command_unclamped: frame.unclamped.get(k).copied()?,
            command_rad: crate::model::command_to_rad(range, command),
        })
    }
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
    // The settings' ranges before anything is allocated for the run.
    config.validate()?;
    let commands = model.retargeting().apply_trajectory(trajectory);
    execute(model, commands, config)
}

/// Runs already retargeted commands (normalised, one set per frame) on `model`.
///
/// The phases: check the commands; build the host's command signal; settle the twin on the
/// first frame; step through the run, recording every step into the statistics and the state
/// at each frame's step into a frame record; set the frames' window flags; estimate the
/// achieved blendshapes; summarise into the report.
pub fn simulate_commands(
    model: &HeadModel,
    commands: &CommandTrajectory,
    config: &SimConfig,
) -> Result<SimRun, SimError> {
    config.validate()?;
    execute(model, commands.clone(), config)
}

/// Frames the run hands to the camera's thread at once (two seconds at 60 FPS).
const CAPTURE_BATCH_FRAMES: usize = 120;

/// [`simulate_commands`] on commands it owns (and keeps in the run), with `config` validated
/// by the caller; the commands are checked here.
///
/// Two threads: this one steps the twin; the second measures the camera's reference poses
/// (three seconds of twin time, independent of the run) and then captures every frame's
/// geometry as the run hands it over, so the achieved blendshapes are ready when the last step
/// is. After the run, the actuators' reports (each one's lag search over its step traces) are
/// shared between the two. No result depends on which thread finishes first. Memory peaks at
/// the end of the run, with every frame record, the step traces and the achieved blendshapes
/// held, and two command traces rebuilt at once for the lag searches.
fn execute(
    model: &HeadModel,
    owned_commands: CommandTrajectory,
    config: &SimConfig,
) -> Result<SimRun, SimError> {
    check_commands(model, &owned_commands)?;
    let (achieved, stepped) = std::thread::scope(|scope| {
        let (to_camera, batches) = std::sync::mpsc::channel::<Vec<MouthGeometry>>();
        let camera = scope.spawn(|| {
            let camera = VirtualCapture::of(model)?;
            let mut achieved = Trajectory::new(owned_commands.frame_rate_hz);
            achieved.start_s = owned_commands.start_s;
            achieved.frames.reserve_exact(owned_commands.frames.len());
            for batch in batches {
                achieved
                    .frames
                    .extend(batch.iter().map(|g| camera.capture(g)));
            }
            Ok(achieved)
        });
        // The frames go over in batches: a hand-over per frame woke the camera's thread 60
        // times a simulated second, and the wake-ups cost the stepping thread 5 % of its time.
        // A send fails only when the camera's thread has stopped on an error, which its join
        // reports.
        let mut batch = Vec::with_capacity(CAPTURE_BATCH_FRAMES);
        let stepped = step_run(model, &owned_commands, config, |g| {
            batch.push(g.clone());
            if batch.len() == CAPTURE_BATCH_FRAMES {
                let full = std::mem::replace(&mut batch, Vec::with_capacity(CAPTURE_BATCH_FRAMES));
                let _ = to_camera.send(full);
            }
        });
        if !batch.is_empty() {
            let _ = to_camera.send(batch);
        }
        drop(to_camera);
        let achieved = camera.join().unwrap_or_else(|_| {
            Err(SimError::Capture(
                "the thread capturing the twin's frames panicked".into(),
            ))
        });
        (achieved, stepped)
    });
    // The capture's error first, as when the reference settled before the run's was looked at.
    let achieved = achieved?;
    let Stepped {
        mut act_stats,
        cable_stats,
        mut frames,
        jaw,
        grid,
        signal,
    } = stepped?;
    let commands = &owned_commands;
    set_frame_flags(&mut frames, &mut act_stats, &cable_stats, commands);
    let actuators = actuator_reports(model, config, &grid, &signal, act_stats);
    let cables = cable_reports(model, &grid, cable_stats);
    let report = SimReport {
        version: REPORT_VERSION,
        model: model.name().to_string(),
        step_hz: config.step_hz,
        frame_rate_hz: grid.fps,
        start_s: grid.start_s,
        duration_s: grid.duration_s,
        frames: grid.frame_count,
        steps: grid.total_steps,
        config: config.clone(),
        jaw,
        actuators,
        cables,
    };
    Ok(SimRun {
        report,
        frames,
        commands: owned_commands,
        achieved,
        static_geometry: StaticGeometry::of(model),
        command_ranges_rad: model
            .actuators()
            .iter()
            .map(|a| [a.command_min_rad, a.command_max_rad])
            .collect(),
        retargeting: model.retargeting().clone(),
    })
}

/// What stepping a run leaves: the statistics, the frame records and the timeline.
struct Stepped {
    act_stats: Vec<ActuatorStats>,
    cable_stats: Vec<CableStats>,
    frames: Vec<FrameRecord>,
    jaw: JawReport,
    grid: StepGrid,
    signal: HostSignal,
}

/// Settles the twin on the first frame, then steps through the run, recording every step into
/// the statistics and the state at each frame's step into a frame record.
fn step_run(
    model: &HeadModel,
    commands: &CommandTrajectory,
    config: &SimConfig,
    mut on_frame: impl FnMut(&MouthGeometry),
) -> Result<Stepped, SimError> {
    let mut twin = Twin::new(model, config)?;
    let signal = HostSignal::new(model, commands, config.interpolate_frames);
    let grid = StepGrid::new(commands, config);

    // Settle on the first frame's commands.
    let mut delivered: Vec<f64> = signal.tracks.iter().map(|t| t.at(grid.start_s)).collect();
    let settle_steps = (config.settle_s * config.step_hz).round() as u64;
    // A divergence's time on the run's timeline (the twin counts from its first settling step).
    let on_timeline = |e: SimError| match e {
        SimError::Diverged {
            time_s,
            body,
            problem,
        } => SimError::Diverged {
            time_s: grid.start_s + time_s - settle_steps as f64 / config.step_hz,
            body,
            problem,
        },
        other => other,
    };
    for _ in 0..settle_steps {
        twin.step(&delivered).map_err(on_timeline)?;
    }

    let mut recorder = Recorder::new(model, config, &grid);
    let links: Vec<CommandLink> = model.actuators().iter().map(CommandLink::of).collect();
    for n in 0..grid.total_steps {
        let t = grid.step_time_s(n);
        for ((d, link), track) in delivered.iter_mut().zip(&links).zip(&signal.tracks) {
            *d = track.at(link.sample_time_s(t, grid.start_s));
        }
        // State at t_n, for the frame due now (taken before the step changes it).
        let pending = grid
            .frame_due(recorder.frames.len(), n)
            .then(|| (twin.geometry(), twin.cable_states().to_vec()));
        recorder.jaw_angle(twin.jaw_angle_rad());
        twin.step(&delivered).map_err(on_timeline)?;
        recorder.step(n, t, &grid, &twin, &signal);
        if let Some((geometry, cables_now)) = pending {
            let recorded = recorder.frames.len();
            recorder.frame(&grid, &twin, commands, geometry, &cables_now);
            if let Some(frame) = recorder.frames.get(recorded) {
                on_frame(&frame.geometry);
            }
        }
    }
    let Recorder {
        act_stats,
        cable_stats,
        frames,
        jaw,
        ..
    } = recorder;
    Ok(Stepped {
        act_stats,
        cable_stats,
        frames,
        jaw,
        grid,
        signal,
    })
}

/// Rejects commands the run cannot execute: none, a bad frame rate, or a frame without one
/// command (clamped and unclamped, and its clamp flag) per actuator.
fn check_commands(model: &HeadModel, commands: &CommandTrajectory) -> Result<(), SimError> {
    let fps = commands.frame_rate_hz;
    if commands.frames.is_empty() {
        return Err(SimError::EmptyTrajectory);
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(SimError::BadFrameRate(fps));
    }
    let k = model.actuators().len();
    for f in &commands.frames {
        if let Some(&found) = [f.values.len(), f.unclamped.len(), f.clamped.len()]
            .iter()
            .find(|&&n| n != k)
        {
            return Err(SimError::CommandCount { expected: k, found });
        }
    }
    Ok(())
}

/// The run's timeline (see the module documentation): frames, steps and the frame windows.
struct StepGrid {
    start_s: f64,
    fps: f64,
    step_hz: f64,
    frame_count: usize,
    duration_s: f64,
    total_steps: u64,
    /// Flag episodes: gaps of at most this many steps are merged.
    merge_gap_steps: u64,
    /// The same in frames (the command clamp).
    merge_gap_frames: u64,
}

impl StepGrid {
    fn new(commands: &CommandTrajectory, config: &SimConfig) -> Self {
        let step_hz = config.step_hz;
        let fps = commands.frame_rate_hz;
        let frame_count = commands.frames.len();
        let duration_s = frame_count.saturating_sub(1) as f64 / fps;
        StepGrid {
            start_s: commands.start_s,
            fps,
            step_hz,
            frame_count,
            duration_s,
            total_steps: (duration_s * step_hz).round() as u64 + 1,
            merge_gap_steps: (config.episode_merge_gap_s * step_hz).round() as u64,
            merge_gap_frames: (config.episode_merge_gap_s * fps).round() as u64,
        }
    }

    /// The start of step `n` on the run's timeline, s.
    fn step_time_s(&self, n: u64) -> f64 {
        self.start_s + n as f64 / self.step_hz
    }

    /// True when frame `frame` (the next one not yet recorded) records the state at step `n`.
    fn frame_due(&self, frame: usize, n: u64) -> bool {
        frame < self.frame_count && ((frame as f64 / self.fps) * self.step_hz).round() as u64 == n
    }

    /// The frame whose window `[t_i − ½/fps, t_i + ½/fps)` contains step `n`'s start.
    fn window_of(&self, n: u64) -> usize {
        let t = n as f64 / self.step_hz;
        ((t * self.fps + 0.5).floor() as usize).min(self.frame_count - 1)
    }
}

/// The host's command signal, per actuator, in radians.
struct HostSignal {
    tracks: Vec<CommandTrack>,
}

/// One actuator's command signal: the trajectory's frames in radians, played `lead_s` ahead.
struct CommandTrack {
    /// The frames' commands, rad (never empty).
    rad: Vec<f64>,
    lead_s: f64,
    start_s: f64,
    fps: f64,
    interpolate: bool,
}

impl HostSignal {
    fn new(model: &HeadModel, commands: &CommandTrajectory, interpolate: bool) -> Self {
        let tracks = model
            .actuators()
            .iter()
            .enumerate()
            .map(|(i, a)| CommandTrack {
                rad: commands
                    .frames
                    .iter()
                    .flat_map(|c| c.values.get(i))
                    .map(|m| a.command_to_rad(*m))
                    .collect(),
                lead_s: a.command_lead_s,
                start_s: commands.start_s,
                fps: commands.frame_rate_hz,
                interpolate,
            })
            .collect();
        HostSignal { tracks }
    }
}

impl CommandTrack {
    /// The signal at host time `t`: the trajectory at `t + lead`, linearly interpolated between
    /// frames or held, the last frame beyond the end.
    fn at(&self, t: f64) -> f64 {
        let x = ((t + self.lead_s - self.start_s) * self.fps).max(0.0);
        let i = x.floor() as usize;
        let last = self.rad.len().saturating_sub(1);
        let frame = |j: usize| {
            let v = self.rad.get(j.min(last)).copied();
            debug_assert!(v.is_some(), "a command track is never empty");
            // NaN, not a plausible command: the twin refuses it.
            v.unwrap_or(f64::NAN)
        };
        if self.interpolate && i < last {
            let frac = x - i as f64;
            frame(i) * (1.0 - frac) + frame(i + 1) * frac
        } else {
            frame(i)
        }
    }
}

/// What a run accumulates step by step: statistics of every step and the frame records.
struct Recorder {
    act_stats: Vec<ActuatorStats>,
    cable_stats: Vec<CableStats>,
    frames: Vec<FrameRecord>,
    jaw: JawReport,
    slack_margin_m: f64,
}

impl Recorder {
    fn new(model: &HeadModel, config: &SimConfig, grid: &StepGrid) -> Self {
        Recorder {
            act_stats: model
                .actuators()
                .iter()
                .map(|_| {
                    ActuatorStats::new(
                        grid.merge_gap_steps,
                        grid.merge_gap_frames,
                        grid.total_steps as usize,
                    )
                })
                .collect(),
            cable_stats: model
                .cables()
                .iter()
                .map(|_| CableStats::new(grid.merge_gap_steps))
                .collect(),
            frames: Vec::with_capacity(grid.frame_count),
            jaw: JawReport {
                min_angle_rad: f64::INFINITY,
                max_angle_rad: f64::NEG_INFINITY,
            },
            slack_margin_m: config.slack_margin_m,
        }
    }

    fn jaw_angle(&mut self, angle_rad: f64) {
        self.jaw.min_angle_rad = self.jaw.min_angle_rad.min(angle_rad);
        self.jaw.max_angle_rad = self.jaw.max_angle_rad.max(angle_rad);
    }

    /// Records step `n` (starting at `t`), just taken.
    fn step(&mut self, n: u64, t: f64, grid: &StepGrid, twin: &Twin, signal: &HostSignal) {
        let window = grid.window_of(n);
        let model = twin.model();
        for (((stats, sample), a), track) in self
            .act_stats
            .iter_mut()
            .zip(twin.actuator_samples())
            .zip(model.actuators())
            .zip(&signal.tracks)
        {
            stats.record(n, t, track.at(t), sample, a);
            stats.window_flags(window, sample, a);
        }
        for (stats, (cable, state)) in self
            .cable_stats
            .iter_mut()
            .zip(model.cables().iter().zip(twin.cable_states()))
        {
            let excess = state.free_length_m - state.distance_m - cable.rest_slack_m.max(0.0);
            let flags = LimitMap::from_fn(Subject::Cable, |limit| match limit {
                Limit::CableSlack => (excess >= self.slack_margin_m, excess),
                Limit::CableOverTension => (state.tension_n > cable.max_tension_n, state.tension_n),
                Limit::Torque | Limit::Speed | Limit::Travel | Limit::CommandClamp => (false, 0.0),
            });
            stats.record(n, t, state.tension_n, &flags);
            stats.window(window, &flags);
        }
    }

    /// Records the next frame: the servos after the step, the mouth and cables before it.
    fn frame(
        &mut self,
        grid: &StepGrid,
        twin: &Twin,
        commands: &CommandTrajectory,
        geometry: MouthGeometry,
        cables_now: &[crate::twin::CableState],
    ) {
        let i = self.frames.len();
        if i >= commands.frames.len() {
            debug_assert!(false, "frame {i} is due but there is no such frame");
            return;
        }
        let actuators = twin
            .actuator_samples()
            .iter()
            .map(|s| ActuatorFrame {
                delivered_command_rad: s.command_rad,
                position_rad: s.position_rad,
                velocity_rad_s: s.velocity_rad_s,
                torque_nm: s.torque_nm,
                torque_limit_nm: s.torque_limit_nm,
                utilisation: s.utilisation,
                flags: LimitMap::from_fn(Subject::Actuator, |_| false),
            })
            .collect();
        let cables = cables_now
            .iter()
            .map(|c| CableFrame {
                tension_n: c.tension_n,
                free_length_m: c.free_length_m,
                flags: LimitMap::from_fn(Subject::Cable, |_| false),
            })
            .collect();
        self.frames.push(FrameRecord {
            time_s: grid.start_s + i as f64 / grid.fps,
            jaw_angle_rad: geometry.jaw_angle_rad,
            actuators,
            cables,
            geometry,
        });
    }
}

/// Sets each frame's flags: the step flags of its window; the command clamp is the frame's own.
fn set_frame_flags(
    frames: &mut [FrameRecord],
    act_stats: &mut [ActuatorStats],
    cable_stats: &[CableStats],
    commands: &CommandTrajectory,
) {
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
}

/// One report per actuator, model order.
fn actuator_reports(
    model: &HeadModel,
    config: &SimConfig,
    grid: &StepGrid,
    signal: &HostSignal,
    act_stats: Vec<ActuatorStats>,
) -> Vec<ActuatorReport> {
    let steps_f = grid.total_steps as f64;
    let lag_stride = ((config.step_hz / 250.0).round() as usize).max(1);
    let max_lag = (config.max_lag_s * config.step_hz).round() as usize;
    let period = 1.0 / config.step_hz;
    let frame_period = 1.0 / grid.fps;
    let items: Vec<_> = act_stats
        .into_iter()
        .zip(model.actuators())
        .zip(&signal.tracks)
        .collect();
    map_on_two(items, |((stats, a), track)| {
        // The command at every step, rebuilt exactly as the run sampled it (one actuator at
        // a time on each thread: keeping it from the run would double the traces' memory).
        let command_trace: Vec<f64> = (0..grid.total_steps)
            .map(|n| track.at(grid.step_time_s(n)))
            .collect();
        let lag = lag_samples(&command_trace, &stats.position_trace, max_lag, lag_stride);
        let range = a.command_max_rad - a.command_min_rad;
        let rms = (stats.sq_error / steps_f).sqrt();
        let (fractions, episodes, longest) = summarise(stats.flags, |limit| {
            if limit.per_frame() {
                (
                    grid.frame_count as f64,
                    grid.start_s - 0.5 * frame_period,
                    frame_period,
                )
            } else {
                (steps_f, grid.start_s, period)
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
}

/// `f` of every item, in the items' order: the first half on this thread, the second on another
/// (the actuators' lag searches are independent and about equally long). A panic of either
/// half is this thread's.
fn map_on_two<T: Send, U: Send>(mut items: Vec<T>, f: impl Fn(T) -> U + Sync) -> Vec<U> {
    let second = items.split_off(items.len() / 2);
    let f = &f;
    std::thread::scope(|scope| {
        let other = scope.spawn(move || second.into_iter().map(f).collect::<Vec<U>>());
        let mut out: Vec<U> = items.into_iter().map(f).collect();
        match other.join() {
            Ok(rest) => out.extend(rest),
            Err(panic) => std::panic::resume_unwind(panic),
        }
        out
    })
}

/// One report per cable, model order.
fn cable_reports(
    model: &HeadModel,
    grid: &StepGrid,
    cable_stats: Vec<CableStats>,
) -> Vec<CableReport> {
    let steps_f = grid.total_steps as f64;
    let period = 1.0 / grid.step_hz;
    cable_stats
        .into_iter()
        .zip(model.cables())
        .map(|(stats, c)| {
            let (fractions, episodes, longest) =
                summarise(stats.flags, |_| (steps_f, grid.start_s, period));
            CableReport {
                name: c.name.clone(),
                actuator: model
                    .actuators()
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
        .collect()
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
    /// The output position at every step, for the lag, in single precision (an hour at 1 kHz
    /// is 50 million samples; 6·10⁻⁸ rad of rounding moves a cross-correlation peak by nothing
    /// the report shows). The command at every step is rebuilt from the host signal instead.
    position_trace: Vec<f32>,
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
        self.position_trace.push(s.position_rad as f32);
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
