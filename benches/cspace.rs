//! C-space build of one arm of the paper scene (`scenes/paper_workcell.toml`, arm R1) at 1°:
//! 331 × 26 × 151 = 1 299 506 nodes, each checked against 3 obstacles, 13 self-collision pairs
//! and the singularity measures.
//!
//! Results (2-core dev machine, rustc 1.95, medians of 10 samples). Other worktrees were
//! running builds and plans at the same time (load average 2.4-3.6 on 2 cores), so the numbers
//! are noisy, the 2-thread one most; compare within a run.
//!
//! | version                                | threads | median | ns/node |
//! |----------------------------------------|---------|--------|---------|
//! | incremental FK + ball culling          | 1       | 417 ms | 321     |
//! | incremental FK + ball culling          | 2       | 435 ms | 335     |
//! | + last blocking shape/pair tried first | 1       | 368 ms | 283     |
//! | + last blocking shape/pair tried first | 2       | 267 ms | 205     |
//! | + sweeps, step bounds, lazy posing     | 1       | 182 ms | 140     |
//! | + sweeps, step bounds, lazy posing     | 2       | 184 ms | 142     |
//!
//! The last two rows (load average 3.4-3.8): `cargo bench` medians. In the same session,
//! single builds of the old and the new builder run alternately (12 each, 1 thread) gave
//! medians of 390 ms (old) and 182 ms (new), 2.1x; with 2 threads 388 ms and 210 ms. Steps
//! of that comparison (1 thread, medians): sweeps with exact per-step bounds, shapes posed on
//! demand, the rule from tables, sequential merge 240 ms; + precomputed step bounds,
//! serpentine order 195 ms; + cheaper FK (kept joint frame, flange origin only) and
//! vectorisable "all clear" scans 182 ms. Reusing a verdict for as many steps as every
//! deciding sweep provably holds was slower (218 ms): the horizons were mostly 0 or 1 steps.
//! Callgrind: 3620 instructions per node before, 1930 after (of which forward kinematics
//! ~600 and `sin_cos` of the rule joints ~120).
//!
//! Run: `cargo bench --bench cspace`.

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use workcell::cspace::{BuildOptions, CSpace};
use workcell::scene::Scene;

fn bench_build(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
    let scene = Scene::load(&path).expect("paper scene");
    let mut group = c.benchmark_group("cspace");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    for threads in [1, 2] {
        let options = BuildOptions {
            threads,
            ..BuildOptions::default()
        };
        let nodes = CSpace::build(&scene, 0, &options)
            .expect("builds")
            .stats
            .nodes;
        eprintln!("cspace/threads_{threads}: {nodes} nodes");
        group.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| black_box(CSpace::build(&scene, 0, &options).expect("builds")));
        });
    }
    group.finish();
}

criterion_group!(benches, bench_build);
criterion_main!(benches);
