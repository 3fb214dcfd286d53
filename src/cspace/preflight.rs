//! Everything decided before a C-space is allocated: the size estimate against the node limit
//! (in floating point, so no lattice range can overflow), the lattice's validity, and whether
//! the start and goal nodes are free by the C-space's own margins. [`CSpace::build`] and
//! [`preflight_scene`] (what `check`, `plan`, `run` and `compare` call) share it, so `check`
//! says "usable" exactly when the planner can start. It does not build or search anything.

use std::fmt;

use crate::collision::{PosedArm, Problem, Shapes, all_pairs, nearest_pair};
use crate::geometry::{BoundingBall, Ssv, distance_ssv_ssv};
use crate::human::{bytes, count, short};
use crate::robot::RobotError;
use crate::scene::{Arm, Scene};

use super::build::{LatticeOf, Verdict, lattice_of};
use super::{Axis, CSpaceError, Margins, Rule};

/// Default of `--max-nodes`: C-space nodes per arm. Enough for an industrial 6-axis arm's
/// three main joints at 1° over their full ranges (a KUKA KR 16-2 has 371 × 191 × 285 =
/// 20 195 385 nodes; a two-KR 16 cell planned in 11.9 s with a measured peak of 779 MB here),
/// which users reach for first. At [`BYTES_PER_NODE`] the estimate is 1.7 GB per arm, an
/// upper bound: measured peaks are about a third of it.
pub const DEFAULT_MAX_NODES: u64 = 24_000_000;

/// Upper estimate of the memory one C-space node costs while planning (bytes): the free mask
/// and the f32 TCP (13), the same again in the builder's per-unit blocks (13), the two search
/// copies of the mask (2), LPA*'s g, rhs and version (20) and one 24-byte queue entry. Measured
/// peaks are lower: 24 bytes per node for `plan` on the paper scene at 1° and 22 at 0.5°.
pub const BYTES_PER_NODE: u64 = 72;

/// Upper estimate of the builder's overhead per value of the first planning joint (bytes): one
/// work unit each, with its own small vectors. It dominates a lattice of one long axis: 3.3 M
/// values of joint 1 alone peaked at 874 MB for two arms.
pub const BYTES_PER_UNIT: u64 = 192;

/// Most ticks a plan may need: a lattice whose start and goal are further apart than this (in
/// steps of one planning joint) is refused before it is built. Every tick is posed, checked
/// against every other arm and written, so the work of step 2 and the plan file grow with it:
/// joint 1 alone at 0.0001° (1.2 M ticks from the paper's start to its goal) ran for more than
/// 100 s and 3.1 GB before this limit, and 48 000 ticks took 18 s and 420 MB (exit 3). The
/// paper's plan has 121 ticks.
pub const MAX_PLAN_TICKS: u64 = 10_000;

/// The size of one arm's C-space, computed before anything is allocated. Floating point, so
/// a lattice of `1e300` nodes is a number like any other.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Lattice values per planning joint, in planning-joint order.
    pub counts: Vec<f64>,
    /// 1-based planning joints.
    pub joints: Vec<usize>,
    /// Lattice resolution (deg).
    pub resolution_deg: f64,
    /// Lattice nodes.
    pub nodes: f64,
    /// Estimated planner memory (bytes).
    pub bytes: f64,
}

impl Estimate {
    /// The estimate for `arm`'s planning settings; never allocates per node.
    pub fn of(arm: &Arm) -> Estimate {
        let step = arm.planning.resolution_rad;
        let counts: Vec<f64> = arm
            .planning
            .joints
            .iter()
            .map(|&j| match arm.robot.joints.get(j) {
                // The same count as the builder's (`lattice_of`), in f64: a huge range gives a
                // huge or infinite count instead of wrapping around.
                Some(limits) => ((limits.upper_rad - limits.lower_rad) / step + 1e-9).floor() + 1.0,
                None => f64::INFINITY,
            })
            .collect();
        let nodes: f64 = counts.iter().product();
        let units = counts.first().copied().unwrap_or(1.0);
        Estimate {
            joints: arm.planning.joints.iter().map(|j| j + 1).collect(),
            resolution_deg: step.to_degrees(),
            bytes: nodes * BYTES_PER_NODE as f64 + units * BYTES_PER_UNIT as f64,
            nodes,
            counts,
        }
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let counts: Vec<String> = self.counts.iter().map(|&c| count(c)).collect();
        let joints: Vec<String> = self
            .joints
            .iter()
            .map(std::string::ToString::to_string)
            .collect();
        write!(
            f,
            "{} nodes ({} values of joints {} at {}°), {}{} of planner memory",
            count(self.nodes),
            counts.join(" × "),
            joints.join(", "),
            short(self.resolution_deg),
            if self.bytes.is_finite() { "about " } else { "" },
            bytes(self.bytes)
        )
    }
}

