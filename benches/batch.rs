//! Batch throughput of `verify-batch`: the shipped manifest (`batches/shipped.toml`, 8 entries
//! of the paper cell's LPA*, A* and BFS plans, kinematic and servo, 1 ms and 4.2 ms steps) run
//! through `commands::batch::run_entries` on 1 thread and on every core. Entries per second =
//! 8 / the median batch time; the ratio is the speed-up of the work queue.
//!
//! Run: `cargo bench --bench batch`.
//!
//! | date       | machine                                  | 1 thread                | all cores (2)           | ratio |
//! |------------|------------------------------------------|-------------------------|-------------------------|-------|
//! | 2026-12-16 | 2 cores, rustc 1.95, load average 3.7-4.6 | 665 ms, 12.0 entries/s | 619 ms, 12.9 entries/s | 1.07 |
//!
//! (Measured while three other builds shared the two cores, so the second core was mostly
//! busy: the ratio shows the work queue costs nothing, not the speed-up of an idle machine.)

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use workcell::batch::{EntryOutcome, Manifest, Shard};
use workcell::commands::batch::run_entries;

fn bench_batch(c: &mut Criterion) {
    let manifest =
        Manifest::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("batches/shipped.toml"))
            .expect("the shipped manifest");
    let cores = workcell::cspace::default_threads();
    let mut group = c.benchmark_group("batch");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10))
        .throughput(Throughput::Elements(manifest.entries.len() as u64));
    for (label, threads) in [("1_thread", 1), ("all_cores", cores)] {
        group.bench_function(label, |b| {
            b.iter(|| {
                let (results, _) = run_entries(&manifest, Shard::ALL, threads, &|_, _| {});
                assert!(results.iter().all(|r| r.outcome == EntryOutcome::Pass));
                results
            });
        });
    }
    group.finish();
    eprintln!("all cores = {cores} threads");
}

criterion_group!(benches, bench_batch);
criterion_main!(benches);
