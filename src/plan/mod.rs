//! A plan: per arm the joint vector at every tick of one common clock, checked once against its
//! scene ([`Plan::from_file`], "parse, don't validate"), with the statistics of how it was found
//! as data. Owns the plan domain type, its file codec and its rules; it does not plan (that is
//! `coordination`) or replay (`sim`).

mod error;
mod file;
mod stats;
mod validate;

#[cfg(test)]
mod tests;

pub use error::{PlanError, PlanJump};
pub use file::{
    INTERPOLATION, PLAN_FORMAT, PLAN_FORMAT_V1, PlanArm, PlanArmStatistics, PlanAttempt,
    PlanConflict, PlanFile, PlanScene, PlanStatistics, PlanWait, V1_STRATEGY, motion_of_rows,
    sha256_hex, tick_duration_s,
};
pub use stats::{ArmStats, Conflict};

use crate::scene::Scene;

/// How the arms move between consecutive ticks: the one rule `verify` certifies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Linear in joint space between consecutive ticks; an arm that has arrived holds its goal.
    /// A file says so as [`INTERPOLATION`] or just `linear`.
    LinearJoint,
}

impl Interpolation {
    /// The interpolation a plan file's text declares, if it is one this build knows.
    pub fn from_file_text(text: &str) -> Option<Interpolation> {
        (text == INTERPOLATION || text == "linear").then_some(Interpolation::LinearJoint)
    }

    /// The text a written plan declares (always the long form).
    pub fn file_text(self) -> &'static str {
        match self {
            Interpolation::LinearJoint => INTERPOLATION,
        }
    }
}

/// One arm of a checked plan.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmPlan {
    name: String,
    robot: String,
    joint_names: Vec<String>,
    planning_joints: Vec<usize>,
    resolution_rad: f64,
    steps: usize,
    path_length_m: f64,
    moving_ticks: Option<usize>,
    waits: Option<Vec<PlanWait>>,
    joints_rad: Vec<Vec<f64>>,
}

impl ArmPlan {
    /// The arm's scene name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The robot's name, as the file records it.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// The joint names, as the file records them.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// 1-based joints searched on the lattice (each within `1..=dof`).
    pub fn planning_joints(&self) -> &[usize] {
        &self.planning_joints
    }

    /// The lattice step (rad, finite and > 0): the most a planning joint moves per tick.
    pub fn resolution_rad(&self) -> f64 {
        self.resolution_rad
    }

    /// Lattice steps of this arm's path (it holds its goal for the remaining ticks).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// End-effector (flange) path length in Cartesian space (m), as recorded.
    pub fn path_length_m(&self) -> f64 {
        self.path_length_m
    }

    /// Ticks on which the arm moves and its waits before its last move, from its rows (a v2
    /// file's own fields are checked to match).
    pub fn motion(&self) -> (usize, Vec<PlanWait>) {
        motion_of_rows(&self.joints_rad)
    }

    /// `[tick][joint]` (rad): one row per tick of the plan, each of the robot's joint count,
    /// within the joint limits; row 0 is the scene's start and the last row its goal.
    pub fn joints_rad(&self) -> &[Vec<f64>] {
        &self.joints_rad
    }
}

/// A plan checked against one scene: as many arms as the scene, in its order and with its
/// names; every row has the arm's joint count and stays within its limits; every arm starts at
/// the scene's start and ends at its goal; no joint moves more per tick than its velocity limit
/// times `tick_duration_s`, and no planning joint more than one lattice step.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    format: String,
    scene: PlanScene,
    algorithm: String,
    strategy: Option<String>,
    makespan_ticks: Option<usize>,
    makespan_s: Option<f64>,
    safety_margin_m: f64,
    tick_duration_s: f64,
    interpolation: Interpolation,
    ticks: usize,
    arms: Vec<ArmPlan>,
    statistics: PlanStatistics,
}

impl Plan {
    /// Checks `file` against `scene` (every rule of the plan file format, in a fixed order; the
    /// first broken one is the error) and keeps it as a plan.
    pub fn from_file(file: PlanFile, scene: &Scene) -> Result<Plan, PlanError> {
        let interpolation = validate::validate_plan(scene, &file)?;
        Ok(Plan {
            format: file.format,
            scene: file.scene,
            algorithm: file.algorithm,
            strategy: file.strategy,
            makespan_ticks: file.makespan_ticks,
            makespan_s: file.makespan_s,
            safety_margin_m: file.safety_margin_m,
            tick_duration_s: file.tick_duration_s,
            interpolation,
            ticks: file.ticks,
            arms: file
                .arms
                .into_iter()
                .map(|a| ArmPlan {
                    name: a.name,
                    robot: a.robot,
                    joint_names: a.joint_names,
                    planning_joints: a.planning_joints,
                    resolution_rad: a.resolution_rad,
                    steps: a.steps,
                    path_length_m: a.path_length_m,
                    moving_ticks: a.moving_ticks,
                    waits: a.waits,
                    joints_rad: a.joints_rad,
                })
                .collect(),
            statistics: file.statistics,
        })
    }

    /// The planner's result as a checked plan: `paths[arm]` holds that arm's configurations from
    /// start to goal (rad), see [`PlanFile::build`]. An error means the paths break a plan rule
    /// (a planner bug), never a plan that `verify` would refuse.
    pub fn new<P: AsRef<[Vec<f64>]>>(
        scene: &Scene,
        algorithm: &str,
        paths: &[P],
        stats: &[ArmStats],
        rounds: usize,
        initial_conflicts: &[Conflict],
    ) -> Result<Plan, PlanError> {
        let file = PlanFile::build(scene, algorithm, paths, stats, rounds, initial_conflicts);
        Plan::from_file(file, scene)
    }

