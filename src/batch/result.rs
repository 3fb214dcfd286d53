//! One entry's result (from a replay's report or from the error that stopped it) and the
//! batch's JSON summary and stdout text built from the results. Pure and deterministic: no
//! wall-clock times (those go to stderr only).

use serde::Serialize;

use crate::record::junit::Junit;
use crate::scene::Scene;
use crate::sim::VerifyReport;

use super::junit::{BatchCase, BatchSuite, CaseResult};
use super::{Entry, Manifest, Shard};

/// How an entry ended, ordered by severity (the batch's exit code is the worst).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EntryOutcome {
    /// The plan verified: exit 0.
    Pass,
    /// The entry could not be verified (bad scene or plan, plan for another scene, a
    /// limit): exit 1.
    Error,
    /// No path: exit 3. Not produced today (every entry names a plan; nothing is planned).
    NoPath,
    /// Verification failed: exit 4.
    Fail,
}

impl EntryOutcome {
    /// `pass`, `fail`, `no-path` or `error`.
    pub fn as_str(self) -> &'static str {
        match self {
            EntryOutcome::Pass => "pass",
            EntryOutcome::Fail => "fail",
            EntryOutcome::NoPath => "no-path",
            EntryOutcome::Error => "error",
        }
    }

    /// The exit code `verify` would end with: 0, 1, 3, 4.
    pub fn exit_code(self) -> u8 {
        match self {
            EntryOutcome::Pass => 0,
            EntryOutcome::Error => 1,
            EntryOutcome::NoPath => 3,
            EntryOutcome::Fail => 4,
        }
    }
}

/// One entry's result.
#[derive(Debug, Clone, PartialEq)]
pub struct EntryResult {
    /// 0-based manifest index.
    pub index: usize,
    /// The entry's name.
    pub name: String,
    /// `scene` as written in the manifest.
    pub scene: String,
    /// `plan` as written in the manifest.
    pub plan: String,
    /// How it ended.
    pub outcome: EntryOutcome,
    /// `kinematic` or `servo`.
    pub mode: &'static str,
    /// Required clearance (m); `None` for an error.
    pub required_clearance_m: Option<f64>,
    /// Smallest sampled clearance (m), when measured.
    pub sampled_min_m: Option<f64>,
    /// Certified lower bound on the clearance (m), when certified.
    pub certified_min_m: Option<f64>,
    /// The first failure line (the first failed case's), or the error message.
    pub first_failure: Option<String>,
    /// The verdict line (`PASS (...)`, `FAIL: ...`, `ERROR: ...`).
    pub verdict: String,
    /// The `JUnit` cases, as `verify --junit` makes them (or one error case).
    pub cases: Vec<BatchCase>,
}

impl EntryResult {
    /// A finished replay; `verdict` is `verify`'s last summary line.
    pub fn verified(entry: &Entry, scene: &Scene, report: &VerifyReport, verdict: &str) -> Self {
        let junit = Junit::new(scene, report);
        let cases: Vec<BatchCase> = junit
            .cases
            .iter()
            .map(|c| BatchCase {
                name: c.name.to_string(),
                result: c
                    .failure
                    .clone()
                    .map_or(CaseResult::Pass, CaseResult::Failure),
            })
            .collect();
        let s = &report.summary;
        Self {
            index: entry.index,
            name: entry.name.clone(),
            scene: entry.scene.clone(),
            plan: entry.plan.clone(),
            outcome: if report.passed() {
                EntryOutcome::Pass
            } else {
                EntryOutcome::Fail
            },
            mode: report.mode.as_str(),
            required_clearance_m: Some(report.required_clearance_m),
            sampled_min_m: s.min_clearance.as_ref().map(|c| c.clearance.distance_m),
            certified_min_m: s.certified_min.as_ref().map(|b| b.lower_bound_m),
            first_failure: junit.cases.iter().find_map(|c| c.failure.clone()),
            verdict: verdict.trim_start_matches("verdict: ").to_string(),
            cases,
        }
    }

    /// An entry that could not be verified; `message` is the whole error chain.
    pub fn error(entry: &Entry, message: String) -> Self {
        Self {
            index: entry.index,
            name: entry.name.clone(),
            scene: entry.scene.clone(),
            plan: entry.plan.clone(),
            outcome: EntryOutcome::Error,
            mode: entry.options.mode.as_str(),
            required_clearance_m: None,
            sampled_min_m: None,
            certified_min_m: None,
            verdict: format!("ERROR: {message}"),
            cases: vec![BatchCase {
                name: "input".to_string(),
                result: CaseResult::Error(message.clone()),
            }],
            first_failure: Some(message),
        }
    }

