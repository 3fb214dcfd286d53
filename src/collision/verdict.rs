//! The verdict of one configuration of one arm (free, or the first failing category: self →
//! obstacle → singular) and its scalar f64 reference check, which the batched kernel falls back to.
//! It owns no margins policy (the caller passes them) and no lattice.

use crate::geometry::{Ssv, distance_ssv_ssv};
use crate::robot::RobotError;
use crate::scene::Arm;

use super::posed::PosedArm;

/// Why a configuration is blocked; `Free` when it is not. The first failing check, in the order
/// self → obstacle → singular: a pose the arm cannot take by itself is blocked by itself
/// whatever the cell, so "blocked by an obstacle" counts what the cell's obstacles take away
/// from the poses the arm could take (and the cheap self checks go first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Verdict {
    /// Every clearance and the singularity measures are at or above their limits.
    Free = 0,
    /// Clear of itself, but a shape is closer than its margin to an obstacle.
    Obstacle = 1,
    /// A self-collision pair is closer than its margin.
    SelfCollision = 2,
    /// `Robot::singularity(kin, threshold).kind` is some singularity.
    Singular = 3,
}

/// What a verdict is checked against: the obstacles, the self pairs and the limits of one arm.
#[derive(Debug, Clone, Copy)]
pub struct VerdictLimits<'a> {
    /// Obstacles in the world frame (m).
    pub obstacles: &'a [Ssv],
    /// Shape index pairs of the arm's self-collision checks.
    pub pairs: &'a [(usize, usize)],
    /// Per robot shape: the clearance it needs from every obstacle (m); blocked when the
    /// distance is `<` it.
    pub obstacle_margins_m: &'a [f64],
    /// Per pair (in `pairs` order): the clearance it needs (m).
    pub pair_margins_m: &'a [f64],
    /// Singular when a measure of `Robot::singularity` is below it.
    pub singularity_threshold: f64,
}

/// The scalar f64 verdict of `arm` at `q`, posed into `posed` (reused buffers): every distance
/// exact (`distance_ssv_ssv`, no culling), categories in order, the first failing one wins.
/// Fails only when `q` does not have one value per joint.
pub fn scalar_verdict(
    arm: &Arm,
    limits: &VerdictLimits<'_>,
    q: &[f64],
    posed: &mut PosedArm,
) -> Result<Verdict, RobotError> {
    posed.set(arm, q)?;
    for (&(i, k), &margin) in limits.pairs.iter().zip(limits.pair_margins_m) {
        if distance_ssv_ssv(&posed.ssvs[i], &posed.ssvs[k]).distance < margin {
            return Ok(Verdict::SelfCollision);
        }
    }
    for (shape, &margin) in posed.ssvs.iter().zip(limits.obstacle_margins_m) {
        if limits
            .obstacles
            .iter()
            .any(|o| distance_ssv_ssv(shape, o).distance < margin)
        {
            return Ok(Verdict::Obstacle);
        }
    }
    let singular = arm
        .robot
        .singularity(&posed.kin, limits.singularity_threshold)
        .and_then(|s| s.kind)
        .is_some();
    Ok(if singular {
        Verdict::Singular
    } else {
        Verdict::Free
    })
}
