//! The MCAP trace on the paper scene's golden plan at 240 Hz: the cost of writing it per
//! physics sample (the recorded samples of one replay observed into `McapTrace`, `finish`
//! included, against observing them into `()`), and the file size per second of motion at the
//! default `--tf-hz 30` and at `--tf-hz 0` (every sample), without and with the C-space clouds.
//!
//! Run: `cargo bench --bench trace`.
//!
//! | date       | machine             | trace/sample (tf 30) | trace/sample (tf 0) | size/s tf 30 | size/s tf 0 | + C-spaces |
//! |------------|---------------------|----------------------|---------------------|--------------|-------------|------------|
//! | 2026-12-16 | 2 cores, rustc 1.95 | 13.9 µs (15.1 ms)    | 25.6 µs (27.8 ms)   | 125 kB/s     | 241 kB/s    | +35 kB/s   |
//!
//! (1087 samples over 4.23 s; observing into `()` takes 4.9 µs for all of them. The trace at
//! the default rate adds about 60 % to the 22 µs of a kinematic physics step.)

// Tests and benches may panic on a broken fixture: that is a failed run with a message.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Isometry3;
use workcell::cspace::{BuildOptions, CSpace};
use workcell::plan::{Plan, PlanFile};
use workcell::record::mcap::{McapTrace, TraceOptions};
use workcell::scene::Scene;
use workcell::sim::{
    self, RapierContact, ReplayObserver, ReplayOptions, SampleView, StepClearances, VerifyReport,
};

fn repo(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// One sample of a replay, owned.
struct Recorded {
    time_s: f64,
    tick: f64,
    links: Vec<Vec<Isometry3<f64>>>,
    clearances: StepClearances,
    contacts: Vec<RapierContact>,
    planned: StepClearances,
    planned_q: Vec<Vec<f64>>,
    simulated_q: Vec<Vec<f64>>,
    ahead: Vec<f64>,
}

impl Recorded {
    fn view(&self) -> SampleView<'_> {
        SampleView {
            time_s: self.time_s,
            tick: self.tick,
            rapier_links: &self.links,
            clearances: &self.clearances,
            contacts: &self.contacts,
            planned_clearances: &self.planned,
            planned_q: &self.planned_q,
            simulated_q: &self.simulated_q,
            certified_ahead_m: &self.ahead,
        }
    }
}

#[derive(Default)]
struct Recorder(Vec<Recorded>);

impl ReplayObserver for Recorder {
    fn sample(&mut self, v: &SampleView<'_>) {
        self.0.push(Recorded {
            time_s: v.time_s,
            tick: v.tick,
            links: v.rapier_links.to_vec(),
            clearances: v.clearances.clone(),
            contacts: v.contacts.to_vec(),
            planned: v.planned_clearances.clone(),
            planned_q: v.planned_q.to_vec(),
            simulated_q: v.simulated_q.to_vec(),
            ahead: v.certified_ahead_m.to_vec(),
        });
    }
}

fn write(
    scene: &Scene,
    samples: &[Recorded],
    report: &VerifyReport,
    tf_hz: f64,
    cspaces: &[CSpace],
) -> Vec<u8> {
    let options = TraceOptions {
        tf_hz,
        command_line: "bench".into(),
    };
    let mut trace = McapTrace::new(scene, options, cspaces).unwrap();
    for s in samples {
        trace.sample(&s.view());
    }
    trace.finish(report, "s", "p").unwrap()
}

fn bench_trace(c: &mut Criterion) {
    let scene = Scene::load(&repo("scenes/paper_workcell.toml")).unwrap();
    let bytes = std::fs::read(repo("tests/golden/paper_workcell.plan.json")).unwrap();
    let plan = Plan::from_file(PlanFile::from_json_bytes(&bytes).unwrap(), &scene).unwrap();
    let mut recorder = Recorder::default();
    let report = sim::replay_with(&scene, &plan, &ReplayOptions::default(), &mut recorder).unwrap();
    let samples = recorder.0;
    let options = BuildOptions {
        threads: 2,
        ..BuildOptions::default()
    };
    let cspaces: Vec<CSpace> = (0..scene.arms.len())
        .map(|i| CSpace::build(&scene, i, &options).unwrap())
        .collect();
    let d = report.duration_s;
    for (tf_hz, with) in [(30.0, false), (0.0, false), (30.0, true), (0.0, true)] {
        let spaces: &[CSpace] = if with { &cspaces } else { &[] };
        let size = write(&scene, &samples, &report, tf_hz, spaces).len();
        eprintln!(
            "trace --tf-hz {tf_hz}{}: {size} bytes for {} samples, {d:.2} s of motion: {:.0} kB/s",
            if with { " with C-spaces" } else { "" },
            samples.len(),
            size as f64 / d / 1e3
        );
    }

    let mut group = c.benchmark_group("trace");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    let n = samples.len();
    group.bench_function(format!("observe {n} samples into ()"), |b| {
        b.iter(|| {
            let mut none = ();
            for s in &samples {
                none.sample(black_box(&s.view()));
            }
        });
    });
    for tf_hz in [30.0, 0.0] {
        group.bench_function(
            format!("observe {n} samples into McapTrace, tf {tf_hz} Hz"),
            |b| {
                b.iter(|| black_box(write(&scene, &samples, &report, tf_hz, &[])));
            },
        );
    }
    group.finish();
}

criterion_group!(benches, bench_trace);
criterion_main!(benches);
