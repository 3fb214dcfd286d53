//! Replaying a plan already checked against its scene ([`crate::plan::Plan`]): builds the
//! world, steps it along the timed trajectory (kinematic joints by default, position servos on request) and feeds every
//! sample to the monitor. Owns the stepping order; rendering and exit codes are `commands`.
//!
//! Order of one iteration, and why: Rapier's narrow phase runs at the start of `step()`, so the
//! contacts read after a step describe the poses *before* it. Each iteration therefore reads the
//! link poses of sample `k`, measures their SSV clearances, sets the drive towards sample `k+1`,
//! steps, and only then reads the contacts, which belong to sample `k`. One last zero-velocity
//! step after the end judges the final sample.

use nalgebra::Isometry3;

use crate::plan::Plan;
use crate::robot::motion::MotionBound;
use crate::scene::Scene;

use super::certify::{Certifier, CertifyOptions};
use super::monitor::{Monitor, StepClearances, Summary};
use super::trajectory::{Sample, Trajectory};
use super::world::{Drive, RapierContact, ServoGains, SimWorld};
use super::{DEFAULT_DT_S, MODEL_MISMATCH_TOLERANCE_M, SimError};

/// How the joints follow the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Kinematic multibody joints driven by generalized velocities: exact replay.
    Kinematic,
    /// Dynamic multibodies under gravity with position motors.
    Servo,
}

impl Mode {
    /// The mode's name in reports: `kinematic` or `servo`.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Kinematic => "kinematic",
            Mode::Servo => "servo",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
/// How a plan is replayed in Rapier.
pub struct ReplayOptions {
    /// Kinematic (joints set to the plan) or servo (PD motors track it).
    pub mode: Mode,
    /// Physics step (s).
    pub dt_s: f64,
    /// Required SSV clearance (m); `None` uses the scene's safety margin.
    pub min_clearance_m: Option<f64>,
    /// Most pieces one physics step is split into when the motion bound exceeds the clearance.
    pub max_substeps: usize,
    /// Servo mode: motor gains and force limit.
    pub servo: ServoGains,
    /// Servo pass criterion: largest joint error (rad) and tool (flange) deviation (m).
    pub tracking_tolerance: (f64, f64),
    /// Most physics steps (without subdivision) the replay may take; checked before the world
    /// is built ([`super::ReplayEstimate::check_steps`]).
    pub max_steps: u64,
    /// Continuous-time certification of the planned motion between samples.
    pub certify: CertifyOptions,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            mode: Mode::Kinematic,
            dt_s: DEFAULT_DT_S,
            min_clearance_m: None,
            max_substeps: 64,
            servo: ServoGains::default(),
            tracking_tolerance: (0.01, 0.01),
            max_steps: super::DEFAULT_MAX_STEPS,
            certify: CertifyOptions::default(),
        }
    }
}

/// The outcome of one replay: timing, counts and the monitor's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyReport {
    /// The replay mode used.
    pub mode: Mode,
    /// Physics time step (s).
    pub dt_s: f64,
    /// Replay duration (s) of the time-scaled plan.
    pub duration_s: f64,
    /// Plan ticks (configurations) replayed.
    pub plan_ticks: usize,
    /// Duration (s) of one plan tick.
    pub plan_tick_duration_s: f64,
    /// Lattice steps of each arm's path, from the plan.
    pub arm_steps: Vec<usize>,
    /// Physics steps taken (subdivisions included).
    pub physics_steps: usize,
    /// Physics steps that were split because the motion bound exceeded the clearance.
    pub subdivided_steps: usize,
    /// Minimum clearance (m) required: the scene's margin or `--min-clearance-mm`.
    pub required_clearance_m: f64,
    /// Servo pass criterion used (rad, m).
    pub tracking_tolerance: (f64, f64),
    /// Whether Rapier also checked the arms' own link pairs.
    pub rapier_self_contacts: bool,
    /// What the monitor concluded.
    pub summary: Summary,
}

impl VerifyReport {
    /// Zero contacts, every clearance at least the required one, no mismatch or tracking error.
    pub fn passed(&self) -> bool {
        self.summary.first_failure.is_none()
    }
}

