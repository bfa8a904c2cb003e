//! The physical twin: a rapier3d world of the jaw linkage and the lip anchors, driven by the
//! servo models of [`crate::actuator`], stepped at a fixed rate (default 1 kHz, one substep of
//! 8 projected Gauss–Seidel iterations: `SimConfig::pgs_iterations` says why).
//!
//! # What is in rapier, and why so
//! Every choice below was measured on rapier 0.36.1; `tests/rapier_probe.rs` keeps the probes.
//! - **Skull**: a fixed body (the world frame), and a second fixed body at the same frame for
//!   the sheath exits on the skull. The skull is the root of the hinges' multibody, and rapier
//!   solves every joint that touches a multibody link in its generic (multibody) path; the
//!   cables from a fixed body outside the multibody take its plain one-body path, the same rows
//!   solved faster (a bare step of head14 12.1 → 11.4 µs: medians of 8 interleaved runs of
//!   `benches/twin.rs` `twin_step_x1000` of both builds). Only the rod and the cables routed on
//!   the jaw remain generic.
//! - **Jaw**: a dynamic body on a revolute hinge at the TMJ, with the model's mass, centre of
//!   mass and inertia (plus half the rod's mass at the rod end).
//! - **Jaw servo horn**: a dynamic body on a revolute joint to the skull carrying the horn's own
//!   inertia plus the motor's reflected to the output (`J·N²`, 5e-4 kg·m² — the dominant
//!   inertia), plus half the rod's mass at the rod end. The servo's torque (loop torque after the
//!   envelope, hard stops, gearbox friction) is applied to it with `add_torque`, so every torque
//!   is one the actuator model computed. Rapier's joint motors are not used: impulse-joint
//!   motors hold a load off the hinge with a fraction of their stiffness (and the default
//!   `AccelerationBased` model is not in N·m/rad at all), multibody motors report no impulse.
//! - **Both hinges are multibody (reduced-coordinate) joints**, rooted at the skull, so they are
//!   exact; only the rod closes the loop as a constraint. With impulse-joint hinges the
//!   projected Gauss–Seidel solver left the loop stretched by 0.4 mm under the jaw's weight at
//!   one substep (0.03 mm at four), a spurious 16 Hz spring in the speech band; with multibody
//!   hinges the stretch is below 1 µm at one substep. Rapier's default damping of multibody
//!   DOFs (0.1 N·m·s/rad each) is removed: it had capped the jaw servo at 3.1 rad/s under stall
//!   torque. At one substep the rod couples the jaw's inertia into the horn ≈ 40 % light (the
//!   servo-side total, dominated by the rotor, ≈ 8 % light), converging as 1/substeps
//!   (`tests/servo_dynamics.rs`).
//! - **Rod**: massless (its 3 g lumped half at each end — a rod body between the 1.5 kg
//!   effective horn tip and the jaw is a mass ratio the solver does not converge on): a
//!   distance constraint between the horn attachment and the jaw attachment, ball joints at both
//!   ends. It is a generic joint with one limited linear axis (y of its frame on the horn) that is
//!   re-aligned with the rod before every step, `(q − p)·u ∈ [L − δ, L + δ]` with `u` the
//!   current rod direction: the distance constraint linearised at the step's start (its error
//!   term is exactly `|q − p| − L`). Rapier's own rope joint limits only the maximum distance
//!   (`FIXME: handle min limit too`), so the rod could buckle when it pushes. The jaw servo's
//!   gearbox play is the rod's clearance `±δ = ±(backlash/2)·|∂p/∂θ · u|` at rest (the horn
//!   and motor are one rigid body), so the jaw rattles within the play when its load reverses.
//!   The rod is given a 500 Hz constraint frequency (`SimConfig::rod_constraint_hz`, which
//!   documents why) instead of rapier's 1 MHz.
//! - **Lip anchors**: dynamic point masses (rotations locked; no colliders — mass properties
//!   are set explicitly). The skin springs (to the rest point on the skull or jaw, and between
//!   neighbours along the contours, damped along the spring) are computed here each step and
//!   applied as equal and opposite forces (on the jaw too, for lower-lip anchors). Explicit
//!   springs are stable with a wide margin at 1 kHz (ω·dt ≈ 0.26 for the stiffest anchor; checked
//!   for every model at start) and cost nothing in the solver, where 24 spring joints would add
//!   24 rows. Rest points are offset by `m·g/k` so that an anchor sits at its rest position
//!   under gravity (the skin is moulded pre-loaded).
//! - **Cables**: tension-only distance constraints between the routing point's body (skull or
//!   jaw) and the anchor, built like the rod: one limited axis along the cable, re-aligned each
//!   step, with limits `[−1 m, L_free]` and `L_free = L_rest − r·θ` set from the pulley angle. So
//!   slack is possible and detected (a slack cable has no active row and transmits nothing).
//!   Tension is the limit impulse over the substep length, reported as its mean over
//!   [`TENSION_WINDOW_S`] (see there why); its per-step reaction `−T·r` loads the
//!   pulley's servo at the next step. Rapier's rope joint is not used: in a world that contains a
//!   multibody, rope joints lose their coupled axes and act as a limit on the routing frame's x
//!   axis alone (anchors were thrown 3 mm per step at the maximum corrective velocity).
//!   Contact with a limit is tracked so that a body held against it does not chatter (see
//!   `DistanceLink`).
//! - **Lip servos**: integrated here as one-DOF rotors (see [`crate::actuator::CableServo`]):
//!   exact, and cheaper than 13 more bodies and joints.
//!
//! Runs are deterministic: rapier is built without its `parallel` feature, the step order is
//! fixed, and nothing depends on time or addresses.

use rapier3d::prelude::{
    CCDSolver, ColliderSet, DefaultBroadPhase, GenericJointBuilder, ImpulseJointHandle,
    ImpulseJointSet, IntegrationParameters, IslandManager, JointAxesMask, JointAxis,
    MassProperties, MultibodyJointSet, NarrowPhase, PhysicsPipeline, RevoluteJointBuilder,
    RigidBodyBuilder, RigidBodyHandle, RigidBodySet, SoftBodySet, SpringCoefficients,
};

use crate::actuator::{CableServo, ServoController, ServoSample};
use crate::config::{ConfigError, SimConfig};
use crate::fourbar::Vec3;
use crate::geometry::{CableGeometry, Isometry, MouthGeometry, arr};
use crate::model::{BodyId, HeadModel, MIN_FREE_CABLE_LENGTH_M};

type GVec = rapier3d::math::Vector;

fn g(v: &Vec3) -> GVec {
    GVec::new(v.x as f32, v.y as f32, v.z as f32)
}

