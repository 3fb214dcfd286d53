//! `workcell verify SCENE --plan PLAN.json`: replays the plan in Rapier, prints a readable
//! summary (`record::text::render_verify`) and, on request, a JSON report, `JUnit`, MCAP and plot
//! (formats in `record`). Every
//! output is rendered in memory and committed (all or none) before the verdict is printed.
//! Exit 0 pass, 4 failed.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::cli::{ReplayArgs, VerifyArgs};
use crate::cspace::CSpace;
use crate::human::Num;
use crate::plan::{Plan, PlanFile, sha256_hex};
use crate::record::junit::render_junit;
use crate::record::mcap::{McapTrace, TraceOptions};
use crate::record::output::{OutputId, OutputSet};
use crate::record::plot::{ClearanceHistories, PlotFormat, render_plot};
use crate::record::report::ReportJson;
use crate::record::text::render_verify;
use crate::scene::Scene;
use crate::sim::{self, ReplayOptions, VerifyReport};

use super::progress::ReplayBar;
use super::{Outcome, print_err, print_out, scene_inputs};

/// `workcell verify`: replays a plan file in Rapier and judges it.
pub fn run(args: &VerifyArgs) -> anyhow::Result<Outcome> {
    let options = options(&args.replay)?;
    let scene =
        Scene::load_with(&args.scene, &args.packages.sources()).context("cannot load the scene")?;
    super::print_fit_notices(&scene);
    let plan = PlanInput::read(&args.plan)?;
    let mut inputs = scene_inputs(&scene);
    inputs.push(("--plan".to_string(), plan.path.as_path()));
    let mut outputs = OutputSet::new(&inputs);
    let ids = ReplayOutputs::add(&mut outputs, &args.replay, "--mcap")?;
    let cspaces = if args.mcap_cspace && ids.mcap.is_some() {
        let planning = crate::cli::PlanningArgs {
            max_rounds: 1,
            threads: None,
            max_nodes: crate::cspace::DEFAULT_MAX_NODES,
            quiet: args.quiet,
            packages: args.packages.clone(),
        };
        super::build_cspaces(&scene, &planning).context("--mcap-cspace")?
    } else {
        Vec::new()
    };
    let trace = TraceSetup {
        tf_hz: args.replay.tf_hz,
        cspaces: &cspaces,
    };
    let verified = replay_with_trace(&scene, &plan, &options, &ids, args.quiet, &trace)?;
    finish(verified, outputs, Vec::new(), args.quiet, false)
}

/// One plan as read: its exact bytes (what `plan.sha256` is computed over) and their parse.
#[derive(Debug, Clone)]
pub struct PlanInput {
    /// The plan file.
    pub path: PathBuf,
    /// Its raw bytes.
    pub bytes: Vec<u8>,
    /// SHA-256 of `bytes`, lower-case hex.
    pub sha256: String,
    /// The decoded plan file.
    pub file: PlanFile,
}

impl PlanInput {
    /// Reads a plan file through the input gate (regular file, size cap, UTF-8).
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = crate::files::read_input_text(path).context("cannot read the plan")?;
        Self::from_bytes(path, text.into_bytes())
    }

    /// A plan held in memory (`run` verifies the bytes it planned, never a re-read file);
    /// `path` only names it in messages.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> anyhow::Result<Self> {
        let file = PlanFile::from_json_bytes(&bytes)
            .with_context(|| format!("not a workcell plan: {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            sha256: sha256_hex(&bytes),
            bytes,
            file,
        })
    }
}

/// Reads a plan file (no checks against a scene yet).
pub fn read_plan(path: &Path) -> anyhow::Result<PlanFile> {
    Ok(PlanInput::read(path)?.file)
}

