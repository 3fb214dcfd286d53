//! Simulation co-verification on the paper scene at 240 Hz: the whole kinematic and servo replay
//! of the LPA* plan (real-time factor = replayed seconds / wall seconds), one Rapier step of the
//! two-arm world, and the monitor's cost per physics sample (SSV clearances on Rapier's poses,
//! the planned configuration's clearances and residuals).
//!
//! Run: `cargo bench --bench sim`. Goals: kinematic >= 200x real time, servo >= 50x.
//!
//! | date       | machine             | kinematic replay    | servo replay        | Rapier step | monitor/sample |
//! |------------|---------------------|---------------------|---------------------|-------------|----------------|
//! | 2026-12-13 | 2 cores, rustc 1.95 | 22-24 µs/step, 160-180x | 58-72 µs/step, 54-67x | 14-17 µs | 5.7 µs |
//! | 2026-12-16 old (`2c899f1`), load 7.6-8.0 | 69 µs/step (75.2 ms), 56x | 154 µs/step (166.9 ms), 25x | 30.7 µs | 9.8 µs |
//! | 2026-12-16 new (`replay` branch), same run | 60 µs/step (65.4 ms), 65x | 153 µs/step (165.7 ms), 26x | 34.8 µs | 8.4 µs |
//! | 2026-12-16 `replay2` (kinematic step without Rapier's dynamics), load 5.3-5.5 | 26.7 µs/step (29.0 ms), 156x | 110 µs/step (119.9 ms), 37x | 6.7 µs | 6.3 µs |
//!
//! (1087 physics steps for the 4.23 s LPA* plan. The 2026-12-16 rows are one run of the old and
//! the new bench binary back to back, criterion medians, on 2 cores shared with three other
//! engineers' builds (load average 7.6-8.0), so every figure is 2-3x the quiet 2026-12-13 row;
//! compare the two rows with each other only. `replay_kinematic_certify_unrefined`: old 66.3 ms,
//! new 63.7 ms (the refinement now costs ~2 ms instead of ~9 ms). Rapier's step is unchanged
//! code (30.7 vs 34.8 µs is load); in kinematic mode it is now about two thirds of the replay
//! (perf), so the 200x goal needs a cheaper Rapier step, not a cheaper monitor.)
//!
//! The `replay2` row is one run of the new bench alone (no old bench binary in the same run), at
//! load 5.3-5.5: compare it with the rows above only through the Rapier step, which fell from
//! 30.7-34.8 µs to 6.7 µs (`SimWorld::step` in kinematic mode is a zero-length Rapier step for the
//! contacts plus our integration of the joints, bit for bit Rapier's full step). Alternating
//! runs of the old and new `workcell verify` on the paper's schedule plan (4.54 s of motion),
//! "replay took" medians of 11 each: 33.0 -> 21.0 ms at load 0.4-0.7 (first half of the change),
//! 44 -> 18 ms (103x -> 252x) at load 3.8, 64 -> 35 ms at load 5.5; fastest runs 30 vs 18 ms
//! (151x vs 252x real time). Servo is unchanged code (82 vs 85 ms at low load).

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Isometry3;
use workcell::coordination::{Algorithm, Options, coordinate};
use workcell::cspace::{BuildOptions, CSpace};
use workcell::plan::Plan;
use workcell::scene::Scene;
use workcell::sim::{self, Drive, Mode, Monitor, ReplayOptions, SimWorld, Trajectory};

fn scene() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml"))
        .expect("paper scene")
}

fn plan(scene: &Scene) -> Plan {
    let options = BuildOptions {
        threads: 2,
        ..BuildOptions::default()
    };
    let spaces: Vec<CSpace> = (0..scene.arms.len())
        .map(|i| CSpace::build(scene, i, &options).expect("C-space"))
        .collect();
    let report = coordinate(scene, &spaces, Algorithm::LpaStar, &Options::default());
    workcell::coordination::plan(scene, &report)
        .expect("the planned paths form a plan")
        .expect("the paper scene plans")
}

fn real_time_factor(scene: &Scene, plan: &Plan, mode: Mode) -> (f64, usize, f64) {
    let options = ReplayOptions {
        mode,
        ..ReplayOptions::default()
    };
    let runs = 5;
    let started = Instant::now();
    let mut last = None;
    for _ in 0..runs {
        last = Some(sim::replay(scene, plan, &options).expect("replays"));
    }
    let wall = started.elapsed().as_secs_f64() / f64::from(runs);
    let report = last.expect("ran");
    (report.duration_s / wall, report.physics_steps, wall)
}

fn bench_sim(c: &mut Criterion) {
    let scene = scene();
    let plan = plan(&scene);
    for mode in [Mode::Kinematic, Mode::Servo] {
        let (rtf, steps, wall) = real_time_factor(&scene, &plan, mode);
        eprintln!(
            "{} replay: {steps} physics steps in {:.1} ms = {:.1} us/step, {rtf:.0}x real time",
            mode.as_str(),
            wall * 1e3,
            wall / steps as f64 * 1e6
        );
    }

    let mut group = c.benchmark_group("sim");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for mode in [Mode::Kinematic, Mode::Servo] {
        let options = ReplayOptions {
            mode,
            ..ReplayOptions::default()
        };
        group.bench_function(format!("replay_{}", mode.as_str()), |b| {
            b.iter(|| sim::replay(&scene, black_box(&plan), &options).expect("replays"));
        });
    }

    // The certificate's refinement near the required clearance (tight reported bounds) against
    // the same replay that only certifies (refine_depth 0): same verdict, looser bounds.
    let unrefined = ReplayOptions {
        certify: sim::CertifyOptions {
            refine_depth: 0,
            ..sim::CertifyOptions::default()
        },
        ..ReplayOptions::default()
    };
    group.bench_function("replay_kinematic_certify_unrefined", |b| {
        b.iter(|| sim::replay(&scene, black_box(&plan), &unrefined).expect("replays"));
    });

    let trajectory = Trajectory::new(&scene, &plan);
    let mid = trajectory.sample(0.5 * trajectory.duration_s());
    let mut world =
        SimWorld::new(&scene, &mid.q, Drive::Kinematic, sim::DEFAULT_DT_S).expect("world");
    group.bench_function("rapier_step_kinematic", |b| {
        b.iter(|| world.step(sim::DEFAULT_DT_S));
    });

    let links: Vec<Vec<Isometry3<f64>>> = scene
        .arms
        .iter()
        .zip(&mid.q)
        .map(|(arm, q)| {
            arm.robot
                .forward_kinematics(&arm.world_from_base, q)
                .expect("fk")
                .world_from_link
        })
        .collect();
    let mut monitor = Monitor::new(
        &scene,
        scene.safety_margin_m,
        Some(sim::MODEL_MISMATCH_TOLERANCE_M),
    );
    group.bench_function("monitor_per_sample", |b| {
        b.iter(|| {
            let here = monitor.measure(black_box(&links));
            let plan = monitor.planned_clearances(black_box(&links));
            monitor.observe(mid.time_s, mid.tick, &links, &links, &here, &plan, &[]);
        });
    });
    group.finish();
}

criterion_group!(benches, bench_sim);
criterion_main!(benches);
