//! The `priority` strategy (space-time A* per arm in a priority order) on the shipped three- and
//! four-arm scenes: the step-1 paths conflict (the premise), `prioritized` finds timed paths,
//! the plan replays in Rapier with zero contacts and the certified clearance, and an independent
//! reference (plain FK and `distance_ssv_ssv` on every shape pair, no culling, no motion bound)
//! sees every pair of arms and every arm–obstacle pair at least the margin apart at every tick
//! and at 16 points between ticks; every tick is a lattice step or a wait; start and goal are
//! the scene's. Also: determinism across runs and C-space thread counts, and the work bound.

use std::time::{Duration, Instant};

use workcell::coordination::priority::{PriorityOptions, PriorityReport, prioritized};
use workcell::coordination::{Algorithm, ArmPath, Options, Outcome, coordinate};
use workcell::cspace::{BuildOptions, CSpace};
use workcell::geometry::{Ssv, distance_ssv_ssv};
use workcell::plan::{ArmStats, Plan};
use workcell::robot::motion::lerp;
use workcell::scene::Scene;
use workcell::sim::{self, ReplayOptions};

use crate::cli::repo;

fn load(name: &str) -> Scene {
    Scene::load(&repo(&format!("scenes/{name}.toml"))).expect("scene loads")
}

fn cspaces(scene: &Scene, threads: usize) -> Vec<CSpace> {
    (0..scene.arms.len())
        .map(|i| {
            CSpace::build(
                scene,
                i,
                &BuildOptions {
                    threads,
                    ..BuildOptions::default()
                },
            )
            .expect("C-space builds")
        })
        .collect()
}

/// Each arm's step-1 path (static obstacles only, A*), from the paper strategy's report.
fn step1(scene: &Scene, cs: &[CSpace]) -> Vec<ArmPath> {
    let report = coordinate(scene, cs, Algorithm::AStar, &Options::default());
    match report.outcome {
        Outcome::Planned { initial, .. } | Outcome::Unresolved { initial, .. } => initial,
        Outcome::NoPath { initial, .. } => initial.into_iter().flatten().collect(),
    }
}

/// Arm `arm`'s world-frame SSVs at `q` by plain forward kinematics.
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

fn min_between(a: &[Ssv], b: &[Ssv]) -> f64 {
    a.iter()
        .flat_map(|x| b.iter().map(move |y| distance_ssv_ssv(x, y).distance))
        .fold(f64::INFINITY, f64::min)
}

fn at(p: &ArmPath, t: usize) -> &[f64] {
    &p.configurations[t.min(p.configurations.len() - 1)]
}

/// The smallest arm–arm distance (over every pair of arms) and arm–obstacle distance at every
/// tick and at `between` evenly spaced points inside every step, each arm holding its last
/// configuration after its path ends: brute force over every shape pair.
fn dense_minima(scene: &Scene, paths: &[ArmPath], between: usize) -> (f64, f64) {
    let ticks = paths
        .iter()
        .map(|p| p.configurations.len())
        .max()
        .unwrap_or(0);
    let obstacles: Vec<Ssv> = scene.obstacles.iter().map(|o| o.ssv).collect();
    let (mut arm_arm, mut obstacle) = (f64::INFINITY, f64::INFINITY);
    for t in 0..ticks {
        let pieces = if t + 1 < ticks { between + 1 } else { 1 };
        for k in 0..pieces {
            let s = k as f64 / (between + 1) as f64;
            let posed: Vec<Vec<Ssv>> = paths
                .iter()
                .enumerate()
                .map(|(i, p)| shapes(scene, i, &lerp(at(p, t), at(p, t + 1), s)))
                .collect();
            for i in 0..posed.len() {
                obstacle = obstacle.min(min_between(&posed[i], &obstacles));
                for j in i + 1..posed.len() {
                    arm_arm = arm_arm.min(min_between(&posed[i], &posed[j]));
                }
            }
        }
    }
    (arm_arm, obstacle)
}

