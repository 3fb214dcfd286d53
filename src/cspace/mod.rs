//! The paper's configuration space of one arm (section 3.1.2): the lattice of its planning
//! joints, which nodes are free (clear of static obstacles and of itself by the safety margin,
//! and not singular), and each node's flange (TCP) position in the world, the Cartesian C-space.
//! Owns the rule that gives every node a full joint vector; it does not search (that is
//! `search`) and knows nothing of the other arms (dynamic obstacles come later).
//!
//! # The rule for the non-planning joints
//!
//! A node fixes only the planning joints `q_p`. Its full configuration is defined node-locally:
//! with `p_s`, `p_g` the planning-joint parts of the scene's start and goal,
//! `s(q_p) = clamp(((q_p − p_s)·(p_g − p_s)) / |p_g − p_s|², 0, 1)` (`s = 0` when
//! `p_g == p_s`), and every non-planning joint is `(1 − s)·start + s·goal`, the same as
//! `start + s·(goal − start)` but exact at both ends. The start node therefore carries exactly
//! the scene's start and the goal node exactly its goal (`s` is exactly 0 and 1 there), and every
//! configuration a path can visit is a lattice node whose full configuration was checked.
//!
//! # Free nodes
//!
//! A node is free iff every shape of the arm is at least `safety_margin_m` from every static
//! obstacle, every pair of [`Robot::self_collision_pairs`](crate::robot::Robot) is at least
//! that far apart (signed SSV distances, `>=` is clear), and
//! [`Robot::singularity`](crate::robot::Robot) reports no `kind` at the arm's
//! `singularity_threshold`. A robot without a spherical wrist is judged by the normalised
//! Jacobian measure (`Singularity::jacobian`, same threshold), evaluated at each node (the
//! sweep bounds that skip nodes cover the spherical-wrist measures only). A blocked node is
//! counted once, under the first failing check in that order.

mod build;
mod posture;
mod preflight;
#[cfg(test)]
mod tests;

use std::time::Duration;

use nalgebra::Point3;

use crate::progress::Progress;
use crate::scene::Scene;
use crate::search::{Lattice, LatticeError};

pub use build::{MAX_THREADS, default_threads};
pub use preflight::{
    BYTES_PER_NODE, BYTES_PER_UNIT, DEFAULT_MAX_NODES, Estimate, MAX_PLAN_TICKS, preflight_scene,
};

/// Joint values within this distance (rad) of a lattice value are on the lattice.
pub const LATTICE_TOLERANCE_RAD: f64 = 1e-9;

/// The heuristic is the straight-line TCP distance to the goal scaled by this factor, a relative
/// 1e-12 below 1, so that consistency survives floating-point rounding (see
/// [`CSpace::heuristic`]).
const HEURISTIC_SCALE: f64 = 1.0 - 1e-12;

/// One lattice axis: planning joint `joint` (0-based) at `lower_rad + k·step_rad`,
/// `k = 0..count`.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// 0-based index of the joint this axis samples.
    pub joint: usize,
    /// Joint value (rad) of lattice index 0.
    pub lower_rad: f64,
    /// Lattice step (rad) between neighbouring values.
    pub step_rad: f64,
    /// Number of lattice values on this axis (index 0..count).
    pub count: usize,
}

/// Why [`CSpace::build_all`] failed: the arm (index into `scene.arms`) and its error.
#[derive(Debug, thiserror::Error)]
#[error("arm {arm}: {source}")]
pub struct ArmBuildError {
    /// Index of the failing arm in `scene.arms`.
    pub arm: usize,
    /// What went wrong with it (boxed: the error is large and the success path common).
    #[source]
    pub source: Box<CSpaceError>,
}

/// Options of [`CSpace::build`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuildOptions {
    /// Worker threads (0 is treated as 1). The result does not depend on it.
    pub threads: usize,
    /// Most lattice nodes the C-space may have; a larger one is refused before anything is
    /// allocated ([`CSpaceError::TooLarge`]). `--max-nodes`, default [`DEFAULT_MAX_NODES`].
    pub max_nodes: u64,
}

