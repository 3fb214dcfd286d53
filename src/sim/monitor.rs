//! The contact monitor: judges every physics sample from (a) Rapier's touching contacts, (b) our
//! exact SSV distances on the link poses Rapier reports and (c) the planner's SSV clearance of
//! the planned configuration at the same time, and keeps minima, events and the first failure.
//! It owns no physics; the replay hands it poses and contacts that describe one sample.

use nalgebra::{Isometry3, Point3};

use std::sync::Arc;

use crate::collision::{PosedArm, ShapeRef, Shapes};
use crate::geometry::BoundingBall;
use crate::scene::Scene;

use super::warm::{Memory, Odometer, PairMemory, Pairs, nearest_warm};
use super::world::{ColliderOwner, RapierContact};

/// Which kind of pair a clearance or contact is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PairClass {
    /// Two different arms.
    ArmArm,
    /// An arm and a static obstacle.
    ArmObstacle,
    /// Two shapes of one arm (non-adjacent, not allowed by the robot file).
    ArmSelf,
}

impl PairClass {
    /// The class's name in reports: `arm-arm`, `arm-obstacle` or `arm-self`.
    pub fn as_str(self) -> &'static str {
        match self {
            PairClass::ArmArm => "arm-arm",
            PairClass::ArmObstacle => "arm-obstacle",
            PairClass::ArmSelf => "arm-self",
        }
    }
}

/// What a channel compares: one arm pair, one arm against one obstacle, or one arm with itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Channel {
    Arms(usize, usize),
    Obstacle(usize, usize),
    Own(usize),
}

/// The nearest pair of one channel at one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// Index of the channel (pair of groups) this clearance belongs to, in the monitor's order.
    pub channel: usize,
    /// What kind of pair the channel checks.
    pub class: PairClass,
    /// The arm of `a`, and the arm of `b` (`None` for an obstacle).
    pub arm_a: usize,
    /// The arm of `b`; `None` when `b` is an obstacle.
    pub arm_b: Option<usize>,
    /// `arm/shape` (the planner's naming) or the obstacle name.
    pub a: Arc<str>,
    /// `arm/shape` or the obstacle name of the second shape.
    pub b: Arc<str>,
    /// The link names of `a` and `b` (the obstacle name for an obstacle).
    pub link_a: Arc<str>,
    /// The link name of `b` (the obstacle name for an obstacle).
    pub link_b: Arc<str>,
    /// Signed surface distance (m); negative = overlap.
    pub distance_m: f64,
    /// Witness point on `a`'s surface (m, world frame).
    pub witness_a: Point3<f64>,
    /// Witness point on `b`'s surface (m, world frame).
    pub witness_b: Point3<f64>,
}

/// Whether clearance `d` fails `required`; a NaN clearance fails (it is never a pass).
pub(super) fn short_of(d: f64, required: f64) -> bool {
    d.is_nan() || d < required
}

/// A clearance together with when it happened.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedClearance {
    /// Replay time (s) of the sample.
    pub time_s: f64,
    /// Fractional plan tick of the sample (tick k = the plan's k-th configuration).
    pub tick: f64,
    /// The nearest pair at that sample.
    pub clearance: Clearance,
}

/// A certified lower bound on one channel's clearance over one piece of the planned motion
/// (continuous time, linear joint interpolation between ticks; see `certify`).
#[derive(Debug, Clone, PartialEq)]
pub struct CertifiedBound {
    /// What kind of pair the channel checks.
    pub class: PairClass,
    /// The arm of `a`.
    pub arm_a: usize,
    /// The arm of `b`; `None` when `b` is an obstacle.
    pub arm_b: Option<usize>,
    /// Lower bound (m) on the signed clearance anywhere on the piece.
    pub lower_bound_m: f64,
    /// The piece: fractional plan ticks and replay times (s) of its ends.
    pub from_tick: f64,
    /// Fractional plan tick of the piece's end.
    pub to_tick: f64,
    /// Replay time (s) of the piece's start.
    pub from_s: f64,
    /// Replay time (s) of the piece's end.
    pub to_s: f64,
    /// The nearest pair at the nearer end of the piece.
    pub a: Arc<str>,
    /// Second shape of that pair (`arm/shape` or obstacle name).
    pub b: Arc<str>,
}

