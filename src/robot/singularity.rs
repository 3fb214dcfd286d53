//! Singularities of a 6R arm with a spherical wrist: the wrist-centre Jacobian, the
//! determinant split `det J = det J_arm · det [z4 z5 z6]`, and three dimensionless measures
//! that are zero exactly at the shoulder, elbow and wrist singularities.
//!
//! Why the split holds: taking the Jacobian at the wrist centre `c` (where axes 4–6 meet)
//! makes the upper-right 3x3 block zero (`z_j × (c − p_j) = 0` for j = 4..6), so
//! `det J_c = det J_arm · det [z4 z5 z6]`. Moving the reference point from `c` to the flange
//! multiplies `J` by `[[I, −[p_flange − c]×], [0, I]]`, whose determinant is 1, so
//! `det J_flange = det J_c`.

use std::fmt;

use nalgebra::{DMatrix, Isometry3, Matrix3, Point3, Vector3};

use super::{Kinematics, Robot};

/// Suggested singularity threshold for every measure: `1e-2 ≈ sin 0.57°`.
pub const DEFAULT_SINGULARITY_THRESHOLD: f64 = 1e-2;

/// The wrist centre of a 6R arm whose axes 4, 5 and 6 meet in one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphericalWrist {
    /// The common point of axes 4–6 in the body frame of link 5 (fixed there for all q).
    pub center_in_link5: Point3<f64>,
    /// Characteristic length (m) that normalises the shoulder measure: the sum of the
    /// distances joint 1 origin → joint 2 origin → … → joint 5 origin → wrist centre. It bounds
    /// the wrist centre's distance from axis 1, so the shoulder measure is in [0, 1].
    pub shoulder_length_m: f64,
}

/// Which singularity a configuration is closest to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SingularityKind {
    /// Wrist centre on axis 1.
    Shoulder,
    /// Elbow stretched or folded (axis 2, axis 3 and the wrist centre coplanar).
    Elbow,
    /// Wrist axes 4, 5, 6 coplanar.
    Wrist,
    /// No spherical wrist: the normalised Jacobian measure ([`Singularity::jacobian`]) is
    /// below the threshold.
    Jacobian,
}

/// Which measure decides "singular" for a robot (see [`Robot::singularity_measure`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SingularityMeasure {
    /// 6R with a spherical wrist: the shoulder, elbow and wrist measures.
    SphericalWrist,
    /// 6 joints without a spherical wrist: the normalised `|det J|` of the full 6×6 Jacobian.
    DetJ,
    /// Another joint count: the normalised manipulability `sqrt(det(J Jᵀ))` (`J` 6×n).
    Manipulability,
}

impl fmt::Display for SingularityMeasure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SingularityMeasure::SphericalWrist => {
                "spherical wrist (shoulder, elbow, wrist measures)"
            }
            SingularityMeasure::DetJ => "full 6x6 Jacobian: |det J'| / 8 (no spherical wrist)",
            SingularityMeasure::Manipulability => {
                "manipulability: sqrt(det(J' J'^T)), normalised (not 6 joints)"
            }
        })
    }
}

impl fmt::Display for SingularityKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SingularityKind::Shoulder => "shoulder",
            SingularityKind::Elbow => "elbow",
            SingularityKind::Wrist => "wrist",
            SingularityKind::Jacobian => "jacobian",
        })
    }
}