fn n(v: GVec) -> Vec3 {
    Vec3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// Why a twin cannot be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A setting is out of range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The physics rate cannot resolve a mode of the model.
    #[error(
        "step_hz = {step_hz} is too coarse for {part}: its {mode} ({rate:.0} per s) needs \
         step_hz ≥ {needed_hz:.0}"
    )]
    StepTooCoarse {
        /// Configured rate.
        step_hz: f64,
        /// The model part (`anchors[3] `upper_center``).
        part: String,
        /// Which mode.
        mode: &'static str,
        /// The mode's rate (rad/s, or 1/s for damping).
        rate: f64,
        /// The smallest acceptable rate.
        needed_hz: f64,
    },
    /// `step` was given the wrong number of commands.
    #[error("expected {expected} commands (one per actuator), got {found}")]
    CommandCount {
        /// Actuators.
        expected: usize,
        /// Commands given.
        found: usize,
    },
    /// A command is not finite.
    #[error("command for actuator `{actuator}` is not finite ({value})")]
    NonFiniteCommand {
        /// Actuator name.
        actuator: String,
        /// The value.
        value: f64,
    },
    /// The state left every physical bound (see [`Twin::step`]): a non-finite value, a speed
    /// or a distance no mouth reaches, a servo beyond its travel by more than its hard stops
    /// allow. An unstable model or step, never a result.
    #[error("the simulation diverged at t = {time_s:.4} s: {body}: {problem}")]
    Diverged {
        /// Time of the step, s: on the run's timeline in [`crate::run`]'s results (negative
        /// while settling before the first frame), since the twin was built in
        /// [`Twin::step`]'s.
        time_s: f64,
        /// Which body (`the jaw`, ``anchor `upper_center` ``, ``actuator `jaw` ``).
        body: String,
        /// What is wrong, with the value and the bound.
        problem: String,
    },
    /// There is nothing to simulate.
    #[error("the trajectory has no frames")]
    EmptyTrajectory,
    /// The trajectory's frame rate is not positive and finite.
    #[error("the trajectory's frame rate {0} Hz is not positive and finite")]
    BadFrameRate(f64),
    /// The achieved-blendshape estimate could not be made.
    #[error("achieved blendshapes: {0}")]
    Retarget(#[from] lipcore::retarget::RetargetError),
    /// The virtual face capture cannot measure the model's mouth.
    #[error("the virtual face capture cannot measure the model: {0}")]
    Capture(String),
}

/// A cable's state after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CableState {
    /// Tension, N (0 when slack).
    pub tension_n: f64,
    /// Maximum free length set from the pulley, m.
    pub free_length_m: f64,
    /// Current distance from routing point to anchor, m.
    pub distance_m: f64,
}

struct SkinRest {
    body: BodyId,
    /// Rest point in the body's frame (= skull frame at rest), gravity-compensated.
    point: Vec3,
    stiffness: f64,
    damping: f64,
}

struct NeighbourSpring {
    a: usize,
    b: usize,
    rest_length_m: f64,
    stiffness: f64,
    damping: f64,
}

/// The twin of one head model: the rapier world, the mechanism's handles in it, the skin, the
/// servos and the cables' states.
pub struct Twin {
    world: World,
    mechanism: Mechanism,
    skin: Skin,
    servos: Servos,
    model: HeadModel,
    cables: Vec<CableState>,
    dt_s: f64,
    dt_substep_s: f64,
    steps: u64,
    /// One per cable: the reported tension's averaging window.
    tension_windows: Vec<TensionWindow>,
}

/// How long a cable's reported tension is averaged over, s: the bandwidth of a load cell,
/// 1 kHz. A cable is an inextensible constraint, so when it snaps taut (or a skin force jerks
/// it) its force is an impulse over a single step, whose peak grows as the step shrinks (×20
/// from 1 to 20 kHz) while the impulse converges; the mean over a fixed window converges with
/// the impulse. At the default 1 kHz the window is the step itself. The servo's load is the
/// per-step force (momentum is exact); only the reported tension (`CableState::tension_n`, and
/// with it the over-tension flag and the peaks) is averaged.
pub const TENSION_WINDOW_S: f64 = 1e-3;

/// The mean of a cable's last per-step forces over [`TENSION_WINDOW_S`].
#[derive(Debug, Clone)]
struct TensionWindow {
    forces_n: Vec<f64>,
    next: usize,
}

impl TensionWindow {
    /// A window of `steps` steps (at least one).
    fn new(steps: usize) -> Self {
        TensionWindow {
            forces_n: vec![0.0; steps.max(1)],
            next: 0,
        }
    }

    /// Adds the force of the step just taken, N; returns the mean over the window.
    fn push(&mut self, force_n: f64) -> f64 {
        if let Some(slot) = self.forces_n.get_mut(self.next) {
            *slot = force_n;
        }
        self.next = (self.next + 1) % self.forces_n.len();
        if self.forces_n.len() == 1 {
            force_n
        } else {
            self.forces_n.iter().sum::<f64>() / self.forces_n.len() as f64
        }
    }
}

