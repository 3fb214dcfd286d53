//! The plan file (`workcell plan --out PLAN.json`, documented in README.md): per arm the full
//! joint vector at every tick of the common clock, the tick duration, the scene it belongs to
//! (path and SHA-256 of its bytes), the algorithm and the statistics of both steps. No wall-clock
//! times, so the same inputs give a byte-identical file. This module is the serde codec only:
//! the rules a plan must meet are [`super::Plan::from_file`]'s.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::stats::{ArmStats, Conflict};
use crate::scene::Scene;

/// The `format` every plan file this build writes: version 2, with the strategy, the makespan
/// and each arm's waits.
pub const PLAN_FORMAT: &str = "workcell-plan/2";

/// The first format (no strategy, makespan or waits), still read: a v1 plan is a `replan` plan.
pub const PLAN_FORMAT_V1: &str = "workcell-plan/1";

/// The strategy a v1 plan file implies: the paper's, the only one v1 planners had.
pub const V1_STRATEGY: &str = "replan";

/// The one interpolation between ticks that plans declare and `verify` certifies; a plan file
/// may also say just `linear`.
pub const INTERPOLATION: &str =
    "linear in joint space between consecutive ticks; an arm that has arrived holds its goal";

/// A plan file as written and read (the serde DTO); [`super::Plan`] is the checked plan.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// The scene the plan was made for.
    pub scene: PlanScene,
    /// `bfs`, `astar` or `lpastar`.
    pub algorithm: String,
    /// v2: the coordination strategy that produced the paths (`replan`, `schedule`, ...);
    /// absent in v1 (which means `replan`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strategy: Option<String>,
    /// The scene's safety margin when the plan was made (m).
    pub safety_margin_m: f64,
    /// Time between ticks: the least that keeps every joint of every arm within its velocity
    /// limit on every step.
    pub tick_duration_s: f64,
    /// How to move between ticks.
    pub interpolation: String,
    /// Ticks of the common clock: rows of every arm's `joints_rad`.
    pub ticks: usize,
    /// v2: steps of the common clock from the first row to the last, `ticks - 1` (checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub makespan_ticks: Option<usize>,
    /// v2: the replay's duration (s) of the whole plan under `verify`'s time scaling (velocity
    /// and acceleration limits, rest at direction changes, ticks where nobody moves take no
    /// time); recorded by the planner, optional in files built otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub makespan_s: Option<f64>,
    /// One entry per scene arm, in the scene's order.
    pub arms: Vec<PlanArm>,
    /// How the plan was found.
    pub statistics: PlanStatistics,
}

/// The scene a plan belongs to.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanScene {
    /// The scene's `name`.
    pub name: String,
    /// The scene file's path as given when planning (for people; the digest decides).
    pub path: String,
    /// SHA-256 of the scene file's bytes, lower-case hex.
    pub sha256: String,
}

/// One arm of a plan file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanArm {
    /// The arm's scene name.
    pub name: String,
    /// The robot's name.
    pub robot: String,
    /// The robot's joint names, in order.
    pub joint_names: Vec<String>,
    /// 1-based joints searched on the lattice; the others follow the C-space rule.
    pub planning_joints: Vec<usize>,
    /// The lattice step (rad): the most a planning joint moves per tick.
    pub resolution_rad: f64,
    /// Lattice steps of this arm's path (it holds its goal for the remaining ticks).
    pub steps: usize,
    /// End-effector (flange) path length in Cartesian space.
    pub path_length_m: f64,
    /// v2: ticks on which the arm moves (its row changes), checked against the rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moving_ticks: Option<usize>,
    /// v2: where the arm holds its configuration before its last move, checked against the rows
    /// (the hold at the goal after the last move is not a wait).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waits: Option<Vec<PlanWait>>,
    /// `ticks` joint vectors (rad), one per tick.
    pub joints_rad: Vec<Vec<f64>>,
}

/// One wait of an arm: it holds its configuration from tick `tick` for `ticks` ticks (rows
/// `tick..=tick + ticks` are equal).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct PlanWait {
    /// The first tick of the hold.
    pub tick: usize,
    /// How many ticks the arm holds.
    pub ticks: usize,
}