/// Singularity measures of one configuration.
///
/// `shoulder`, `elbow` and `wrist` are in [0, 1] and each is 0 exactly at its singularity:
/// - `shoulder`: distance of the wrist centre from axis 1, divided by
///   [`SphericalWrist::shoulder_length_m`]. Zero when the wrist centre is on axis 1 (joint 1
///   then cannot move it).
/// - `elbow`: `|sin|` of the angle between the wrist-centre velocity columns of joints 2 and 3,
///   `z2 × (c − p2)` and `z3 × (c − p3)` (0 when either column vanishes). With axes 2 and 3
///   parallel (as on this arm) both columns lie in the arm plane and are parallel exactly
///   when axis 2, axis 3 and the wrist centre are coplanar: elbow stretched or folded.
/// - `wrist`: `|z4 · (z5 × z6)|` = `|det [z4 z5 z6]|`, 0 exactly when the three wrist axes are
///   coplanar (for this arm: z4 ∥ z6, θ5 = 0 or ±180°).
///
/// `kind` is the smallest measure that is below the threshold (ties in the order shoulder,
/// elbow, wrist), `None` when all are at or above it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Singularity {
    /// `det J` of the 6x6 flange Jacobian (m³/rad⁶ scale: three linear rows).
    pub det: f64,
    /// Yoshikawa's `sqrt(det(J Jᵀ))`, which is `|det J|` for 6 joints (computed that way).
    pub manipulability: f64,
    /// Shoulder measure in [0, 1]; 0 with the wrist centre on axis 1.
    pub shoulder: f64,
    /// Elbow measure in [0, 1]; 0 with the elbow stretched or folded.
    pub elbow: f64,
    /// Wrist measure in [0, 1]; 0 with the wrist axes coplanar.
    pub wrist: f64,
    /// The Jacobian measure in [0, 1], for every robot: with `J'` the flange Jacobian whose
    /// linear rows are divided by [`Robot::reach_bound_m`] (so every column has norm ≤ √2),
    /// `|det J'| / 8` for 6 joints and `sqrt(det(J' J'ᵀ)) / 2^(n/2)` (n < 6) or
    /// `sqrt(det(J' J'ᵀ)) / (8 sqrt(C(n, 6)))` (n > 6) otherwise (Hadamard and Cauchy–Binet
    /// bounds). Zero exactly at a singularity. It decides `kind` only without a spherical
    /// wrist; the shoulder, elbow and wrist measures are then NaN (not defined).
    pub jacobian: f64,
    /// The smallest measure below the threshold; `None` when all are at or above it.
    pub kind: Option<SingularityKind>,
}

const AXIS_TOLERANCE_M: f64 = 1e-6;

impl SphericalWrist {
    /// Finds the common point of axes 4–6 at q = 0 (the relation is then fixed for all q), or
    /// `None` when the chain does not have 6 joints or the axes do not meet.
    pub(crate) fn detect(robot: &Robot) -> Option<SphericalWrist> {
        if robot.dof() != 6 {
            return None;
        }
        let kin = robot
            .forward_kinematics(&Isometry3::identity(), &[0.0; 6])
            .ok()?;
        let (z4, p4) = robot.joint_axis(&kin, 3);
        let (z5, p5) = robot.joint_axis(&kin, 4);
        let (z6, p6) = robot.joint_axis(&kin, 5);
        let center = closest_point_of_lines(p4, z4, p5, z5)?;
        let on_all = [(p4, z4), (p5, z5), (p6, z6)]
            .iter()
            .all(|(p, z)| distance_point_line(center, *p, *z) <= AXIS_TOLERANCE_M);
        if !on_all {
            return None;
        }
        let mut origins: Vec<Vector3<f64>> = (0..5).map(|i| robot.joint_axis(&kin, i).1).collect();
        origins.push(center);
        let shoulder_length_m: f64 = origins.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let center_in_link5 = kin.world_from_link[5].inverse() * Point3::from(center);
        if shoulder_length_m.is_nan() || shoulder_length_m <= 0.0 {
            return None;
        }
        Some(SphericalWrist {
            center_in_link5,
            shoulder_length_m,
        })
    }
}

/// Midpoint of the closest points of two lines, `None` when they are (nearly) parallel.
fn closest_point_of_lines(
    p1: Vector3<f64>,
    d1: Vector3<f64>,
    p2: Vector3<f64>,
    d2: Vector3<f64>,
) -> Option<Vector3<f64>> {
    let r = p1 - p2;
    let (a, b, e) = (d1.dot(&d1), d1.dot(&d2), d2.dot(&d2));
    let (c, f) = (d1.dot(&r), d2.dot(&r));
    let denom = a * e - b * b;
    if denom <= 1e-12 * a * e {
        return None;
    }
    let s = (b * f - c * e) / denom;
    let t = (a * f - b * c) / denom;
    Some(((p1 + d1 * s) + (p2 + d2 * t)) / 2.0)
}

fn distance_point_line(x: Vector3<f64>, p: Vector3<f64>, unit_dir: Vector3<f64>) -> f64 {
    let v = x - p;
    (v - unit_dir * unit_dir.dot(&v)).norm()
}

impl Robot {
    /// World position of the wrist centre, if the arm has a spherical wrist.
    pub fn wrist_center(&self, kin: &Kinematics) -> Option<Point3<f64>> {
        let wrist = self.wrist.as_ref()?;
        Some(kin.world_from_link.get(5)? * wrist.center_in_link5)
    }