/// The rapier side: the pipeline, its parameters and every set it steps.
struct World {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: GVec,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

impl World {
    /// One rapier step.
    fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}

/// The mechanism in the world: its bodies and its distance constraints.
struct Mechanism {
    jaw: RigidBodyHandle,
    horn: RigidBodyHandle,
    /// One per anchor, model order.
    anchor_bodies: Vec<RigidBodyHandle>,
    rod: DistanceLink,
    rod_limits: [f32; 2],
    /// One per cable, model order.
    links: Vec<DistanceLink>,
    /// The hinge axis (jaw and horn), skull frame.
    axis: Vec3,
}

/// The skin: each anchor's spring to its rest point and the springs between neighbours, with
/// the force on each anchor (recomputed every step).
struct Skin {
    rest: Vec<SkinRest>,
    neighbours: Vec<NeighbourSpring>,
    forces: Vec<Vec3>,
}

/// The servo models and what they exchange with the world each step.
struct Servos {
    jaw_index: usize,
    jaw: ServoController,
    /// One per actuator; `None` for the jaw's.
    cables: Vec<Option<CableServo>>,
    samples: Vec<ServoSample>,
    /// Each servo's load from its cables' tensions of the last step, N·m.
    loads_nm: Vec<f64>,
}

impl std::fmt::Debug for Twin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Twin")
            .field("model", &self.model.name())
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

/// A joint frame whose y axis points along `along` (a unit vector in the body's frame): the
/// frame of the distance constraints of the rod and the cables (see the module documentation).
fn y_along(along: GVec) -> rapier3d::math::Rotation {
    rapier3d::math::Rotation::from_rotation_arc(GVec::Y, along)
}

/// How close to a limit a distance constraint counts as in contact, m.
const CONTACT_TOLERANCE_M: f32 = 2e-6;

/// How far inside the current distance a held limit is set, m: enough to be past any f32
/// round-off of the distance (≈ 4 nm at 30 mm), so rapier sees the limit as reached.
const HOLD_MARGIN_M: f32 = 2e-8;

/// A distance constraint between a point on body 1 and body 2's anchor with an allowed range
/// `[lo, hi]`: the rod (two-sided, `lo ≈ hi`) and every cable (`lo` = [`NO_MIN_M`]). Its one
/// limited axis (y of its frame on body 1) is re-aligned with the link before every step.
///
/// Rapier enables a (non-coupled) limit row only while the distance is at or beyond the limit,
/// with no speculative margin, so a body pressed against a limit by an explicit force (an
/// anchor held by its cable against the skin, the jaw hanging on the rod) chatters: the row
/// holds it, round-off leaves it a hair inside, the row is off for a step and the force throws
/// the body 0.1 mm out, the row pulls it back — a period-3 cycle whose tension samples read
/// 0, 2× and 1× the true value, and which biased the static torque through the rod by 1–2 %.
/// So a limit within [`CONTACT_TOLERANCE_M`] of the current distance is *held*: moved to just
/// inside the current distance (so the row is on) with the row's position correction switched
/// off (so it does not creep); it keeps the distance from growing (or shrinking) and can still
/// only pull (or only push), so a cable stays tension-only. A limit violated by more than the
/// tolerance (a servo winding in) is left where it is, with the joint's normal correction.
/// (Locking the axis instead would change the joint's row layout between steps, which panics
/// rapier 0.36 for joints on multibody links.)
#[derive(Debug, Clone, Copy)]
struct DistanceLink {
    joint: ImpulseJointHandle,
    /// Position correction when not holding.
    softness: SpringCoefficients<f32>,
}

impl DistanceLink {
    /// Force carried during the last step, N: positive pulls the ends together.
    fn force_n(&self, joints: &ImpulseJointSet, dt_substep_s: f64) -> f64 {
        let impulse = joints
            .get(self.joint)
            .and_then(|j| j.data.limits(JointAxis::LinY))
            .map_or(0.0, |l| l.impulse);
        f64::from(impulse) / dt_substep_s
    }

    /// Sets the constraint up for the coming step, the link now `distance` long, pointing
    /// `along_local1` (unit, body 1's frame).
    fn prepare(
        &self,
        joints: &mut ImpulseJointSet,
        distance: f32,
        [lo, hi]: [f32; 2],
        along_local1: GVec,
    ) {
        let mut held = false;
        let hi = if distance >= hi - CONTACT_TOLERANCE_M && distance <= hi + CONTACT_TOLERANCE_M {
            held = true;
            distance - HOLD_MARGIN_M
        } else {
            hi
        };
        let lo = if distance <= lo + CONTACT_TOLERANCE_M && distance >= lo - CONTACT_TOLERANCE_M {
            held = true;
            distance + HOLD_MARGIN_M
        } else {
            lo
        };
        let Some(joint) = joints.get_mut(self.joint, false) else {
            return;
        };
        if along_local1 != GVec::ZERO {
            joint.data.local_frame1.rotation = y_along(along_local1);
        }
        joint.data.set_limits(JointAxis::LinY, [lo, hi]);
        joint.data.softness = if held {
            SpringCoefficients::new(0.0, 1.0)
        } else {
            self.softness
        };
    }
}

/// Fastest the jaw or the horn may turn before the state counts as diverged, rad/s: 20× the
/// fastest hobby servo's no-load speed (and a human jaw peaks near 10 rad/s).
pub const MAX_ANGULAR_SPEED_RAD_S: f64 = 200.0;

/// Fastest an anchor may move before the state counts as diverged, m/s (lips move < 1 m/s).
pub const MAX_ANCHOR_SPEED_M_S: f64 = 20.0;

/// Farthest an anchor may be from its rest point before the state counts as diverged, m: the
/// size of a whole face.
pub const MAX_ANCHOR_EXCURSION_M: f64 = 0.1;

/// A servo turning faster than this multiple of its no-load speed has diverged (back-driven by
/// its load it may exceed the no-load speed, never by this much).
pub const MAX_SPEED_OVER_NO_LOAD: f64 = 5.0;

/// How far beyond its travel a servo may be before the state counts as diverged, rad: twice
/// what its hard stop allows — the static penetration under stall torque, `τ_stall/k`, plus the
/// dynamic one of the rotor arriving at no-load speed, `ω₀·√(J/k)` — plus 0.02 rad.
pub fn overtravel_allowed_rad(a: &crate::model::Actuator) -> f64 {
    let k = a.hard_stop_stiffness_nm_per_rad;
    2.0 * (a.stall_torque_nm / k + a.no_load_speed_rad_s * (a.reflected_inertia_kg_m2() / k).sqrt())
        + 0.02
}

/// Lower limit of the cable constraints, m: far below any distance, so only the upper limit
/// (the free length) ever acts and the cable is tension-only.
const NO_MIN_M: f32 = -1.0;

/// Rotation angle of a body (which started at identity) about `axis`.
fn angle_about(rotation: &rapier3d::math::Rotation, axis: &Vec3) -> f64 {
    let v = Vec3::new(
        f64::from(rotation.x),
        f64::from(rotation.y),
        f64::from(rotation.z),
    );
    2.0 * v.dot(axis).atan2(f64::from(rotation.w))
}

impl Twin {
    /// Builds the world at rest: jaw closed, every servo at 0 rad, anchors at rest.
    pub fn new(model: &HeadModel, config: &SimConfig) -> Result<Twin, SimError> {
        config.validate()?;
        check_resolution(model, config)?;
        let dt_s = 1.0 / config.step_hz;
        let params = IntegrationParameters {
            dt: dt_s as f32,
            num_solver_iterations: config.solver_substeps,
            num_internal_pgs_iterations: config.pgs_iterations,
            // No colliders, so no continuous collision detection (0 switches it off globally;
            // its per-body motion test was 5 % of a step).
            max_ccd_substeps: 0,
            ..IntegrationParameters::default()
        };
        let gravity_m_s2 = Vec3::from(config.gravity_m_s2);
        let mut bodies = RigidBodySet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let skull = bodies.insert(RigidBodyBuilder::fixed());

        let jaw_index = model.four_bar().actuator;
        let Some(jaw_actuator) = model.actuators().get(jaw_index) else {
            return Err(SimError::CommandCount {
                expected: jaw_index + 1,
                found: model.actuators().len(),
            });
        };
        let linkage = build_linkage(
            model,
            jaw_actuator,
            config,
            skull,
            &mut bodies,
            &mut multibody_joints,
            &mut impulse_joints,
        );
        let (anchor_bodies, skin) = build_skin(model, gravity_m_s2, &mut bodies);
        // The sheath exits on the skull are fixed to a second fixed body at the skull frame. The
        // skull is the root of the hinges' multibody, and rapier solves every joint touching a
        // multibody link in its generic (multibody) path; the cables between a body outside it
        // and an anchor take the plain path instead (the same rows; see the module
        // documentation for what it saves). Physically one rigid skull.
        let sheaths = bodies.insert(RigidBodyBuilder::fixed());
        let (links, cables) = build_cables(
            model,
            [sheaths, linkage.jaw],
            &anchor_bodies,
            &mut impulse_joints,
        );
        let k = model.actuators().len();
        Ok(Twin {
            world: World {
                pipeline: PhysicsPipeline::new(),
                params,
                gravity: g(&gravity_m_s2),
                islands: IslandManager::new(),
                broad_phase: DefaultBroadPhase::default(),
                narrow_phase: NarrowPhase::new(),
                bodies,
                colliders: ColliderSet::new(),
                impulse_joints,
                multibody_joints,
                soft_bodies: SoftBodySet::new(),
                ccd: CCDSolver::new(),
            },
            mechanism: Mechanism {
                jaw: linkage.jaw,
                horn: linkage.horn,
                anchor_bodies,
                rod: DistanceLink {
                    joint: linkage.rod_joint,
                    softness: SpringCoefficients::new(config.rod_constraint_hz as f32, 1.0),
                },
                rod_limits: linkage.rod_limits,
                links,
                axis: model.jaw().hinge_axis,
            },
            skin,
            servos: Servos {
                jaw_index,
                jaw: ServoController::new(jaw_actuator, config.speed_saturation_fraction),
                cables: model
                    .actuators()
                    .iter()
                    .enumerate()
                    .map(|(i, a)| {
                        (i != jaw_index)
                            .then(|| CableServo::new(a, config.speed_saturation_fraction))
                    })
                    .collect(),
                samples: vec![ServoSample::default(); k],
                loads_nm: vec![0.0; k],
            },
            cables,
            dt_s,
            dt_substep_s: dt_s / config.solver_substeps as f64,
            steps: 0,
            tension_windows: vec![
                TensionWindow::new(
                    (TENSION_WINDOW_S * config.step_hz).round() as usize
                );
                model.cables().len()
            ],
            model: model.clone(),
        })
    }

