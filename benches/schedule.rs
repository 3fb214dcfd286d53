//! `schedule` beyond the step-1 search (issue 10): the two-arm coordination diagram and its
//! minimum-makespan schedule on the step-1 paths of the paper scene and of `scenes/head_on.toml`,
//! with the cells evaluated lazily (what `plan` does) and all of them (what a picture needs),
//! and `--strategy schedule` end to end after the C-spaces (step 1 + schedule).
//!
//! Run: `cargo bench --bench schedule`. Results (2-core machine, release; target ≤ 50 ms beyond
//! step 1):
//!
//! | scene | schedule, lazy (cells evaluated) | schedule, full (cells; blocked; deadlock) | step 1 (A*) | step 1 + schedule |
//! |---|---:|---:|---:|---:|
//! | paper_workcell | 16.7 ms (6 257) | 27.4 ms (14 641; 975; 691) | 50.1 ms | 63.4 ms |
//! | head_on | 19.0 ms (1 596) | 34.4 ms (14 641; 3 736; 35) | 50.2 ms | 66.1 ms |

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::build;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use workcell::coordination::{
    Algorithm, Coordinator, Evaluation, Options, Strategy, StrategyOptions, run_strategy,
    schedule_paths,
};
use workcell::scene::Scene;

fn scene(name: &str) -> Scene {
    common::shipped_scene(name)
}

fn bench_schedule(c: &mut Criterion) {
    let mut group = c.benchmark_group("schedule");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for (label, file) in [
        ("paper", "scenes/paper_workcell.toml"),
        ("head_on", "scenes/head_on.toml"),
    ] {
        let scene = scene(file);
        let spaces = build(&scene);
        let options = Options::default();
        let mut coordinator = Coordinator::new(&scene, &spaces, Algorithm::AStar, &options);
        let _ = coordinator.step1();
        let paths = coordinator.paths().to_vec();
        for (mode, evaluation) in [("lazy", Evaluation::Lazy), ("full", Evaluation::Full)] {
            let report = schedule_paths(&scene, &paths, evaluation, &options);
            let d = report.diagram.as_ref().expect("two arms");
            eprintln!(
                "{label} {mode}: {}x{} diagram, {} cells evaluated, {} blocked, {} deadlock, makespan {} ticks",
                d.cols,
                d.rows,
                d.evaluated,
                d.blocked_count(),
                d.deadlock_count(),
                d.schedule.len().saturating_sub(1)
            );
            group.bench_function(format!("{label}_{mode}"), |b| {
                b.iter(|| schedule_paths(&scene, black_box(&paths), evaluation, &options));
            });
        }
        let strategy = StrategyOptions {
            coordination: options,
            evaluation: Evaluation::Lazy,
        };
        group.bench_function(format!("{label}_step1_astar"), |b| {
            b.iter(|| {
                let mut c =
                    Coordinator::new(&scene, black_box(&spaces), Algorithm::AStar, &options);
                c.step1()
            });
        });
        group.bench_function(format!("{label}_strategy_schedule_astar"), |b| {
            b.iter(|| {
                run_strategy(
                    &scene,
                    black_box(&spaces),
                    Algorithm::AStar,
                    &strategy,
                    Strategy::Schedule,
                )
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench_schedule);
criterion_main!(benches);