/// Ticks on which an arm moves and the waits before its last move, from its rows (exact
/// equality of consecutive rows is a hold: a waiting arm repeats its configuration).
pub fn motion_of_rows(rows: &[Vec<f64>]) -> (usize, Vec<PlanWait>) {
    let moves: Vec<bool> = rows.windows(2).map(|w| w[0] != w[1]).collect();
    let last_move = moves.iter().rposition(|&m| m);
    let moving = moves.iter().filter(|&&m| m).count();
    let mut waits: Vec<PlanWait> = Vec::new();
    for (t, &m) in moves.iter().enumerate() {
        if m || last_move.is_none_or(|l| t > l) {
            continue;
        }
        match waits.last_mut() {
            Some(w) if w.tick + w.ticks == t => w.ticks += 1,
            _ => waits.push(PlanWait { tick: t, ticks: 1 }),
        }
    }
    (moving, waits)
}

/// How a plan was found: both steps of the coordination, as recorded.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanStatistics {
    /// Step-2 rounds until no conflict was left.
    pub rounds: usize,
    /// Conflicts between the uncoordinated step-1 paths.
    pub initial_conflicts: Vec<PlanConflict>,
    /// Per arm, in the scene's order.
    pub arms: Vec<PlanArmStatistics>,
    /// v2, `schedule`: coordination-diagram cells (or space-time steps) certified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagram_cells_evaluated: Option<u64>,
    /// v2: the strategies tried before the one that produced the plan, and why each failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_strategies: Option<Vec<PlanAttempt>>,
}

/// A strategy that was tried and failed before the plan's own strategy succeeded.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanAttempt {
    /// The strategy (`schedule`, `replan`, ...).
    pub strategy: String,
    /// Why it found no plan, one line.
    pub reason: String,
}

/// A recorded conflict ([`Conflict`]): two shapes, by name, closer than the margin at a tick.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanConflict {
    /// The tick of the common clock.
    pub tick: usize,
    /// One shape, `arm/shape`.
    pub a: String,
    /// The other shape, `arm/shape`.
    pub b: String,
    /// Their SSV distance (m).
    pub distance_m: f64,
}

impl PlanConflict {
    /// `c` with its shapes named as in `scene` (`arm/shape`).
    pub fn new(c: &Conflict, scene: &Scene) -> Self {
        PlanConflict {
            tick: c.tick,
            a: c.a.name(scene).to_string(),
            b: c.b.name(scene).to_string(),
            distance_m: c.distance_m,
        }
    }
}

/// One arm's recorded search figures (see [`ArmStats`] for each).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanArmStatistics {
    /// The arm's scene name.
    pub name: String,
    /// [`ArmStats::initial_nodes_expanded`].
    pub step1_nodes_expanded: u64,
    /// [`ArmStats::initial_nodes_generated`].
    pub step1_nodes_generated: u64,
    /// [`ArmStats::initial_steps`].
    pub step1_steps: usize,
    /// [`ArmStats::initial_length_m`].
    pub step1_length_m: f64,
    /// [`ArmStats::final_nodes_expanded`].
    pub step2_final_nodes_expanded: u64,
    /// [`ArmStats::step2_nodes_expanded`].
    pub step2_total_nodes_expanded: u64,
    /// [`ArmStats::step2_nodes_generated`].
    pub step2_total_nodes_generated: u64,
    /// [`ArmStats::replanning_cycles`].
    pub replanning_cycles: u32,
    /// [`ArmStats::removed_dynamic`].
    pub removed_dynamic: u32,
    /// [`ArmStats::removed_static`].
    pub removed_static: u32,
    /// v2: ticks the arm waits before its last move (the sum of its `waits`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wait_ticks: Option<usize>,
    /// v2: replay time (s) the arm spends in those waits (under `makespan_s`'s time scaling).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wait_s: Option<f64>,
}

/// SHA-256 of `bytes`, lower-case hex: the scene and plan digests.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Time per tick so that no joint exceeds its velocity limit on any step of any arm.
pub fn tick_duration_s<P: AsRef<[Vec<f64>]>>(scene: &Scene, paths: &[P]) -> f64 {
    let mut t: f64 = 0.0;
    for (arm, path) in scene.arms.iter().zip(paths) {
        for w in path.as_ref().windows(2) {
            for ((a, b), joint) in w[0].iter().zip(&w[1]).zip(&arm.robot.joints) {
                t = t.max((b - a).abs() / joint.velocity_rad_s);
            }
        }
    }
    t
}

