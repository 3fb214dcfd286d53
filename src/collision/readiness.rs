//! Whether a scene can be planned at its endpoints: each arm's clearances at its start and
//! goal (the other arms at the same endpoint) against the safety margin, and singularity
//! there; the reasons a scene is unusable. The C-space's own checks add theirs (`cspace`).

use std::fmt;

use crate::robot::{RobotError, Singularity, SingularityKind};
use crate::scene::Scene;

use super::clearance::ArmClearance;
use super::posed::PosedArm;

/// Which end of an arm's task a report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// The arm's start configuration.
    Start,
    /// The arm's goal configuration.
    Goal,
}

impl Endpoint {
    /// `start` or `goal`, as outputs name it.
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
    /// Index of the arm in the scene.
    pub arm: usize,
    /// Start or goal.
    pub endpoint: Endpoint,
    /// The arm posed there.
    pub posed: PosedArm,
    /// Its clearances, the other arms posed at the same endpoint.
    pub clearance: ArmClearance,
    /// `None` when the robot has no spherical wrist (the measures are not defined).
    pub singularity: Option<Singularity>,
}

/// A reason the scene cannot be planned. `arm` is the arm's name, `endpoint` `start` or `goal`.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    /// A pair closer than the safety margin, its volumes named (`arm/shape` or obstacle).
    #[allow(missing_docs)]
    Collision {
        arm: String,
        endpoint: &'static str,
        a: String,
        b: String,
        /// Signed distance (m).
        distance_m: f64,
        margin_m: f64,
    },
    /// A singular configuration: `kind` (shoulder, elbow, wrist) has `measure` below
    /// `threshold` (dimensionless).
    #[allow(missing_docs)]
    Singular {
        arm: String,
        endpoint: &'static str,
        kind: String,
        measure: f64,
        threshold: f64,
    },
    /// The arm's C-space would block this end node (its margins include half the motion bound
    /// of one lattice step), so the planner could not start from it or reach it.
    #[allow(missing_docs)]
    BlockedNode {
        arm: String,
        endpoint: &'static str,
        reason: String,
    },
    /// The arm's C-space cannot be built (too many nodes, start or goal off the lattice);
    /// `reason` names the arm.
    #[allow(missing_docs)]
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
                a,
                b,
                distance_m,
                margin_m,
            } => write!(
                f,
                "arm `{arm}` at its {endpoint}: `{a}` and `{b}` are {:.1} mm apart, closer than the safety margin of {:.1} mm",
                distance_m * 1e3,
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
        SingularityKind::Jacobian => s.jacobian,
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
                    a: pair.a.name(scene).to_string(),
                    b: pair.b.name(scene).to_string(),
                    distance_m: pair.distance_m,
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