    /// Positional Jacobian (m/rad) of the wrist centre `c` over joints 1–3, in the world
    /// frame: column j is `z_j × (c − p_j)`. `None` without a spherical wrist.
    pub fn wrist_center_jacobian(&self, kin: &Kinematics) -> Option<Matrix3<f64>> {
        let c = self.wrist_center(kin)?.coords;
        let mut jac = Matrix3::zeros();
        for j in 0..3 {
            let (z, p) = self.joint_axis(kin, j);
            jac.set_column(j, &z.cross(&(c - p)));
        }
        Some(jac)
    }

    /// Determinant, manipulability and the three measures (see [`Singularity`]) at `kin`;
    /// `kind` names the smallest measure below `threshold`. `None` without a spherical wrist.
    pub fn singularity(&self, kin: &Kinematics, threshold: f64) -> Option<Singularity> {
        let Some(wrist) = self.wrist.as_ref() else {
            return self.jacobian_singularity(kin, threshold);
        };
        let c = self.wrist_center(kin)?.coords;
        // det J = det J_arm · det [z4 z5 z6] (module doc); for a square J,
        // sqrt(det(J Jᵀ)) = |det J|. Both are exact identities and ~5x cheaper than a 6x6 LU.
        let arm = self.wrist_center_jacobian(kin)?;

        let (z1, p1) = self.joint_axis(kin, 0);
        let shoulder = (distance_point_line(c, p1, z1) / wrist.shoulder_length_m).clamp(0.0, 1.0);

        let (z2, p2) = self.joint_axis(kin, 1);
        let (z3, p3) = self.joint_axis(kin, 2);
        let col2 = z2.cross(&(c - p2));
        let col3 = z3.cross(&(c - p3));
        let norms = col2.norm() * col3.norm();
        let elbow = if norms > 1e-24 {
            (col2.cross(&col3).norm() / norms).clamp(0.0, 1.0)
        } else {
            0.0
        };

        let (z4, _) = self.joint_axis(kin, 3);
        let (z5, _) = self.joint_axis(kin, 4);
        let (z6, _) = self.joint_axis(kin, 5);
        let triple = z4.dot(&z5.cross(&z6));
        let wrist_measure = triple.abs().clamp(0.0, 1.0);
        let det = arm.determinant() * triple;
        let manipulability = det.abs();

        let mut kind = None;
        let mut smallest = threshold;
        for (k, m) in [
            (SingularityKind::Shoulder, shoulder),
            (SingularityKind::Elbow, elbow),
            (SingularityKind::Wrist, wrist_measure),
        ] {
            if m < smallest {
                smallest = m;
                kind = Some(k);
            }
        }
        let reach = self.reach_bound_m();
        Some(Singularity {
            det,
            manipulability,
            shoulder,
            elbow,
            wrist: wrist_measure,
            jacobian: (manipulability / (reach * reach * reach) / 8.0).clamp(0.0, 1.0),
            kind,
        })
    }

    /// Which measure [`Robot::singularity`] decides with for this robot.
    pub fn singularity_measure(&self) -> SingularityMeasure {
        match (self.wrist.is_some(), self.dof()) {
            (true, _) => SingularityMeasure::SphericalWrist,
            (false, 6) => SingularityMeasure::DetJ,
            (false, _) => SingularityMeasure::Manipulability,
        }
    }

    /// An upper bound (m) on the distance from any joint's origin to the TCP in every
    /// configuration: the sum of the joint-to-joint offsets after the first joint and the
    /// last joint's offset to the TCP (each is fixed in a body frame). At least 1 mm.
    pub fn reach_bound_m(&self) -> f64 {
        let offsets: f64 = self
            .joints
            .iter()
            .skip(1)
            .map(|j| j.parent_from_joint.translation.vector.norm())
            .sum();
        (offsets + self.link_n_from_flange.translation.vector.norm()).max(1e-3)
    }

    /// The full geometric Jacobian `J` (6×n, at the TCP, world frame): column `i` is
    /// `[z_i × (p_tcp − p_i); z_i]`, for every joint (unlike [`Robot::jacobian`], not capped
    /// at six).
    pub fn jacobian_full(&self, kin: &Kinematics) -> DMatrix<f64> {
        let n = self.dof();
        let p_tcp = kin.world_from_flange.translation.vector;
        let mut jac = DMatrix::zeros(6, n);
        for i in 0..n {
            let (z, p) = self.joint_axis(kin, i);
            let linear = z.cross(&(p_tcp - p));
            for r in 0..3 {
                jac[(r, i)] = linear[r];
                jac[(r + 3, i)] = z[r];
            }
        }
        jac
    }

