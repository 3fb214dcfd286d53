//! Certifying motion between two configurations instead of assuming it: a bound on how far any
//! point of an arm's SSV cores can move while the joints move linearly from `q0` to `q1`, and
//! the clearance test built on it.
//!
//! Bound: a core point `p` on link `k` moves by at most `Σ_{j<=k} |Δq_j| · ρ_{j,shape}`, where
//! `ρ_{j,shape}` bounds `|p − o_j|` (`o_j` a point on axis j) over *all* configurations: the chain
//! from joint j's frame to the shape is a sum of fixed offsets, so `|p − o_j|` is at most the sum
//! of their lengths plus the farthest core point in the link frame. Each rotation moves `p` along
//! an arc no longer than `ρ·|Δq|`, and along the straight joint-space segment the motion after a
//! fraction `s` is at most `s` times the bound (and `1 − s` times it from the other end).
//!
//! Hence, with clearances `d0`, `d1` at the ends and `δ` the sum of the bounds of both bodies,
//! the clearance anywhere on the step is at least `(d0 + d1 − δ) / 2`. Moving the whole SSV
//! rigidly moves its surface no more than its core, so the bound holds for the volumes.

use nalgebra::{Point3, Unit, Vector3};

use crate::geometry::Ssv;

use super::Robot;

/// Per shape, per joint: `ρ_{j,shape}` in metres (0 for joints that do not move the shape).
#[derive(Debug, Clone)]
pub struct MotionBound {
    rho: Vec<Vec<f64>>,
    /// Link index of each shape.
    links: Vec<usize>,
}