    /// The model.
    pub fn model(&self) -> &HeadModel {
        &self.model
    }

    /// Physics step length, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Each actuator's sample of the last step (state at its start, torques applied during it).
    pub fn actuator_samples(&self) -> &[ServoSample] {
        &self.servos.samples
    }

    /// Each cable's state after the last step.
    pub fn cable_states(&self) -> &[CableState] {
        &self.cables
    }

    /// Jaw angle about the hinge, rad.
    pub fn jaw_angle_rad(&self) -> f64 {
        self.world
            .bodies
            .get(self.mechanism.jaw)
            .map_or(0.0, |b| angle_about(b.rotation(), &self.mechanism.axis))
    }

    /// The jaw servo's horn (output) angle, rad.
    pub fn jaw_servo_output_rad(&self) -> f64 {
        self.world
            .bodies
            .get(self.mechanism.horn)
            .map_or(0.0, |b| angle_about(b.rotation(), &self.mechanism.axis))
    }

    /// Output angle of every actuator after the last step, rad.
    pub fn output_angles_rad(&self, out: &mut Vec<f64>) {
        out.clear();
        let jaw = self.jaw_servo_output_rad();
        out.extend(
            self.servos
                .cables
                .iter()
                .map(|s| s.as_ref().map_or(jaw, CableServo::output_rad)),
        );
    }

    /// Anchor positions after the last step, model order.
    pub fn anchor_position_m(&self, index: usize) -> Option<Vec3> {
        let h = self.mechanism.anchor_bodies.get(index)?;
        self.world.bodies.get(*h).map(|b| n(b.translation()))
    }

    /// Advances one step with the commands in effect at the servos (radians, one per actuator:
    /// after the link's rate and latency).
    ///
    /// The phases: check the commands; step the servo models (the jaw servo's torque onto the
    /// horn, the lip servos against their cables' last tensions); align the distance
    /// constraints with the rod and the cables; apply the skin forces; step rapier; read the
    /// cables' tensions (and the loads they put on the servos); check the state is finite.
    pub fn step(&mut self, commands_rad: &[f64]) -> Result<(), SimError> {
        self.check_commands(commands_rad)?;
        self.step_servos(commands_rad);
        let Some(jaw_before) = self
            .world
            .bodies
            .get(self.mechanism.jaw)
            .map(|b| *b.position())
        else {
            return Err(self.diverged("the jaw"));
        };
        self.prepare_cables(&jaw_before);
        self.prepare_rod(&jaw_before);
        self.apply_skin_forces()?;
        self.world.step();
        self.steps += 1;
        self.read_cables();
        self.check_finite()
    }

    fn check_commands(&self, commands_rad: &[f64]) -> Result<(), SimError> {
        let k = self.servos.samples.len();
        if commands_rad.len() != k {
            return Err(SimError::CommandCount {
                expected: k,
                found: commands_rad.len(),
            });
        }
        if let Some((i, &value)) = commands_rad
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            let actuator = self
                .model
                .actuators()
                .get(i)
                .map_or_else(String::new, |a| a.name.clone());
            return Err(SimError::NonFiniteCommand { actuator, value });
        }
        Ok(())
    }

    /// The servo models' step: the jaw servo (horn and motor are one body; the loop closes on
    /// its angle) puts its torque on the horn; the lip servos turn against the cable tensions
    /// of the last step. `commands_rad` has one command per actuator (checked).
    fn step_servos(&mut self, commands_rad: &[f64]) {
        let dt = self.dt_s;
        let axis = self.mechanism.axis;
        let servos = &mut self.servos;
        let (horn_angle, horn_speed) = self
            .world
            .bodies
            .get(self.mechanism.horn)
            .map_or((0.0, 0.0), |b| {
                (angle_about(b.rotation(), &axis), n(b.angvel()).dot(&axis))
            });
        for (i, (((command, servo), sample), load)) in commands_rad
            .iter()
            .zip(&mut servos.cables)
            .zip(&mut servos.samples)
            .zip(&servos.loads_nm)
            .enumerate()
        {
            if let Some(servo) = servo {
                *sample = servo.step(*command, *load, dt);
            } else if i == servos.jaw_index {
                let (jaw_sample, passive) = servos
                    .jaw
                    .step(*command, horn_angle, horn_angle, horn_speed, dt);
                *sample = jaw_sample;
                if let Some(b) = self.world.bodies.get_mut(self.mechanism.horn) {
                    b.reset_torques(false);
                    b.add_torque(g(&(axis * (jaw_sample.torque_nm + passive))), false);
                }
            }
        }
    }