/// The replay options the command line asks for, checked before any work.
pub fn options(args: &ReplayArgs) -> anyhow::Result<ReplayOptions> {
    if !(args.dt.is_finite() && args.dt > 0.0 && args.dt <= 0.1) {
        anyhow::bail!(
            "--dt {}: expected a physics step in (0, 0.1] s",
            Num(args.dt)
        );
    }
    if !(args.tf_hz.is_finite() && args.tf_hz >= 0.0) {
        anyhow::bail!(
            "--tf-hz {}: expected a display rate >= 0 Hz (0 writes every sample)",
            Num(args.tf_hz)
        );
    }
    if let Some(mm) = args.min_clearance_mm
        && !(mm.is_finite() && mm >= 0.0)
    {
        anyhow::bail!(
            "--min-clearance-mm {}: expected a finite clearance >= 0 mm (a negative one would accept overlapping volumes)",
            Num(mm)
        );
    }
    Ok(ReplayOptions {
        mode: args.mode.into(),
        dt_s: args.dt,
        min_clearance_m: args.min_clearance_mm.map(|mm| mm * 1e-3),
        max_steps: args.max_steps,
        ..ReplayOptions::default()
    })
}

/// The optional outputs of a replay, validated in an [`OutputSet`] before the replay starts.
#[derive(Debug, Clone, Copy)]
pub struct ReplayOutputs {
    /// `--max-trace-mb`: the most the trace and plot histories may hold in memory.
    pub max_trace_mb: u64,
    /// `--mcap` output, if asked for.
    pub mcap: Option<OutputId>,
    /// `--plot` output and its format (from the file name), if asked for.
    pub plot: Option<(OutputId, PlotFormat)>,
    /// `--junit` output, if asked for.
    pub junit: Option<OutputId>,
    /// `--report` output, if asked for.
    pub report: Option<OutputId>,
}

impl ReplayOutputs {
    /// `mcap_flag` names the trace in messages (`run` writes it by default, without `--mcap`).
    pub fn add(set: &mut OutputSet, args: &ReplayArgs, mcap_flag: &str) -> anyhow::Result<Self> {
        let mut add = |flag: &str, path: &Option<PathBuf>| -> anyhow::Result<Option<OutputId>> {
            Ok(match path {
                Some(p) => Some(set.add(flag, p)?),
                None => None,
            })
        };
        Ok(Self {
            max_trace_mb: args.max_trace_mb,
            report: add("--report", &args.report)?,
            junit: add("--junit", &args.junit)?,
            mcap: add(mcap_flag, &args.mcap)?,
            plot: add("--plot", &args.plot)?.zip(args.plot.as_deref().map(PlotFormat::for_path)),
        })
    }
}

/// Refuses, before the trace or the Rapier world is allocated, a replay whose step count or
/// in-memory records exceed their limits; returns the replay's duration (s) and the options with
/// the in-loop step cap lowered so that the records of subdivided steps also fit.
fn replay_budget(
    scene: &Scene,
    plan: &Plan,
    plan_path: &Path,
    options: &ReplayOptions,
    ids: &ReplayOutputs,
) -> anyhow::Result<(f64, ReplayOptions)> {
    let mut capped = options.clone();
    let context = || format!("cannot verify the plan {}", plan_path.display());
    let duration_s = sim::Trajectory::new(scene, plan).duration_s();
    if options.dt_s.is_finite() && options.dt_s > 0.0 {
        let estimate = sim::ReplayEstimate::new(scene, duration_s, options.dt_s);
        estimate
            .check_steps(options.max_steps)
            .and_then(|()| {
                estimate.check_records(ids.mcap.is_some(), ids.plot.is_some(), ids.max_trace_mb)
            })
            .with_context(context)?;
        if let Some(limit) =
            estimate.record_step_limit(ids.mcap.is_some(), ids.plot.is_some(), ids.max_trace_mb)
        {
            capped.max_steps = capped.max_steps.min(limit);
        }
    }
    Ok((duration_s, capped))
}

/// A finished replay: the report, the summary text and every requested output's bytes.
pub struct Verified {
    /// The replay's report.
    pub report: VerifyReport,
    /// The human summary.
    pub text: String,
    /// Wall time of the replay.
    pub elapsed: std::time::Duration,
    /// The encoded output files, by output.
    pub files: Vec<(OutputId, Vec<u8>)>,
}