impl Default for BuildOptions {
    /// [`default_threads`] threads, [`DEFAULT_MAX_NODES`].
    fn default() -> Self {
        BuildOptions {
            threads: default_threads(),
            max_nodes: DEFAULT_MAX_NODES,
        }
    }
}

/// What a build did. Every count is deterministic; `elapsed` is not.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildStats {
    /// Lattice nodes (product of the axes' counts).
    pub nodes: usize,
    /// Nodes that are free (not blocked by any reason below).
    pub free: usize,
    /// Clear of itself, but closer than the margin to a static obstacle.
    pub blocked_obstacle: usize,
    /// Two of the arm's own shapes are closer than the margin.
    pub blocked_self: usize,
    /// Clear of everything, but singular.
    pub blocked_singular: usize,
    /// Whether nodes were checked for singularity (every robot with joints: spherical-wrist
    /// measures or the Jacobian fallback).
    pub singularity_checked: bool,
    /// Wall time of the build.
    pub elapsed: Duration,
    /// Worker threads the build used.
    pub threads: usize,
}

/// Why a C-space could not be built.
#[derive(Debug, thiserror::Error)]
pub enum CSpaceError {
    #[error("arm index {arm} out of range (the scene has {arms} arms)")]
    /// The arm index is not an arm of the scene.
    NoSuchArm {
        /// The requested arm index.
        arm: usize,
        /// Number of arms in the scene.
        arms: usize,
    },
    #[error("arm `{arm}`: {count} planning joints (supported: 1 to 3, each a joint of the robot)")]
    /// The arm plans over fewer than 1 or more than 3 joints, or over a joint it does not have.
    PlanningJoints {
        /// Arm name.
        arm: String,
        /// Planning joints the scene gives the arm.
        count: usize,
    },
    /// The lattice would exceed the node limit; nothing was allocated.
    #[error(
        "arm `{arm}`: its C-space would have {estimate}; the limit is {} nodes per arm: raise it \
         with --max-nodes N (at most 4 294 967 295), or use a coarser resolution_deg or fewer \
         planning joints",
        crate::human::count(*limit as f64)
    )]
    TooLarge {
        /// Arm name.
        arm: String,
        /// The size estimate that exceeded the limit.
        estimate: Estimate,
        /// The node limit (`--max-nodes`).
        limit: u64,
    },
    /// Start and goal are so far apart on one planning joint that a plan needs more ticks
    /// than allowed; nothing was allocated.
    #[error(
        "arm `{arm}`: its start and goal are {} lattice steps apart on joint {joint} (at {}°), \
         so a plan needs at least that many ticks; the limit is {} ticks: use a coarser \
         resolution_deg",
        crate::human::count(*steps as f64),
        crate::human::short(*resolution_deg),
        crate::human::count(*limit as f64)
    )]
    TooManyTicks {
        /// Arm name.
        arm: String,
        /// 1-based.
        joint: usize,
        /// Lattice steps from start to goal on that joint.
        steps: u64,
        /// The arm's lattice resolution (deg).
        resolution_deg: f64,
        /// The tick limit.
        limit: u64,
    },
    /// Forward kinematics refused an end configuration (wrong number of values).
    #[error("arm `{arm}`: cannot pose its {endpoint}")]
    Pose {
        /// Arm name.
        arm: String,
        /// `start` or `goal`.
        endpoint: &'static str,
        #[source]
        /// Why the robot could not be posed there.
        source: Box<crate::robot::RobotError>,
    },
    #[error(
        "arm `{arm}`: {endpoint} value {value_rad} rad of joint {joint} is not on the lattice \
         {lower_rad} + k·{step_rad} rad, k = 0..{count}"
    )]
    /// An endpoint's planning-joint value is not on the lattice.
    NotOnLattice {
        /// Arm name.
        arm: String,
        /// `start` or `goal`.
        endpoint: &'static str,
        /// 1-based joint number.
        joint: usize,
        /// The endpoint's joint value (rad).
        value_rad: f64,
        /// Joint value (rad) of lattice index 0.
        lower_rad: f64,
        /// Lattice step (rad).
        step_rad: f64,
        /// Number of lattice values on that axis.
        count: usize,
    },
    /// Start and goal round to the same lattice value of a joint but differ: one node cannot
    /// carry both exactly.
    #[error(
        "arm `{arm}`: start {start_rad} rad and goal {goal_rad} rad of joint {joint} share one \
         lattice value but differ"
    )]
    EndpointsShareValue {
        /// Arm name.
        arm: String,
        /// 1-based joint number.
        joint: usize,
        /// Start value (rad) of that joint.
        start_rad: f64,
        /// Goal value (rad) of that joint.
        goal_rad: f64,
    },
    /// Start and goal are the same node but differ in a non-planning joint.
    #[error(
        "arm `{arm}`: start and goal are the same lattice node but differ in joint {joint}, \
         which is not a planning joint"
    )]
    EndpointsShareNode {
        /// Arm name.
        arm: String,
        /// 1-based joint number.
        joint: usize,
    },
    #[error("arm `{arm}`: the {endpoint} lies outside its lattice")]
    /// An endpoint maps outside the lattice.
    EndpointOutside {
        /// Arm name.
        arm: String,
        /// `start` or `goal`.
        endpoint: &'static str,
    },
    #[error(transparent)]
    /// The lattice itself could not be built.
    Lattice(#[from] LatticeError),
}