/// The start of a touching interval of one collider pair, as Rapier reported it.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactEvent {
    /// Replay time (s) at which the touching started.
    pub time_s: f64,
    /// Fractional plan tick at which the touching started.
    pub tick: f64,
    /// What kind of pair touched.
    pub class: PairClass,
    /// First collider (`arm/shape` or obstacle name).
    pub a: String,
    /// Second collider (`arm/shape` or obstacle name).
    pub b: String,
    /// Link of `a` (the obstacle name for an obstacle).
    pub link_a: String,
    /// Link of `b` (the obstacle name for an obstacle).
    pub link_b: String,
    /// Deepest penetration Rapier reported (m, positive = overlap).
    pub depth_m: f64,
    /// The deepest contact point (m, world frame).
    pub point_in_world: Point3<f64>,
}

/// The earliest reason the replay fails.
#[derive(Debug, Clone, PartialEq)]
pub enum FirstFailure {
    /// Rapier reported a touching pair.
    Contact(ContactEvent),
    /// An SSV clearance on Rapier's poses below the required minimum (negative = overlap).
    Clearance {
        /// The violating clearance and when it happened.
        at: TimedClearance,
        /// The clearance (m) that was required.
        required_m: f64,
    },
    /// Kinematic replay: Rapier's poses are not our model's (residual above tolerance).
    ModelMismatch {
        /// Replay time (s) of the mismatch.
        time_s: f64,
        /// Fractional plan tick of the mismatch.
        tick: f64,
        /// Clearance or pose residual (m) that exceeded its tolerance.
        residual_m: f64,
    },
    /// The planned motion over a piece of one physics step could not be proven to keep the
    /// required clearance within the subdivision limit (and no sample below it was found).
    Uncertified {
        /// The piece whose lower bound stayed below `required_m`.
        bound: CertifiedBound,
        /// The clearance (m) that was required.
        required_m: f64,
    },
    /// Servo replay: tracking outside tolerance.
    Tracking {
        /// Replay time (s) of the failure.
        time_s: f64,
        /// Fractional plan tick of the failure.
        tick: f64,
        /// The arm that lost track.
        arm: String,
        /// Worst joint error (rad) at that sample.
        joint_error_rad: f64,
        /// Tool (flange) deviation (m) at that sample.
        tool_error_m: f64,
    },
}

impl FirstFailure {
    /// Replay time (s) at which the failure happened (a piece's start for `Uncertified`).
    pub fn time_s(&self) -> f64 {
        match self {
            FirstFailure::Contact(c) => c.time_s,
            FirstFailure::Clearance { at, .. } => at.time_s,
            FirstFailure::Uncertified { bound, .. } => bound.from_s,
            FirstFailure::ModelMismatch { time_s, .. } | FirstFailure::Tracking { time_s, .. } => {
                *time_s
            }
        }
    }
}

/// The clearances of one sample, one per channel, in channel order.
#[derive(Debug, Clone, PartialEq)]
pub struct StepClearances {
    /// One clearance per channel, in channel order.
    pub channels: Vec<Clearance>,
}