/// Replays `plan` against `scene` and renders every requested output in memory; writes nothing.
/// Shared by `verify` and `run`.
pub fn replay(
    scene: &Scene,
    plan_input: &PlanInput,
    options: &ReplayOptions,
    ids: &ReplayOutputs,
    quiet: bool,
) -> anyhow::Result<Verified> {
    let trace = TraceSetup {
        tf_hz: crate::record::mcap::DEFAULT_TF_HZ,
        cspaces: &[],
    };
    replay_with_trace(scene, plan_input, options, ids, quiet, &trace)
}

/// What the MCAP trace of a replay needs besides its output id.
#[derive(Debug, Clone, Copy)]
pub struct TraceSetup<'c> {
    /// `--tf-hz`: the `/tf` display rate.
    pub tf_hz: f64,
    /// The arms' C-spaces (scene order; empty for none), drawn as `/cspace/<arm>`.
    pub cspaces: &'c [CSpace],
}

/// The process's command line for the trace's metadata: argv joined by spaces as given, except
/// that the program is named by its file name only (`workcell`), so the same command gives the
/// same trace wherever the binary lives.
fn command_line() -> String {
    std::env::args_os()
        .enumerate()
        .map(|(i, a)| {
            let program = (i == 0)
                .then(|| {
                    Path::new(&a)
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                })
                .flatten();
            program.unwrap_or_else(|| a.to_string_lossy().into_owned())
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// As [`replay`], with the trace written as `trace` says.
pub fn replay_with_trace(
    scene: &Scene,
    plan_input: &PlanInput,
    options: &ReplayOptions,
    ids: &ReplayOutputs,
    quiet: bool,
    trace: &TraceSetup<'_>,
) -> anyhow::Result<Verified> {
    let plan_path = plan_input.path.as_path();
    // Checked once here; the replay and everything after it take the checked plan.
    let plan = &Plan::from_file(plan_input.file.clone(), scene)
        .with_context(|| format!("cannot verify the plan {}", plan_path.display()))?;
    let (duration_s, options) = replay_budget(scene, plan, plan_path, options, ids)?;
    // A progress bar on stderr for replays that run longer than a second (not with --quiet or
    // when stderr is not a terminal).
    let show_progress = !quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = ReplayBar::new(show_progress, duration_s);
    let mut recorders = Recorders::new(scene, ids, bar, trace)?;
    // The replay's time: the simulation, monitor, certificate and the trace's per-sample
    // records. The trace's t = 0 records (scene entities and the C-space clouds, written by
    // `Recorders::new`) and the outputs after it are not part of it.
    let started = std::time::Instant::now();
    let report = sim::replay_with(scene, plan, &options, &mut recorders)
        .with_context(|| format!("cannot verify the plan {}", plan_path.display()))?;
    recorders.bar.finish();
    let elapsed = started.elapsed();
    let files = render_outputs(scene, plan_input, ids, &report, recorders)?;
    let text = render_verify(scene, plan_path, &report);
    Ok(Verified {
        report,
        text,
        elapsed,
        files,
    })
}

/// Everything that observes the replay: the progress bar and, when asked for, the MCAP trace
/// and the plot's clearance histories.
struct Recorders<'a> {
    bar: ReplayBar,
    trace: Option<McapTrace<'a>>,
    histories: Option<ClearanceHistories<'a>>,
}

impl<'a> Recorders<'a> {
    fn new(
        scene: &'a Scene,
        ids: &ReplayOutputs,
        bar: ReplayBar,
        setup: &TraceSetup<'_>,
    ) -> anyhow::Result<Self> {
        let trace = TraceOptions {
            tf_hz: setup.tf_hz,
            command_line: command_line(),
        };
        Ok(Recorders {
            bar,
            trace: match ids.mcap {
                Some(_) => Some(McapTrace::new(scene, trace, setup.cspaces)?),
                None => None,
            },
            histories: ids.plot.map(|_| ClearanceHistories::new(scene)),
        })
    }
}

impl sim::ReplayObserver for Recorders<'_> {
    fn sample(&mut self, view: &sim::SampleView<'_>) {
        self.bar.sample(view);
        if let Some(t) = self.trace.as_mut() {
            t.sample(view);
        }
        if let Some(h) = self.histories.as_mut() {
            h.sample(view);
        }
    }
}

/// The bytes of every requested output file of a finished replay, in the order trace, plot,
/// `JUnit`, report.
fn render_outputs(
    scene: &Scene,
    plan_input: &PlanInput,
    ids: &ReplayOutputs,
    report: &VerifyReport,
    recorders: Recorders<'_>,
) -> anyhow::Result<Vec<(OutputId, Vec<u8>)>> {
    let scene_sha256 = &plan_input.file.scene.sha256;
    let mut files = Vec::new();
    if let (Some(id), Some(trace)) = (ids.mcap, recorders.trace) {
        files.push((id, trace.finish(report, scene_sha256, &plan_input.sha256)?));
    }
    if let (Some((id, format)), Some(histories)) = (ids.plot, recorders.histories) {
        let title = format!(
            "clearance: scene `{}`, plan {}",
            scene.name,
            plan_input.path.display()
        );
        let image = render_plot(format, &title, &histories.into_series(), report)
            .context("cannot render the --plot image")?;
        files.push((id, image));
    }
    if let Some(id) = ids.junit {
        files.push((id, render_junit(scene, report).into_bytes()));
    }
    if let Some(id) = ids.report {
        let json = ReportJson::new(scene, scene_sha256, &plan_input.sha256, report);
        files.push((id, json.to_bytes()?));
    }
    Ok(files)
}

/// The stderr line after a replay: its wall-clock time and speed against the motion's
/// `duration_s` (not compared by the golden test, which masks wall-clock figures).
pub fn render_replay_time(duration_s: f64, elapsed: std::time::Duration) -> String {
    let speed = if duration_s > 0.0 {
        format!(
            "{:.0}x real time",
            duration_s / elapsed.as_secs_f64().max(1e-9)
        )
    } else {
        "the plan does not move".to_string()
    };
    format!(
        "replay took {:.0} ms ({speed})\n",
        elapsed.as_secs_f64() * 1e3
    )
}

/// Commits `verified`'s files together with `extra` (the plan, for `run`), then prints the
/// summary and verdict: a verdict is never printed for outputs that were not written. With
/// `list_written`, first names every file written (the verdict is known by then and stays the
/// last line).
pub fn finish(
    verified: Verified,
    outputs: OutputSet,
    extra: Vec<(OutputId, Vec<u8>)>,
    quiet: bool,
    list_written: bool,
) -> anyhow::Result<Outcome> {
    let Verified {
        report,
        text,
        elapsed,
        mut files,
    } = verified;
    files.extend(extra);
    let written = outputs.commit(files)?;
    // The files first: the verdict stays the last line of stdout, as scripts read it.
    if list_written {
        for path in &written {
            print_out(&format!("wrote {}\n", path.display()))?;
        }
    }
    if quiet {
        if let Some(last) = text.lines().last() {
            print_out(&format!("{last}\n"))?;
        }
    } else {
        print_out(&text)?;
        print_err(&render_replay_time(report.duration_s, elapsed));
    }
    Ok(if report.passed() {
        Outcome::Success
    } else {
        Outcome::VerificationFailed
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_replay_time_line_names_the_speed() {
        let quarter = std::time::Duration::from_millis(250);
        assert_eq!(
            render_replay_time(4.0, quarter),
            "replay took 250 ms (16x real time)\n"
        );
        assert_eq!(
            render_replay_time(0.0, quarter),
            "replay took 250 ms (the plan does not move)\n"
        );
    }
}