/// The configuration space of one arm. See the module documentation for the rule and what
/// makes a node free.
#[derive(Debug, Clone)]
pub struct CSpace {
    /// The arm's index in the scene.
    pub arm: usize,
    /// Nodes and free mask. Lattice axis `i` is `axes[i]`; axes beyond `axes.len()` have size 1.
    pub lattice: Lattice<3>,
    /// One per planning joint, in the arm's (ascending) planning-joint order.
    pub axes: Vec<Axis>,
    /// Lattice node of the start configuration.
    pub start: u32,
    /// Lattice node of the goal configuration.
    pub goal: u32,
    /// How the build went: counts per blocking reason, time, threads.
    pub stats: BuildStats,
    /// The clearances a node needed to be free.
    pub margins: Margins,
    rule: Rule,
    /// Flange origin in the world frame (m), one per node (blocked ones too).
    tcp_m: Vec<[f32; 3]>,
}

/// The clearances a node needs to be free. The safety margin plus half the motion bound of one
/// lattice step ([`crate::robot::motion`]): then every step between two free nodes is
/// certified, `(d0 + d1 − δ)/2 >= margin`, without subdivision. Obstacles are fixed, so the
/// arm's whole displacement counts; a self pair only moves through the joints between its links.
#[derive(Debug, Clone, PartialEq)]
pub struct Margins {
    /// One per robot shape: its clearance needed from every obstacle.
    pub obstacle_m: Vec<f64>,
    /// One per `Robot::self_collision_pairs()` entry.
    pub pairs_m: Vec<f64>,
}

impl Margins {
    fn new(scene: &Scene, arm: usize, rule: &Rule, steps: &[f64]) -> Margins {
        let robot = &scene.arms[arm].robot;
        let bound = crate::robot::motion::MotionBound::new(robot);
        let zero = vec![0.0; robot.dof()];
        let delta = rule.largest_step(steps);
        let margin = scene.safety_margin_m;
        Margins {
            obstacle_m: (0..robot.shapes.len())
                .map(|i| margin + 0.5 * bound.shape_displacement(i, &zero, &delta))
                .collect(),
            pairs_m: robot
                .self_collision_pairs()
                .iter()
                .map(|&(i, k)| margin + 0.5 * bound.relative_displacement(i, k, &zero, &delta))
                .collect(),
        }
    }
}