/// The extreme points of a core (its vertices): the farthest core point from any point, and
/// from any line, is one of them (both distances are convex in the point). Unused entries
/// repeat the first.
fn core_vertices(ssv: &Ssv) -> [Point3<f64>; 4] {
    match ssv {
        Ssv::Point(p) => [p.center; 4],
        Ssv::Line(l) => [l.a, l.b, l.a, l.a],
        Ssv::Rect(r) => {
            let (u, v) = (r.axes[0] * r.half_extents[0], r.axes[1] * r.half_extents[1]);
            [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .map(|(a, b)| r.center + u * a + v * b)
        }
    }
}

fn core_reach(ssv: &Ssv) -> f64 {
    core_vertices(ssv)
        .iter()
        .map(|p| p.coords.norm())
        .fold(0.0, f64::max)
}

/// The largest distance of a core point of `ssv` (in its link's frame) from the line through
/// the frame's origin along the unit vector `axis`: a turn `Δq` of that link about this axis
/// moves every core point by at most this times `|Δq|`, relative to the parent link.
pub fn core_reach_from_axis(ssv: &Ssv, axis: &Unit<Vector3<f64>>) -> f64 {
    core_vertices(ssv)
        .iter()
        .map(|p| (p.coords - axis.as_ref() * p.coords.dot(axis)).norm())
        .fold(0.0, f64::max)
}

/// How far one radian of joint `j` can move the core of `robot.shapes[k]` (a shape on a link
/// after the joint), whatever the other joints are: its largest distance from the joint's
/// axis. Tighter than [`MotionBound`]'s rate, which adds the norms of every link offset from
/// the axis on: the first offset counts here only by its distance from the axis (a wrist
/// whose next joint lies along the axis turns about it in place; the paper arm's rates for
/// joint 4 drop from 0.54 to 0 m/rad for the wrist ball and from 0.74 to 0.2 for the tool), and
/// the joint's own link by its core's distance from the axis. 0 when the joint does not move
/// the shape.
pub fn turn_reach(robot: &Robot, k: usize, j: usize) -> f64 {
    let shape = &robot.shapes[k];
    if shape.link < j + 1 {
        return 0.0;
    }
    let axis = &robot.joints[j].axis;
    if shape.link == j + 1 {
        return core_reach_from_axis(&shape.ssv, axis);
    }
    // In link j+1's frame the axis passes through the origin; joint j+1's origin is fixed
    // there, every later offset and the core can point anywhere.
    let first = robot.joints[j + 1].parent_from_joint.translation.vector;
    let off_axis = (first - axis.as_ref() * first.dot(axis)).norm();
    let rest: f64 = (j + 2..shape.link)
        .map(|i| robot.joints[i].parent_from_joint.translation.vector.norm())
        .sum();
    off_axis + rest + core_reach(&shape.ssv)
}

impl MotionBound {
    /// The motion bound of `robot`.
    pub fn new(robot: &Robot) -> MotionBound {
        let n = robot.dof();
        let rho = robot
            .shapes
            .iter()
            .map(|shape| {
                // Joint j (0-based) rotates link j+1 and everything after it; its axis passes
                // through the origin of link j+1's body frame.
                (0..n)
                    .map(|j| {
                        if shape.link < j + 1 {
                            return 0.0;
                        }
                        let offsets: f64 = (j + 1..shape.link)
                            .map(|i| robot.joints[i].parent_from_joint.translation.vector.norm())
                            .sum();
                        offsets + core_reach(&shape.ssv)
                    })
                    .collect()
            })
            .collect();
        MotionBound {
            rho,
            links: robot.shapes.iter().map(|s| s.link).collect(),
        }
    }

    /// Bound on how much the distance between shapes `i` and `k` of the same arm can change
    /// over the step: joints up to the proximal shape's link move both rigidly and change
    /// nothing; only the joints between the two links move the distal shape relative to the
    /// proximal one.
    pub fn relative_displacement(&self, i: usize, k: usize, q0: &[f64], q1: &[f64]) -> f64 {
        let (near, far) = if self.links[i] <= self.links[k] {
            (i, k)
        } else {
            (k, i)
        };
        let from = self.links[near];
        self.rho[far]
            .iter()
            .zip(q0.iter().zip(q1))
            .enumerate()
            .filter(|(j, _)| *j >= from)
            .map(|(_, (rho, (a, b)))| rho * (b - a).abs())
            .sum()
    }

    /// The largest displacement (m) of any core point of shape `i` for the joint-space step
    /// `q0 → q1`.
    pub fn shape_displacement(&self, i: usize, q0: &[f64], q1: &[f64]) -> f64 {
        self.rho[i]
            .iter()
            .zip(q0.iter().zip(q1))
            .map(|(rho, (a, b))| rho * (b - a).abs())
            .sum()
    }

    /// The largest displacement (m) of any core point of any shape for the step `q0 → q1`.
    pub fn displacement(&self, q0: &[f64], q1: &[f64]) -> f64 {
        (0..self.rho.len())
            .map(|i| self.shape_displacement(i, q0, q1))
            .fold(0.0, f64::max)
    }
}

/// Linear interpolation in joint space.
pub fn lerp(q0: &[f64], q1: &[f64], s: f64) -> Vec<f64> {
    q0.iter().zip(q1).map(|(a, b)| a + (b - a) * s).collect()
}

/// Whether the clearance over the whole step is provably at least `margin_m`, given clearances
/// `d0`, `d1` at its ends and the summed displacement bound `delta` of the bodies involved.
pub fn certified(d0: f64, d1: f64, delta: f64, margin_m: f64) -> bool {
    d0 >= margin_m && d1 >= margin_m && 0.5 * (d0 + d1 - delta) >= margin_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The bound must never be exceeded by the real motion: sample many steps of random size
    /// and measure the largest displacement of every core point by dense interpolation.
    #[test]
    fn displacement_bound_holds_for_sampled_motion() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let bound = MotionBound::new(&robot);
        let seed = 7u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..300 {
            let q0: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                .collect();
            let scale = if case % 2 == 0 { 0.02 } else { 0.5 };
            let q1: Vec<f64> = q0
                .iter()
                .map(|q| q + rng.random_range(-scale..=scale))
                .collect();
            let delta = bound.displacement(&q0, &q1);
            let pose = |q: &[f64]| {
                let kin = robot
                    .forward_kinematics(&Isometry3::identity(), q)
                    .expect("fk");
                let mut v = Vec::new();
                robot.posed_shapes(&kin, &mut v);
                v
            };
            let start = pose(&q0);
            let mut worst: f64 = 0.0;
            for k in 1..=64 {
                let s = f64::from(k) / 64.0;
                for (a, b) in start.iter().zip(pose(&lerp(&q0, &q1, s))) {
                    let d = match (a, b) {
                        (Ssv::Point(a), Ssv::Point(b)) => (a.center - b.center).norm(),
                        (Ssv::Line(a), Ssv::Line(b)) => (a.a - b.a).norm().max((a.b - b.b).norm()),
                        _ => 0.0,
                    };
                    worst = worst.max(d);
                }
            }
            assert!(
                worst <= delta * (1.0 + 1e-9) + 1e-12,
                "seed {seed} case {case}: moved {worst} > bound {delta}"
            );
        }
    }

    /// `turn_reach` against brute force: at random configurations of the paper arm, every core
    /// vertex's distance from each joint's axis (world frame) stays within the reach, which
    /// is never above `MotionBound`'s rate; for the wrist ball and joint 4 it is 0.
    #[test]
    fn turn_reach_bounds_the_distance_from_each_axis() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let bound = MotionBound::new(&robot);
        let n = robot.dof();
        let seed = 0x7e4c_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut worst_ratio: f64 = 0.0;
        for case in 0..2000 {
            let q: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                .collect();
            let kin = robot
                .forward_kinematics(&Isometry3::identity(), &q)
                .expect("fk");
            for (k, shape) in robot.shapes.iter().enumerate() {
                let posed = shape.posed(&kin.world_from_link);
                for j in 0..n {
                    let reach = turn_reach(&robot, k, j);
                    let mut unit = vec![0.0; n];
                    unit[j] = 1.0;
                    assert!(
                        reach <= bound.shape_displacement(k, &vec![0.0; n], &unit) + 1e-12,
                        "shape {k} joint {j}: reach {reach} above the generic rate"
                    );
                    if shape.link < j + 1 {
                        continue;
                    }
                    // Joint j's axis in the world: the z of link j+1's frame turned by q_j.
                    let frame = kin.world_from_link[j + 1];
                    let dir = frame.rotation * robot.joints[j].axis.into_inner();
                    let origin = frame.translation.vector;
                    for p in core_vertices(&posed) {
                        let v = p.coords - origin;
                        let d = (v - dir * v.dot(&dir)).norm();
                        assert!(
                            d <= reach + 1e-9,
                            "seed {seed:#x} case {case}: shape {k} joint {j}: {d} > {reach}"
                        );
                        if reach > 0.0 {
                            worst_ratio = worst_ratio.max(d / reach);
                        }
                    }
                }
            }
        }
        // Not vacuous: some vertex comes close to its bound.
        assert!(worst_ratio > 0.9, "largest distance/reach {worst_ratio}");
        let wrist = robot
            .shapes
            .iter()
            .position(|s| s.name == "link5_wrist")
            .expect("wrist");
        assert_eq!(turn_reach(&robot, wrist, 3), 0.0);
    }

    /// `core_reach_from_axis` against brute force: dense points of random cores turned about
    /// random axes never move farther than the reach times the angle, and a vertex moves by
    /// about that much (the bound is tight).
    #[test]
    fn core_reach_from_axis_bounds_turns_about_the_axis() {
        use crate::geometry::{LineSsv, PointSsv, RectSsv};
        use nalgebra::{Rotation3, Unit};
        let seed = 0x0a15_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let point = |rng: &mut ChaCha8Rng| {
            Point3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
        };
        for case in 0..600 {
            let ssv = match case % 3 {
                0 => Ssv::Point(PointSsv {
                    center: point(&mut rng),
                    radius: 0.1,
                }),
                1 => Ssv::Line(LineSsv {
                    a: point(&mut rng),
                    b: point(&mut rng),
                    radius: 0.1,
                }),
                _ => {
                    let u = Unit::new_normalize(point(&mut rng).coords);
                    let v = Unit::new_normalize(u.cross(&point(&mut rng).coords));
                    Ssv::Rect(RectSsv {
                        center: point(&mut rng),
                        axes: [u.into_inner(), v.into_inner()],
                        half_extents: [rng.random_range(0.0..0.5), rng.random_range(0.0..0.5)],
                        radius: 0.1,
                    })
                }
            };
            // Every fourth axis is z, the common joint axis (a core along it has reach 0).
            let axis = if case % 4 == 0 {
                Vector3::z_axis()
            } else {
                Unit::new_normalize(point(&mut rng).coords)
            };
            let reach = core_reach_from_axis(&ssv, &axis);
            let angle = rng.random_range(1e-4..0.3);
            let turn = Rotation3::from_axis_angle(&axis, angle);
            let vertices = core_vertices(&ssv);
            let mut worst: f64 = 0.0;
            for k in 0..=32 {
                for l in 0..=32 {
                    let (s, t) = (f64::from(k) / 32.0, f64::from(l) / 32.0);
                    let p = match &ssv {
                        Ssv::Point(p) => p.center,
                        Ssv::Line(l) => l.a + (l.b - l.a) * s,
                        Ssv::Rect(r) => {
                            r.center
                                + r.axes[0] * r.half_extents[0] * (2.0 * s - 1.0)
                                + r.axes[1] * r.half_extents[1] * (2.0 * t - 1.0)
                        }
                    };
                    worst = worst.max((turn * p - p).norm());
                }
            }
            // A turn by `angle` moves a point at distance `r` from the axis along a chord of
            // `2·r·sin(angle/2)`, at most the arc `r·angle`.
            assert!(
                worst <= reach * angle * (1.0 + 1e-9) + 1e-15,
                "seed {seed:#x} case {case}: moved {worst} > reach {reach} × {angle}"
            );
            let chord = 2.0 * reach * (0.5 * angle).sin();
            let at_vertex = vertices
                .iter()
                .map(|p| (turn * p - p).norm())
                .fold(0.0, f64::max);
            assert!(
                (at_vertex - chord).abs() <= 1e-12,
                "seed {seed:#x} case {case}: a vertex moved {at_vertex}, chord {chord}"
            );
        }
    }

    /// The relative bound must cover the real change of distance between two shapes of one arm.
    #[test]
    fn relative_bound_covers_self_distance_changes() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let bound = MotionBound::new(&robot);
        let pairs = robot.self_collision_pairs();
        let seed = 11u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let pose = |q: &[f64]| {
            let kin = robot
                .forward_kinematics(&Isometry3::identity(), q)
                .expect("fk");
            let mut v = Vec::new();
            robot.posed_shapes(&kin, &mut v);
            v
        };
        for case in 0..300 {
            let q0: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                .collect();
            let q1: Vec<f64> = q0
                .iter()
                .map(|q| q + rng.random_range(-0.1..=0.1))
                .collect();
            let (s0, s1) = (pose(&q0), pose(&q1));
            for &(i, k) in &pairs {
                let d0 = crate::geometry::distance_ssv_ssv(&s0[i], &s0[k]).distance;
                let d1 = crate::geometry::distance_ssv_ssv(&s1[i], &s1[k]).distance;
                let delta = bound.relative_displacement(i, k, &q0, &q1);
                assert!(
                    (d1 - d0).abs() <= delta + 1e-12,
                    "seed {seed} case {case} pair ({i},{k}): changed {} > bound {delta}",
                    (d1 - d0).abs()
                );
            }
        }
    }

    #[test]
    fn certification_needs_both_ends_and_the_bound() {
        assert!(certified(0.10, 0.10, 0.05, 0.02));
        assert!(!certified(0.03, 0.03, 0.05, 0.02));
        assert!(!certified(0.01, 0.5, 0.0, 0.02));
    }
}