impl StepClearances {
    /// The smallest distance (m), infinity when there is no channel.
    pub fn min_distance_m(&self) -> f64 {
        self.channels
            .iter()
            .map(|c| c.distance_m)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Per-arm minima over the whole replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSummary {
    /// Arm name.
    pub name: String,
    /// Smallest sampled clearance to another arm (`None` with one arm).
    pub min_arm: Option<TimedClearance>,
    /// Smallest sampled clearance to an obstacle (`None` without obstacles).
    pub min_obstacle: Option<TimedClearance>,
    /// Smallest sampled clearance between the arm's own shapes (`None` without self pairs).
    pub min_self: Option<TimedClearance>,
    /// Certified lower bounds over the whole replay, per pair class (continuous time).
    pub certified_arm: Option<CertifiedBound>,
    /// Certified lower bound to the obstacles over the whole replay.
    pub certified_obstacle: Option<CertifiedBound>,
    /// Certified lower bound between the arm's own shapes over the whole replay.
    pub certified_self: Option<CertifiedBound>,
    /// Contact events that involve this arm.
    pub contacts: usize,
    /// Servo mode: worst joint tracking error (rad) and tool (flange) deviation (m).
    pub max_joint_error_rad: f64,
    /// Servo mode: worst tool (flange) deviation (m); 0 in kinematic mode.
    pub max_tool_error_m: f64,
}

/// Everything the monitor concluded.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Physics samples judged.
    pub samples: usize,
    /// Per-arm minima, in scene order.
    pub arms: Vec<ArmSummary>,
    /// Contact events (start of each touching interval per pair), by time then names.
    pub contacts: Vec<ContactEvent>,
    /// Samples at which at least one pair touched in Rapier.
    pub contact_samples: usize,
    /// Largest |(b) − (c)| over channels and samples (m).
    pub max_clearance_residual_m: f64,
    /// Largest link-origin distance between Rapier's poses and our FK of the plan (m).
    pub max_pose_residual_m: f64,
    /// The smallest sampled clearance over all channels.
    pub min_clearance: Option<TimedClearance>,
    /// The smallest certified lower bound over all channels and the whole planned motion.
    pub certified_min: Option<CertifiedBound>,
    /// Clearance evaluations of the planned motion made to certify it (samples included).
    pub certification_evaluations: usize,
    /// Pieces of physics steps that were bisected to certify them.
    pub certification_bisections: usize,
    /// The earliest SSV clearance below the required one (at a sample, on Rapier's poses, or
    /// between samples, on the planned motion).
    pub first_violation: Option<TimedClearance>,
    /// The earliest piece that could not be certified.
    pub first_uncertified: Option<CertifiedBound>,
    /// The earliest model mismatch or tracking failure.
    pub first_model_failure: Option<FirstFailure>,
    /// The failure that decides the verdict: the earliest of the first violation, uncertified piece and model failure.
    pub first_failure: Option<FirstFailure>,
}

/// What the nearest-pair searches of one stream of poses (Rapier's, or the planned ones)
/// remember between calls, per channel and per arm (see `warm`).
#[derive(Debug, Default)]
struct Stream {
    /// Per channel: the position of its last answer in its pair order.
    hints: Vec<Option<usize>>,
    /// Per channel: the pairs' remembered lower bounds.
    pairs: Vec<PairMemory>,
    /// Per arm: how far its shapes have moved in this stream.
    odometers: Vec<Odometer>,
}

impl Stream {
    fn new(scene: &Scene, channels: usize) -> Stream {
        Stream {
            hints: vec![None; channels],
            pairs: vec![PairMemory::default(); channels],
            odometers: vec![Odometer::default(); scene.arms.len()],
        }
    }
}

/// The memory of one channel between arm `x` and arm `y` (`None`: a static obstacle).
fn memory_of<'m>(
    pairs: &'m mut PairMemory,
    odometers: &'m [Odometer],
    x: usize,
    y: Option<usize>,
) -> Memory<'m> {
    Memory {
        pairs,
        travelled_a: &odometers[x].travelled_m,
        travelled_b: y.map_or(&[0.0][..], |y| &odometers[y].travelled_m),
    }
}

/// Accumulates the judgement over samples.
pub struct Monitor<'a> {
    scene: &'a Scene,
    channels: Vec<Channel>,
    self_pairs: Vec<Vec<(usize, usize)>>,
    required_m: f64,
    mismatch_tolerance_m: Option<f64>,
    touching: Vec<(ColliderOwner, ColliderOwner)>,
    summary: Summary,
    /// Each arm's shapes on Rapier's poses (b) and on our FK of the plan (c).
    posed: Vec<PosedArm>,
    planned: Vec<PosedArm>,
    /// What the searches on Rapier's poses (b) and on the planned ones (c) remember from one
    /// pose to the next (`warm`); it only saves work, the answers do not depend on it.
    warm_posed: Stream,
    warm_planned: Stream,
    obstacle_bounds: Vec<BoundingBall>,
    /// `[arm][shape]`: (`arm/shape`, `arm/link`).
    shape_names: Vec<Vec<(Arc<str>, Arc<str>)>>,
    obstacle_names: Vec<Arc<str>>,
}

