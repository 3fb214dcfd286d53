//! The `priority` strategy (space-time A* per arm, `coordination::priority::prioritized`) on
//! the shipped multi-arm scenes: `prioritized` alone on prebuilt C-spaces, and end to end (load
//! the scene, build every C-space on 2 threads, prioritize), for `three_arms` and `four_arms`;
//! and how the cost grows with the number of arms: `four_arms` cut to its first 2, 3 and 4
//! arms (R1 and R2 are the paper's crossing pair, R3 and R4 stand to either side).
//!
//! Results: see README.md (the `priority` section), medians of 10 samples.
//!
//! Run: `cargo bench --bench priority`.

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::build;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use workcell::coordination::priority::{PriorityOptions, prioritized};
use workcell::scene::Scene;

fn scene(name: &str) -> Scene {
    common::shipped_scene(&format!("scenes/{name}.toml"))
}

fn bench_priority(c: &mut Criterion) {
    let options = PriorityOptions::default();
    let mut group = c.benchmark_group("priority");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    for name in ["three_arms", "four_arms"] {
        let s = scene(name);
        let spaces = build(&s);
        let report = prioritized(&s, &spaces, None, &options);
        assert!(report.paths.is_some(), "{name}: {:?}", report.orders_tried);
        eprintln!(
            "{name}: {} states expanded, order {:?}, {} ticks",
            report.nodes_expanded,
            report.order,
            report.paths.as_ref().map_or(0, |p| p[0].nodes.len())
        );
        group.bench_function(format!("{name}/prioritized"), |b| {
            b.iter(|| black_box(prioritized(&s, &spaces, None, &options)));
        });
        group.bench_function(format!("{name}/end_to_end"), |b| {
            b.iter(|| {
                let s = scene(name);
                let spaces = build(&s);
                black_box(prioritized(&s, &spaces, None, &options))
            });
        });
    }
    let full = scene("four_arms");
    let spaces = build(&full);
    for arms in 2..=4 {
        let mut s = full.clone();
        s.arms.truncate(arms);
        let cs = &spaces[..arms];
        let report = prioritized(&s, cs, None, &options);
        assert!(
            report.paths.is_some(),
            "{arms} arms: {:?}",
            report.orders_tried
        );
        eprintln!("{arms} arms: {} states expanded", report.nodes_expanded);
        group.bench_function(format!("arms/{arms}"), |b| {
            b.iter(|| black_box(prioritized(&s, cs, None, &options)));
        });
    }
    group.finish();
}

criterion_group!(benches, bench_priority);
criterion_main!(benches);
