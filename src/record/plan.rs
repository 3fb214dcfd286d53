//! The plan file (`workcell plan --out PLAN.json`, documented in README.md): per arm the full
//! joint vector at every tick of the common clock, the tick duration, the scene it belongs to
//! (path and SHA-256 of its bytes), the algorithm and the statistics of both steps. No wall-clock
//! times, so the same inputs give a byte-identical file.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::coordination::{ArmPath, ArmStats, Conflict};
use crate::scene::Scene;

pub const PLAN_FORMAT: &str = "workcell-plan/1";

/// The one interpolation between ticks that plans declare and `verify` certifies; a plan file
/// may also say just `linear`.
pub const INTERPOLATION: &str =
    "linear in joint space between consecutive ticks; an arm that has arrived holds its goal";

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    pub format: String,
    pub scene: PlanScene,
    /// `bfs`, `astar` or `lpastar`.
    pub algorithm: String,
    pub safety_margin_m: f64,
    /// Time between ticks: the least that keeps every joint of every arm within its velocity
    /// limit on every step.
    pub tick_duration_s: f64,
    /// How to move between ticks.
    pub interpolation: String,
    pub ticks: usize,
    pub arms: Vec<PlanArm>,
    pub statistics: PlanStatistics,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanScene {
    pub name: String,
    pub path: String,
    /// SHA-256 of the scene file's bytes, lower-case hex.
    pub sha256: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanArm {
    pub name: String,
    pub robot: String,
    pub joint_names: Vec<String>,
    /// 1-based joints searched on the lattice; the others follow the C-space rule.
    pub planning_joints: Vec<usize>,
    pub resolution_rad: f64,
    /// Lattice steps of this arm's path (it holds its goal for the remaining ticks).
    pub steps: usize,
    /// End-effector (flange) path length in Cartesian space.
    pub path_length_m: f64,
    /// `ticks` joint vectors (rad), one per tick.
    pub joints_rad: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanStatistics {
    pub rounds: usize,
    /// Conflicts between the uncoordinated step-1 paths.
    pub initial_conflicts: Vec<PlanConflict>,
    pub arms: Vec<PlanArmStatistics>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanConflict {
    pub tick: usize,
    pub a: String,
    pub b: String,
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

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanArmStatistics {
    pub name: String,
    pub step1_nodes_expanded: u64,
    pub step1_nodes_generated: u64,
    pub step1_steps: usize,
    pub step1_length_m: f64,
    pub step2_final_nodes_expanded: u64,
    pub step2_total_nodes_expanded: u64,
    pub step2_total_nodes_generated: u64,
    pub replanning_cycles: u32,
    pub removed_dynamic: u32,
    pub removed_static: u32,
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Time per tick so that no joint exceeds its velocity limit on any step of any arm.
pub fn tick_duration_s(scene: &Scene, paths: &[ArmPath]) -> f64 {
    let mut t: f64 = 0.0;
    for (arm, path) in scene.arms.iter().zip(paths) {
        for w in path.configurations.windows(2) {
            for ((a, b), joint) in w[0].iter().zip(&w[1]).zip(&arm.robot.joints) {
                t = t.max((b - a).abs() / joint.velocity_rad_s);
            }
        }
    }
    t
}

pub fn plan_file(
    scene: &Scene,
    algorithm: &str,
    paths: &[ArmPath],
    stats: &[ArmStats],
    rounds: usize,
    initial_conflicts: &[Conflict],
) -> PlanFile {
    let ticks = paths
        .iter()
        .map(|p| p.configurations.len())
        .max()
        .unwrap_or(0);
    PlanFile {
        format: PLAN_FORMAT.to_string(),
        scene: PlanScene {
            name: scene.name.clone(),
            path: scene.path.display().to_string(),
            sha256: sha256_hex(scene.text.as_bytes()),
        },
        algorithm: algorithm.to_string(),
        safety_margin_m: scene.safety_margin_m,
        tick_duration_s: tick_duration_s(scene, paths),
        interpolation: INTERPOLATION.to_string(),
        ticks,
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
                joints_rad: (0..ticks)
                    .map(|t| path.configurations[t.min(path.configurations.len() - 1)].clone())
                    .collect(),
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
                })
                .collect(),
        },
    }
}