    /// The fallback without a spherical wrist: `det J`, manipulability and the normalised
    /// [`Singularity::jacobian`] measure; `kind` is [`SingularityKind::Jacobian`] when that is
    /// below `threshold`. `None` only for a robot without joints.
    fn jacobian_singularity(&self, kin: &Kinematics, threshold: f64) -> Option<Singularity> {
        let n = self.dof();
        if n == 0 {
            return None;
        }
        let jac = self.jacobian_full(kin);
        let reach = self.reach_bound_m();
        let mut scaled = jac.clone();
        for r in 0..3 {
            for c in 0..n {
                scaled[(r, c)] /= reach;
            }
        }
        let (det, manipulability, jacobian) = if n == 6 {
            let det = jac.determinant();
            let det_scaled = scaled.determinant();
            (det, det.abs(), det_scaled.abs() / 8.0)
        } else {
            let gram = |m: &DMatrix<f64>| {
                if n < 6 {
                    (m.transpose() * m).determinant().max(0.0).sqrt()
                } else {
                    (m * m.transpose()).determinant().max(0.0).sqrt()
                }
            };
            let bound = if n < 6 {
                2f64.powf(n as f64 / 2.0)
            } else {
                8.0 * binomial(n, 6).sqrt()
            };
            (f64::NAN, gram(&jac), gram(&scaled) / bound)
        };
        let jacobian = jacobian.clamp(0.0, 1.0);
        Some(Singularity {
            det,
            manipulability,
            shoulder: f64::NAN,
            elbow: f64::NAN,
            wrist: f64::NAN,
            jacobian,
            kind: (jacobian < threshold).then_some(SingularityKind::Jacobian),
        })
    }
}