fn planned_links(scene: &Scene, sample: &Sample, out: &mut [Vec<Isometry3<f64>>]) {
    for ((arm, q), links) in scene.arms.iter().zip(&sample.q).zip(out.iter_mut()) {
        links.clear();
        if let Ok(kin) = arm.robot.forward_kinematics(&arm.world_from_base, q) {
            links.extend(kin.world_from_link);
        }
    }
}

/// One judged physics sample, handed to the observer of [`replay_with`].
pub struct SampleView<'a> {
    /// Replay time (s) of the sample.
    pub time_s: f64,
    /// Fractional plan tick of the sample.
    pub tick: f64,
    /// `[arm][link]` world poses as Rapier holds them.
    pub rapier_links: &'a [Vec<Isometry3<f64>>],
    /// Our SSV clearances on Rapier's poses, one per channel.
    pub clearances: &'a StepClearances,
    /// Contacts Rapier reported at this sample.
    pub contacts: &'a [RapierContact],
    /// Our SSV clearances on our FK of the planned configuration at this sample, one per
    /// channel (`clearances` minus these is the residual against the planner).
    pub planned_clearances: &'a StepClearances,
    /// `[arm][joint]` planned joint positions (rad) at this sample.
    pub planned_q: &'a [Vec<f64>],
    /// `[arm][joint]` joint positions (rad) Rapier holds at this sample.
    pub simulated_q: &'a [Vec<f64>],
    /// Per channel (monitor order, as `clearances`): the smallest certified lower bound (m) over
    /// the pieces of planned motion certified from this sample to the next one (at the last
    /// sample, the piece without motion at it); infinity where none was certified (after a
    /// failure the certificate stops). First-pass bounds: the refinement at the end of the
    /// replay only raises them, so the report's certified minimum is at least their minimum.
    pub certified_ahead_m: &'a [f64],
}