impl PlanFile {
    /// The file of paths found by the planner, not checked (see [`super::Plan::new`] for the
    /// checked plan): `paths[arm]` holds that arm's configurations from start to goal (rad); an arm
    /// that arrives early holds its goal for the remaining ticks. Tests use it to build plans that
    /// break the rules on purpose.
    pub fn build<P: AsRef<[Vec<f64>]>>(
        scene: &Scene,
        algorithm: &str,
        paths: &[P],
        stats: &[ArmStats],
        rounds: usize,
        initial_conflicts: &[Conflict],
    ) -> PlanFile {
        let ticks = paths.iter().map(|p| p.as_ref().len()).max().unwrap_or(0);
        let mut file = PlanFile {
            format: PLAN_FORMAT.to_string(),
            scene: PlanScene {
                name: scene.name.clone(),
                path: scene.path.display().to_string(),
                sha256: sha256_hex(scene.text.as_bytes()),
            },
            algorithm: algorithm.to_string(),
            strategy: Some(V1_STRATEGY.to_string()),
            safety_margin_m: scene.safety_margin_m,
            tick_duration_s: tick_duration_s(scene, paths),
            interpolation: INTERPOLATION.to_string(),
            ticks,
            makespan_ticks: Some(ticks.saturating_sub(1)),
            makespan_s: None,
            arms: scene
                .arms
                .iter()
                .zip(paths)
                .zip(stats)
                .map(|((arm, path), st)| PlanArm {
                    name: arm.name.clone(),
                    robot: arm.robot.name.clone(),
                    joint_names: arm.robot.joints.iter().map(|j| j.name.clone()).collect(),
                    planning_joints: arm.planning.joints.iter().map(|j| j + 1).collect(),
                    resolution_rad: arm.planning.resolution_rad,
                    steps: st.final_steps,
                    path_length_m: st.final_length_m,
                    moving_ticks: None,
                    waits: None,
                    joints_rad: {
                        let path = path.as_ref();
                        (0..ticks)
                            .map(|t| path[t.min(path.len() - 1)].clone())
                            .collect()
                    },
                })
                .collect(),
            statistics: PlanStatistics {
                rounds,
                initial_conflicts: initial_conflicts
                    .iter()
                    .map(|c| PlanConflict::new(c, scene))
                    .collect(),
                arms: scene
                    .arms
                    .iter()
                    .zip(stats)
                    .map(|(arm, s)| PlanArmStatistics {
                        name: arm.name.clone(),
                        step1_nodes_expanded: s.initial_nodes_expanded,
                        step1_nodes_generated: s.initial_nodes_generated,
                        step1_steps: s.initial_steps,
                        step1_length_m: s.initial_length_m,
                        step2_final_nodes_expanded: s.final_nodes_expanded,
                        step2_total_nodes_expanded: s.step2_nodes_expanded,
                        step2_total_nodes_generated: s.step2_nodes_generated,
                        replanning_cycles: s.replanning_cycles,
                        removed_dynamic: s.removed_dynamic,
                        removed_static: s.removed_static,
                        wait_ticks: None,
                        wait_s: None,
                    })
                    .collect(),
                diagram_cells_evaluated: None,
                failed_strategies: None,
            },
        };
        file.fill_waits();
        file
    }

    /// Sets every arm's `moving_ticks`, `waits` and `wait_ticks` from its rows (v2).
    pub fn fill_waits(&mut self) {
        for (arm, st) in self.arms.iter_mut().zip(&mut self.statistics.arms) {
            let (moving, waits) = motion_of_rows(&arm.joints_rad);
            st.wait_ticks = Some(waits.iter().map(|w| w.ticks).sum());
            arm.moving_ticks = Some(moving);
            arm.waits = Some(waits);
        }
    }

    /// The file's exact bytes: pretty JSON and a final newline (what `plan --out` writes).
    pub fn to_json_bytes(&self) -> Result<Vec<u8>, serde_json::Error> {
        let mut text = serde_json::to_string_pretty(self)?;
        text.push('\n');
        Ok(text.into_bytes())
    }

    /// Parses a plan file's bytes; nothing is checked against a scene yet
    /// ([`super::Plan::from_file`] does that).
    pub fn from_json_bytes(bytes: &[u8]) -> Result<PlanFile, serde_json::Error> {
        serde_json::from_slice(bytes)
    }
}