    /// Each cable's constraint along its current direction, its free length from the pulley.
    fn prepare_cables(&mut self, jaw_before: &rapier3d::math::Pose) {
        let m = &mut self.mechanism;
        for ((cable, state), link) in self
            .model
            .cables()
            .iter()
            .zip(&mut self.cables)
            .zip(&m.links)
        {
            let angle = self
                .servos
                .cables
                .get(cable.actuator)
                .and_then(Option::as_ref)
                .map_or(0.0, CableServo::output_rad);
            let free = (cable.rest_free_length_m - cable.pulley_radius_m * angle)
                .max(MIN_FREE_CABLE_LENGTH_M);
            state.free_length_m = free;
            let (routing, body_rotation) = match cable.routing_body {
                BodyId::Jaw => (
                    jaw_before.transform_point(g(&cable.routing_point_m)),
                    jaw_before.rotation,
                ),
                BodyId::Skull => (
                    g(&cable.routing_point_m),
                    rapier3d::math::Rotation::IDENTITY,
                ),
            };
            let Some(anchor) = m
                .anchor_bodies
                .get(cable.anchor)
                .and_then(|h| self.world.bodies.get(*h))
            else {
                debug_assert!(false, "cable `{}` pulls no anchor body", cable.name);
                continue;
            };
            let offset = anchor.translation() - routing;
            let along = offset.normalize_or_zero();
            link.prepare(
                &mut self.world.impulse_joints,
                offset.length(),
                [NO_MIN_M, free as f32],
                body_rotation.inverse() * along,
            );
        }
    }

    /// The rod's constraint along its current direction.
    fn prepare_rod(&mut self, jaw_before: &rapier3d::math::Pose) {
        let kin = &self.model.four_bar().kinematics;
        let m = &self.mechanism;
        if let Some(h) = self.world.bodies.get(m.horn) {
            let tip = h.position().transform_point(g(&kin.horn_attachment_m));
            let end = jaw_before.transform_point(g(&kin.jaw_attachment_m));
            let offset = end - tip;
            let along = offset.normalize_or_zero();
            let local = h.rotation().inverse() * along;
            m.rod.prepare(
                &mut self.world.impulse_joints,
                offset.length(),
                m.rod_limits,
                local,
            );
        }
    }

    /// The skin springs' forces on the anchors, and their reactions on the jaw.
    fn apply_skin_forces(&mut self) -> Result<(), SimError> {
        let m = &self.mechanism;
        let bodies = &mut self.world.bodies;
        let (jaw_pose, jaw_linvel, jaw_angvel, jaw_com) = match bodies.get(m.jaw) {
            Some(b) => (*b.position(), b.linvel(), b.angvel(), b.center_of_mass()),
            None => return Err(self.diverged("jaw")),
        };
        let mut jaw_force = Vec3::zeros();
        let mut jaw_torque = Vec3::zeros();
        for ((handle, rest), slot) in m
            .anchor_bodies
            .iter()
            .zip(&self.skin.rest)
            .zip(&mut self.skin.forces)
        {
            let Some(b) = bodies.get(*handle) else {
                debug_assert!(false, "an anchor body is missing");
                continue;
            };
            let p = n(b.translation());
            let v = n(b.linvel());
            let (rest_world, rest_velocity) = match rest.body {
                BodyId::Skull => (rest.point, Vec3::zeros()),
                BodyId::Jaw => {
                    let w = n(jaw_pose.transform_point(g(&rest.point)));
                    let r = w - n(jaw_com);
                    (w, n(jaw_linvel) + n(jaw_angvel).cross(&r))
                }
            };
            let f = -(p - rest_world) * rest.stiffness - (v - rest_velocity) * rest.damping;
            if rest.body == BodyId::Jaw {
                jaw_force -= f;
                jaw_torque -= (rest_world - n(jaw_com)).cross(&f);
            }
            *slot = f;
        }
        for s in &self.skin.neighbours {
            let (Some(ba), Some(bb)) = (
                m.anchor_bodies.get(s.a).and_then(|h| bodies.get(*h)),
                m.anchor_bodies.get(s.b).and_then(|h| bodies.get(*h)),
            ) else {
                debug_assert!(false, "a neighbour spring's anchor is missing");
                continue;
            };
            let d = n(bb.translation()) - n(ba.translation());
            let length = d.norm();
            if length < 1e-9 {
                continue;
            }
            let u = d / length;
            let closing = (n(bb.linvel()) - n(ba.linvel())).dot(&u);
            let f = u * (s.stiffness * (length - s.rest_length_m) + s.damping * closing);
            if let Some(fa) = self.skin.forces.get_mut(s.a) {
                *fa += f;
            }
            if let Some(fb) = self.skin.forces.get_mut(s.b) {
                *fb -= f;
            }
        }
        for (handle, f) in m.anchor_bodies.iter().zip(&self.skin.forces) {
            if let Some(b) = bodies.get_mut(*handle) {
                b.reset_forces(false);
                b.add_force(g(f), false);
            }
        }
        if let Some(b) = bodies.get_mut(m.jaw) {
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_force(g(&jaw_force), false);
            b.add_torque(g(&jaw_torque), false);
        }
        Ok(())
    }

    /// Tensions after the step, the servo loads they make, and each cable's distance.
    fn read_cables(&mut self) {
        let servos = &mut self.servos;
        let m = &self.mechanism;
        for load in &mut servos.loads_nm {
            *load = 0.0;
        }
        let jaw_after = self.world.bodies.get(m.jaw).map(|b| *b.position());
        for (((cable, state), link), window) in self
            .model
            .cables()
            .iter()
            .zip(&mut self.cables)
            .zip(&m.links)
            .zip(&mut self.tension_windows)
        {
            let force_n = link
                .force_n(&self.world.impulse_joints, self.dt_substep_s)
                .max(0.0);
            if let Some(load) = servos.loads_nm.get_mut(cable.actuator) {
                *load -= cable.pulley_radius_m * force_n;
            }
            state.tension_n = window.push(force_n);
            let routing = match (cable.routing_body, jaw_after) {
                (BodyId::Jaw, Some(pose)) => n(pose.transform_point(g(&cable.routing_point_m))),
                _ => cable.routing_point_m,
            };
            let anchor = m
                .anchor_bodies
                .get(cable.anchor)
                .and_then(|h| self.world.bodies.get(*h))
                .map(|b| n(b.translation()));
            if let Some(p) = anchor {
                state.distance_m = (p - routing).norm();
            }
        }
    }