/// `C(n, k)` as a float (exact for the joint counts a robot file allows).
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::{FRAC_PI_2, PI};

    use nalgebra::{Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::test_support::{kuka_toml, kuka_urdf};
    use super::*;

    // Table 1 (m).
    const A1: f64 = 0.280;
    const A2: f64 = 0.615;
    const D4: f64 = 0.540;

    fn kuka() -> Robot {
        Robot::from_file(&kuka_toml()).expect("kuka dh file")
    }

    fn base() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(1.0, 0.5, 0.2),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
        )
    }

    fn sing(robot: &Robot, q: &[f64]) -> Singularity {
        let kin = robot.forward_kinematics(&base(), q).expect("fk");
        robot
            .singularity(&kin, DEFAULT_SINGULARITY_THRESHOLD)
            .expect("kuka has a spherical wrist")
    }

    #[test]
    fn kuka_wrist_centre_is_dh_frame_4_origin_in_both_files() {
        for path in [kuka_toml(), kuka_urdf()] {
            let robot = Robot::from_file(&path).expect("robot file");
            let wrist = robot.spherical_wrist().expect("spherical wrist");
            let q = [0.2, -0.7, -2.0, 0.5, -1.0, 0.3];
            let kin = robot.forward_kinematics(&base(), &q).expect("fk");
            let c = robot.wrist_center(&kin).expect("wrist centre");
            assert!((c.coords - kin.world_from_dh[4].translation.vector).norm() < 1e-12);
            // 0.768 (joint 1 -> 2) + 0.615 + 0 + 0.540 + 0.
            let expected = (A1 * A1 + 0.715 * 0.715).sqrt() + A2 + D4;
            assert!((wrist.shoulder_length_m - expected).abs() < 1e-12);
        }
    }

    /// The split is what lets the planner name which part of the arm is singular.
    #[test]
    fn det_factors_into_arm_and_wrist_parts_and_matches_the_closed_form() {
        let robot = kuka();
        let seed = 0x5eed_0002;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..500 {
            // Full circle, not just the limits: singular regions outside them count too.
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-PI..PI)).collect();
            let kin = robot.forward_kinematics(&base(), &q).expect("fk");
            let det = robot.jacobian(&kin).determinant();
            let arm = robot
                .wrist_center_jacobian(&kin)
                .expect("wrist jacobian")
                .determinant();
            let (z4, _) = robot.joint_axis(&kin, 3);
            let (z5, _) = robot.joint_axis(&kin, 4);
            let (z6, _) = robot.joint_axis(&kin, 5);
            let wrist = Matrix3::from_columns(&[z4, z5, z6]).determinant();
            assert!(
                (det - arm * wrist).abs() <= 1e-12,
                "seed {seed:#x} case {case}: det {det} vs {arm} * {wrist}"
            );
            // Closed form for Table 1: |det J| = r · a2 · d4 · |cos θ3| · |sin θ5| with r the
            // wrist centre's distance from axis 1.
            let r = A1 + A2 * q[1].cos() + D4 * (q[1] + q[2]).sin();
            let closed = (r * A2 * D4 * q[2].cos() * q[4].sin()).abs();
            assert!(
                (det.abs() - closed).abs() <= 1e-12,
                "seed {seed:#x} case {case}: |det| {} vs closed form {closed}",
                det.abs()
            );
            let s = robot.singularity(&kin, 0.01).expect("singularity");
            let jac = robot.jacobian(&kin);
            let yoshikawa = (jac * jac.transpose()).determinant().max(0.0).sqrt();
            assert!(
                (s.det - det).abs() <= 1e-12,
                "seed {seed:#x} case {case}: det {} vs LU {det}",
                s.det
            );
            assert!(
                (s.manipulability - yoshikawa).abs() <= 1e-9
                    && (yoshikawa - det.abs()).abs() <= 1e-9,
                "seed {seed:#x} case {case}: manipulability {} vs sqrt(det(J Jt)) {yoshikawa} vs |det| {}",
                s.manipulability,
                det.abs()
            );
        }
    }

    #[test]
    fn wrist_singularity_when_theta5_aligns_axes_4_and_6() {
        let robot = kuka();
        for theta5 in [0.0, -PI] {
            let s = sing(&robot, &[0.3, -0.7, -2.6, 0.4, theta5, 0.2]);
            assert_eq!(s.kind, Some(SingularityKind::Wrist), "{s:?}");
            assert!(s.wrist < 1e-12 && s.det.abs() < 1e-12, "{s:?}");
        }
    }

    #[test]
    fn elbow_singularity_when_the_forearm_folds_onto_the_upper_arm() {
        // cos θ3 = 0: θ3 = -90° (folded, inside the limits) and +90° (stretched, outside).
        let robot = kuka();
        for theta3 in [-FRAC_PI_2, FRAC_PI_2] {
            let s = sing(&robot, &[0.3, -0.7, theta3, 0.4, -1.0, 0.2]);
            assert_eq!(s.kind, Some(SingularityKind::Elbow), "{s:?}");
            assert!(s.elbow < 1e-12 && s.det.abs() < 1e-12, "{s:?}");
        }
    }

    #[test]
    fn shoulder_singularity_when_the_wrist_centre_is_on_axis_1() {
        // r = a1 + a2 cos θ2 + d4 sin(θ2 + θ3) = 0; with θ2 = 90° (outside the limits: within
        // them r >= 0.63 m, no shoulder singularity is reachable) sin(θ2 + θ3) = -a1/d4.
        let robot = kuka();
        let theta2 = FRAC_PI_2;
        let theta3 = (-A1 / D4).asin() - theta2;
        let s = sing(&robot, &[0.3, theta2, theta3, 0.4, -1.0, 0.2]);
        assert_eq!(s.kind, Some(SingularityKind::Shoulder), "{s:?}");
        assert!(s.shoulder < 1e-12 && s.det.abs() < 1e-12, "{s:?}");
        assert_eq!(SingularityKind::Shoulder.to_string(), "shoulder");
    }

    #[test]
    fn regular_configuration_has_no_kind() {
        let robot = kuka();
        let s = sing(&robot, &[0.3, -0.7, -2.6, 0.4, -1.0, 0.2]);
        assert_eq!(s.kind, None, "{s:?}");
        for m in [s.shoulder, s.elbow, s.wrist] {
            assert!((DEFAULT_SINGULARITY_THRESHOLD..=1.0).contains(&m), "{s:?}");
        }
        // A threshold of 1 names the smallest measure.
        let kin = robot
            .forward_kinematics(&base(), &[0.3, -0.7, -2.6, 0.4, -1.0, 0.2])
            .expect("fk");
        let s1 = robot.singularity(&kin, 1.0).expect("singularity");
        let smallest = s.shoulder.min(s.elbow).min(s.wrist);
        let named = match s1.kind {
            Some(SingularityKind::Shoulder) => s.shoulder,
            Some(SingularityKind::Elbow) => s.elbow,
            Some(SingularityKind::Wrist) => s.wrist,
            Some(SingularityKind::Jacobian) | None => f64::NAN,
        };
        assert_eq!(named, smallest);
    }
}

