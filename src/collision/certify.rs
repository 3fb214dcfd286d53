//! Certified steps: whether the linear joint-space motion between two configurations provably
//! keeps the safety margin, from the clearances at its ends and the displacement bound of
//! [`crate::robot::motion`], halving the step where the bound is too loose. Static (obstacles
//! and the arm's own pairs) and pairwise (two arms on a common clock).

use crate::geometry::{BoundingBall, Ssv};
use crate::robot::motion::{MotionBound, certified, lerp};
use crate::scene::Scene;

use super::clearance::{arm_arm_clearance, arm_obstacle_nearest};
use super::nearest::Shapes;
use super::posed::PosedArm;

/// Static clearances at one configuration: to the nearest obstacle, and per self-collision
/// pair (in [`ArmCollider::self_pairs`] order).
#[derive(Debug, Clone, PartialEq)]
pub struct StaticEnds {
    /// The smallest distance (m) of any shape to any obstacle; infinity without obstacles.
    pub obstacle: f64,
    /// Distance (m) of each self-collision pair.
    pub pairs: Vec<f64>,
}

/// Everything needed to pose one arm of a scene and certify its steps.
#[derive(Debug, Clone)]
pub struct ArmCollider<'a> {
    /// The scene the arm belongs to.
    pub scene: &'a Scene,
    /// Index of the arm in [`Scene::arms`].
    pub index: usize,
    /// The arm's displacement bound.
    pub bound: MotionBound,
    /// The robot's self-collision pairs (shape indices).
    pub self_pairs: Vec<(usize, usize)>,
    obstacle_balls: Vec<BoundingBall>,
}

impl<'a> ArmCollider<'a> {
    /// The collider of `scene.arms[index]`.
    pub fn new(scene: &'a Scene, index: usize) -> ArmCollider<'a> {
        let robot = &scene.arms[index].robot;
        ArmCollider {
            scene,
            index,
            bound: MotionBound::new(robot),
            self_pairs: robot.self_collision_pairs(),
            obstacle_balls: scene
                .obstacles
                .iter()
                .map(|o| o.ssv.bounding_ball())
                .collect(),
        }
    }

    /// Buffers to pose this arm into.
    pub fn posed_buffer(&self) -> PosedArm {
        PosedArm::empty(&self.scene.arms[self.index])
    }

    /// Poses the arm at `q` into `out`. Joint counts were validated with the scene, so a
    /// failure cannot happen; it would leave `out` without shapes.
    pub fn pose(&self, q: &[f64], out: &mut PosedArm) {
        // An empty shape list only makes checks pass, but a wrong joint count is impossible
        // for a validated scene; nothing else can fail.
        let _ = out.set(&self.scene.arms[self.index], q);
    }

    /// The smallest distance (m) of the posed shapes to any obstacle (infinity without
    /// obstacles or shapes).
    pub fn obstacle_clearance(&self, shapes: Shapes<'_>) -> f64 {
        self.scene
            .obstacles
            .iter()
            .zip(&self.obstacle_balls)
            .filter_map(|(o, ball)| arm_obstacle_nearest(shapes, &o.ssv, ball))
            .fold(f64::INFINITY, |best, (_, d)| {
                if d.distance < best { d.distance } else { best }
            })
    }

    /// Distances (m) of every self-collision pair of the posed shapes, in `self_pairs` order.
    pub fn self_distances(&self, ssvs: &[Ssv]) -> Vec<f64> {
        self.self_pairs
            .iter()
            .map(|&(i, k)| crate::geometry::distance_ssv_ssv(&ssvs[i], &ssvs[k]).distance)
            .collect()
    }

    /// The static clearances of the posed arm.
    pub fn static_ends(&self, posed: &PosedArm) -> StaticEnds {
        StaticEnds {
            obstacle: self.obstacle_clearance(posed.shapes()),
            pairs: self.self_distances(&posed.ssvs),
        }
    }

    /// Certifies the step `q0 → q1` against obstacles and self-collision, halving it at most
    /// `depth_left` times.
    pub fn certify_static(&self, q0: &[f64], q1: &[f64], depth_left: u32) -> bool {
        let mut posed = self.posed_buffer();
        self.pose(q0, &mut posed);
        let e0 = self.static_ends(&posed);
        self.pose(q1, &mut posed);
        let e1 = self.static_ends(&posed);
        self.certify_static_with(q0, q1, &e0, &e1, depth_left, &mut posed)
    }

    /// [`ArmCollider::certify_static`] with the ends' clearances known; `scratch` is reused
    /// for the midpoints.
    pub fn certify_static_with(
        &self,
        q0: &[f64],
        q1: &[f64],
        e0: &StaticEnds,
        e1: &StaticEnds,
        depth_left: u32,
        scratch: &mut PosedArm,
    ) -> bool {
        let margin = self.scene.safety_margin_m;
        // Obstacles do not move, so only this arm's displacement counts; self pairs only move
        // relative to each other through the joints between their links.
        let obstacle_ok = certified(
            e0.obstacle,
            e1.obstacle,
            self.bound.displacement(q0, q1),
            margin,
        );
        let pairs_ok = self.self_pairs.iter().enumerate().all(|(p, &(i, k))| {
            certified(
                e0.pairs[p],
                e1.pairs[p],
                self.bound.relative_displacement(i, k, q0, q1),
                margin,
            )
        });
        if obstacle_ok && pairs_ok {
            return true;
        }
        let ends_ok = e0.obstacle >= margin
            && e1.obstacle >= margin
            && e0.pairs.iter().chain(&e1.pairs).all(|d| *d >= margin);
        if depth_left == 0 || !ends_ok {
            return false;
        }
        let mid = lerp(q0, q1, 0.5);
        self.pose(&mid, scratch);
        let em = self.static_ends(scratch);
        self.certify_static_with(q0, &mid, e0, &em, depth_left - 1, scratch)
            && self.certify_static_with(&mid, q1, &em, e1, depth_left - 1, scratch)
    }
}

/// Certifies one common-clock step of two arms against each other (`a` moves `a0 → a1` while
/// `b` moves `b0 → b1`, with arm–arm clearances `d0`, `d1` at the ends), halving both motions
/// at most `depth_left` times.
pub fn certify_pair(
    ma: &ArmCollider<'_>,
    mb: &ArmCollider<'_>,
    (a0, a1): (&[f64], &[f64]),
    (b0, b1): (&[f64], &[f64]),
    d0: f64,
    d1: f64,
    depth_left: u32,
) -> bool {
    let margin = ma.scene.safety_margin_m;
    let delta = ma.bound.displacement(a0, a1) + mb.bound.displacement(b0, b1);
    if certified(d0, d1, delta, margin) {
        return true;
    }
    if depth_left == 0 || d0 < margin || d1 < margin {
        return false;
    }
    let (am, bm) = (lerp(a0, a1, 0.5), lerp(b0, b1, 0.5));
    let (mut sa, mut sb) = (ma.posed_buffer(), mb.posed_buffer());
    ma.pose(&am, &mut sa);
    mb.pose(&bm, &mut sb);
    let Some((_, _, dm)) = arm_arm_clearance(sa.shapes(), sb.shapes()) else {
        return true;
    };
    certify_pair(ma, mb, (a0, &am), (b0, &bm), d0, dm, depth_left - 1)
        && certify_pair(ma, mb, (&am, a1), (&bm, b1), dm, d1, depth_left - 1)
}