/// What [`prepare`] found: the validated lattice, the margins a node needs and the verdicts of
/// the start and goal nodes.
pub(super) struct Prepared {
    pub axes: Vec<Axis>,
    pub rule: Rule,
    pub start_coords: [usize; 3],
    pub goal_coords: [usize; 3],
    pub margins: Margins,
    /// Verdict and reason of the start and the goal node.
    pub start: (Verdict, String),
    pub goal: (Verdict, String),
}

/// Checks `scene.arms[arm_index]` before its C-space is allocated: the estimate against
/// `max_nodes` (and the 32-bit node index), then the lattice, then its two end nodes.
pub(super) fn prepare(
    scene: &Scene,
    arm_index: usize,
    max_nodes: u64,
) -> Result<Prepared, CSpaceError> {
    let arm = scene.arms.get(arm_index).ok_or(CSpaceError::NoSuchArm {
        arm: arm_index,
        arms: scene.arms.len(),
    })?;
    let estimate = Estimate::of(arm);
    // Node indices are u32; a limit above that cannot be honoured whatever the flag says.
    let limit = max_nodes.min(u64::from(u32::MAX));
    if estimate.nodes.is_nan() || estimate.nodes > limit as f64 {
        return Err(CSpaceError::TooLarge {
            arm: arm.name.clone(),
            estimate,
            limit,
        });
    }
    let (axes, rule, start_coords, goal_coords): LatticeOf = lattice_of(arm)?;
    for (a, axis) in axes.iter().enumerate() {
        let apart = start_coords[a].abs_diff(goal_coords[a]) as u64;
        if apart > MAX_PLAN_TICKS {
            return Err(CSpaceError::TooManyTicks {
                arm: arm.name.clone(),
                joint: axis.joint + 1,
                steps: apart,
                resolution_deg: axis.step_rad.to_degrees(),
                limit: MAX_PLAN_TICKS,
            });
        }
    }
    let steps: Vec<f64> = axes.iter().map(|a| a.step_rad).collect();
    let margins = Margins::new(scene, arm_index, &rule, &steps);
    let verdict = |endpoint: &'static str, q: &[f64]| {
        check_node(scene, arm_index, &margins, q)
            .map(|c| (c.verdict, c.reason))
            .map_err(|source| CSpaceError::Pose {
                arm: arm.name.clone(),
                endpoint,
                source: Box::new(source),
            })
    };
    let start = verdict("start", &arm.start_rad)?;
    let goal = verdict("goal", &arm.goal_rad)?;
    Ok(Prepared {
        axes,
        rule,
        start_coords,
        goal_coords,
        margins,
        start,
        goal,
    })
}

/// Every arm of `scene` through `prepare`: one [`Problem`] per arm whose C-space cannot be
/// built at all (too large, start or goal off the lattice), and one per start or goal node
/// that its C-space would block, so the planner could not start from it or reach it.
pub fn preflight_scene(scene: &Scene, max_nodes: u64) -> Vec<Problem> {
    let mut problems = Vec::new();
    for (i, arm) in scene.arms.iter().enumerate() {
        let prepared = match prepare(scene, i, max_nodes) {
            Ok(p) => p,
            Err(e) => {
                problems.push(Problem::CSpace {
                    arm: arm.name.clone(),
                    reason: e.to_string(),
                });
                continue;
            }
        };
        for (endpoint, (verdict, reason)) in [("start", prepared.start), ("goal", prepared.goal)] {
            if verdict != Verdict::Free {
                problems.push(Problem::BlockedNode {
                    arm: arm.name.clone(),
                    endpoint,
                    reason,
                });
            }
        }
    }
    problems
}

