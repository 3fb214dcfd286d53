//! The `priority` strategy's parts and toy cases: the order sequence against a brute-force
//! enumeration, and the enclosing ball against every ball it should enclose.

use super::*;

/// Every permutation of `0..n` by brute force (all `n`-digit base-`n` numbers with distinct
/// digits, in increasing order, which is lexicographic order).
fn brute_permutations(n: usize) -> Vec<Vec<usize>> {
    let total = n.pow(n as u32);
    (0..total)
        .map(|mut k| {
            let mut digits = vec![0; n];
            for d in digits.iter_mut().rev() {
                *d = k % n;
                k /= n;
            }
            digits
        })
        .filter(|d| {
            let mut s = d.clone();
            s.sort_unstable();
            s.dedup();
            s.len() == n
        })
        .collect()
}

#[test]
fn orders_start_with_the_scene_order_and_follow_lexicographic_order() {
    for n in 1..=4 {
        let all = brute_permutations(n);
        assert_eq!(orders(n, 100), all, "n = {n}");
        assert_eq!(orders(n, 5), all[..all.len().min(5)].to_vec(), "n = {n}");
    }
    assert_eq!(orders(3, 0), Vec::<Vec<usize>>::new());
    assert_eq!(orders(3, 1), vec![vec![0, 1, 2]]);
}

#[test]
fn the_hull_encloses_every_ball() {
    let ball = |x: f64, y: f64, z: f64, r: f64| BoundingBall {
        center: nalgebra::Point3::new(x, y, z),
        radius: r,
    };
    let balls = [
        ball(0.0, 0.0, 0.0, 0.1),
        ball(1.0, 0.5, -0.2, 0.3),
        ball(-0.4, 2.0, 0.7, 0.05),
    ];
    let h = crate::collision::enclosing_ball(&balls);
    for b in &balls {
        assert!((b.center - h.center).norm() + b.radius <= h.radius + 1e-12);
    }
}

/// One `[[arm]]` table of a toy scene: name, robot file (under `robots/`), base (mm), yaw
/// (deg), start and goal (deg, six joints).
struct ArmSpec {
    name: &'static str,
    robot: &'static str,
    base_mm: [f64; 3],
    yaw_deg: f64,
    start_deg: [f64; 6],
    goal_deg: [f64; 6],
}

/// A scene of `arms` without obstacles, planning joints 1 and 2 at 1° (a few thousand nodes).
fn toy(arms: &[ArmSpec]) -> Scene {
    let robots = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    let mut text = "name = \"toy\"\nsafety_margin_mm = 20.0\n[planning]\njoints = [1, 2]\n\
                    resolution_deg = 1.0\n"
        .to_string();
    for a in arms {
        text += &format!(
            "[[arm]]\nname = \"{}\"\nrobot = {:?}\nbase_xyz_mm = {:?}\n\
             base_rpy_deg = [0.0, 0.0, {:?}]\nstart_deg = {:?}\ngoal_deg = {:?}\n",
            a.name,
            robots.join(a.robot).display().to_string(),
            a.base_mm,
            a.yaw_deg,
            a.start_deg,
            a.goal_deg
        );
    }
    Scene::from_text(std::path::Path::new("toy.toml"), &text).expect("toy scene is valid")
}

fn toy_cspaces(scene: &Scene) -> Vec<CSpace> {
    let options = crate::cspace::BuildOptions {
        threads: 1,
        ..crate::cspace::BuildOptions::default()
    };
    (0..scene.arms.len())
        .map(|i| CSpace::build(scene, i, &options).expect("C-space builds"))
        .collect()
}

/// The smallest distance between arms 0 and 1 posed at `q0`, `q1`: plain FK and every shape
/// pair's exact distance.
fn distance(scene: &Scene, q0: &[f64], q1: &[f64]) -> f64 {
    let shapes = |arm: usize, q: &[f64]| {
        let a = &scene.arms[arm];
        let kin = a
            .robot
            .forward_kinematics(&a.world_from_base, q)
            .expect("one value per joint");
        let mut out = Vec::new();
        a.robot.posed_shapes(&kin, &mut out);
        out
    };
    let (a, b) = (shapes(0, q0), shapes(1, q1));
    a.iter()
        .flat_map(|x| {
            b.iter()
                .map(move |y| crate::geometry::distance_ssv_ssv(x, y).distance)
        })
        .fold(f64::INFINITY, f64::min)
}

