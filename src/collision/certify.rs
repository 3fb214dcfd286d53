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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{PointSsv, distance_ssv_ssv};
    use crate::scene::{Obstacle, ObstacleKind};

    fn paper_scene() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    /// Arm 0 of the paper scene alone with one sphere obstacle.
    fn with_sphere(center: nalgebra::Point3<f64>, radius: f64) -> Scene {
        let mut scene = paper_scene();
        scene.arms.truncate(1);
        scene.obstacles = vec![Obstacle {
            name: "probe".into(),
            kind: ObstacleKind::Sphere,
            ssv: Ssv::Point(PointSsv { center, radius }),
        }];
        scene
    }

    /// The smallest clearance (obstacle and self pairs) over 257 evenly spaced configurations
    /// of the step, from the robot's FK and the exact distances (no culling, no bound).
    fn dense_minimum(scene: &Scene, q0: &[f64], q1: &[f64]) -> (f64, f64, f64) {
        let arm = &scene.arms[0];
        let pairs = arm.robot.self_collision_pairs();
        let clearance = |q: &[f64]| {
            let kin = arm
                .robot
                .forward_kinematics(&arm.world_from_base, q)
                .expect("fk");
            let mut ssvs = Vec::new();
            arm.robot.posed_shapes(&kin, &mut ssvs);
            let mut d = f64::INFINITY;
            for s in &ssvs {
                for o in &scene.obstacles {
                    d = d.min(distance_ssv_ssv(s, &o.ssv).distance);
                }
            }
            for &(i, k) in &pairs {
                d = d.min(distance_ssv_ssv(&ssvs[i], &ssvs[k]).distance);
            }
            d
        };
        let min = (0..=256)
            .map(|k| clearance(&lerp(q0, q1, f64::from(k) / 256.0)))
            .fold(f64::INFINITY, f64::min);
        (clearance(q0), clearance(q1), min)
    }

    /// A one-joint swing of arm 0 from its start: 1 rad on joint 1, within its limits.
    fn swing(scene: &Scene) -> (Vec<f64>, Vec<f64>) {
        let arm = &scene.arms[0];
        let q0 = arm.start_rad.clone();
        let mut q1 = q0.clone();
        let j = &arm.robot.joints[0];
        q1[0] = if q0[0] + 1.0 <= j.upper_rad {
            q0[0] + 1.0
        } else {
            q0[0] - 1.0
        };
        (q0, q1)
    }

    /// Far from the probe, the sampled minimum is well above the margin: certified.
    #[test]
    fn certify_static_accepts_a_step_that_stays_well_clear() {
        let scene = with_sphere(nalgebra::Point3::new(0.0, 0.0, 20.0), 0.1);
        let (q0, q1) = swing(&scene);
        let margin = scene.safety_margin_m;
        let (_, _, min) = dense_minimum(&scene, &q0, &q1);
        // The nearest self pair (not moved by joint 1) stays at twice the margin.
        assert!(min > margin + 0.015, "precondition: sampled minimum {min}");
        let collider = ArmCollider::new(&scene, 0);
        assert!(collider.certify_static(&q0, &q1, 6));
    }

    /// The probe sits where the tool is halfway through the swing: both ends are clear by the
    /// margin but the motion runs through it, so the step must not be certified.
    #[test]
    fn certify_static_rejects_a_step_that_dips_below_the_margin_between_clear_ends() {
        let scene = paper_scene();
        let (q0, q1) = swing(&scene);
        let arm = &scene.arms[0];
        let mid = PosedArm::new(arm, &lerp(&q0, &q1, 0.5)).expect("poses");
        let tool = mid.balls.last().expect("a tool shape").center;
        let scene = with_sphere(tool, 0.05);
        let margin = scene.safety_margin_m;
        let (d0, d1, min) = dense_minimum(&scene, &q0, &q1);
        assert!(
            d0 >= margin && d1 >= margin && min < margin,
            "precondition: ends {d0}, {d1}, sampled minimum {min}"
        );
        let collider = ArmCollider::new(&scene, 0);
        assert!(!collider.certify_static(&q0, &q1, 6));
        // Not for lack of subdivision: no depth certifies it.
        assert!(!collider.certify_static(&q0, &q1, 12));
    }

    /// Arm–arm clearances of arm 0 at configurations `qa` against arm 1 held at `qb`, by every
    /// pair's exact distance: (start, end, minimum over 257 samples of the step).
    fn dense_pair(scene: &Scene, q0: &[f64], q1: &[f64], qb: &[f64]) -> (f64, f64, f64) {
        let pb = PosedArm::new(&scene.arms[1], qb).expect("poses");
        let clearance = |qa: &[f64]| {
            let pa = PosedArm::new(&scene.arms[0], qa).expect("poses");
            let mut d = f64::INFINITY;
            for x in &pa.ssvs {
                for y in &pb.ssvs {
                    d = d.min(distance_ssv_ssv(x, y).distance);
                }
            }
            d
        };
        let min = (0..=256)
            .map(|k| clearance(&lerp(q0, q1, f64::from(k) / 256.0)))
            .fold(f64::INFINITY, f64::min);
        (clearance(q0), clearance(q1), min)
    }

    /// Arm 0 swings while arm 1 (at its start, about 1.45 m away) holds: certified.
    #[test]
    fn certify_pair_accepts_a_step_that_stays_well_clear() {
        let scene = paper_scene();
        let (q0, q1) = swing(&scene);
        let qb = scene.arms[1].start_rad.clone();
        let (d0, d1, min) = dense_pair(&scene, &q0, &q1, &qb);
        assert!(min > 1.0, "precondition: sampled minimum {min}");
        let (a, b) = (ArmCollider::new(&scene, 0), ArmCollider::new(&scene, 1));
        assert!(certify_pair(&a, &b, (&q0, &q1), (&qb, &qb), d0, d1, 8));
    }

    /// Arm 1 is moved so that its tool stands where arm 0's tool is halfway through the swing:
    /// both ends are clear, the motion is not, so no depth certifies the step.
    #[test]
    fn certify_pair_rejects_a_step_that_dips_below_the_margin_between_clear_ends() {
        let mut scene = paper_scene();
        let (q0, q1) = swing(&scene);
        let qb = scene.arms[1].start_rad.clone();
        let mid = PosedArm::new(&scene.arms[0], &lerp(&q0, &q1, 0.5)).expect("poses");
        let other = PosedArm::new(&scene.arms[1], &qb).expect("poses");
        let (want, have) = (mid.balls.last(), other.balls.last());
        let shift = want.expect("a tool").center - have.expect("a tool").center;
        let base = &mut scene.arms[1].world_from_base;
        base.translation.vector += shift;
        let (d0, d1, min) = dense_pair(&scene, &q0, &q1, &qb);
        let margin = scene.safety_margin_m;
        assert!(
            d0 >= margin && d1 >= margin && min < margin,
            "precondition: ends {d0}, {d1}, sampled minimum {min}"
        );
        let (a, b) = (ArmCollider::new(&scene, 0), ArmCollider::new(&scene, 1));
        for depth in [0, 6, 12] {
            assert!(!certify_pair(&a, &b, (&q0, &q1), (&qb, &qb), d0, d1, depth));
        }
    }
}