    /// Fails when the state has left every physical bound: a body's pose or velocity is not
    /// finite, the jaw or horn turns faster than [`MAX_ANGULAR_SPEED_RAD_S`], an anchor moves
    /// faster than [`MAX_ANCHOR_SPEED_M_S`] or further than [`MAX_ANCHOR_EXCURSION_M`] from its
    /// rest point, or a servo is beyond its travel by more than its hard stops allow
    /// ([`overtravel_allowed_rad`]) or turns faster than [`MAX_SPEED_OVER_NO_LOAD`] times its
    /// no-load speed.
    fn check_finite(&self) -> Result<(), SimError> {
        let bodies = &self.world.bodies;
        for (handle, body) in [
            (self.mechanism.jaw, "the jaw"),
            (self.mechanism.horn, "the jaw servo's horn"),
        ] {
            let Some(b) = bodies.get(handle) else {
                return Err(self.diverged(body));
            };
            if !(b.position().is_finite() && b.angvel().is_finite()) {
                return Err(self.diverged(body));
            }
            let speed = f64::from(b.angvel().length());
            if speed > MAX_ANGULAR_SPEED_RAD_S {
                return Err(self.diverged_because(
                    body,
                    format!("turns at {speed:.3e} rad/s (bound {MAX_ANGULAR_SPEED_RAD_S} rad/s)"),
                ));
            }
        }
        for (h, a) in self
            .mechanism
            .anchor_bodies
            .iter()
            .zip(self.model.anchors())
        {
            let body = || format!("anchor `{}`", a.name);
            let Some(b) = bodies.get(*h) else {
                return Err(self.diverged(&body()));
            };
            if !(b.translation().is_finite() && b.linvel().is_finite()) {
                return Err(self.diverged(&body()));
            }
            let speed = f64::from(b.linvel().length());
            if speed > MAX_ANCHOR_SPEED_M_S {
                return Err(self.diverged_because(
                    &body(),
                    format!("moves at {speed:.3e} m/s (bound {MAX_ANCHOR_SPEED_M_S} m/s)"),
                ));
            }
            let excursion = (n(b.translation()) - a.rest_position_m).norm();
            if excursion > MAX_ANCHOR_EXCURSION_M {
                return Err(self.diverged_because(
                    &body(),
                    format!(
                        "is {excursion:.3e} m from its rest point (bound {MAX_ANCHOR_EXCURSION_M} m)"
                    ),
                ));
            }
        }
        for (s, a) in self.servos.samples.iter().zip(self.model.actuators()) {
            let body = || format!("actuator `{}`", a.name);
            if !(s.position_rad.is_finite() && s.velocity_rad_s.is_finite()) {
                return Err(self.diverged(&body()));
            }
            let allowed = overtravel_allowed_rad(a);
            if s.position_rad < a.travel_min_rad - allowed
                || s.position_rad > a.travel_max_rad + allowed
            {
                return Err(self.diverged_because(
                    &body(),
                    format!(
                        "at {:.4} rad, beyond its travel [{}, {}] rad by more than its hard stops \
                         allow ({allowed:.4} rad)",
                        s.position_rad, a.travel_min_rad, a.travel_max_rad
                    ),
                ));
            }
            let max_speed = MAX_SPEED_OVER_NO_LOAD * a.no_load_speed_rad_s;
            if s.velocity_rad_s.abs() > max_speed {
                return Err(self.diverged_because(
                    &body(),
                    format!(
                        "turns at {:.3e} rad/s, over {MAX_SPEED_OVER_NO_LOAD}× its no-load speed \
                         ({max_speed:.3} rad/s)",
                        s.velocity_rad_s
                    ),
                ));
            }
        }
        Ok(())
    }

    fn diverged(&self, body: &str) -> SimError {
        self.diverged_because(body, "its state is not finite".into())
    }

    fn diverged_because(&self, body: &str, problem: String) -> SimError {
        SimError::Diverged {
            time_s: self.steps as f64 * self.dt_s,
            body: body.to_string(),
            problem,
        }
    }

    fn routing_point_world(&self, body: BodyId, point: &Vec3) -> Vec3 {
        match body {
            BodyId::Skull => *point,
            BodyId::Jaw => self
                .world
                .bodies
                .get(self.mechanism.jaw)
                .map_or(*point, |b| n(b.position().transform_point(g(point)))),
        }
    }

    /// The mouth's moving geometry now.
    pub fn geometry(&self) -> MouthGeometry {
        let (world_from_jaw, jaw_pose) = match self.world.bodies.get(self.mechanism.jaw) {
            Some(b) => {
                let p = *b.position();
                (
                    Isometry {
                        translation_m: arr(&n(p.translation)),
                        rotation_xyzw: [
                            f64::from(p.rotation.x),
                            f64::from(p.rotation.y),
                            f64::from(p.rotation.z),
                            f64::from(p.rotation.w),
                        ],
                    },
                    Some(p),
                )
            }
            None => (Isometry::IDENTITY, None),
        };
        let kin = &self.model.four_bar().kinematics;
        let horn_tip = self
            .world
            .bodies
            .get(self.mechanism.horn)
            .map_or(kin.horn_attachment_m, |b| {
                n(b.position().transform_point(g(&kin.horn_attachment_m)))
            });
        let rod_end = jaw_pose.map_or(kin.jaw_attachment_m, |p| {
            n(p.transform_point(g(&kin.jaw_attachment_m)))
        });
        let anchors_m: Vec<[f64; 3]> = (0..self.mechanism.anchor_bodies.len())
            .map(|i| arr(&self.anchor_position_m(i).unwrap_or_else(Vec3::zeros)))
            .collect();
        let cables = self
            .model
            .cables()
            .iter()
            .map(|c| CableGeometry {
                routing_point_m: arr(&self.routing_point_world(c.routing_body, &c.routing_point_m)),
            })
            .collect();
        MouthGeometry {
            world_from_jaw,
            jaw_angle_rad: self.jaw_angle_rad(),
            servo_position_m: arr(&kin.servo_m),
            horn_tip_m: arr(&horn_tip),
            rod_jaw_end_m: arr(&rod_end),
            anchors_m,
            cables,
        }
    }
}