/// What a replay reports, sample by sample, to whoever records it (the MCAP trace, the plot
/// histories, a progress bar): the caller implements it, as rapier's `EventHandler`. The
/// replay never draws or writes anything itself.
pub trait ReplayObserver {
    /// Called once per judged physics sample, in time order, after the monitor has seen it.
    fn sample(&mut self, view: &SampleView<'_>);
}

/// Observes nothing.
impl ReplayObserver for () {
    fn sample(&mut self, _view: &SampleView<'_>) {}
}

/// Replays `plan` (checked against `scene` when it was made) in Rapier and judges every physics sample.
pub fn replay(
    scene: &Scene,
    plan: &Plan,
    options: &ReplayOptions,
) -> Result<VerifyReport, SimError> {
    replay_with(scene, plan, options, &mut ())
}

/// As [`replay`], handing every judged sample to `observer`, in time order.
///
/// Phases per physics sample: measure Rapier's poses ([`Monitor::measure`]), judge servo
/// tracking (`observe_tracking`), choose the next sample (`next_sample`, subdivided when
/// the motion bound exceeds the clearance), certify the planned motion to it
/// (`certify_to`), drive the joints there (`drive_joints`), step, and record.
pub fn replay_with(
    scene: &Scene,
    plan: &Plan,
    options: &ReplayOptions,
    observer: &mut dyn ReplayObserver,
) -> Result<VerifyReport, SimError> {
    let required_m = checked_required_clearance(scene, options)?;
    let trajectory = Trajectory::new(scene, plan);
    super::ReplayEstimate::new(scene, trajectory.duration_s(), options.dt_s)
        .check_steps(options.max_steps)?;
    let mut certifier = Certifier::new(scene, &trajectory, options.certify);
    let drive = match options.mode {
        Mode::Kinematic => Drive::Kinematic,
        Mode::Servo => Drive::Servo(options.servo),
    };
    let mut current = trajectory.sample(0.0);
    let mut world = SimWorld::new(scene, &current.q, drive, options.dt_s)?;
    let bounds: Vec<MotionBound> = scene
        .arms
        .iter()
        .map(|a| MotionBound::new(&a.robot))
        .collect();
    let mut monitor = Monitor::new(
        scene,
        required_m,
        (options.mode == Mode::Kinematic).then_some(MODEL_MISMATCH_TOLERANCE_M),
    );
    let n = scene.arms.len();
    let mut rapier: Vec<Vec<Isometry3<f64>>> = vec![Vec::new(); n];
    let mut planned: Vec<Vec<Isometry3<f64>>> = vec![Vec::new(); n];
    let mut planned_next: Vec<Vec<Isometry3<f64>>> = vec![Vec::new(); n];
    planned_links(scene, &current, &mut planned);
    let mut plan_now = monitor.planned_clearances(&planned);
    let (mut physics_steps, mut subdivided_steps) = (0usize, 0usize);
    loop {
        for (a, links) in rapier.iter_mut().enumerate() {
            world.link_poses(a, links);
        }
        // Read with the link poses, before the step moves the joints on.
        let simulated_q: Vec<Vec<f64>> = (0..n).map(|a| world.joint_positions(a)).collect();
        let here = monitor.measure(&rapier);
        if options.mode == Mode::Servo {
            observe_tracking(
                scene,
                &world,
                &mut monitor,
                &current,
                &rapier,
                &planned,
                options,
            );
        }
        let (next, h, subdivided) = next_sample(
            &trajectory,
            &bounds,
            &current,
            here.min_distance_m(),
            options,
        );
        subdivided_steps += usize::from(subdivided);
        let plan_next = next.as_ref().map(|next| {
            planned_links(scene, next, &mut planned_next);
            monitor.planned_clearances(&planned_next)
        });
        let to = next.as_ref().zip(plan_next.as_ref());
        certify_to(&mut certifier, &mut monitor, (&current, &plan_now), to);
        let certified_ahead_m = certifier.take_recent(plan_now.channels.len());
        drive_joints(scene, &mut world, &current, next.as_ref(), h, options);
        world.step(h);
        physics_steps += 1;
        if physics_steps as u64 > options.max_steps {
            return Err(SimError::StepsExceeded {
                limit: options.max_steps,
            });
        }
        let contacts = world.touching_contacts();
        monitor.observe(
            current.time_s,
            current.tick,
            &rapier,
            &planned,
            &here,
            &plan_now,
            &contacts,
        );
        observer.sample(&SampleView {
            time_s: current.time_s,
            tick: current.tick,
            rapier_links: &rapier,
            clearances: &here,
            contacts: &contacts,
            planned_clearances: &plan_now,
            planned_q: &current.q,
            simulated_q: &simulated_q,
            certified_ahead_m: &certified_ahead_m,
        });
        match (next, plan_next) {
            (Some(next), Some(plan_next)) => {
                current = next;
                plan_now = plan_next;
                std::mem::swap(&mut planned, &mut planned_next);
            }
            _ => break,
        }
    }
    certifier.finish(&mut monitor);
    Ok(VerifyReport {
        mode: options.mode,
        dt_s: options.dt_s,
        duration_s: trajectory.duration_s(),
        plan_ticks: plan.ticks(),
        plan_tick_duration_s: plan.tick_duration_s(),
        arm_steps: plan
            .arms()
            .iter()
            .map(super::super::plan::ArmPlan::steps)
            .collect(),
        physics_steps,
        subdivided_steps,
        required_clearance_m: required_m,
        tracking_tolerance: options.tracking_tolerance,
        rapier_self_contacts: world.rapier_self_contacts,
        summary: monitor.finish(),
    })
}

/// The options a replay refuses, and the clearance it requires (`--min-clearance-mm`, or the
/// scene's margin).
fn checked_required_clearance(scene: &Scene, options: &ReplayOptions) -> Result<f64, SimError> {
    if !(options.dt_s.is_finite() && options.dt_s > 0.0 && options.dt_s <= 0.1) {
        return Err(SimError::InvalidOption {
            option: "dt",
            value: options.dt_s.to_string(),
            expected: "a step in (0, 0.1] s",
        });
    }
    let required_m = options.min_clearance_m.unwrap_or(scene.safety_margin_m);
    if !(required_m.is_finite() && required_m >= 0.0) {
        return Err(SimError::InvalidOption {
            option: "min-clearance-mm",
            value: format!("{}", required_m * 1e3),
            expected: "a finite clearance >= 0 mm (a negative one would accept overlapping volumes)",
        });
    }
    Ok(required_m)
}

/// Servo mode: each arm's joint and tool errors against the plan at this sample.
fn observe_tracking(
    scene: &Scene,
    world: &SimWorld,
    monitor: &mut Monitor<'_>,
    current: &Sample,
    rapier: &[Vec<Isometry3<f64>>],
    planned: &[Vec<Isometry3<f64>>],
    options: &ReplayOptions,
) {
    for (a, arm) in scene.arms.iter().enumerate() {
        let q = world.joint_positions(a);
        let joint_error = q
            .iter()
            .zip(&current.q[a])
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let flange = |links: &[Isometry3<f64>]| {
            links
                .last()
                .map(|l| (l * arm.robot.link_n_from_flange).translation.vector)
        };
        let tool_error = match (flange(&rapier[a]), flange(&planned[a])) {
            (Some(x), Some(y)) => (x - y).norm(),
            _ => f64::INFINITY,
        };
        monitor.observe_tracking(
            current.time_s,
            current.tick,
            a,
            joint_error,
            tool_error,
            options.tracking_tolerance,
        );
    }
}

/// The next sample after `current` (`None` at the end of the plan), the step `h` (s) to it,
/// and whether the step was shortened: when the summed motion bound of the arms over a full
/// `dt` exceeds the measured `clearance`, the step is cut into that many pieces (at most
/// `max_substeps`) so no contact can begin and end between two samples.
fn next_sample(
    trajectory: &Trajectory,
    bounds: &[MotionBound],
    current: &Sample,
    clearance: f64,
    options: &ReplayOptions,
) -> (Option<Sample>, f64, bool) {
    let duration = trajectory.duration_s();
    if current.time_s >= duration {
        return (None, options.dt_s, false);
    }
    let mut next_t = (current.time_s + options.dt_s).min(duration);
    let mut next = trajectory.sample(next_t);
    let delta: f64 = bounds
        .iter()
        .enumerate()
        .map(|(a, b)| b.displacement(&current.q[a], &next.q[a]))
        .sum();
    let mut subdivided = false;
    if clearance > 0.0 && delta > clearance {
        let pieces = ((delta / clearance).ceil() as usize).clamp(2, options.max_substeps.max(2));
        next_t = current.time_s + (next_t - current.time_s) / pieces as f64;
        next = trajectory.sample(next_t);
        subdivided = true;
    }
    let h = next_t - current.time_s;
    (Some(next), h, subdivided)
}

/// Certifies the planned motion from `now` to `to` (sample and its planned clearances). The
/// last sample (`to` is `None`) is certified as a piece without motion, so a plan that never
/// moves still reports its (exact) certified clearance.
fn certify_to(
    certifier: &mut Certifier<'_>,
    monitor: &mut Monitor<'_>,
    (current, plan_now): (&Sample, &StepClearances),
    to: Option<(&Sample, &StepClearances)>,
) {
    let (next, plan_next) = to.unwrap_or((current, plan_now));
    // A sample's `q` is the trajectory's configuration at its `tick`, bit for bit.
    certifier.step(
        monitor,
        (current.tick, current.time_s, &current.q, plan_now),
        (next.tick, next.time_s, &next.q, plan_next),
    );
}

/// Drives every arm's joints towards `next` over `h` seconds (kinematic: joint velocities;
/// servo: motor targets), or holds them at the end of the plan.
fn drive_joints(
    scene: &Scene,
    world: &mut SimWorld,
    current: &Sample,
    next: Option<&Sample>,
    h: f64,
    options: &ReplayOptions,
) {
    for a in 0..scene.arms.len() {
        match (options.mode, next) {
            (Mode::Kinematic, Some(next)) => {
                let now = world.joint_positions(a);
                let v: Vec<f64> = next.q[a]
                    .iter()
                    .zip(&now)
                    .map(|(x, y)| (x - y) / h)
                    .collect();
                world.set_joint_velocities(a, &v);
            }
            (Mode::Kinematic, None) => {
                let zero = vec![0.0; scene.arms[a].robot.dof()];
                world.set_joint_velocities(a, &zero);
            }
            (Mode::Servo, Some(next)) => {
                world.set_motor_targets(a, &next.q[a], &next.qdot[a], &options.servo);
            }
            (Mode::Servo, None) => {
                let zero = vec![0.0; scene.arms[a].robot.dof()];
                world.set_motor_targets(a, &current.q[a], &zero, &options.servo);
            }
        }
    }
}