    /// The entry's `JUnit` suite: named by the entry, the manifest index, count and hash as
    /// properties (what `merge-junit` checks and sorts by), then the outcome and figures.
    pub fn suite(&self, manifest: &Manifest) -> BatchSuite {
        let figure = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
        let properties = vec![
            ("entry_index".to_string(), self.index.to_string()),
            (
                "entry_count".to_string(),
                manifest.entries.len().to_string(),
            ),
            ("manifest_sha256".to_string(), manifest.sha256.clone()),
            ("scene".to_string(), self.scene.clone()),
            ("plan".to_string(), self.plan.clone()),
            ("mode".to_string(), self.mode.to_string()),
            ("outcome".to_string(), self.outcome.as_str().to_string()),
            (
                "exit_code".to_string(),
                self.outcome.exit_code().to_string(),
            ),
            (
                "required_clearance_m".to_string(),
                figure(self.required_clearance_m),
            ),
            ("certified_min_m".to_string(), figure(self.certified_min_m)),
            ("sampled_min_m".to_string(), figure(self.sampled_min_m)),
        ];
        BatchSuite {
            name: self.name.clone(),
            properties,
            cases: self.cases.clone(),
        }
    }
}

/// The worst outcome of `results` (`Pass` when empty): 4 > 3 > 1 > 0.
pub fn worst(results: &[EntryResult]) -> EntryOutcome {
    results
        .iter()
        .map(|r| r.outcome)
        .max()
        .unwrap_or(EntryOutcome::Pass)
}

#[derive(Serialize)]
struct SummaryJson<'a> {
    manifest: String,
    manifest_sha256: &'a str,
    shard: ShardJson,
    entries: Vec<EntryJson<'a>>,
    totals: TotalsJson,
}

#[derive(Serialize)]
struct ShardJson {
    index: usize,
    count: usize,
}

#[derive(Serialize)]
struct EntryJson<'a> {
    index: usize,
    name: &'a str,
    scene: &'a str,
    plan: &'a str,
    shard: usize,
    mode: &'a str,
    outcome: &'a str,
    exit_code: u8,
    required_clearance_m: Option<f64>,
    min_clearance_m: Option<f64>,
    certified_min_m: Option<f64>,
    first_failure: Option<&'a str>,
}

#[derive(Serialize)]
struct TotalsJson {
    manifest_entries: usize,
    run: usize,
    pass: usize,
    fail: usize,
    no_path: usize,
    error: usize,
    exit_code: u8,
}

/// The `--json` summary: the manifest, the shard, one object per entry run (manifest order;
/// `min_clearance_m` is the sampled minimum) and the totals, as pretty JSON with a final
/// newline. Byte-identical for any thread count: no times.
pub fn summary_json(
    manifest: &Manifest,
    shard: Shard,
    results: &[EntryResult],
) -> serde_json::Result<Vec<u8>> {
    let n = |o: EntryOutcome| results.iter().filter(|r| r.outcome == o).count();
    let doc = SummaryJson {
        manifest: manifest.path.display().to_string(),
        manifest_sha256: &manifest.sha256,
        shard: ShardJson {
            index: shard.index,
            count: shard.count,
        },
        entries: results
            .iter()
            .map(|r| EntryJson {
                index: r.index,
                name: &r.name,
                scene: &r.scene,
                plan: &r.plan,
                shard: r.index % shard.count,
                mode: r.mode,
                outcome: r.outcome.as_str(),
                exit_code: r.outcome.exit_code(),
                required_clearance_m: r.required_clearance_m,
                min_clearance_m: r.sampled_min_m,
                certified_min_m: r.certified_min_m,
                first_failure: r.first_failure.as_deref(),
            })
            .collect(),
        totals: TotalsJson {
            manifest_entries: manifest.entries.len(),
            run: results.len(),
            pass: n(EntryOutcome::Pass),
            fail: n(EntryOutcome::Fail),
            no_path: n(EntryOutcome::NoPath),
            error: n(EntryOutcome::Error),
            exit_code: worst(results).exit_code(),
        },
    };
    let mut bytes = serde_json::to_vec_pretty(&doc)?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// The stdout text: a header, one line per entry run (all of them, or with `quiet` only those
/// that did not pass) and the totals line, which is always last.
pub fn render_batch(
    manifest: &Manifest,
    shard: Shard,
    results: &[EntryResult],
    quiet: bool,
) -> String {
    let mut out = String::new();
    if !quiet {
        out.push_str(&format!(
            "verify-batch {}: shard {shard}, {} of {} entries\n",
            manifest.path.display(),
            results.len(),
            manifest.entries.len()
        ));
    }
    for r in results {
        if !quiet || r.outcome != EntryOutcome::Pass {
            out.push_str(&format!("  [{}] {}: {}\n", r.index, r.name, r.verdict));
        }
    }
    let n = |o: EntryOutcome| results.iter().filter(|r| r.outcome == o).count();
    out.push_str(&format!(
        "batch: {} run, {} pass, {} fail, {} error; exit {}\n",
        results.len(),
        n(EntryOutcome::Pass),
        n(EntryOutcome::Fail) + n(EntryOutcome::NoPath),
        n(EntryOutcome::Error),
        worst(results).exit_code()
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_outcome_orders_4_above_3_above_1_above_0() {
        use EntryOutcome::*;
        let codes: Vec<u8> = [Pass, Error, NoPath, Fail]
            .iter()
            .map(|o| o.exit_code())
            .collect();
        assert_eq!(codes, [0, 1, 3, 4]);
        // Every pair: the larger exit code wins.
        for a in [Pass, Error, NoPath, Fail] {
            for b in [Pass, Error, NoPath, Fail] {
                assert_eq!(a.max(b).exit_code(), a.exit_code().max(b.exit_code()));
            }
        }
    }
}