/// The joint vector of every node: lattice values per axis and the rule for the rest.
#[derive(Debug, Clone)]
struct Rule {
    dof: usize,
    /// Planning joint of each axis.
    joints: Vec<usize>,
    /// `values[axis][k]`: the joint value of coordinate `k`; `lower + k·step`, except that the
    /// start's and the goal's coordinates carry the scene's values exactly.
    values: Vec<Vec<f64>>,
    start_rad: Vec<f64>,
    goal_rad: Vec<f64>,
    /// `p_g − p_s` per axis and its squared length.
    direction: Vec<f64>,
    direction_sq: f64,
    /// Joints that are not planning joints, ascending.
    others: Vec<usize>,
}

impl Rule {
    /// The largest joint change of any single lattice step (26-neighbourhood): one step on
    /// every planning joint, and on the others the most the rule can move them in that step.
    /// `|Δs| <= Σ_a step_a·|d_a| / |d|²` (Cauchy-Schwarz on the projection), so a rule joint
    /// moves at most `|Δs|·|goal − start|`.
    fn largest_step(&self, steps: &[f64]) -> Vec<f64> {
        let mut delta = vec![0.0; self.dof];
        for (&j, &step) in self.joints.iter().zip(steps) {
            delta[j] = step;
        }
        if self.direction_sq > 0.0 {
            let ds: f64 = steps
                .iter()
                .zip(&self.direction)
                .map(|(st, d)| st * d.abs())
                .sum::<f64>()
                / self.direction_sq;
            for &j in &self.others {
                delta[j] = ds.min(1.0) * (self.goal_rad[j] - self.start_rad[j]).abs();
            }
        }
        delta
    }

    /// The rule's `s` at planning values `q_p` (one per axis).
    fn s(&self, q_p: impl Iterator<Item = f64>) -> f64 {
        if self.direction_sq == 0.0 {
            return 0.0;
        }
        let mut dot = 0.0;
        for ((q, &j), d) in q_p.zip(&self.joints).zip(&self.direction) {
            dot += (q - self.start_rad[j]) * d;
        }
        (dot / self.direction_sq).clamp(0.0, 1.0)
    }

    /// Writes the full joint vector of lattice coordinates `coords` into `q` (`dof` values).
    fn configuration_into(&self, coords: [usize; 3], q: &mut [f64]) {
        for (axis, &j) in self.joints.iter().enumerate() {
            q[j] = self.values[axis][coords[axis]];
        }
        let s = self.s(self.joints.iter().map(|&j| q[j]));
        for &j in &self.others {
            q[j] = (1.0 - s) * self.start_rad[j] + s * self.goal_rad[j];
        }
    }
}

impl CSpace {
    /// Builds the C-space of `scene.arms[arm]`: checks every node, records its TCP. Output is
    /// identical for every thread count.
    pub fn build(scene: &Scene, arm: usize, options: &BuildOptions) -> Result<CSpace, CSpaceError> {
        build::build(scene, arm, options, &mut ())
    }

    /// As [`CSpace::build`], telling `progress` how many of the lattice's nodes are checked
    /// (every 100 ms while the workers run). The result does not depend on it.
    pub fn build_with_progress(
        scene: &Scene,
        arm: usize,
        options: &BuildOptions,
        progress: &mut dyn Progress,
    ) -> Result<CSpace, CSpaceError> {
        build::build(scene, arm, options, progress)
    }

    /// The C-spaces of every arm of `scene`, in arm order, built together on one pool of
    /// `options.threads` workers (no core idles between two arms' builds), telling `progress`
    /// about the nodes of all of them. Each is identical to [`CSpace::build`] of its arm. Every
    /// arm is validated before any node is checked; the first failing arm is the error.
    pub fn build_all(
        scene: &Scene,
        options: &BuildOptions,
        progress: &mut dyn Progress,
    ) -> Result<Vec<CSpace>, ArmBuildError> {
        let arms: Vec<usize> = (0..scene.arms.len()).collect();
        build::build_many(scene, &arms, options, progress)
    }

