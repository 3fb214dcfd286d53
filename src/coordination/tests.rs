//! Coordination on toy scenes built in the tests (the shipped robot files, coarse lattices so
//! that each C-space has a few thousand nodes). Every result is checked independently of the
//! planner: both arms posed by plain forward kinematics at every tick, every shape pair's
//! distance by `geometry::distance_ssv_ssv`, no culling and no `collision` code.

use std::path::Path;

use super::*;
use crate::cspace::BuildOptions;
use crate::geometry::{Ssv, distance_ssv_ssv};

/// One `[[arm]]` table: name, robot file (under `robots/`), base position (mm), yaw (deg),
/// start and goal (deg, six joints).
struct ArmSpec {
    name: &'static str,
    robot: &'static str,
    base_mm: [f64; 3],
    yaw_deg: f64,
    start_deg: [f64; 6],
    goal_deg: [f64; 6],
}

/// A scene of `arms` with no obstacles, planning joints 1–3 at `resolution_deg`.
fn scene(arms: &[ArmSpec], joints: &[usize], resolution_deg: f64) -> Scene {
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    let mut text = format!(
        "name = \"toy\"\nsafety_margin_mm = 20.0\n[planning]\njoints = {joints:?}\n\
         resolution_deg = {resolution_deg:?}\n"
    );
    for a in arms {
        let robot = robots.join(a.robot);
        text += &format!(
            "[[arm]]\nname = \"{}\"\nrobot = {:?}\nbase_xyz_mm = {:?}\nbase_rpy_deg = [0.0, 0.0, {:?}]\n\
             start_deg = {:?}\ngoal_deg = {:?}\n",
            a.name,
            robot.display().to_string(),
            a.base_mm,
            a.yaw_deg,
            a.start_deg,
            a.goal_deg
        );
    }
    Scene::from_text(Path::new("toy.toml"), &text).expect("toy scene is valid")
}

fn cspaces(scene: &Scene) -> Vec<CSpace> {
    (0..scene.arms.len())
        .map(|i| {
            CSpace::build(
                scene,
                i,
                &BuildOptions {
                    threads: 1,
                    ..BuildOptions::default()
                },
            )
            .expect("C-space builds")
        })
        .collect()
}

/// Arm `arm`'s world-frame SSVs at `q`, by plain FK.
fn shapes(scene: &Scene, arm: usize, q: &[f64]) -> Vec<Ssv> {
    let a = &scene.arms[arm];
    let kin = a
        .robot
        .forward_kinematics(&a.world_from_base, q)
        .expect("one value per joint");
    let mut out = Vec::new();
    a.robot.posed_shapes(&kin, &mut out);
    out
}

/// The smallest distance between arms `a` and `b` over every tick of `paths` (each arm holds its
/// goal after its path ends), over every shape pair: brute force.
fn min_distance(scene: &Scene, paths: &[ArmPath], a: usize, b: usize) -> f64 {
    let ticks = paths[a]
        .configurations
        .len()
        .max(paths[b].configurations.len());
    let at = |p: &ArmPath, t: usize| p.configurations[t.min(p.configurations.len() - 1)].clone();
    let mut d = f64::INFINITY;
    for t in 0..ticks {
        let sa = shapes(scene, a, &at(&paths[a], t));
        let sb = shapes(scene, b, &at(&paths[b], t));
        for x in &sa {
            for y in &sb {
                d = d.min(distance_ssv_ssv(x, y).distance);
            }
        }
    }
    d
}

/// The paper's two arms facing each other 2 m apart, crossing the middle at the same time.
fn crossing() -> Vec<ArmSpec> {
    let (start, goal) = (
        [60.0, -40.0, -180.0, -30.0, -120.0, 0.0],
        [-60.0, -35.0, -170.0, 30.0, -150.0, 90.0],
    );
    vec![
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
            base_mm: [2000.0, 0.0, 450.0],
            yaw_deg: 180.0,
            start_deg: start,
            goal_deg: goal,
        },
    ]
}

fn run(scene: &Scene, max_rounds: usize) -> Report {
    let cs = cspaces(scene);
    let options = Options {
        max_rounds,
        ..Options::default()
    };
    coordinate(scene, &cs, Algorithm::LpaStar, &options)
}

/// Every pair of arms at least the safety margin apart at every tick, by brute force.
fn assert_clear(scene: &Scene, paths: &[ArmPath]) {
    for a in 0..paths.len() {
        for b in a + 1..paths.len() {
            let d = min_distance(scene, paths, a, b);
            assert!(
                d >= scene.safety_margin_m,
                "arms {a} and {b} come {d} m close, margin {}",
                scene.safety_margin_m
            );
        }
    }
}

