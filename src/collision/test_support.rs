//! Fixtures the collision tests and the layers above share (test builds only).

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::geometry::{BoundingBall, Ssv, SsvDistance, distance_ssv_ssv};
use crate::robot::Robot;

/// The robot's shapes at a random configuration and a random base within `spread_m`.
pub(crate) fn random_posed(robot: &Robot, rng: &mut ChaCha8Rng, spread_m: f64) -> Vec<Ssv> {
    let q: Vec<f64> = robot
        .joints
        .iter()
        .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
        .collect();
    let mut t = || rng.random_range(-spread_m..=spread_m);
    let base = Isometry3::from_parts(
        Translation3::new(t(), t(), t()),
        UnitQuaternion::from_euler_angles(t(), t(), t()),
    );
    let kin = robot.forward_kinematics(&base, &q).expect("fk");
    let mut out = Vec::new();
    robot.posed_shapes(&kin, &mut out);
    out
}

/// Each volume's bounding ball.
pub(crate) fn balls(ssvs: &[Ssv]) -> Vec<BoundingBall> {
    ssvs.iter().map(Ssv::bounding_ball).collect()
}

/// The exhaustive nearest pair: every pair's exact distance in `pairs` order, the first
/// strictly smallest kept (a NaN first pair stays), with no culling.
pub(crate) fn brute_nearest(
    a: &[Ssv],
    b: &[Ssv],
    pairs: &[(usize, usize)],
) -> Option<(usize, usize, SsvDistance)> {
    let mut best: Option<(usize, usize, SsvDistance)> = None;
    for &(i, j) in pairs {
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