/// R1 swings `r1_swing_deg` on a1 to the paper's goal; R2 (1.5 m away) starts where R1's goal
/// pose is.
fn blocked_goal(r1_swing_deg: f64, r2_goal_deg: [f64; 6]) -> Scene {
    let goal = [-60.0, -35.0, -170.0, 30.0, -150.0, 90.0];
    let mut start = [-60.0 + r1_swing_deg, -40.0, -180.0, -30.0, -120.0, 0.0];
    if r1_swing_deg < 120.0 {
        start[1..].copy_from_slice(&goal[1..]);
    }
    toy(&[
        ArmSpec {
            name: "R1",
            robot: "kuka_kr.dh.toml",
            base_mm: [0.0, 0.0, 0.0],
            yaw_deg: 0.0,
            start_deg: start,
            goal_deg: goal,
        },
        ArmSpec {
            name: "R2",
            robot: "kuka_kr.urdf",
            base_mm: [1500.0, -600.0, 450.0],
            yaw_deg: 180.0,
            start_deg: [20.0, -30.0, -180.0, 0.0, -90.0, 0.0],
            goal_deg: r2_goal_deg,
        },
    ])
}

/// R2 never moves and stands in R1's goal pose: no order can work. R1 first: R2's goal (its
/// start) is too close to R1's final pose; R2 first: R1's goal is too close to R2's. Both
/// reasons are named.
#[test]
fn no_order_works_when_an_arm_that_never_moves_blocks_the_others_goal() {
    let scene = blocked_goal(120.0, [20.0, -30.0, -180.0, 0.0, -90.0, 0.0]);
    let (r1, r2) = (&scene.arms[0], &scene.arms[1]);
    assert!(
        distance(&scene, &r1.goal_rad, &r2.start_rad) < 0.0,
        "premise: R2 blocks R1's goal"
    );
    let cs = toy_cspaces(&scene);
    let report = prioritized(&scene, &cs, None, &PriorityOptions::default());
    assert!(report.paths.is_none() && report.order.is_none());
    let tried: Vec<&Vec<usize>> = report.orders_tried.iter().map(|o| &o.0).collect();
    assert_eq!(tried, [&vec![0, 1], &vec![1, 0]]);
    let (first, second) = (&report.orders_tried[0].1, &report.orders_tried[1].1);
    assert!(
        first.starts_with("arm `R2` (priority 2 of 2)") && first.contains("final pose"),
        "{first}"
    );
    assert!(
        second.starts_with("arm `R1` (priority 2 of 2)") && second.contains("final pose"),
        "{second}"
    );
}

/// R2 starts in R1's goal pose and leaves it (swinging away to a1 = 100°), but R1 is only 8°
/// from its goal and would arrive before R2 has left. The paper strategy can only change
/// R1's path, not *when* it arrives, and gives no plan; `priority` plans both (R1 waits), and
/// the result is clear at every tick by brute force (plain FK, every shape pair).
#[test]
fn priority_plans_where_replanning_alone_fails() {
    let scene = blocked_goal(-8.0, [100.0, -30.0, -180.0, 0.0, -90.0, 0.0]);
    let (r1, r2) = (&scene.arms[0], &scene.arms[1]);
    assert!(
        distance(&scene, &r1.goal_rad, &r2.start_rad) < 0.0,
        "premise: R2 blocks R1's goal"
    );
    assert!(
        distance(&scene, &r1.start_rad, &r2.start_rad) > 0.05,
        "premise: not R1's start"
    );
    let cs = toy_cspaces(&scene);
    let replan = super::super::coordinate(
        &scene,
        &cs,
        super::super::Algorithm::LpaStar,
        &super::super::Options::default(),
    );
    assert!(
        !matches!(replan.outcome, super::super::Outcome::Planned { .. }),
        "premise: replanning alone fails, got {:?}",
        replan.outcome
    );
    let report = prioritized(&scene, &cs, None, &PriorityOptions::default());
    let paths = report.paths.expect("priority plans it");
    let ticks = paths[0].configurations.len();
    let mut min = f64::INFINITY;
    for t in 0..ticks {
        min = min.min(distance(
            &scene,
            &paths[0].configurations[t],
            &paths[1].configurations[t],
        ));
    }
    assert!(min >= scene.safety_margin_m, "arms come {min} m close");
    // R1 could arrive after 8 lattice steps; it must have waited (or gone round) for R2.
    let arrival = paths[0]
        .configurations
        .iter()
        .position(|q| q == &scene.arms[0].goal_rad)
        .expect("R1 arrives");
    assert!(
        arrival > 8,
        "R1 arrived at tick {arrival}, before R2 could leave"
    );
    for (p, arm) in paths.iter().zip(&scene.arms) {
        assert_eq!(p.configurations.len(), ticks);
        assert_eq!(p.configurations.first(), Some(&arm.start_rad));
        assert_eq!(p.configurations.last(), Some(&arm.goal_rad));
    }
}
