//! One arm posed at a configuration: forward kinematics, then its link SSVs and their bounding
//! balls in the world frame, into buffers that can be reused from pose to pose.

use nalgebra::Isometry3;

use crate::geometry::{BoundingBall, Ssv};
use crate::robot::{Kinematics, RobotError};
use crate::scene::Arm;

use super::nearest::Shapes;

/// An arm's kinematics and world-frame volumes at one configuration, in the robot's shape
/// order.
#[derive(Debug, Clone)]
pub struct PosedArm {
    /// The configuration (rad), one value per joint.
    pub q: Vec<f64>,
    /// Link, DH and flange frames at `q`.
    pub kin: Kinematics,
    /// The link SSVs in the world frame (m).
    pub ssvs: Vec<Ssv>,
    /// `balls[i]` encloses `ssvs[i]`.
    pub balls: Vec<BoundingBall>,
}

impl PosedArm {
    /// `arm` posed at `q`. Fails only when `q` does not have one value per joint.
    pub fn new(arm: &Arm, q: &[f64]) -> Result<PosedArm, RobotError> {
        let mut posed = PosedArm::empty(arm);
        posed.set(arm, q)?;
        Ok(posed)
    }

    /// Buffers for `arm`, not yet posed (no shapes).
    pub fn empty(arm: &Arm) -> PosedArm {
        let dof = arm.robot.dof();
        PosedArm {
            q: vec![0.0; dof],
            kin: Kinematics::new(dof),
            ssvs: Vec::with_capacity(arm.robot.shapes.len()),
            balls: Vec::with_capacity(arm.robot.shapes.len()),
        }
    }

    /// Poses `arm` at `q`, reusing the buffers. On a wrong joint count the shapes are left
    /// empty (so nothing is posed at a stale configuration) and the error is returned.
    pub fn set(&mut self, arm: &Arm, q: &[f64]) -> Result<(), RobotError> {
        self.ssvs.clear();
        self.balls.clear();
        arm.robot
            .forward_kinematics_into(&arm.world_from_base, q, &mut self.kin)?;
        self.q.clear();
        self.q.extend_from_slice(q);
        let shapes = &mut self.ssvs;
        arm.robot.posed_shapes(&self.kin, shapes);
        self.balls.extend(shapes.iter().map(Ssv::bounding_ball));
        Ok(())
    }

    /// Poses the shapes of `arm` on link body frames `world_from_link` given directly (e.g. as
    /// a physics engine reports them); `q` and `kin` are left as they were.
    pub fn set_links(&mut self, arm: &Arm, world_from_link: &[Isometry3<f64>]) {
        arm.robot.posed_shapes_at(world_from_link, &mut self.ssvs);
        self.balls.clear();
        self.balls.extend(self.ssvs.iter().map(Ssv::bounding_ball));
    }

    /// The posed volumes with their balls.
    pub fn shapes(&self) -> Shapes<'_> {
        Shapes {
            ssvs: &self.ssvs,
            balls: &self.balls,
        }
    }
}
