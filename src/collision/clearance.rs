//! Per-class clearances: an arm against another arm, against one obstacle, and against its own
//! non-adjacent links, each as the nearest pair of SSVs with witness points; and all of them
//! for one arm of a scene (what `check` reports at a start or goal).

use nalgebra::Point3;

use crate::geometry::{BoundingBall, Ssv, SsvDistance};
use crate::scene::Scene;

use super::nearest::{Shapes, all_pairs, nearest_pair};
use super::posed::PosedArm;
use super::refs::{ObstacleRef, ShapeRef, VolumeRef};

/// The nearest pair between two groups of volumes.
#[derive(Debug, Clone, PartialEq)]
pub struct PairClearance {
    /// The shape of the arm the clearance is about.
    pub a: ShapeRef,
    /// The other arm's shape, the same arm's other shape, or the obstacle.
    pub b: VolumeRef,
    /// Signed surface distance (m); negative = overlap.
    pub distance_m: f64,
    /// Nearest point on `a` (world frame, m).
    pub witness_a: Point3<f64>,
    /// Nearest point on `b` (world frame, m).
    pub witness_b: Point3<f64>,
}

/// The nearest pair of shapes between two arms: `(shape of a, shape of b, distance)`.
pub fn arm_arm_nearest(a: Shapes<'_>, b: Shapes<'_>) -> Option<(usize, usize, SsvDistance)> {
    nearest_pair(a, b, all_pairs(a.len(), b.len()))
}

/// [`arm_arm_nearest`] without the witness points: `(shape of a, shape of b, distance m)`.
pub fn arm_arm_clearance(a: Shapes<'_>, b: Shapes<'_>) -> Option<(usize, usize, f64)> {
    arm_arm_nearest(a, b).map(|(i, j, d)| (i, j, d.distance))
}

/// The arm's shape nearest to one obstacle and its distance.
pub fn arm_obstacle_nearest(
    arm: Shapes<'_>,
    obstacle: &Ssv,
    ball: &BoundingBall,
) -> Option<(usize, SsvDistance)> {
    nearest_pair(arm, Shapes::one(obstacle, ball), all_pairs(arm.len(), 1)).map(|(i, _, d)| (i, d))
}

/// The nearest of an arm's self-collision `pairs` (shape indices) and its distance.
pub fn arm_self_nearest(
    arm: Shapes<'_>,
    pairs: &[(usize, usize)],
) -> Option<(usize, usize, SsvDistance)> {
    nearest_pair(arm, arm, pairs.iter().copied())
}

/// Every clearance of one arm at one configuration.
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
        let me = arms[index].shapes();
        let shape = |arm: usize, k: usize| ShapeRef { arm, shape: k };
        let pair = |a: ShapeRef, b: VolumeRef, d: SsvDistance| PairClearance {
            a,
            b,
            distance_m: d.distance,
            witness_a: d.witness_a,
            witness_b: d.witness_b,
        };
        let obstacles = scene
            .obstacles
            .iter()
            .enumerate()
            .filter_map(|(o, obstacle)| {
                let ball = obstacle.ssv.bounding_ball();
                arm_obstacle_nearest(me, &obstacle.ssv, &ball).map(|(i, d)| {
                    let b = VolumeRef::Obstacle(ObstacleRef { index: o });
                    pair(shape(index, i), b, d)
                })
            })
            .collect();
        let other_arms = arms
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != index)
            .filter_map(|(j, other)| {
                arm_arm_nearest(me, other.shapes())
                    .map(|(i, k, d)| pair(shape(index, i), VolumeRef::Shape(shape(j, k)), d))
            })
            .collect();
        let pairs = scene.arms[index].robot.self_collision_pairs();
        let self_collision = arm_self_nearest(me, &pairs)
            .map(|(i, k, d)| pair(shape(index, i), VolumeRef::Shape(shape(index, k)), d));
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