#[cfg(test)]
mod fallback_tests {
    //! UR-like arms have no spherical wrist (the wrist axes are offset by `d5`, `d6`): the
    //! measures fall back to the full Jacobian, which must be the derivative of the TCP pose.

    use std::path::Path;

    use nalgebra::Isometry3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::Robot;
    use super::*;

    /// A UR5 laid out as `universal_robot` publishes it (`base_link_inertia` turned by π,
    /// fixed flange and tool0 after `wrist_3`), with capsules instead of meshes.
    pub(crate) const UR5_LIKE: &str = r#"<robot name="ur5_like" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <link name="base_link"/>
  <link name="base_link_inertia"><collision><geometry><capsule radius="0.08" length="0.05"/></geometry></collision></link>
  <link name="shoulder_link"/><link name="upper_arm_link"/><link name="forearm_link"/>
  <link name="wrist_1_link"/><link name="wrist_2_link"/><link name="wrist_3_link"/>
  <link name="flange"/><link name="tool0"/><link name="base"/>
  <joint name="base_link-base_link_inertia" type="fixed"><parent link="base_link"/><child link="base_link_inertia"/><origin xyz="0 0 0" rpy="0 0 3.141592653589793"/></joint>
  <joint name="base_link-base_fixed_joint" type="fixed"><parent link="base_link"/><child link="base"/><origin xyz="0 0 0" rpy="0 0 3.141592653589793"/></joint>
  <joint name="shoulder_pan_joint" type="revolute"><parent link="base_link_inertia"/><child link="shoulder_link"/><origin xyz="0 0 0.089159" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="150" velocity="3.14"/><safety_controller k_velocity="20" soft_lower_limit="-6" soft_upper_limit="6"/></joint>
  <joint name="shoulder_lift_joint" type="revolute"><parent link="shoulder_link"/><child link="upper_arm_link"/><origin xyz="0 0 0" rpy="1.570796327 0 0"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="150" velocity="3.14"/></joint>
  <joint name="elbow_joint" type="revolute"><parent link="upper_arm_link"/><child link="forearm_link"/><origin xyz="-0.425 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14" upper="3.14" effort="150" velocity="3.14"/></joint>
  <joint name="wrist_1_joint" type="revolute"><parent link="forearm_link"/><child link="wrist_1_link"/><origin xyz="-0.39225 0 0.10915" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="28" velocity="3.14"/></joint>
  <joint name="wrist_2_joint" type="revolute"><parent link="wrist_1_link"/><child link="wrist_2_link"/><origin xyz="0 -0.09465 0" rpy="1.570796327 0 0"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="28" velocity="3.14"/></joint>
  <joint name="wrist_3_joint" type="revolute"><parent link="wrist_2_link"/><child link="wrist_3_link"/><origin xyz="0 0.0823 0" rpy="1.570796326589793 3.141592653589793 3.141592653589793"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="0" velocity="3.14"/></joint>
  <joint name="wrist_3-flange" type="fixed"><parent link="wrist_3_link"/><child link="flange"/><origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/></joint>
  <joint name="flange-tool0" type="fixed"><parent link="flange"/><child link="tool0"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/></joint>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type></transmission>
  <gazebo reference="base_link"><selfCollide>true</selfCollide></gazebo>
</robot>
"#;

    fn ur5() -> Robot {
        Robot::from_text(Path::new("ur5_like.urdf"), UR5_LIKE).expect("the UR-like tree loads")
    }

    #[test]
    fn a_ur_arm_has_no_spherical_wrist_and_uses_det_j() {
        let robot = ur5();
        assert!(robot.spherical_wrist().is_none());
        assert_eq!(robot.singularity_measure(), SingularityMeasure::DetJ);
        assert_eq!(robot.dof(), 6);
        assert_eq!(robot.tcp_frame, "tool0");
    }