    /// The full joint vector (rad) of `node` into `q` (`q.len()` = the robot's dof). Nodes out
    /// of range leave `q` unchanged.
    pub fn configuration_into(&self, node: u32, q: &mut [f64]) {
        if let Some(coords) = self.lattice.coords(node) {
            self.rule.configuration_into(coords, q);
        }
    }

    /// Joints of the arm's robot (the length of every configuration).
    pub fn dof(&self) -> usize {
        self.rule.dof
    }

    /// The full joint vector (rad) of `node`; empty when `node` is out of range.
    pub fn configuration(&self, node: u32) -> Vec<f64> {
        if !self.lattice.contains(node) {
            return Vec::new();
        }
        let mut q = vec![0.0; self.rule.dof];
        self.configuration_into(node, &mut q);
        q
    }

    /// The rule's `s` of `node` (0 at the start, 1 at the goal); `None` out of range.
    pub fn interpolation(&self, node: u32) -> Option<f64> {
        let coords = self.lattice.coords(node)?;
        Some(
            self.rule
                .s((0..self.axes.len()).map(|a| self.rule.values[a][coords[a]])),
        )
    }

    /// Flange origin of `node` in the world frame (m), stored as f32 (about 0.1 µm at workcell
    /// scale). NaN for a blocked node (the builder proves most of them blocked without posing
    /// the arm, so it computes no flange origin for any) and out of range.
    pub fn tcp(&self, node: u32) -> Point3<f64> {
        match self.tcp_m.get(node as usize) {
            Some(p) => Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])),
            None => Point3::new(f64::NAN, f64::NAN, f64::NAN),
        }
    }

    /// Cost of the edge `a`–`b`: the Euclidean distance between their TCPs (m). Symmetric.
    pub fn edge_cost(&self, a: u32, b: u32) -> f64 {
        (self.tcp(a) - self.tcp(b)).norm()
    }

    /// Straight-line TCP distance from `node` to the goal (m), scaled by `1 − 1e-12`.
    /// Admissible and consistent: every edge costs the straight-line distance between its TCPs,
    /// so by the triangle inequality `h(a) <= edge_cost(a, b) + h(b)` and `h` never exceeds the
    /// cost of any path to the goal; the factor absorbs the rounding of the three distances.
    pub fn heuristic(&self, node: u32) -> f64 {
        HEURISTIC_SCALE * (self.tcp(node) - self.tcp(self.goal)).norm()
    }

    /// The node whose full configuration is `q` (rad, one value per joint): planning joints on
    /// the lattice and the other joints as the rule gives them, each to within
    /// [`LATTICE_TOLERANCE_RAD`]. `None` otherwise.
    pub fn node_of(&self, q: &[f64]) -> Option<u32> {
        if q.len() != self.rule.dof {
            return None;
        }
        let mut coords = [0usize; 3];
        for (a, axis) in self.axes.iter().enumerate() {
            coords[a] = lattice_coordinate(axis, q[axis.joint])?;
        }
        let node = self.lattice.index(coords)?;
        let mut own = vec![0.0; self.rule.dof];
        self.rule.configuration_into(coords, &mut own);
        let matches = own
            .iter()
            .zip(q)
            .all(|(a, b)| (a - b).abs() <= LATTICE_TOLERANCE_RAD);
        matches.then_some(node)
    }
}

/// Coordinate `k` of `value` on `axis`, if within [`LATTICE_TOLERANCE_RAD`] of
/// `lower + k·step` for some `k` in range.
fn lattice_coordinate(axis: &Axis, value: f64) -> Option<usize> {
    let k = ((value - axis.lower_rad) / axis.step_rad).round();
    if !(k >= 0.0 && k < axis.count as f64) {
        return None;
    }
    let on = (axis.lower_rad + k * axis.step_rad - value).abs() <= LATTICE_TOLERANCE_RAD;
    on.then_some(k as usize)
}
