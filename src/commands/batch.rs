//! `workcell verify-batch MANIFEST.toml`: verifies the entries of a manifest (or of one shard
//! of it) on a pool of worker threads, each replay single-threaded through
//! `verify::replay`, and writes one `JUnit` file and a JSON summary (formats in `batch`). An
//! entry that cannot be verified is that entry's error, never the batch's; the exit code is
//! the worst over the entries run (4 > 3 > 1 > 0).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;

use crate::batch::{self, Entry, EntryOutcome, EntryResult, Manifest, Shard};
use crate::cli::VerifyBatchArgs;
use crate::record::output::OutputSet;
use crate::scene::Scene;

use super::verify::{PlanInput, ReplayOutputs};
use super::{Outcome, print_err, print_out};

/// `workcell verify-batch`.
pub fn run(args: &VerifyBatchArgs) -> anyhow::Result<Outcome> {
    let choice = batch::shard::resolve(args.shard, args.shard_count.map(|c| c as usize), |v| {
        std::env::var(v).ok()
    })
    .context("cannot choose the shard")?;
    let manifest = Manifest::load(&args.manifest).context("cannot load the batch manifest")?;
    let shard = choice.shard;
    let owned = manifest
        .entries
        .iter()
        .filter(|e| shard.owns(e.index))
        .count();
    print_err(&format!(
        "verify-batch: shard {shard} ({}): {owned} of {} entries\n",
        choice.source,
        manifest.entries.len()
    ));
    // The outputs are checked before any replay, against the manifest and every scene and
    // plan it names, and again at the end with the robot files the scenes named.
    let mut inputs = manifest_inputs(&manifest);
    let outputs = batch_outputs(&inputs, args)?;
    drop(outputs);
    let threads = args
        .threads
        .map_or_else(crate::cspace::default_threads, usize::from)
        .clamp(1, owned.max(1));
    let started = Instant::now();
    let quiet = args.quiet;
    let done = AtomicUsize::new(0);
    let progress = |r: &EntryResult, took: Duration| {
        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
        if !quiet {
            print_err(&format!(
                "[{k}/{owned}] {}: {} ({:.0} ms)\n",
                r.name,
                r.outcome.as_str(),
                took.as_secs_f64() * 1e3
            ));
        }
    };
    let (results, robots) = run_entries(&manifest, shard, threads, &progress);
    let elapsed = started.elapsed();
    inputs.extend(
        robots
            .into_iter()
            .map(|p| ("robot file of a scene of the batch".to_string(), p)),
    );
    let mut outputs = OutputSet::new(&borrowed(&inputs));
    let mut files = Vec::new();
    if let Some(path) = &args.junit {
        let suites: Vec<_> = results.iter().map(|r| r.suite(&manifest)).collect();
        let id = outputs.add("--junit", path)?;
        files.push((id, batch::render_document(&suites).into_bytes()));
    }
    if let Some(path) = &args.json {
        let id = outputs.add("--json", path)?;
        let json = batch::summary_json(&manifest, shard, &results)
            .context("cannot encode the JSON summary")?;
        files.push((id, json));
    }
    outputs.commit(files)?;
    print_out(&batch::render_batch(&manifest, shard, &results, args.quiet))?;
    print_err(&render_throughput(results.len(), threads, elapsed));
    Ok(outcome(batch::worst(&results)))
}

/// The `Outcome` (exit code) of an entry outcome.
pub fn outcome(o: EntryOutcome) -> Outcome {
    match o {
        EntryOutcome::Pass => Outcome::Success,
        EntryOutcome::Error => Outcome::Unusable,
        EntryOutcome::NoPath => Outcome::NoPath,
        EntryOutcome::Fail => Outcome::VerificationFailed,
    }
}

/// The stderr line after a batch (wall-clock figures: never in an output file).
fn render_throughput(entries: usize, threads: usize, elapsed: Duration) -> String {
    let secs = elapsed.as_secs_f64();
    format!(
        "verify-batch: {entries} entries in {secs:.2} s on {threads} threads ({:.1} entries/s)\n",
        entries as f64 / secs.max(1e-9)
    )
}