/// The jaw linkage's parts in the world.
struct Linkage {
    jaw: RigidBodyHandle,
    horn: RigidBodyHandle,
    rod_joint: ImpulseJointHandle,
    rod_limits: [f32; 2],
}

/// The jaw on its hinge and the jaw servo: rotor (reflected motor inertia) → play → horn → rod
/// → jaw (see the module documentation).
fn build_linkage(
    model: &HeadModel,
    jaw_actuator: &crate::model::Actuator,
    config: &SimConfig,
    skull: RigidBodyHandle,
    bodies: &mut RigidBodySet,
    multibody_joints: &mut MultibodyJointSet,
    impulse_joints: &mut ImpulseJointSet,
) -> Linkage {
    let jaw_model = model.jaw();
    let axis = jaw_model.hinge_axis;
    let jaw = bodies.insert(
        RigidBodyBuilder::dynamic()
            .additional_mass_properties(MassProperties::new(
                g(&jaw_model.center_of_mass_m),
                jaw_model.mass_kg as f32,
                g(&jaw_model.inertia_kg_m2),
            ))
            .can_sleep(false),
    );
    let hinge = g(&jaw_model.hinge_position_m);
    let jaw_hinge = multibody_joints.insert(
        skull,
        jaw,
        RevoluteJointBuilder::new(g(&axis))
            .local_anchor1(hinge)
            .local_anchor2(hinge),
        true,
    );

    let fb = model.four_bar();
    let kin = &fb.kinematics;
    let shaft = kin.servo_m + axis * (kin.horn_attachment_m - kin.servo_m).dot(&axis);
    let horn_com = (shaft + kin.horn_attachment_m) * 0.5;
    let horn_own = fb.horn_inertia_kg_m2
        - fb.horn_mass_kg * (0.5 * kin.horn_length_m) * (0.5 * kin.horn_length_m);
    let half_rod = 0.5 * fb.rod_mass_kg;
    let point = |at: &Vec3, mass: f64| MassProperties::new(g(at), mass as f32, GVec::ZERO);
    let horn_mass = MassProperties::new(
        g(&horn_com),
        fb.horn_mass_kg as f32,
        GVec::splat(horn_own as f32),
    ) + MassProperties::new(
        g(&shaft),
        // The motor's rotor: its mass is irrelevant (centred on the shaft), its inertia is
        // the reflected J·N².
        1e-3,
        GVec::splat(jaw_actuator.reflected_inertia_kg_m2() as f32),
    ) + point(&kin.horn_attachment_m, half_rod);
    let horn = bodies.insert(
        RigidBodyBuilder::dynamic()
            .additional_mass_properties(horn_mass)
            .can_sleep(false),
    );
    let horn_hinge = multibody_joints.insert(
        skull,
        horn,
        RevoluteJointBuilder::new(g(&axis))
            .local_anchor1(g(&shaft))
            .local_anchor2(g(&shaft)),
        true,
    );
    // Rapier gives every free angular DOF of a multibody a default damping of
    // 0.1 N·m·s/rad (`MultibodyJoint::default_damping`). On the horn that is 2.4× the
    // servo's own back-EMF damping τ_stall/ω₀ (0.048) and capped the jaw servo at 3.1 rad/s
    // under stall torque instead of ≈ 10 rad/s. Every damping here is modelled explicitly
    // (position loop, gearbox friction, skin), so the hinges get none.
    for handle in [jaw_hinge, horn_hinge].into_iter().flatten() {
        if let Some((multibody, _)) = multibody_joints.get_mut(handle) {
            multibody.damping_mut().fill(0.0);
        }
    }
    if let Some(b) = bodies.get_mut(jaw) {
        let jaw_mass = MassProperties::new(
            g(&jaw_model.center_of_mass_m),
            jaw_model.mass_kg as f32,
            g(&jaw_model.inertia_kg_m2),
        ) + point(&kin.jaw_attachment_m, half_rod);
        b.set_additional_mass_properties(jaw_mass, false);
    }
    let rod = kin.horn_attachment_m - kin.jaw_attachment_m;
    let tip_speed = axis.cross(&(kin.horn_attachment_m - shaft));
    let play_m = 0.5 * jaw_actuator.backlash_rad * tip_speed.dot(&(rod / kin.rod_length_m)).abs();
    let rod_limits = [
        (kin.rod_length_m - play_m) as f32,
        (kin.rod_length_m + play_m) as f32,
    ];
    let rod_joint = impulse_joints.insert(
        horn,
        jaw,
        GenericJointBuilder::new(JointAxesMask::empty())
            .limits(JointAxis::LinY, rod_limits)
            .local_frame1(rapier3d::math::Pose::from_parts(
                g(&kin.horn_attachment_m),
                y_along(g(&(-rod / kin.rod_length_m))),
            ))
            .local_anchor2(g(&kin.jaw_attachment_m))
            .softness(rapier3d::dynamics::SpringCoefficients::new(
                config.rod_constraint_hz as f32,
                1.0,
            )),
        true,
    );
    Linkage {
        jaw,
        horn,
        rod_joint,
        rod_limits,
    }
}

/// The anchors (point masses at rest) and the skin springs.
fn build_skin(
    model: &HeadModel,
    gravity_m_s2: Vec3,
    bodies: &mut RigidBodySet,
) -> (Vec<RigidBodyHandle>, Skin) {
    let mut anchor_bodies = Vec::with_capacity(model.anchors().len());
    let mut rest = Vec::with_capacity(model.anchors().len());
    for a in model.anchors() {
        anchor_bodies.push(
            bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(g(&a.rest_position_m))
                    .additional_mass_properties(MassProperties::new(
                        GVec::ZERO,
                        a.mass_kg as f32,
                        GVec::splat(1e-9),
                    ))
                    .lock_rotations()
                    .can_sleep(false),
            ),
        );
        rest.push(SkinRest {
            body: a.body,
            point: a.rest_position_m - gravity_m_s2 * (a.mass_kg / a.rest_stiffness_n_per_m),
            stiffness: a.rest_stiffness_n_per_m,
            damping: a.rest_damping_n_s_per_m,
        });
    }
    let mut neighbours = Vec::new();
    for contour in [model.upper_contour(), model.lower_contour()] {
        let positions: Vec<Option<Vec3>> = contour
            .anchors
            .iter()
            .map(|&i| model.anchors().get(i).map(|a| a.rest_position_m))
            .collect();
        for (pair, ends) in contour.anchors.windows(2).zip(positions.windows(2)) {
            // Validated: contours name existing anchors.
            if let ([a, b], [Some(pa), Some(pb)]) = (pair, ends) {
                neighbours.push(NeighbourSpring {
                    a: *a,
                    b: *b,
                    rest_length_m: (pa - pb).norm(),
                    stiffness: contour.stiffness_n_per_m,
                    damping: contour.damping_n_s_per_m,
                });
            } else {
                debug_assert!(false, "contour anchors {pair:?} not in the model");
            }
        }
    }
    let skin = Skin {
        rest,
        neighbours,
        forces: vec![Vec3::zeros(); model.anchors().len()],
    };
    (anchor_bodies, skin)
}

