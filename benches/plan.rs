//! The planner on the paper scene (`scenes/paper_workcell.toml`): A* and LPA* on arm R1's real
//! C-space (per expansion), the two-step coordination per algorithm, and `workcell plan` end to
//! end (load the scene, build both C-spaces on 2 threads, coordinate with LPA*), which is what
//! `cargo run --release -- plan` does apart from writing the file.
//!
//! Run: `cargo bench --bench plan`. Results are in README.md (benchmarks table).

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::build;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use workcell::coordination::{Algorithm, Options, coordinate};
use workcell::scene::Scene;
use workcell::search::{LpaStar, astar};

fn scene() -> Scene {
    common::shipped_scene("scenes/paper_workcell.toml")
}

fn bench_plan(c: &mut Criterion) {
    let scene = scene();
    let spaces = build(&scene);
    let cs = &spaces[0];
    let expanded = astar(
        &cs.lattice,
        cs.start,
        cs.goal,
        |a, b| cs.edge_cost(a, b),
        |n| cs.heuristic(n),
    )
    .stats()
    .nodes_expanded;
    eprintln!("A* on R1's C-space expands {expanded} nodes");

    let mut group = c.benchmark_group("plan");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("astar_r1_step1", |b| {
        b.iter(|| {
            astar(
                black_box(&cs.lattice),
                cs.start,
                cs.goal,
                |a, b| cs.edge_cost(a, b),
                |n| cs.heuristic(n),
            )
        });
    });
    group.bench_function("lpastar_r1_step1", |b| {
        b.iter(|| {
            let mut lpa = LpaStar::new(
                cs.lattice.clone(),
                cs.start,
                cs.goal,
                |a, b| cs.edge_cost(a, b),
                |n| cs.heuristic(n),
            );
            lpa.compute_shortest_path()
        });
    });
    for alg in Algorithm::ALL {
        group.bench_function(format!("coordinate_{alg}"), |b| {
            b.iter(|| coordinate(&scene, black_box(&spaces), alg, &Options::default()));
        });
    }
    group.bench_function("end_to_end_lpastar", |b| {
        b.iter(|| {
            let scene = self::scene();
            let spaces = build(&scene);
            coordinate(&scene, &spaces, Algorithm::LpaStar, &Options::default())
        });
    });
    group.finish();
}

criterion_group!(benches, bench_plan);
criterion_main!(benches);