/// Give-way: the two arms' independent (step-1) paths cross in the middle at the same time;
/// coordination must make one of them replan and end with no conflict left. Fails if the
/// coordinator returned the step-1 paths, or replanned into a path that still comes too close.
#[test]
fn crossing_arms_give_way_and_end_clear() {
    let scene = scene(&crossing(), &[1, 2], 1.0);
    let report = run(&scene, 200);
    let Outcome::Planned {
        initial,
        paths,
        initial_conflicts,
        rounds,
    } = &report.outcome
    else {
        panic!("expected a plan, got {:?}", report.outcome);
    };
    // The premise, independently: the step-1 paths collide.
    assert!(min_distance(&scene, initial, 0, 1) < scene.safety_margin_m);
    assert!(!initial_conflicts.is_empty());
    assert_clear(&scene, paths);
    let replanned: u32 = report.stats.iter().map(|s| s.replanning_cycles).sum();
    assert!(replanned >= 1, "someone must have given way");
    assert!(
        *rounds >= 2,
        "the round that changed a path is followed by one that confirms it"
    );
    for (p, arm) in paths.iter().zip(&scene.arms) {
        assert_eq!(p.configurations.first(), Some(&arm.start_rad));
        assert_eq!(p.configurations.last(), Some(&arm.goal_rad));
    }
}

/// The crossing scene with a third arm 1.8 m to the side of the middle, facing it from +y. (At
/// 1.3 m and 1.6 m R1 ends with no path in step 2; at 1.8 m R3 stays clear of both, so only R1
/// and R2 conflict.)
fn three_arms() -> Scene {
    let mut arms = crossing();
    arms.push(ArmSpec {
        name: "R3",
        robot: "kuka_kr.dh.toml",
        base_mm: [1000.0, 1800.0, 0.0],
        yaw_deg: -90.0,
        start_deg: [60.0, -40.0, -180.0, -30.0, -120.0, 0.0],
        goal_deg: [-60.0, -35.0, -170.0, 30.0, -150.0, 90.0],
    });
    scene(&arms, &[1, 2], 1.0)
}

/// The round limit: on the crossing scene round 1 replans R1, so `max_rounds = 1` stops before
/// the round that would confirm the new paths; the outcome must be `Unresolved` after one round,
/// not `Planned` from an unconfirmed round, and the final statistics stay unset. (Here R1's new
/// path already clears R2, so `remaining` is empty; a scene whose first round leaves conflicts
/// is still to be found for this test.)
#[test]
fn the_round_limit_gives_unresolved() {
    let scene = scene(&crossing(), &[1, 2], 1.0);
    let report = run(&scene, 1);
    let Outcome::Unresolved {
        initial, rounds, ..
    } = &report.outcome
    else {
        panic!("expected unresolved, got {:?}", report.outcome);
    };
    assert_eq!(*rounds, 1);
    assert_eq!(initial.len(), 2);
    assert!(min_distance(&scene, initial, 0, 1) < scene.safety_margin_m);
    assert_eq!(report.stats[0].replanning_cycles, 1);
    assert!(report.stats.iter().all(|s| s.final_steps == 0));
}

/// Three arms: planned, and all three pairs clear at every tick by brute force. Fails if the
/// coordinator checked only arms 0 and 1, or if a third arm broke the crossing's resolution.
#[test]
fn three_arms_are_coordinated_without_conflicts() {
    let scene = three_arms();
    let report = run(&scene, 200);
    let Outcome::Planned { paths, initial, .. } = &report.outcome else {
        panic!("expected a plan, got {:?}", report.outcome);
    };
    // R1 and R2 must still have resolved their crossing with R3 present.
    assert!(min_distance(&scene, initial, 0, 1) < scene.safety_margin_m);
    assert_eq!(paths.len(), 3);
    assert_clear(&scene, paths);
}

/// R2 never moves (start = goal) and sits where R1's goal pose is (it overlaps R1 there by
/// 82 mm, brute force below), clear of R1's start. The outcome must be `NoPath` for R1 in step
/// 2: R1's conflicts are at its goal, so its flood removes the whole connected region around
/// the goal that comes within the margin of R2, every node except the goal itself (which is
/// never removed). That cuts the goal off and the replanned search finds nothing. `Unresolved`
/// would need R1 to decline, which happens only when nothing at all can be removed; `Planned`
/// would be a plan ending in a collision.
#[test]
fn an_arm_whose_start_blocks_the_others_goal_gives_no_path() {
    let mut arms = crossing();
    arms[1].base_mm = [1500.0, -600.0, 450.0];
    arms[1].start_deg = [20.0, -30.0, -180.0, 0.0, -90.0, 0.0];
    arms[1].goal_deg = arms[1].start_deg;
    let scene = scene(&arms, &[1, 2], 1.0);
    let (r1, r2) = (&scene.arms[0], &scene.arms[1]);
    let d = |q1: &[f64]| {
        let (a, b) = (shapes(&scene, 0, q1), shapes(&scene, 1, &r2.start_rad));
        a.iter()
            .flat_map(|x| b.iter().map(|y| distance_ssv_ssv(x, y).distance))
            .fold(f64::INFINITY, f64::min)
    };
    assert!(d(&r1.goal_rad) < 0.0, "the premise: R2 blocks R1's goal");
    assert!(d(&r1.start_rad) > 0.1, "and not R1's start");
    let report = run(&scene, 200);
    match &report.outcome {
        Outcome::NoPath {
            arm,
            step,
            remaining,
            ..
        } => {
            assert_eq!((*arm, *step), (0, 2));
            assert!(!remaining.is_empty(), "the goal conflict is still there");
        }
        other => panic!("expected no path for R1 in step 2, got {other:?}"),
    }
}
