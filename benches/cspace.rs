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
//! Issue 12 (2026-12-16, load about 1.5, criterion medians, one run of
//! `cargo bench --bench cspace -- "cspace_all_arms|cspace_scaling"`):
//!
//! | bench | median |
//! |---|---:|
//! | `cspace_all_arms/one_after_the_other_threads_1` | 502 ms |
//! | `cspace_all_arms/together_threads_1` | 518 ms |
//! | `cspace_all_arms/one_after_the_other_threads_2` | 247 ms |
//! | `cspace_all_arms/together_threads_2` | 234 ms |
//! | `cspace_scaling/paper_2.5deg` (178 486 nodes) | 23.1 ms |
//! | `cspace_scaling/paper_1deg` (2 599 012 nodes) | 248 ms |
//! | `cspace_scaling/paper_0.5deg` (20 294 022 nodes) | 1.69 s |
//! | `cspace_scaling/three_arms` (3 898 518 nodes) | 325 ms |
//! | `cspace_scaling/four_arms` (5 198 024 nodes) | 465 ms |
//!
//! Memory traffic (compact blocks, tiled gather, no channel; 2026-12-16, load about 1.8,
//! `cargo bench --bench cspace -- cspace/`, old (725ea6c) then new, criterion estimates):
//!
//! | bench | old | new | ratio |
//! |---|---:|---:|---:|
//! | `cspace/threads_1` | 201 ms | 152 ms | 0.76 |
//! | `cspace/threads_2` | 102 ms | 86 ms | 0.84 |
//!
//! Session 9 (pair tables, self pairs before obstacles, nodes blocked by a table skipped;
//! 2026-12-17, load 1.0–1.7, one run of `cargo bench --bench cspace -- "cspace_scaling|cspace/"`):
//!
//! | bench | median |
//! |---|---:|
//! | `cspace/threads_1` | 86.1 ms |
//! | `cspace/threads_2` | 57.5 ms |
//! | `cspace_scaling/paper_2.5deg` | 7.97 ms |
//! | `cspace_scaling/paper_1deg` | 108 ms |
//! | `cspace_scaling/paper_0.5deg` | 752 ms |
//! | `cspace_scaling/three_arms` | 153 ms |
//! | `cspace_scaling/four_arms` | 218 ms |
//!
//! Session 12 (kinematics by rows in SIMD lanes, `robot::suffix`; 2026-12-17, load about 2,
//! one run of `cargo bench --bench cspace -- "cspace_scaling|cspace/"`):
//!
//! | bench | median |
//! |---|---:|
//! | `cspace/threads_1` | 74.3 ms (65–67 ms pinned, alternating with session 11's 66–71 ms) |
//! | `cspace/threads_2` | 39.0 ms |
//! | `cspace_scaling/paper_2.5deg` | 5.97 ms |
//! | `cspace_scaling/paper_1deg` | 77.3 ms |
//! | `cspace_scaling/paper_0.5deg` | 527 ms |
//! | `cspace_scaling/three_arms` | 111 ms |
//! | `cspace_scaling/four_arms` | 138 ms |
//!
//! Session 13 (postures, gather without zeroing; 2026-12-17, outside load 1.2–1.4,
//! `cspace/threads_1` pinned to CPU 1 alternating with the build `7bf9cfe`):
//!
//! | bench | issue's | new |
//! |---|---:|---:|
//! | `cspace/threads_1`, final build (interior postures) | 171.1 / 173.5 / 174.4 ms | 49.0 / 54.8 / 48.9 ms (0.28–0.32) |
//! | `cspace/threads_1`, quiet machine, before them | 169.3 / 170.4 / 169.9 ms | 51.0 / 52.5 / 50.8 ms (0.30) |
//! | `cspace/threads_1`, load 1.2–1.4 | 182–228 ms (5 rounds) | 51–66 ms (median of rounds 56.1 ms) |
//! | `cspace/threads_2` (unpinned), final build | 103.4 / 104.0 ms | 34.4 / 28.9 ms |
//! | `cspace/threads_2` (unpinned), before the interior postures | 116.4 / 117.9 ms | 36.7 / 38.7 ms |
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

/// Every arm of the paper scene: one build after the other (as `workcell plan` did before the
/// joint build) against [`CSpace::build_all`] (one pool over all arms' work units).
fn bench_all_arms(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
    let scene = Scene::load(&path).expect("paper scene");
    let mut group = c.benchmark_group("cspace_all_arms");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    for threads in [1, 2] {
        let options = BuildOptions {
            threads,
            ..BuildOptions::default()
        };
        group.bench_function(format!("one_after_the_other_threads_{threads}"), |b| {
            b.iter(|| {
                let spaces: Vec<CSpace> = (0..scene.arms.len())
                    .map(|a| CSpace::build(&scene, a, &options).expect("builds"))
                    .collect();
                black_box(spaces)
            });
        });
        group.bench_function(format!("together_threads_{threads}"), |b| {
            b.iter(|| black_box(CSpace::build_all(&scene, &options, &mut ()).expect("builds")));
        });
    }
    group.finish();
}

/// How the build grows with the cell: the paper scene at 2.5°, 1° and 0.5°, and the shipped
/// cells with 2, 3 and 4 arms, every arm built together on all threads. Prints nodes per
/// second beside criterion's times.
fn bench_scaling(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let options = BuildOptions::default();
    let mut cells: Vec<(String, Scene)> = Vec::new();
    // 2.5° rather than 2°: the paper scene's start and goal lie on a 2.5° lattice, not on a 2° one.
    for deg in [2.5f64, 1.0, 0.5] {
        let mut scene = Scene::load(&root.join("scenes/paper_workcell.toml")).expect("scene");
        for arm in &mut scene.arms {
            arm.planning.resolution_rad = deg.to_radians();
        }
        cells.push((format!("paper_{deg}deg"), scene));
    }
    for name in ["three_arms", "four_arms"] {
        let scene = Scene::load(&root.join(format!("scenes/{name}.toml"))).expect("scene");
        cells.push((name.to_string(), scene));
    }
    let mut group = c.benchmark_group("cspace_scaling");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for (name, scene) in &cells {
        let started = std::time::Instant::now();
        let spaces = CSpace::build_all(scene, &options, &mut ()).expect("builds");
        let secs = started.elapsed().as_secs_f64();
        let nodes: usize = spaces.iter().map(|s| s.stats.nodes).sum();
        eprintln!(
            "cspace_scaling/{name}: {} arm(s), {nodes} nodes, {} threads, one build {:.0} ms = {:.2} M nodes/s",
            spaces.len(),
            options.threads,
            secs * 1e3,
            nodes as f64 / secs / 1e6
        );
        group.bench_function(name.as_str(), |b| {
            b.iter(|| black_box(CSpace::build_all(scene, &options, &mut ()).expect("builds")));
        });
    }
    group.finish();
}

criterion_group!(benches, bench_build, bench_all_arms, bench_scaling);
criterion_main!(benches);
