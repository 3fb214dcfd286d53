//! Forward kinematics and the geometric Jacobian of the serial chain. Pure functions of the
//! joint vector; no allocation on the `_into` path.

use nalgebra::{Isometry3, Matrix6, Quaternion, UnitQuaternion, Vector3};

use super::{Joint, Robot, RobotError};

/// Poses of one configuration, all in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// `dof + 1` link body frames; `[0]` is the base.
    pub world_from_link: Vec<Isometry3<f64>>,
    /// `dof + 1` DH frames 0..=n of the paper: `[i] = link_i * parent_from_joint_{i+1}` for
    /// `i < n`, `[n]` = the flange. Frame `i-1` is where joint `i`'s axis and origin are.
    pub world_from_dh: Vec<Isometry3<f64>>,
    /// The tool flange frame in the world.
    pub world_from_flange: Isometry3<f64>,
}

impl Kinematics {
    /// Identity poses for a chain of `dof` joints, to be filled by
    /// [`Robot::forward_kinematics_into`].
    pub fn new(dof: usize) -> Kinematics {
        Kinematics {
            world_from_link: vec![Isometry3::identity(); dof + 1],
            world_from_dh: vec![Isometry3::identity(); dof + 1],
            world_from_flange: Isometry3::identity(),
        }
    }

    /// Number of joints these poses are for.
    pub fn dof(&self) -> usize {
        self.world_from_link.len().saturating_sub(1)
    }
}

/// One step of the chain: the child link's body frame `world_from_link_{i+1}` from joint `i`'s
/// frame `world_from_joint` (at `q = 0`) turned about the joint's axis by `q + offset`, given
/// `half = (0.5·(q + offset)).sin_cos()` and whether the axis is exactly `z` (every DH joint:
/// the quaternion product written out, half the multiplications). The one place this is
/// computed: [`Robot::forward_kinematics_into`] and the C-space builder's incremental chain
/// both call it, so their frames are bit-identical by construction.
#[inline]
pub fn joint_turned(
    world_from_joint: &Isometry3<f64>,
    joint: &Joint,
    axis_is_z: bool,
    (s, c): (f64, f64),
) -> Isometry3<f64> {
    // Rot(axis, q) as a unit quaternion; the axis is unit length by construction.
    let r = world_from_joint.rotation.as_ref();
    let rotation = if axis_is_z {
        // r ⊗ (c, 0, 0, s) written out.
        Quaternion::new(
            r.w * c - r.k * s,
            r.i * c + r.j * s,
            r.j * c - r.i * s,
            r.k * c + r.w * s,
        )
    } else {
        let a = joint.axis.as_ref();
        r * Quaternion::new(c, a.x * s, a.y * s, a.z * s)
    };
    Isometry3::from_parts(
        world_from_joint.translation,
        UnitQuaternion::new_unchecked(rotation),
    )
}

impl Joint {
    /// Whether the axis is exactly `z` (every DH joint), the case [`joint_turned`] computes
    /// with half the multiplications.
    #[inline]
    pub fn axis_is_z(&self) -> bool {
        let a = self.axis.as_ref();
        a.x == 0.0 && a.y == 0.0 && a.z == 1.0
    }
}

impl Robot {
    /// Link, DH and flange frames at joint values `q` (rad, `q.len() == dof()`), with the base
    /// at `world_from_base`.
    pub fn forward_kinematics(
        &self,
        world_from_base: &Isometry3<f64>,
        q: &[f64],
    ) -> Result<Kinematics, RobotError> {
        let mut kin = Kinematics::new(self.dof());
        self.forward_kinematics_into(world_from_base, q, &mut kin)?;
        Ok(kin)
    }

    /// As [`Robot::forward_kinematics`], overwriting `kin` in place. `kin` is resized if it was
    /// made for another dof (allocation only then). About 100 ns for 6 joints; see
    /// `benches/kinematics.rs`.
    pub fn forward_kinematics_into(
        &self,
        world_from_base: &Isometry3<f64>,
        q: &[f64],
        kin: &mut Kinematics,
    ) -> Result<(), RobotError> {
        let n = self.dof();
        if q.len() != n {
            return Err(RobotError::JointCount {
                expected: n,
                got: q.len(),
            });
        }
        if kin.world_from_link.len() != n + 1 || kin.world_from_dh.len() != n + 1 {
            *kin = Kinematics::new(n);
        }
        let mut world_from_link = *world_from_base;
        kin.world_from_link[0] = world_from_link;
        for (i, (joint, &qi)) in self.joints.iter().zip(q).enumerate() {
            let world_from_joint = world_from_link * joint.parent_from_joint;
            kin.world_from_dh[i] = world_from_joint;
            let half = (0.5 * (qi + joint.offset_rad)).sin_cos();
            world_from_link = joint_turned(&world_from_joint, joint, joint.axis_is_z(), half);
            kin.world_from_link[i + 1] = world_from_link;
        }
        let world_from_flange = world_from_link * self.link_n_from_flange;
        kin.world_from_dh[n] = world_from_flange;
        kin.world_from_flange = world_from_flange;
        Ok(())
    }