impl<'a> Monitor<'a> {
    /// `required_m`: the smallest acceptable SSV clearance. `mismatch_tolerance_m`: the largest
    /// acceptable model residual (kinematic mode), `None` to skip that check (servo mode).
    pub fn new(
        scene: &'a Scene,
        required_m: f64,
        mismatch_tolerance_m: Option<f64>,
    ) -> Monitor<'a> {
        let n = scene.arms.len();
        let mut channels = Vec::new();
        for a in 0..n {
            for b in a + 1..n {
                channels.push(Channel::Arms(a, b));
            }
        }
        for a in 0..n {
            for o in 0..scene.obstacles.len() {
                channels.push(Channel::Obstacle(a, o));
            }
            if !scene.arms[a].robot.self_collision_pairs().is_empty() {
                channels.push(Channel::Own(a));
            }
        }
        let count = channels.len();
        Monitor {
            scene,
            channels,
            self_pairs: scene
                .arms
                .iter()
                .map(|a| a.robot.self_collision_pairs())
                .collect(),
            required_m,
            mismatch_tolerance_m,
            touching: Vec::new(),
            summary: Summary {
                samples: 0,
                arms: scene
                    .arms
                    .iter()
                    .map(|a| ArmSummary {
                        name: a.name.clone(),
                        min_arm: None,
                        min_obstacle: None,
                        min_self: None,
                        certified_arm: None,
                        certified_obstacle: None,
                        certified_self: None,
                        contacts: 0,
                        max_joint_error_rad: 0.0,
                        max_tool_error_m: 0.0,
                    })
                    .collect(),
                contacts: Vec::new(),
                contact_samples: 0,
                max_clearance_residual_m: 0.0,
                max_pose_residual_m: 0.0,
                min_clearance: None,
                certified_min: None,
                certification_evaluations: 0,
                certification_bisections: 0,
                first_violation: None,
                first_uncertified: None,
                first_model_failure: None,
                first_failure: None,
            },
            posed: scene.arms.iter().map(PosedArm::empty).collect(),
            planned: scene.arms.iter().map(PosedArm::empty).collect(),
            warm_posed: Stream::new(scene, count),
            warm_planned: Stream::new(scene, count),
            obstacle_bounds: scene
                .obstacles
                .iter()
                .map(|o| o.ssv.bounding_ball())
                .collect(),
            // Rendered once: every sample's clearances carry them.
            shape_names: scene
                .arms
                .iter()
                .enumerate()
                .map(|(arm, a)| {
                    a.robot
                        .shapes
                        .iter()
                        .enumerate()
                        .map(|(shape, s)| {
                            (
                                Arc::from(ShapeRef { arm, shape }.name(scene).to_string()),
                                Arc::from(format!("{}/{}", a.name, a.robot.links[s.link])),
                            )
                        })
                        .collect()
                })
                .collect(),
            obstacle_names: scene
                .obstacles
                .iter()
                .map(|o| Arc::from(o.name.as_str()))
                .collect(),
        }
    }

    fn owner_names(&self, o: ColliderOwner) -> (String, String) {
        match o {
            ColliderOwner::Arm { arm, shape } => {
                let (name, link) = self.shape_names(arm, shape);
                (name.to_string(), link.to_string())
            }
            ColliderOwner::Obstacle { index } => {
                let name = self.scene.obstacles[index].name.clone();
                (name.clone(), name)
            }
        }
    }

    fn shape_names(&self, arm: usize, shape: usize) -> (Arc<str>, Arc<str>) {
        self.shape_names[arm][shape].clone()
    }

    /// The clearance of every channel for the posed arms `arms` (all of the scene's), each
    /// channel's search warm-started from `warm` (whose odometers are at `arms`' poses).
    fn clearances(&self, arms: &[PosedArm], warm: &mut Stream) -> StepClearances {
        let mut out = Vec::with_capacity(self.channels.len());
        for channel in 0..self.channels.len() {
            out.extend(self.channel_clearance(arms, channel, warm));
        }
        StepClearances { channels: out }
    }

    /// The clearance of `channel` for the posed arms `arms` (only the channel's arms are read),
    /// warm-started from `warm`; `None` for a channel without shapes.
    fn channel_clearance(
        &self,
        arms: &[PosedArm],
        channel: usize,
        warm: &mut Stream,
    ) -> Option<Clearance> {
        let shapes = |a: usize| arms[a].shapes();
        let Stream {
            hints,
            pairs: memories,
            odometers,
        } = warm;
        let (hint, pair_memory) = (&mut hints[channel], &mut memories[channel]);
        let (class, (arm_a, arm_b), a, b, link_a, link_b, d) = match self.channels[channel] {
            Channel::Arms(a, b) => {
                let (x, y) = (shapes(a), shapes(b));
                let pairs = Pairs::All {
                    n: x.len(),
                    m: y.len(),
                };
                nearest_warm(
                    x,
                    y,
                    pairs,
                    hint,
                    Some(memory_of(pair_memory, odometers, a, Some(b))),
                )
                .map(|(i, j, d)| {
                    let (na, la) = self.shape_names(a, i);
                    let (nb, lb) = self.shape_names(b, j);
                    (PairClass::ArmArm, (a, Some(b)), na, nb, la, lb, d)
                })
            }
            Channel::Obstacle(a, o) => {
                let obstacle = Shapes::one(&self.scene.obstacles[o].ssv, &self.obstacle_bounds[o]);
                let pairs = Pairs::All {
                    n: shapes(a).len(),
                    m: 1,
                };
                nearest_warm(
                    shapes(a),
                    obstacle,
                    pairs,
                    hint,
                    Some(memory_of(pair_memory, odometers, a, None)),
                )
                .map(|(i, _, d)| {
                    let (na, la) = self.shape_names(a, i);
                    let name = self.obstacle_names[o].clone();
                    (
                        PairClass::ArmObstacle,
                        (a, None),
                        na,
                        name.clone(),
                        la,
                        name,
                        d,
                    )
                })
            }
            Channel::Own(a) => {
                let pairs = Pairs::List(&self.self_pairs[a]);
                nearest_warm(
                    shapes(a),
                    shapes(a),
                    pairs,
                    hint,
                    Some(memory_of(pair_memory, odometers, a, Some(a))),
                )
                .map(|(i, j, d)| {
                    let (na, la) = self.shape_names(a, i);
                    let (nb, lb) = self.shape_names(a, j);
                    (PairClass::ArmSelf, (a, Some(a)), na, nb, la, lb, d)
                })
            }
        }?;
        Some(Clearance {
            channel,
            class,
            arm_a,
            arm_b,
            a,
            b,
            link_a,
            link_b,
            distance_m: d.distance,
            witness_a: d.witness_a,
            witness_b: d.witness_b,
        })
    }

    /// Keeps the earliest failure; at the same sample a Rapier contact wins over the others.
    fn fail(&mut self, f: FirstFailure) {
        let is_contact = |x: &FirstFailure| matches!(x, FirstFailure::Contact(_));
        if self.summary.first_failure.as_ref().is_none_or(|g| {
            f.time_s() < g.time_s()
                || (f.time_s() == g.time_s() && is_contact(&f) && !is_contact(g))
        }) {
            self.summary.first_failure = Some(f);
        }
    }

    /// Judges one sample. `rapier_links[arm]` are the link poses Rapier holds for the sample and
    /// `here` their clearances (from [`Monitor::measure`]), `planned_links[arm]` our FK of the
    /// planned configuration at the same time and `plan` its clearances (from
    /// [`Monitor::planned_clearances`]), `contacts` the narrow-phase pairs touching at those
    /// poses.
    #[allow(clippy::too_many_arguments)]
    pub fn observe(
        &mut self,
        time_s: f64,
        tick: f64,
        rapier_links: &[Vec<Isometry3<f64>>],
        planned_links: &[Vec<Isometry3<f64>>],
        here: &StepClearances,
        plan: &StepClearances,
        contacts: &[RapierContact],
    ) {
        self.summary.samples += 1;

        // (c) residuals.
        let mut residual: f64 = 0.0;
        for (x, y) in here.channels.iter().zip(&plan.channels) {
            residual = residual.max((x.distance_m - y.distance_m).abs());
        }
        let mut pose_residual: f64 = 0.0;
        for (r, p) in rapier_links.iter().zip(planned_links) {
            for (x, y) in r.iter().zip(p) {
                pose_residual =
                    pose_residual.max((x.translation.vector - y.translation.vector).norm());
            }
        }
        self.summary.max_clearance_residual_m = self.summary.max_clearance_residual_m.max(residual);
        self.summary.max_pose_residual_m = self.summary.max_pose_residual_m.max(pose_residual);
        if let Some(tol) = self.mismatch_tolerance_m {
            let worst = residual.max(pose_residual);
            if worst > tol {
                let f = FirstFailure::ModelMismatch {
                    time_s,
                    tick,
                    residual_m: worst,
                };
                self.summary.first_model_failure.get_or_insert(f.clone());
                self.fail(f);
            }
        }

        // (b) minima and violations.
        for c in &here.channels {
            self.sampled(time_s, tick, c);
        }

        // (a) Rapier contacts: one event when a pair starts touching.
        if !contacts.is_empty() {
            self.summary.contact_samples += 1;
        }
        let mut now: Vec<(ColliderOwner, ColliderOwner)> = Vec::with_capacity(contacts.len());
        for c in contacts {
            now.push((c.a, c.b));
            if self.touching.contains(&(c.a, c.b)) {
                continue;
            }
            let class = match (c.a, c.b) {
                (ColliderOwner::Arm { arm: x, .. }, ColliderOwner::Arm { arm: y, .. })
                    if x == y =>
                {
                    PairClass::ArmSelf
                }
                (ColliderOwner::Arm { .. }, ColliderOwner::Arm { .. }) => PairClass::ArmArm,
                _ => PairClass::ArmObstacle,
            };
            let (a, link_a) = self.owner_names(c.a);
            let (b, link_b) = self.owner_names(c.b);
            let event = ContactEvent {
                time_s,
                tick,
                class,
                a,
                b,
                link_a,
                link_b,
                depth_m: c.depth_m,
                point_in_world: c.point_in_world,
            };
            for owner in [c.a, c.b] {
                if let ColliderOwner::Arm { arm, .. } = owner {
                    self.summary.arms[arm].contacts += 1;
                }
            }
            self.fail(FirstFailure::Contact(event.clone()));
            self.summary.contacts.push(event);
        }
        self.touching = now;
    }

    /// One sampled clearance on Rapier's poses: minima per arm and class, and the verdict.
    fn sampled(&mut self, time_s: f64, tick: f64, c: &Clearance) {
        let timed = || TimedClearance {
            time_s,
            tick,
            clearance: c.clone(),
        };
        let mut arms = vec![c.arm_a];
        arms.extend(c.arm_b.filter(|b| *b != c.arm_a));
        for a in arms {
            let s = &mut self.summary.arms[a];
            let slot = match c.class {
                PairClass::ArmArm => &mut s.min_arm,
                PairClass::ArmObstacle => &mut s.min_obstacle,
                PairClass::ArmSelf => &mut s.min_self,
            };
            if slot
                .as_ref()
                .is_none_or(|m| c.distance_m < m.clearance.distance_m)
            {
                *slot = Some(timed());
            }
        }
        if self
            .summary
            .min_clearance
            .as_ref()
            .is_none_or(|m| c.distance_m < m.clearance.distance_m)
        {
            self.summary.min_clearance = Some(timed());
        }
        if short_of(c.distance_m, self.required_m) {
            self.violation(timed());
        }
    }

    /// A clearance below the required one, at a sample or found between samples.
    pub(super) fn violation(&mut self, at: TimedClearance) {
        if self
            .summary
            .first_violation
            .as_ref()
            .is_none_or(|v| at.time_s < v.time_s)
        {
            self.summary.first_violation = Some(at.clone());
        }
        self.fail(FirstFailure::Clearance {
            at,
            required_m: self.required_m,
        });
    }

    /// A piece of planned motion that could not be certified.
    pub(super) fn uncertified(&mut self, bound: CertifiedBound) {
        if self
            .summary
            .first_uncertified
            .as_ref()
            .is_none_or(|u| bound.from_s < u.from_s)
        {
            self.summary.first_uncertified = Some(bound.clone());
        }
        self.fail(FirstFailure::Uncertified {
            bound,
            required_m: self.required_m,
        });
    }

    /// Keeps `bound` where it is the smallest of its arms and class, and overall.
    pub(super) fn certified(&mut self, bound: CertifiedBound) {
        let lower = |slot: &Option<CertifiedBound>| {
            slot.as_ref()
                .is_none_or(|m| bound.lower_bound_m < m.lower_bound_m)
        };
        let mut arms = vec![bound.arm_a];
        arms.extend(bound.arm_b.filter(|b| *b != bound.arm_a));
        for a in arms {
            let s = &mut self.summary.arms[a];
            let slot = match bound.class {
                PairClass::ArmArm => &mut s.certified_arm,
                PairClass::ArmObstacle => &mut s.certified_obstacle,
                PairClass::ArmSelf => &mut s.certified_self,
            };
            if lower(slot) {
                *slot = Some(bound.clone());
            }
        }
        if lower(&self.summary.certified_min) {
            self.summary.certified_min = Some(bound);
        }
    }

    pub(super) fn count_certification(&mut self, evaluations: usize, bisections: usize) {
        self.summary.certification_evaluations += evaluations;
        self.summary.certification_bisections += bisections;
    }

    pub(super) fn required_m(&self) -> f64 {
        self.required_m
    }

    /// The channels, in the order of `Clearance::channel`.
    pub(super) fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// The self-collision shape pairs of `arm`.
    pub(super) fn self_pairs(&self, arm: usize) -> &[(usize, usize)] {
        &self.self_pairs[arm]
    }

    /// (c): the clearances of every channel for our FK of the planned configuration.
    pub fn planned_clearances(&mut self, planned_links: &[Vec<Isometry3<f64>>]) -> StepClearances {
        for ((arm, posed), links) in self
            .scene
            .arms
            .iter()
            .zip(&mut self.planned)
            .zip(planned_links)
        {
            posed.set_links(arm, links);
        }
        for (odometer, posed) in self.warm_planned.odometers.iter_mut().zip(&self.planned) {
            odometer.pose(&posed.ssvs);
        }
        let mut warm = std::mem::take(&mut self.warm_planned);
        let out = self.clearances(&self.planned, &mut warm);
        self.warm_planned = warm;
        out
    }

    /// (c) for one channel: its clearance for our FK of the planned configuration, the same
    /// value and pair as that channel's entry of [`Monitor::planned_clearances`]. Only the
    /// channel's arms are posed and read (`planned_links` of the others may be stale), which is
    /// why the certificate's refinement, which follows one channel, calls this instead.
    pub(super) fn planned_channel_clearance(
        &mut self,
        planned_links: &[Vec<Isometry3<f64>>],
        channel: usize,
    ) -> Option<Clearance> {
        for a in self.channel_arms(channel) {
            self.planned[a].set_links(&self.scene.arms[a], &planned_links[a]);
            self.warm_planned.odometers[a].pose(&self.planned[a].ssvs);
        }
        let mut warm = std::mem::take(&mut self.warm_planned);
        let out = self.channel_clearance(&self.planned, channel, &mut warm);
        self.warm_planned = warm;
        out
    }

    /// The arms a channel reads: one or two.
    pub(super) fn channel_arms(&self, channel: usize) -> impl Iterator<Item = usize> + use<> {
        let (a, b) = match self.channels[channel] {
            Channel::Arms(a, b) => (a, Some(b)),
            Channel::Obstacle(a, _) | Channel::Own(a) => (a, None),
        };
        std::iter::once(a).chain(b)
    }

    /// (b): the clearances of every channel on the link poses Rapier reports.
    pub fn measure(&mut self, rapier_links: &[Vec<Isometry3<f64>>]) -> StepClearances {
        for ((arm, posed), links) in self
            .scene
            .arms
            .iter()
            .zip(&mut self.posed)
            .zip(rapier_links)
        {
            posed.set_links(arm, links);
        }
        for (odometer, posed) in self.warm_posed.odometers.iter_mut().zip(&self.posed) {
            odometer.pose(&posed.ssvs);
        }
        let mut warm = std::mem::take(&mut self.warm_posed);
        let out = self.clearances(&self.posed, &mut warm);
        self.warm_posed = warm;
        out
    }

    /// Servo mode: records the tracking error of `arm` at one sample and fails beyond the
    /// tolerances.
    pub fn observe_tracking(
        &mut self,
        time_s: f64,
        tick: f64,
        arm: usize,
        joint_error_rad: f64,
        tool_error_m: f64,
        tolerance: (f64, f64),
    ) {
        let s = &mut self.summary.arms[arm];
        s.max_joint_error_rad = s.max_joint_error_rad.max(joint_error_rad);
        s.max_tool_error_m = s.max_tool_error_m.max(tool_error_m);
        if joint_error_rad > tolerance.0 || tool_error_m > tolerance.1 {
            let f = FirstFailure::Tracking {
                time_s,
                tick,
                arm: s.name.clone(),
                joint_error_rad,
                tool_error_m,
            };
            self.summary.first_model_failure.get_or_insert(f.clone());
            self.fail(f);
        }
    }

    /// Ends the replay and returns what the monitor concluded.
    pub fn finish(mut self) -> Summary {
        self.summary.contacts.sort_by(|x, y| {
            x.time_s
                .total_cmp(&y.time_s)
                .then_with(|| x.a.cmp(&y.a))
                .then_with(|| x.b.cmp(&y.b))
        });
        self.summary
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Point3, Translation3};

    use super::*;
    use crate::geometry::{PointSsv, Ssv};
    use crate::robot::Robot;
    use crate::scene::{Obstacle, ObstacleKind};

    /// A one-joint robot: link 1 carries `ball` (a point SSV at its origin) and `far` (its
    /// second shape), both given as TOML shape tables.
    fn robot(name: &str, shapes: &str) -> Robot {
        let text = format!(
            r#"
name = "{name}"
base_link = "base"

[[joint]]
name = "j1"
link = "link1"
a_mm = 0.0
alpha_deg = 0.0
d_mm = 0.0
lower_deg = -90.0
upper_deg = 90.0
velocity_deg_s = 90.0
effort_nm = 10.0
{shapes}
"#
        );
        Robot::from_text(std::path::Path::new("toy.dh.toml"), &text).expect("toy robot")
    }

    /// Two toy arms 1 m apart along x and one obstacle below the first. By hand:
    /// A/ball (r 0.1 at the origin) – B/ball (r 0.2 at x = 1) are 1 − 0.3 = 0.7 m apart, the
    /// nearest arm pair (A/ball – B/stick, the segment x = 1, z 0.5..1.5, r 0.05: √1.25 − 0.15
    /// = 0.968; A/far at x = −2: 2.7 and farther); A/ball – the obstacle (r 0.25 at z = −1):
    /// 1 − 0.35 = 0.65; B/ball – obstacle: √2 − 0.45 = 0.964 (B/stick 1.503).
    fn toy_scene() -> Scene {
        let path =
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
        let mut scene = Scene::load(&path).expect("paper scene loads");
        scene.arms.truncate(2);
        let point = |name: &str, x: f64, r: f64| {
            format!(
                "[[shape]]\nname = \"{name}\"\nlink = \"link1\"\nkind = \"point\"\ncenter_mm = [{x}, 0.0, 0.0]\nradius_mm = {r}\n"
            )
        };
        let a = robot(
            "a",
            &(point("ball", 0.0, 100.0) + &point("far", -2000.0, 100.0)),
        );
        let b = robot(
            "b",
            &(point("ball", 0.0, 200.0)
                + "[[shape]]\nname = \"stick\"\nlink = \"link1\"\nkind = \"line\"\nfrom_mm = [0.0, 0.0, 500.0]\nto_mm = [0.0, 0.0, 1500.0]\nradius_mm = 50.0\n"),
        );
        for (arm, (name, robot, x)) in scene.arms.iter_mut().zip([("A", a, 0.0), ("B", b, 1.0)]) {
            arm.name = name.into();
            arm.world_from_base = Isometry3::translation(x, 0.0, 0.0);
            arm.start_rad = vec![0.0];
            arm.goal_rad = vec![0.0];
            arm.robot = robot;
        }
        scene.obstacles = vec![Obstacle {
            name: "block".into(),
            kind: ObstacleKind::Sphere,
            ssv: Ssv::Point(PointSsv {
                center: Point3::new(0.0, 0.0, -1.0),
                radius: 0.25,
            }),
        }];
        scene
    }

    /// The monitor names the hand-worked nearest pair of every channel with its distance and
    /// witness points, from link poses given directly (as Rapier reports them).
    #[test]
    fn measure_reports_the_hand_worked_nearest_pairs() {
        let scene = toy_scene();
        let mut monitor = Monitor::new(&scene, 0.02, None);
        let links: Vec<Vec<Isometry3<f64>>> = [0.0, 1.0]
            .iter()
            .map(|&x| {
                vec![Isometry3::from_parts(Translation3::new(x, 0.0, 0.0), Default::default()); 2]
            })
            .collect();
        let got = monitor.measure(&links);
        let found: Vec<(PairClass, &str, &str)> = got
            .channels
            .iter()
            .map(|c| (c.class, &*c.a, &*c.b))
            .collect();
        assert_eq!(
            found,
            [
                (PairClass::ArmArm, "A/ball", "B/ball"),
                (PairClass::ArmObstacle, "A/ball", "block"),
                (PairClass::ArmObstacle, "B/ball", "block"),
            ]
        );
        let close = |x: f64, y: f64| (x - y).abs() < 1e-12;
        let arm_arm = &got.channels[0];
        assert!(close(arm_arm.distance_m, 0.7), "{arm_arm:?}");
        assert!((arm_arm.witness_a - Point3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
        assert!((arm_arm.witness_b - Point3::new(0.8, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!((&*arm_arm.link_a, &*arm_arm.link_b), ("A/link1", "B/link1"));
        assert!(close(got.channels[1].distance_m, 0.65));
        assert!(close(got.channels[2].distance_m, 2f64.sqrt() - 0.45));
        assert!(close(got.min_distance_m(), 0.65));
    }
}