/// Everything the reference demands of a successful report, independently of the planner.
fn assert_valid(scene: &Scene, report: &PriorityReport) -> Vec<ArmPath> {
    let paths = report.paths.clone().expect("a plan");
    let ticks = paths[0].configurations.len();
    for (p, arm) in paths.iter().zip(&scene.arms) {
        assert_eq!(p.configurations.len(), ticks, "one entry per global tick");
        assert_eq!(p.nodes.len(), ticks);
        assert_eq!(
            p.configurations.first(),
            Some(&arm.start_rad),
            "{}",
            arm.name
        );
        assert_eq!(p.configurations.last(), Some(&arm.goal_rad), "{}", arm.name);
        let step = arm.planning.resolution_rad;
        for (t, w) in p.configurations.windows(2).enumerate() {
            for &j in &arm.planning.joints {
                let d = (w[1][j] - w[0][j]).abs();
                assert!(
                    d < 1e-9 || (d - step).abs() < 1e-9,
                    "{} tick {t} joint {j}: moved {d} rad, neither a wait nor one lattice step",
                    arm.name
                );
            }
        }
    }
    let (arm_arm, obstacle) = dense_minima(scene, &paths, 16);
    let margin = scene.safety_margin_m;
    assert!(
        arm_arm >= margin,
        "arms come {arm_arm} m close, margin {margin}"
    );
    assert!(
        obstacle >= margin,
        "an arm comes {obstacle} m to an obstacle"
    );
    paths
}

/// The plan of `paths` replayed in Rapier: zero contacts, certified clearance >= margin.
fn assert_replays(scene: &Scene, paths: &[ArmPath]) {
    let stats = vec![ArmStats::default(); scene.arms.len()];
    let plan = Plan::new(scene, "priority", paths, &stats, 0, &[]).expect("a valid plan");
    let report = sim::replay(scene, &plan, &ReplayOptions::default()).expect("replays");
    assert!(report.passed(), "{:?}", report.summary.first_failure);
    assert!(report.summary.contacts.is_empty());
}

fn plan_and_check(name: &str) -> (Scene, PriorityReport, Duration) {
    let scene = load(name);
    let cs = cspaces(&scene, 2);
    let initial = step1(&scene, &cs);
    assert_eq!(
        initial.len(),
        scene.arms.len(),
        "every arm has a step-1 path"
    );
    // The premise: the step-1 paths, run together, come closer than the margin.
    let (arm_arm, _) = dense_minima(&scene, &initial, 0);
    assert!(
        arm_arm < scene.safety_margin_m,
        "{name}: step-1 paths are already clear"
    );
    let t0 = Instant::now();
    let report = prioritized(&scene, &cs, Some(&initial), &PriorityOptions::default());
    let took = t0.elapsed();
    eprintln!(
        "{name}: prioritized in {took:?}, {} states expanded, order {:?}",
        report.nodes_expanded, report.order
    );
    assert!(report.order.is_some(), "{name}: {:#?}", report.orders_tried);
    let paths = assert_valid(&scene, &report);
    assert_replays(&scene, &paths);
    (scene, report, took)
}

#[test]
fn three_arms_are_planned_by_priority_and_pass_the_reference_and_the_replay() {
    let (_, report, _) = plan_and_check("three_arms");
    assert_eq!(report.orders_tried.last().map(|o| o.1.as_str()), Some("ok"));
}

#[test]
fn four_arms_are_planned_by_priority_and_pass_the_reference_and_the_replay() {
    let (scene, report, _) = plan_and_check("four_arms");
    assert_eq!(report.paths.map(|p| p.len()), Some(scene.arms.len()));
}

/// Same inputs, same report (but the wall time); and C-spaces built with 1 and 2 threads give
/// the same report.
#[test]
fn priority_is_deterministic_across_runs_and_thread_counts() {
    let scene = load("three_arms");
    let (one, two) = (cspaces(&scene, 1), cspaces(&scene, 2));
    let options = PriorityOptions::default();
    let strip = |mut r: PriorityReport| {
        r.elapsed = Duration::ZERO;
        r
    };
    let a = strip(prioritized(&scene, &one, None, &options));
    let b = strip(prioritized(&scene, &one, None, &options));
    let c = strip(prioritized(&scene, &two, None, &options));
    assert!(a.paths.is_some());
    assert_eq!(a, b);
    assert_eq!(a, c);
}

/// A tiny expansion budget: the search stops at once with the figure, for every order tried.
#[test]
fn the_work_bound_fails_fast_with_the_figure() {
    let scene = load("three_arms");
    let cs = cspaces(&scene, 2);
    let options = PriorityOptions {
        max_expansions: 100,
        ..PriorityOptions::default()
    };
    let t0 = Instant::now();
    let report = prioritized(&scene, &cs, None, &options);
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    assert!(report.paths.is_none() && report.order.is_none());
    assert_eq!(report.nodes_expanded, 100);
    assert_eq!(
        report.orders_tried.len(),
        6,
        "every order of three arms is tried"
    );
    for (order, why) in &report.orders_tried {
        assert!(
            why.contains("max_expansions = 100") && why.contains("100 states expanded"),
            "{order:?}: {why}"
        );
    }
}