    /// World-frame unit axis and a point on it (the joint frame origin) of joint `i`
    /// (0-based), from the poses in `kin`.
    pub fn joint_axis(&self, kin: &Kinematics, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let (Some(joint), Some(link)) = (self.joints.get(i), kin.world_from_link.get(i + 1)) else {
            return (Vector3::zeros(), Vector3::zeros());
        };
        (
            link.rotation * joint.axis.into_inner(),
            link.translation.vector,
        )
    }

    /// Geometric Jacobian at the flange origin, in the world frame: rows 0..3 linear
    /// velocity (m/rad), rows 3..6 angular velocity (rad/rad); column `i` is
    /// `[z_i × (p_flange − p_i); z_i]` for joint `i` with world axis `z_i` through `p_i`.
    /// Columns beyond `dof()` (and beyond 6) are zero / ignored.
    pub fn jacobian(&self, kin: &Kinematics) -> Matrix6<f64> {
        let p_flange = kin.world_from_flange.translation.vector;
        let mut jac = Matrix6::zeros();
        for i in 0..self.dof().min(6) {
            let (z, p) = self.joint_axis(kin, i);
            let linear = z.cross(&(p_flange - p));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jac
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Translation3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::test_support::kuka_toml;
    use super::*;

    fn random_q(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
        robot
            .joints
            .iter()
            .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
            .collect()
    }

    /// Guards the column formula and the frame each axis is taken in: an off-by-one between
    /// link frames and DH frames shows up here as a wrong column.
    #[test]
    fn jacobian_matches_central_differences_of_forward_kinematics() {
        let robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        let seed = 0x5eed_0001;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let base = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 0.1),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        );
        let h = 1e-6;
        for case in 0..200 {
            let q = random_q(&robot, &mut rng);
            let kin = robot.forward_kinematics(&base, &q).expect("fk");
            let jac = robot.jacobian(&kin);
            for i in 0..6 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                let kp = robot.forward_kinematics(&base, &qp).expect("fk");
                let km = robot.forward_kinematics(&base, &qm).expect("fk");
                let dp = (kp.world_from_flange.translation.vector
                    - km.world_from_flange.translation.vector)
                    / (2.0 * h);
                let dr = (kp.world_from_flange.rotation * km.world_from_flange.rotation.inverse())
                    .scaled_axis()
                    / (2.0 * h);
                let lin = jac.fixed_view::<3, 1>(0, i).into_owned();
                let ang = jac.fixed_view::<3, 1>(3, i).into_owned();
                assert!(
                    (lin - dp).norm() <= 1e-6 && (ang - dr).norm() <= 1e-6,
                    "seed {seed:#x} case {case} joint {i}: q = {q:?}\n linear {lin} vs {dp}\n angular {ang} vs {dr}"
                );
            }
        }
    }

    #[test]
    fn wrong_joint_count_is_an_error() {
        let robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        let err = robot
            .forward_kinematics(&Isometry3::identity(), &[0.0; 5])
            .expect_err("5 values for 6 joints");
        assert!(matches!(
            err,
            RobotError::JointCount {
                expected: 6,
                got: 5
            }
        ));
    }

    #[test]
    fn into_variant_resizes_a_kinematics_made_for_another_dof() {
        let robot = Robot::from_file(&kuka_toml()).expect("kuka dh file");
        let mut kin = Kinematics::new(2);
        let q = [0.1, -0.6, -2.0, 0.3, -1.0, 0.5];
        robot
            .forward_kinematics_into(&Isometry3::identity(), &q, &mut kin)
            .expect("fk");
        let fresh = robot
            .forward_kinematics(&Isometry3::identity(), &q)
            .expect("fk");
        assert_eq!(kin, fresh);
    }
}