/// The cables: a tension-only distance constraint from each routing point (`[skull, jaw]`
/// body) to its anchor, at its rest free length.
fn build_cables(
    model: &HeadModel,
    [skull, jaw]: [RigidBodyHandle; 2],
    anchor_bodies: &[RigidBodyHandle],
    impulse_joints: &mut ImpulseJointSet,
) -> (Vec<DistanceLink>, Vec<CableState>) {
    let mut links = Vec::with_capacity(model.cables().len());
    let mut cables = Vec::with_capacity(model.cables().len());
    for c in model.cables() {
        let body1 = match c.routing_body {
            BodyId::Skull => skull,
            BodyId::Jaw => jaw,
        };
        // Validated: a cable pulls an existing anchor.
        let (Some(&anchor), Some(anchor_model)) =
            (anchor_bodies.get(c.anchor), model.anchors().get(c.anchor))
        else {
            debug_assert!(false, "cable `{}` pulls no anchor", c.name);
            continue;
        };
        let rest_anchor = anchor_model.rest_position_m;
        let joint = impulse_joints.insert(
            body1,
            anchor,
            GenericJointBuilder::new(JointAxesMask::empty())
                .limits(JointAxis::LinY, [NO_MIN_M, c.rest_free_length_m as f32])
                .local_frame1(rapier3d::math::Pose::from_parts(
                    g(&c.routing_point_m),
                    y_along(g(&(rest_anchor - c.routing_point_m).normalize())),
                )),
            true,
        );
        links.push(DistanceLink {
            joint,
            softness: SpringCoefficients::joint_defaults(),
        });
        cables.push(CableState {
            tension_n: 0.0,
            free_length_m: c.rest_free_length_m,
            distance_m: (rest_anchor - c.routing_point_m).norm(),
        });
    }
    (links, cables)
}

/// Rejects a physics rate that cannot resolve the model's fastest modes with explicit forces:
/// `ω·dt ≤ 1` for springs and `c·dt/m ≤ 1` for dampers (stability needs < 2; accuracy of a few
/// per cent needs about 1).
fn check_resolution(model: &HeadModel, config: &SimConfig) -> Result<(), SimError> {
    let dt = 1.0 / config.step_hz;
    let check = |part: String, mode: &'static str, rate: f64| -> Result<(), SimError> {
        if rate * dt > 1.0 {
            Err(SimError::StepTooCoarse {
                step_hz: config.step_hz,
                part,
                mode,
                rate,
                needed_hz: rate,
            })
        } else {
            Ok(())
        }
    };
    let mut stiffness: Vec<f64> = model
        .anchors()
        .iter()
        .map(|a| a.rest_stiffness_n_per_m)
        .collect();
    let mut damping: Vec<f64> = model
        .anchors()
        .iter()
        .map(|a| a.rest_damping_n_s_per_m)
        .collect();
    for contour in [model.upper_contour(), model.lower_contour()] {
        for pair in contour.anchors.windows(2) {
            for &i in pair {
                if let Some(k) = stiffness.get_mut(i) {
                    *k += contour.stiffness_n_per_m;
                }
                if let Some(c) = damping.get_mut(i) {
                    *c += contour.damping_n_s_per_m;
                }
            }
        }
    }
    for (i, ((a, k), c)) in model
        .anchors()
        .iter()
        .zip(&stiffness)
        .zip(&damping)
        .enumerate()
    {
        let part = || format!("anchors[{i}] `{}`", a.name);
        check(part(), "skin spring", (k / a.mass_kg).sqrt())?;
        check(part(), "skin damping", c / a.mass_kg)?;
    }
    for (i, a) in model.actuators().iter().enumerate() {
        let j = a.reflected_inertia_kg_m2();
        let part = || format!("actuators[{i}] `{}`", a.name);
        check(part(), "position loop", (a.kp_nm_per_rad / j).sqrt())?;
        check(
            part(),
            "hard stop",
            (a.hard_stop_stiffness_nm_per_rad / j).sqrt(),
        )?;
        check(
            part(),
            "damping",
            (a.kd_nm_s_per_rad
                + a.hard_stop_damping_nm_s_per_rad
                + a.viscous_friction_nm_s_per_rad)
                / j,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 16: the twin detects divergence at run time and names the time and the body.
    #[test]
    fn divergence_names_the_time_and_the_body() {
        let model = HeadModel::embedded_default().unwrap();
        let rest = vec![0.0; model.actuators().len()];
        let diverge = |poke: &dyn Fn(&mut Twin)| {
            let mut twin = Twin::new(&model, &SimConfig::default()).unwrap();
            for _ in 0..10 {
                twin.step(&rest).unwrap();
            }
            poke(&mut twin);
            match twin.step(&rest) {
                Err(SimError::Diverged {
                    time_s,
                    body,
                    problem,
                }) => (time_s, body, problem),
                other => panic!("expected a divergence, got {other:?}"),
            }
        };
        let (time_s, body, problem) = diverge(&|twin| {
            let anchor = twin.mechanism.anchor_bodies[3];
            if let Some(b) = twin.world.bodies.get_mut(anchor) {
                b.set_linvel(GVec::new(0.0, 0.0, 1e4), true);
            }
        });
        assert!((time_s - 0.011).abs() < 1e-9, "{time_s}");
        assert!(body.starts_with("anchor `"), "{body}");
        assert!(problem.contains("m/s (bound 20 m/s)"), "{problem}");
        let (_, body, problem) = diverge(&|twin| {
            let anchor = twin.mechanism.anchor_bodies[0];
            if let Some(b) = twin.world.bodies.get_mut(anchor) {
                b.set_translation(GVec::new(f32::NAN, 0.0, 0.0), true);
            }
        });
        assert!(body.starts_with("anchor `"), "{body}");
        assert!(problem.contains("not finite"), "{problem}");
        let message = SimError::Diverged {
            time_s: 1.25,
            body: "actuator `jaw`".into(),
            problem: "at 6.2 rad".into(),
        }
        .to_string();
        assert_eq!(
            message,
            "the simulation diverged at t = 1.2500 s: actuator `jaw`: at 6.2 rad"
        );
    }
}
