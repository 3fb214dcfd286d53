//! Clearances of an arm at one configuration: to every obstacle, to the other arms and to its own
//! non-adjacent links, each as the nearest pair of SSVs with witness points. Also the checks that
//! make a scene usable: start and goal clear by the safety margin and non-singular.

use std::fmt;

use nalgebra::Point3;

use crate::geometry::{Ssv, SsvDistance, distance_ssv_ssv};
use crate::robot::{Kinematics, RobotError, Singularity, SingularityKind};

use super::{Arm, Scene};

/// One arm posed at a configuration: its kinematics and its link SSVs in the world frame, in the
/// robot's shape order.
#[derive(Debug, Clone)]
pub struct PosedArm {
    pub q: Vec<f64>,
    pub kin: Kinematics,
    pub ssvs: Vec<Ssv>,
}

impl PosedArm {
    /// Fails only when `q` does not have one value per joint.
    pub fn new(arm: &Arm, q: &[f64]) -> Result<PosedArm, RobotError> {
        let kin = arm.robot.forward_kinematics(&arm.world_from_base, q)?;
        let mut ssvs = Vec::with_capacity(arm.robot.shapes.len());
        arm.robot.posed_shapes(&kin, &mut ssvs);
        Ok(PosedArm {
            q: q.to_vec(),
            kin,
            ssvs,
        })
    }
}

/// The nearest pair between two named groups of volumes.
#[derive(Debug, Clone, PartialEq)]
pub struct PairClearance {
    /// `arm/shape` or `obstacle`.
    pub a: String,
    pub b: String,
    /// Signed surface distance (m); negative = overlap.
    pub distance_m: f64,
    pub witness_a: Point3<f64>,
    pub witness_b: Point3<f64>,
}

/// The nearest of `pairs` (indices into `a` and `b`), ties broken by the first in `pairs` order.
pub fn nearest_pair(
    a: &[Ssv],
    b: &[Ssv],
    pairs: impl IntoIterator<Item = (usize, usize)>,
) -> Option<(usize, usize, SsvDistance)> {
    let mut best: Option<(usize, usize, SsvDistance)> = None;
    for (i, j) in pairs {
        let d = distance_ssv_ssv(&a[i], &b[j]);
        if best
            .as_ref()
            .is_none_or(|(_, _, bd)| d.distance < bd.distance)
        {
            best = Some((i, j, d));
        }
    }
    best
}

fn all_pairs(n: usize, m: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n).flat_map(move |i| (0..m).map(move |j| (i, j)))
}

#[derive(Debug, Clone)]
pub struct ArmClearance {
    /// One entry per obstacle, in scene order.
    pub obstacles: Vec<PairClearance>,
    /// One entry per other arm, in scene order, that arm posed at the same endpoint.
    pub other_arms: Vec<PairClearance>,
    /// `None` when the robot has no self-collision pairs.
    pub self_collision: Option<PairClearance>,
}

impl ArmClearance {
    /// Clearances of `arms[index]` against the scene's obstacles, the other posed arms and
    /// itself. `arms` holds every arm of the scene, posed.
    pub fn compute(scene: &Scene, arms: &[PosedArm], index: usize) -> ArmClearance {
        let arm = &scene.arms[index];
        let me = &arms[index];
        let shape = |k: usize| format!("{}/{}", arm.name, arm.robot.shapes[k].name);
        let obstacles = scene
            .obstacles
            .iter()
            .filter_map(|o| {
                let one = std::slice::from_ref(&o.ssv);
                nearest_pair(&me.ssvs, one, all_pairs(me.ssvs.len(), 1)).map(|(i, _, d)| {
                    PairClearance {
                        a: shape(i),
                        b: o.name.clone(),
                        distance_m: d.distance,
                        witness_a: d.witness_a,
                        witness_b: d.witness_b,
                    }
                })
            })
            .collect();
        let other_arms = arms
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != index)
            .filter_map(|(j, other)| {
                let other_arm = &scene.arms[j];
                nearest_pair(
                    &me.ssvs,
                    &other.ssvs,
                    all_pairs(me.ssvs.len(), other.ssvs.len()),
                )
                .map(|(i, k, d)| PairClearance {
                    a: shape(i),
                    b: format!("{}/{}", other_arm.name, other_arm.robot.shapes[k].name),
                    distance_m: d.distance,
                    witness_a: d.witness_a,
                    witness_b: d.witness_b,
                })
            })
            .collect();
        let self_collision = nearest_pair(&me.ssvs, &me.ssvs, arm.robot.self_collision_pairs())
            .map(|(i, k, d)| PairClearance {
                a: shape(i),
                b: shape(k),
                distance_m: d.distance,
                witness_a: d.witness_a,
                witness_b: d.witness_b,
            });
        ArmClearance {
            obstacles,
            other_arms,
            self_collision,
        }
    }

    /// Every pair closer than `margin_m`, nearest first.
    pub fn violations(&self, margin_m: f64) -> Vec<&PairClearance> {
        let mut v: Vec<&PairClearance> = self
            .obstacles
            .iter()
            .chain(&self.other_arms)
            .chain(&self.self_collision)
            .filter(|p| p.distance_m < margin_m)
            .collect();
        v.sort_by(|a, b| a.distance_m.total_cmp(&b.distance_m));
        v
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    Start,
    Goal,
}