    /// Column `i` of the full Jacobian is the derivative of the TCP position and orientation
    /// by joint `i`: central differences of forward kinematics, at random configurations.
    #[test]
    fn the_full_jacobian_matches_finite_differences_of_fk() {
        let robot = ur5();
        let seed = 0x5eed_0011;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let h = 1e-6;
        for case in 0..100 {
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
            let kin = robot
                .forward_kinematics(&Isometry3::identity(), &q)
                .expect("fk");
            let jac = robot.jacobian_full(&kin);
            for i in 0..6 {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                let kp = robot
                    .forward_kinematics(&Isometry3::identity(), &qp)
                    .expect("fk");
                let km = robot
                    .forward_kinematics(&Isometry3::identity(), &qm)
                    .expect("fk");
                let dp = (kp.world_from_flange.translation.vector
                    - km.world_from_flange.translation.vector)
                    / (2.0 * h);
                let dr = (kp.world_from_flange.rotation * km.world_from_flange.rotation.inverse())
                    .scaled_axis()
                    / (2.0 * h);
                for r in 0..3 {
                    assert!(
                        (jac[(r, i)] - dp[r]).abs() < 1e-6
                            && (jac[(r + 3, i)] - dr[r]).abs() < 1e-6,
                        "seed {seed:#x} case {case} joint {i} row {r}"
                    );
                }
            }
        }
    }

    /// A UR wrist is singular with `wrist_2` at 0 (axes 4 and 6 parallel): the Jacobian measure
    /// is 0 there and clearly positive at a generic configuration; `kind` follows it.
    #[test]
    fn the_jacobian_measure_vanishes_at_the_ur_wrist_singularity() {
        let robot = ur5();
        let at = |q: [f64; 6]| {
            let kin = robot
                .forward_kinematics(&Isometry3::identity(), &q)
                .expect("fk");
            robot.singularity(&kin, 1e-2).expect("fallback measure")
        };
        let singular = at([0.3, -1.2, 1.5, -0.8, 0.0, 0.4]);
        assert!(singular.jacobian < 1e-12, "{singular:?}");
        assert_eq!(singular.kind, Some(SingularityKind::Jacobian));
        assert!(singular.shoulder.is_nan());
        let generic = at([0.3, -1.2, 1.5, -0.8, 1.2, 0.4]);
        assert!(
            generic.jacobian > 1e-3 && generic.jacobian <= 1.0,
            "{generic:?}"
        );
        assert_eq!(generic.kind, None);
        // |det J| is the unnormalised manipulability for 6 joints.
        assert!((generic.det.abs() - generic.manipulability).abs() < 1e-15);
    }

    /// The UR tree's frames: `base` hangs off `base_link` (body 0), `flange` and `tool0` are
    /// on the last body; the default TCP is the last frame of the chain (`tool0`), and
    /// `with_tcp` moves `world_from_flange` to another frame on the last body only.
    #[test]
    fn fixed_frames_are_kept_and_the_tcp_can_be_chosen() {
        let robot = ur5();
        let names: Vec<&str> = robot.frames.iter().map(|f| f.name.as_str()).collect();
        for n in [
            "base_link",
            "base_link_inertia",
            "base",
            "wrist_3_link",
            "flange",
            "tool0",
        ] {
            assert!(names.contains(&n), "{n} in {names:?}");
        }
        let base = robot
            .frames
            .iter()
            .find(|f| f.name == "base")
            .expect("base");
        assert_eq!(base.body, 0);
        let q = [0.3, -1.2, 1.5, -0.8, 1.2, 0.4];
        let kin = robot
            .forward_kinematics(&Isometry3::identity(), &q)
            .expect("fk");
        let flange_frame = robot
            .frames
            .iter()
            .find(|f| f.name == "flange")
            .expect("flange");
        let world_from_named_flange = kin.world_from_link[6] * flange_frame.body_from_frame;
        let at_flange = robot
            .clone()
            .with_tcp("flange")
            .expect("flange is on the last body");
        assert_eq!(at_flange.tcp_frame, "flange");
        let kf = at_flange
            .forward_kinematics(&Isometry3::identity(), &q)
            .expect("fk");
        let d = kf.world_from_flange.inverse() * world_from_named_flange;
        assert!(d.translation.vector.norm() < 1e-15 && d.rotation.angle() < 1e-12);
        // tool0 = flange rotated, same origin (the UR convention).
        let dt = kin.world_from_flange.translation.vector - kf.world_from_flange.translation.vector;
        assert!(dt.norm() < 1e-12);
        assert!(robot.clone().with_tcp("base").is_none());
        assert!(robot.with_tcp("nope").is_none());
    }
}
