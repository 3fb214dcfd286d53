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
    INTERPOLATION, PLAN_FORMAT, PlanArm, PlanArmStatistics, PlanConflict, PlanFile, PlanScene,
    PlanStatistics, sha256_hex, tick_duration_s,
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
    scene: PlanScene,
    algorithm: String,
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
            scene: file.scene,
            algorithm: file.algorithm,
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

    /// The plan as its file.
    pub fn to_file(&self) -> PlanFile {
        PlanFile {
            format: PLAN_FORMAT.to_string(),
            scene: self.scene.clone(),
            algorithm: self.algorithm.clone(),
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