impl Endpoint {
    pub fn as_str(self) -> &'static str {
        match self {
            Endpoint::Start => "start",
            Endpoint::Goal => "goal",
        }
    }
}

/// Everything `check` reports about one arm at its start or goal.
#[derive(Debug, Clone)]
pub struct EndpointReport {
    pub arm: usize,
    pub endpoint: Endpoint,
    pub posed: PosedArm,
    pub clearance: ArmClearance,
    /// `None` when the robot has no spherical wrist (the measures are not defined).
    pub singularity: Option<Singularity>,
}

/// A reason the scene cannot be planned.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    Collision {
        arm: String,
        endpoint: &'static str,
        pair: PairClearance,
        margin_m: f64,
    },
    Singular {
        arm: String,
        endpoint: &'static str,
        kind: String,
        measure: f64,
        threshold: f64,
    },
    /// The arm's C-space would block this end node (its margins include half the motion bound
    /// of one lattice step), so the planner could not start from it or reach it.
    BlockedNode {
        arm: String,
        endpoint: &'static str,
        reason: String,
    },
    /// The arm's C-space cannot be built (too many nodes, start or goal off the lattice);
    /// `reason` names the arm.
    CSpace { arm: String, reason: String },
}

impl Problem {
    /// The arm and endpoint (`start`, `goal`; empty for the whole C-space) the problem is
    /// about.
    pub fn at(&self) -> (&str, &str) {
        match self {
            Problem::Collision { arm, endpoint, .. }
            | Problem::Singular { arm, endpoint, .. }
            | Problem::BlockedNode { arm, endpoint, .. } => (arm, endpoint),
            Problem::CSpace { arm, .. } => (arm, ""),
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::Collision {
                arm,
                endpoint,
                pair,
                margin_m,
            } => write!(
                f,
                "arm `{arm}` at its {endpoint}: `{}` and `{}` are {:.1} mm apart, closer than the safety margin of {:.1} mm",
                pair.a,
                pair.b,
                pair.distance_m * 1e3,
                margin_m * 1e3
            ),
            Problem::Singular {
                arm,
                endpoint,
                kind,
                measure,
                threshold,
            } => write!(
                f,
                "arm `{arm}` at its {endpoint}: {kind} singularity (measure {measure:.3e} below the threshold {threshold:.3e})"
            ),
            Problem::BlockedNode {
                arm,
                endpoint,
                reason,
            } => write!(
                f,
                "arm `{arm}` at its {endpoint}: blocked in the arm's C-space, so the planner cannot use it: {reason}"
            ),
            Problem::CSpace { reason, .. } => f.write_str(reason),
        }
    }
}

fn measure_of(s: &Singularity, kind: SingularityKind) -> f64 {
    match kind {
        SingularityKind::Shoulder => s.shoulder,
        SingularityKind::Elbow => s.elbow,
        SingularityKind::Wrist => s.wrist,
    }
}

/// Start and goal of every arm, with the other arms at the same endpoint, and the problems that
/// make the scene unusable (sorted by arm, then endpoint, then distance).
pub fn endpoint_reports(scene: &Scene) -> Result<(Vec<EndpointReport>, Vec<Problem>), RobotError> {
    let mut reports = Vec::new();
    let mut problems = Vec::new();
    for endpoint in [Endpoint::Start, Endpoint::Goal] {
        let posed: Vec<PosedArm> = scene
            .arms
            .iter()
            .map(|a| {
                let q = match endpoint {
                    Endpoint::Start => &a.start_rad,
                    Endpoint::Goal => &a.goal_rad,
                };
                PosedArm::new(a, q)
            })
            .collect::<Result<_, _>>()?;
        for (i, arm) in scene.arms.iter().enumerate() {
            let clearance = ArmClearance::compute(scene, &posed, i);
            for pair in clearance.violations(scene.safety_margin_m) {
                problems.push(Problem::Collision {
                    arm: arm.name.clone(),
                    endpoint: endpoint.as_str(),
                    pair: pair.clone(),
                    margin_m: scene.safety_margin_m,
                });
            }
            let singularity = arm
                .robot
                .singularity(&posed[i].kin, arm.planning.singularity_threshold);
            if let Some((kind, measure)) =
                singularity.and_then(|s| s.kind.map(|k| (k, measure_of(&s, k))))
            {
                problems.push(Problem::Singular {
                    arm: arm.name.clone(),
                    endpoint: endpoint.as_str(),
                    kind: kind.to_string(),
                    measure,
                    threshold: arm.planning.singularity_threshold,
                });
            }
            reports.push(EndpointReport {
                arm: i,
                endpoint,
                posed: posed[i].clone(),
                clearance,
                singularity,
            });
        }
    }
    reports.sort_by_key(|r| (r.arm, r.endpoint as u8));
    Ok((reports, problems))
}