/// The manifest and every distinct scene and plan it names, as output-set inputs.
fn manifest_inputs(manifest: &Manifest) -> Vec<(String, PathBuf)> {
    let mut seen = std::collections::BTreeSet::new();
    let mut inputs = vec![("batch manifest".to_string(), manifest.path.clone())];
    for e in &manifest.entries {
        for (what, path) in [("scene", &e.scene_path), ("plan", &e.plan_path)] {
            if seen.insert(path.clone()) {
                inputs.push((format!("{what} of entry `{}`", e.name), path.clone()));
            }
        }
    }
    inputs
}

fn borrowed(inputs: &[(String, PathBuf)]) -> Vec<(String, &Path)> {
    inputs
        .iter()
        .map(|(what, p)| (what.clone(), p.as_path()))
        .collect()
}

/// Validates `--junit` and `--json` against `inputs` (and each other).
fn batch_outputs(
    inputs: &[(String, PathBuf)],
    args: &VerifyBatchArgs,
) -> anyhow::Result<OutputSet> {
    let mut outputs = OutputSet::new(&borrowed(inputs));
    if let Some(path) = &args.junit {
        outputs.add("--junit", path)?;
    }
    if let Some(path) = &args.json {
        outputs.add("--json", path)?;
    }
    Ok(outputs)
}

/// Verifies the entries of `shard` on `threads` workers that take the next entry from a shared
/// counter; `progress` hears each result as it finishes (any order). Returns the results in
/// manifest order and the robot files the loaded scenes named (sorted, distinct).
pub fn run_entries(
    manifest: &Manifest,
    shard: Shard,
    threads: usize,
    progress: &(dyn Fn(&EntryResult, Duration) + Sync),
) -> (Vec<EntryResult>, Vec<PathBuf>) {
    let entries: Vec<&Entry> = manifest
        .entries
        .iter()
        .filter(|e| shard.owns(e.index))
        .collect();
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<Verified>>> = Mutex::new(vec![None; entries.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, entries.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(entry) = entries.get(k) else { break };
                    let started = Instant::now();
                    // A panic in one replay (a bug, never bad input) is that entry's error,
                    // not the end of the batch's other entries.
                    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        verify_entry(entry)
                    }));
                    let (result, robots) = caught.unwrap_or_else(|panic| {
                        let what = panic
                            .downcast_ref::<&str>()
                            .map(|s| (*s).to_string())
                            .or_else(|| panic.downcast_ref::<String>().cloned())
                            .unwrap_or_default();
                        let message = format!("internal error: the replay panicked: {what}");
                        (EntryResult::error(entry, message), Vec::new())
                    });
                    progress(&result, started.elapsed());
                    slots
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)[k] =
                        Some((result, robots));
                }
            });
        }
    });
    let slots = slots
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut robots = std::collections::BTreeSet::new();
    let mut results = Vec::with_capacity(slots.len());
    for (result, paths) in slots.into_iter().flatten() {
        robots.extend(paths);
        results.push(result);
    }
    (results, robots.into_iter().collect())
}

/// An entry's result and the robot files its scene named.
type Verified = (EntryResult, Vec<PathBuf>);

/// One entry, in memory: load its scene and plan, replay (no outputs), judge. Any error is the
/// entry's result, with the whole message chain.
fn verify_entry(entry: &Entry) -> Verified {
    let mut robots = Vec::new();
    let verified = (|| -> anyhow::Result<(Scene, crate::sim::VerifyReport, String)> {
        let scene = Scene::load(&entry.scene_path).context("cannot load the scene")?;
        robots.extend(scene.arms.iter().map(|a| a.robot_path.clone()));
        let plan = PlanInput::read(&entry.plan_path)?;
        let ids = ReplayOutputs {
            max_trace_mb: crate::sim::DEFAULT_MAX_TRACE_MB,
            mcap: None,
            plot: None,
            junit: None,
            report: None,
        };
        let v = super::verify::replay(&scene, &plan, &entry.options, &ids, true)?;
        let verdict = v.text.lines().last().unwrap_or_default().to_string();
        Ok((scene, v.report, verdict))
    })();
    let result = match verified {
        Ok((scene, report, verdict)) => EntryResult::verified(entry, &scene, &report, &verdict),
        Err(err) => EntryResult::error(entry, format!("{err:#}")),
    };
    (result, robots)
}