    /// Parses a plan file's bytes and checks them against `scene`.
    pub fn decode(bytes: &[u8], scene: &Scene) -> Result<Plan, DecodeError> {
        let file = PlanFile::from_json_bytes(bytes).map_err(DecodeError::Json)?;
        Plan::from_file(file, scene).map_err(DecodeError::Plan)
    }

    /// The plan with its strategy and the statistics only the caller knows: the replay's
    /// duration of the whole plan and of each arm's waits (`sim::Trajectory`'s time scaling,
    /// which this layer cannot compute), the diagram cells evaluated and the strategies that
    /// failed first. Only a v2 plan records them; a v1 plan is returned unchanged.
    #[must_use]
    pub fn with_timing(mut self, timing: Timing) -> Plan {
        if self.format != PLAN_FORMAT {
            return self;
        }
        self.strategy = Some(timing.strategy);
        self.makespan_s = Some(timing.makespan_s);
        for (st, w) in self.statistics.arms.iter_mut().zip(timing.wait_s) {
            st.wait_s = Some(w);
        }
        self.statistics.diagram_cells_evaluated = timing.diagram_cells_evaluated;
        self.statistics.failed_strategies = Some(timing.failed);
        self
    }

    /// The plan as its file.
    pub fn to_file(&self) -> PlanFile {
        PlanFile {
            format: self.format.clone(),
            scene: self.scene.clone(),
            algorithm: self.algorithm.clone(),
            strategy: self.strategy.clone(),
            makespan_ticks: self.makespan_ticks,
            makespan_s: self.makespan_s,
            safety_margin_m: self.safety_margin_m,
            tick_duration_s: self.tick_duration_s,
            interpolation: self.interpolation.file_text().to_string(),
            ticks: self.ticks,
            arms: self
                .arms
                .iter()
                .map(|a| PlanArm {
                    name: a.name.clone(),
                    robot: a.robot.clone(),
                    joint_names: a.joint_names.clone(),
                    planning_joints: a.planning_joints.clone(),
                    resolution_rad: a.resolution_rad,
                    steps: a.steps,
                    path_length_m: a.path_length_m,
                    moving_ticks: a.moving_ticks,
                    waits: a.waits.clone(),
                    joints_rad: a.joints_rad.clone(),
                })
                .collect(),
            statistics: self.statistics.clone(),
        }
    }

    /// The plan file's exact bytes (pretty JSON and a final newline).
    pub fn to_json_bytes(&self) -> Result<Vec<u8>, serde_json::Error> {
        self.to_file().to_json_bytes()
    }

    /// The scene the plan was made for: name, path and the SHA-256 of its bytes (which equals
    /// the scene's, checked).
    pub fn scene(&self) -> &PlanScene {
        &self.scene
    }

    /// The algorithm that found the plan (`bfs`, `astar`, `lpastar`, or what a file says).
    pub fn algorithm(&self) -> &str {
        &self.algorithm
    }

    /// The coordination strategy that produced the plan (`replan` for a v1 file).
    pub fn strategy(&self) -> &str {
        self.strategy.as_deref().unwrap_or(V1_STRATEGY)
    }

    /// The file format the plan was read as (or is written as): [`PLAN_FORMAT`] or
    /// [`PLAN_FORMAT_V1`].
    pub fn format(&self) -> &str {
        &self.format
    }

    /// Steps of the common clock from the first tick to the last (`ticks - 1`).
    pub fn makespan_ticks(&self) -> usize {
        self.ticks - 1
    }

    /// The replay's duration of the plan (s), as recorded by the planner (v2), if recorded.
    pub fn makespan_s(&self) -> Option<f64> {
        self.makespan_s
    }

    /// The safety margin the plan was made with (m), as recorded.
    pub fn safety_margin_m(&self) -> f64 {
        self.safety_margin_m
    }

    /// Time between ticks (s, finite and >= 0) on the plan's own clock.
    pub fn tick_duration_s(&self) -> f64 {
        self.tick_duration_s
    }

    /// How the arms move between ticks.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// Ticks of the common clock (at least 1): every arm has this many rows.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The arms, in the scene's order.
    pub fn arms(&self) -> &[ArmPlan] {
        &self.arms
    }

    /// How the plan was found, as recorded (not checked against the scene).
    pub fn statistics(&self) -> &PlanStatistics {
        &self.statistics
    }
}

/// What [`Plan::with_timing`] records.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// The strategy that produced the plan.
    pub strategy: String,
    /// The replay's duration of the whole plan (s).
    pub makespan_s: f64,
    /// Per arm, the replay time (s) spent in its waits.
    pub wait_s: Vec<f64>,
    /// Diagram cells (or space-time steps) certified by `schedule`, if it ran.
    pub diagram_cells_evaluated: Option<u64>,
    /// The strategies that failed first, in order.
    pub failed: Vec<PlanAttempt>,
}

/// Why bytes are not a plan for a scene: not a plan file at all, or a file that breaks a rule.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// Not a workcell plan file (JSON syntax, a missing or unknown field).
    #[error("not a workcell plan")]
    Json(#[source] serde_json::Error),
    /// A plan file that breaks a rule for this scene.
    #[error(transparent)]
    Plan(PlanError),
}