/// The straightforward check of one configuration, as the builder decides it (the tests hold
/// the builder to it bit for bit): the first failing check, the TCP, and why.
pub(super) struct NodeCheck {
    pub verdict: Verdict,
    #[cfg_attr(
        not(test),
        expect(dead_code, reason = "the tests hold the builder's TCPs to it")
    )]
    pub tcp: [f64; 3],
    /// Empty when free.
    pub reason: String,
}

/// Each self pair must clear by its margin, each shape every obstacle by its own, and the
/// configuration must not be singular at the arm's threshold.
pub(super) fn check_node(
    scene: &Scene,
    arm: usize,
    margins: &Margins,
    q: &[f64],
) -> Result<NodeCheck, RobotError> {
    let arm = &scene.arms[arm];
    let posed = PosedArm::new(arm, q)?;
    let tcp = posed.kin.world_from_flange.translation.vector;
    let tcp = [tcp.x, tcp.y, tcp.z];
    let blocked = |verdict, reason| {
        Ok(NodeCheck {
            verdict,
            tcp,
            reason,
        })
    };
    let obstacles: Vec<Ssv> = scene.obstacles.iter().map(|o| o.ssv).collect();
    let balls: Vec<BoundingBall> = obstacles.iter().map(Ssv::bounding_ball).collect();
    let obstacles = Shapes {
        ssvs: &obstacles,
        balls: &balls,
    };
    let pairs = arm.robot.self_collision_pairs();
    for (p, &(i, k)) in pairs.iter().enumerate() {
        let d = distance_ssv_ssv(&posed.ssvs[i], &posed.ssvs[k]).distance;
        if d < margins.pairs_m[p] {
            let reason = format!(
                "its own shapes `{}` and `{}` are {:.1} mm apart; a C-space node needs {:.1} mm (the safety margin plus half the motion bound of one lattice step)",
                arm.robot.shapes[i].name,
                arm.robot.shapes[k].name,
                d * 1e3,
                margins.pairs_m[p] * 1e3
            );
            return blocked(Verdict::SelfCollision, reason);
        }
    }
    for (i, (shape, ball)) in posed.ssvs.iter().zip(&posed.balls).enumerate() {
        let one = Shapes::one(shape, ball);
        if let Some((_, j, d)) = nearest_pair(one, obstacles, all_pairs(1, obstacles.len()))
            && d.distance < margins.obstacle_m[i]
        {
            let reason = format!(
                "`{}/{}` is {:.1} mm from obstacle `{}`; a C-space node needs {:.1} mm (the safety margin plus half the motion bound of one lattice step)",
                arm.name,
                arm.robot.shapes[i].name,
                d.distance * 1e3,
                scene.obstacles[j].name,
                margins.obstacle_m[i] * 1e3
            );
            return blocked(Verdict::Obstacle, reason);
        }
    }
    let threshold = arm.planning.singularity_threshold;
    if let Some(kind) = arm
        .robot
        .singularity(&posed.kin, threshold)
        .and_then(|s| s.kind)
    {
        let reason = format!("{kind} singularity at the threshold {threshold}");
        return blocked(Verdict::Singular, reason);
    }
    Ok(NodeCheck {
        verdict: Verdict::Free,
        tcp,
        reason: String::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cspace::{BuildOptions, CSpace};

    fn paper_scene() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    /// The estimate is the builder's exact node count on the paper lattice (331 × 26 × 151).
    #[test]
    fn estimate_equals_the_built_node_count() {
        let scene = paper_scene();
        let e = Estimate::of(&scene.arms[0]);
        assert_eq!(e.counts, vec![331.0, 26.0, 151.0]);
        assert_eq!(e.nodes, 1_299_506.0);
        assert_eq!(
            e.bytes,
            1_299_506.0 * BYTES_PER_NODE as f64 + 331.0 * BYTES_PER_UNIT as f64
        );
    }

    /// The 0.1° lattice (1.24 G nodes, 5.8 GB before it aborted) is refused by the
    /// builder itself, before allocating, and so is the paper lattice under a lower limit.
    #[test]
    fn build_refuses_above_the_limit() {
        let mut scene = paper_scene();
        let options = BuildOptions::default();
        scene.arms[0].planning.resolution_rad = 0.1f64.to_radians();
        let started = std::time::Instant::now();
        let err = CSpace::build(&scene, 0, &options).expect_err("too large");
        assert!(started.elapsed() < std::time::Duration::from_secs(1));
        match &err {
            CSpaceError::TooLarge {
                estimate, limit, ..
            } => {
                assert_eq!(estimate.nodes, 3301.0 * 251.0 * 1501.0);
                assert_eq!(*limit, DEFAULT_MAX_NODES);
            }
            other => panic!("expected TooLarge, got {other}"),
        }
        let text = err.to_string();
        assert!(text.contains("1 243 655 051 nodes"), "{text}");
        assert!(text.contains("--max-nodes"), "{text}");
        let scene = paper_scene();
        let low = BuildOptions {
            max_nodes: 1_299_505,
            ..BuildOptions::default()
        };
        assert!(matches!(
            CSpace::build(&scene, 1, &low),
            Err(CSpaceError::TooLarge { .. })
        ));
        // u32 node indices: a limit above 2^32 − 1 is capped there.
        let mut scene = paper_scene();
        scene.arms[0].planning.resolution_rad = 0.01f64.to_radians();
        let huge = BuildOptions {
            max_nodes: u64::MAX,
            ..BuildOptions::default()
        };
        match CSpace::build(&scene, 0, &huge) {
            Err(CSpaceError::TooLarge { limit, .. }) => assert_eq!(limit, u64::from(u32::MAX)),
            other => panic!("expected TooLarge, got {:?}", other.map(|c| c.stats)),
        }
    }

    /// Joint 1 alone at 0.0001° fits in the node limit (3.3 M) but puts start and goal 1.2 M
    /// steps apart: refused before the build, naming the joint and the limit.
    #[test]
    fn start_and_goal_too_far_apart_are_refused() {
        let mut scene = paper_scene();
        scene.arms[0].planning.joints = vec![0];
        scene.arms[0].planning.resolution_rad = 0.0001f64.to_radians();
        let err = CSpace::build(&scene, 0, &BuildOptions::default()).expect_err("too long");
        match &err {
            CSpaceError::TooManyTicks { joint, steps, .. } => {
                assert_eq!(*joint, 1);
                assert_eq!(*steps, 1_200_000);
            }
            other => panic!("expected TooManyTicks, got {other}"),
        }
        assert!(err.to_string().contains("1 200 000 lattice steps"), "{err}");
    }

    /// The paper scene's ends are free; moving `sphere_a` onto R1's start blocks it, and the
    /// problem names the arm, the endpoint, the shape and the obstacle.
    #[test]
    fn blocked_end_nodes_are_problems() {
        let mut scene = paper_scene();
        assert!(preflight_scene(&scene, DEFAULT_MAX_NODES).is_empty());
        // Too large is a problem of the arm, not an error: `check --json` still reports.
        let mut big = paper_scene();
        big.arms[1].planning.resolution_rad = 0.1f64.to_radians();
        let problems = preflight_scene(&big, DEFAULT_MAX_NODES);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert_eq!(problems[0].at(), ("R2", ""));
        let posed = PosedArm::new(&scene.arms[0], &scene.arms[0].start_rad).expect("poses");
        let tool = posed.ssvs.last().expect("a tool shape").bounding_ball();
        let o = &mut scene.obstacles[0];
        o.ssv = Ssv::Point(crate::geometry::PointSsv {
            center: tool.center,
            radius: 0.01,
        });
        let problems = preflight_scene(&scene, DEFAULT_MAX_NODES);
        assert_eq!(problems.len(), 1, "{problems:?}");
        let text = problems[0].to_string();
        assert!(text.starts_with("arm `R1` at its start: blocked"), "{text}");
        assert!(text.contains("sphere_a"), "{text}");
    }
}
