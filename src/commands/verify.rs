//! `workcell verify SCENE --plan PLAN.json`: replays the plan in Rapier, prints a readable
//! summary (pure `render_verify`) and, on request, a JSON report, JUnit, MCAP and plot. Every
//! output is rendered in memory and committed (all or none) before the verdict is printed.
//! Exit 0 pass, 4 failed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::cli::{ReplayArgs, VerifyArgs};
use crate::human::Num;
use crate::plan::{Plan, PlanFile, sha256_hex};
use crate::record::output::{OutputId, OutputSet};
use crate::scene::Scene;
use crate::sim::{
    self, CertifiedBound, ContactEvent, FirstFailure, ReplayOptions, TimedClearance, VerifyReport,
};

use super::{Outcome, print_err, print_out, scene_inputs};

pub fn run(args: &VerifyArgs) -> anyhow::Result<Outcome> {
    let options = options(&args.replay)?;
    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    let plan = PlanInput::read(&args.plan)?;
    let mut inputs = scene_inputs(&scene);
    inputs.push(("--plan".to_string(), plan.path.as_path()));
    let mut outputs = OutputSet::new(&inputs);
    let ids = ReplayOutputs::add(&mut outputs, &args.replay, "--mcap")?;
    let verified = replay(&scene, &plan, &options, &ids, args.quiet)?;
    finish(verified, outputs, Vec::new(), args.quiet, false)
}

/// One plan as read: its exact bytes (what `plan.sha256` is computed over) and their parse.
#[derive(Debug, Clone)]
pub struct PlanInput {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
    /// SHA-256 of `bytes`, lower-case hex.
    pub sha256: String,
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
    if let Some(mm) = args.min_clearance_mm {
        if !(mm.is_finite() && mm >= 0.0) {
            anyhow::bail!(
                "--min-clearance-mm {}: expected a finite clearance >= 0 mm (a negative one would accept overlapping volumes)",
                Num(mm)
            );
        }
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
    pub mcap: Option<OutputId>,
    pub plot: Option<OutputId>,
    pub junit: Option<OutputId>,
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
            plot: add("--plot", &args.plot)?,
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
    pub report: VerifyReport,
    pub text: String,
    pub elapsed: std::time::Duration,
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
    let plan_path = plan_input.path.as_path();
    // Checked once here; the replay and everything after it take the checked plan.
    let plan = &Plan::from_file(plan_input.file.clone(), scene)
        .with_context(|| format!("cannot verify the plan {}", plan_path.display()))?;
    let (duration_s, options) = replay_budget(scene, plan, plan_path, options, ids)?;
    let options = &options;
    let started = std::time::Instant::now();
    let mut trace = match &ids.mcap {
        Some(_) => Some(sim::McapTrace::new(scene)?),
        None => None,
    };
    // Clearance histories for `--plot`: per pair class and arm, the smallest distance of each
    // sample. A BTreeMap keeps the series in a fixed order.
    let mut histories: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    let want_plot = ids.plot.is_some();
    // A progress bar on stderr for replays that run longer than a second (not with --quiet or
    // when stderr is not a terminal).
    let show_progress = !quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let total_s = duration_s;
    let mut last_drawn = std::time::Duration::ZERO;
    let mut drawn = false;
    let report = sim::replay_with(scene, plan, options, &mut |view| {
        let wall = started.elapsed();
        if show_progress
            && wall > std::time::Duration::from_secs(1)
            && wall - last_drawn > std::time::Duration::from_millis(100)
        {
            const WIDTH: usize = 30;
            let fraction = (view.time_s / total_s.max(1e-9)).clamp(0.0, 1.0);
            let filled = (fraction * WIDTH as f64) as usize;
            print_err(&format!(
                "\rreplay [{}{}] {:>3.0}%  {:.2}/{:.2} s",
                "#".repeat(filled),
                " ".repeat(WIDTH - filled),
                fraction * 100.0,
                view.time_s,
                total_s
            ));
            last_drawn = wall;
            drawn = true;
        }
        if let Some(t) = trace.as_mut() {
            t.sample(&view);
        }
        if want_plot {
            let mut mins: std::collections::BTreeMap<String, f64> = Default::default();
            for c in &view.clearances.channels {
                let key = match c.class {
                    sim::PairClass::ArmArm => "arm-arm".to_string(),
                    sim::PairClass::ArmObstacle => {
                        format!("{} to obstacles", scene.arms[c.arm_a].name)
                    }
                    sim::PairClass::ArmSelf => format!("{} self", scene.arms[c.arm_a].name),
                };
                let e = mins.entry(key).or_insert(f64::INFINITY);
                *e = e.min(c.distance_m);
            }
            for (k, d) in mins {
                histories.entry(k).or_default().push((view.time_s, d));
            }
        }
    })
    .with_context(|| format!("cannot verify the plan {}", plan_path.display()))?;
    if drawn {
        print_err("\n");
    }
    let elapsed = started.elapsed();
    let mut files = Vec::new();
    if let (Some(id), Some(trace)) = (ids.mcap, trace) {
        files.push((
            id,
            trace.finish(&report, &plan.scene().sha256, &plan_input.sha256)?,
        ));
    }
    if let Some(id) = ids.plot {
        let series: Vec<crate::record::plot::Series> = histories
            .into_iter()
            .map(|(name, points)| crate::record::plot::Series { name, points })
            .collect();
        let title = format!(
            "clearance histories: scene `{}`, plan {}",
            scene.name,
            plan_path.display()
        );
        let svg = crate::record::plot::clearance_svg(&title, &series, report.required_clearance_m);
        files.push((id, svg.into_bytes()));
    }
    if let Some(id) = ids.junit {
        files.push((id, render_junit(scene, &report).into_bytes()));
    }
    if let Some(id) = ids.report {
        let mut json = serde_json::to_string_pretty(&report_json(
            scene,
            &plan_input.file,
            &plan_input.sha256,
            &report,
        ))?;
        json.push('\n');
        files.push((id, json.into_bytes()));
    }
    let text = render_verify(scene, plan_path, &report);
    Ok(Verified {
        report,
        text,
        elapsed,
        files,
    })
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
        let speed = if report.duration_s > 0.0 {
            format!(
                "{:.0}x real time",
                report.duration_s / elapsed.as_secs_f64().max(1e-9)
            )
        } else {
            "the plan does not move".to_string()
        };
        print_err(&format!(
            "replay took {:.0} ms ({speed})\n",
            elapsed.as_secs_f64() * 1e3
        ));
    }
    Ok(if report.passed() {
        Outcome::Success
    } else {
        Outcome::VerificationFailed
    })
}

fn mm(m: f64) -> String {
    format!("{:.3} mm", m * 1e3)
}

fn at(report: &VerifyReport, time_s: f64, tick: f64) -> String {
    format!(
        "{time_s:.4} s (tick {tick:.2}, plan time {:.4} s)",
        tick * report.plan_tick_duration_s
    )
}

fn clearance_line(report: &VerifyReport, what: &str, c: &Option<TimedClearance>) -> String {
    match c {
        None => format!("{what}: none"),
        Some(t) => format!(
            "{what} {} at {}: {} – {}",
            mm(t.clearance.distance_m),
            at(report, t.time_s, t.tick),
            t.clearance.a,
            t.clearance.b
        ),
    }
}

fn certified_text(report: &VerifyReport, b: &CertifiedBound) -> String {
    format!(
        "{} over {} .. {}: {} – {}",
        mm(b.lower_bound_m),
        at(report, b.from_s, b.from_tick),
        at(report, b.to_s, b.to_tick),
        b.a,
        b.b
    )
}

fn certified_line(
    report: &VerifyReport,
    what: &str,
    sampled: &Option<TimedClearance>,
    certified: &Option<CertifiedBound>,
) -> String {
    let sampled = clearance_line(report, what, sampled);
    match certified {
        None => sampled,
        Some(b) => format!(
            "{sampled}\n      certified lower bound {}",
            certified_text(report, b)
        ),
    }
}

fn contact_text(report: &VerifyReport, c: &ContactEvent) -> String {
    format!(
        "{} contact at {} between {} ({}) and {} ({}), depth {}",
        c.class.as_str(),
        at(report, c.time_s, c.tick),
        c.link_a,
        c.a,
        c.link_b,
        c.b,
        mm(c.depth_m)
    )
}

/// The readable summary; the last line is the verdict. Pure and deterministic (no wall-clock).
pub fn render_verify(scene: &Scene, plan_path: &Path, report: &VerifyReport) -> String {
    let s = &report.summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "verify `{}` ({}) with plan {}: {} replay, dt {:.3} ms, {} physics steps ({} subdivided) over {:.4} s; plan {} ticks of {:.4} s",
        scene.name,
        scene.path.display(),
        plan_path.display(),
        report.mode.as_str(),
        report.dt_s * 1e3,
        report.physics_steps,
        report.subdivided_steps,
        report.duration_s,
        report.plan_ticks,
        report.plan_tick_duration_s
    );
    for (arm, steps) in s.arms.iter().zip(&report.arm_steps) {
        let _ = writeln!(
            out,
            "  {}: {} plan steps, {} contact(s)",
            arm.name, steps, arm.contacts
        );
        for (what, c, b) in [
            (
                "min clearance to other arms",
                &arm.min_arm,
                &arm.certified_arm,
            ),
            (
                "min clearance to obstacles",
                &arm.min_obstacle,
                &arm.certified_obstacle,
            ),
            ("min self clearance", &arm.min_self, &arm.certified_self),
        ] {
            let _ = writeln!(out, "    {}", certified_line(report, what, c, b));
        }
        if report.mode == sim::Mode::Servo {
            let _ = writeln!(
                out,
                "    tracking: max joint error {:.3} mrad, max tool deviation {}",
                arm.max_joint_error_rad * 1e3,
                mm(arm.max_tool_error_m)
            );
        }
    }
    let _ = writeln!(
        out,
        "  model residual (Rapier poses vs our FK of the plan): clearance {:.3e} m, link origins {:.3e} m{}",
        s.max_clearance_residual_m,
        s.max_pose_residual_m,
        if report.mode == sim::Mode::Kinematic {
            format!(" (tolerance {:.0e} m)", sim::MODEL_MISMATCH_TOLERANCE_M)
        } else {
            " (servo: tracking, not a mismatch)".to_string()
        }
    );
    let _ = writeln!(
        out,
        "  Rapier self-contacts: {}",
        if report.rapier_self_contacts {
            "on for the checked link pairs"
        } else {
            "off (self judged by SSV distances only)"
        }
    );
    if s.contacts.is_empty() {
        let _ = writeln!(out, "  Rapier contacts: none");
    } else {
        let _ = writeln!(
            out,
            "  Rapier contacts: {} touching interval(s), {} sample(s) with contact; first {}:",
            s.contacts.len(),
            s.contact_samples,
            s.contacts.len().min(5)
        );
        for c in s.contacts.iter().take(5) {
            let _ = writeln!(out, "    {}", contact_text(report, c));
        }
    }
    let _ = writeln!(
        out,
        "  continuous-time certificate (linear joint interpolation between ticks): {} clearance evaluations, {} bisections",
        s.certification_evaluations, s.certification_bisections
    );
    let verdict = match &s.first_failure {
        None => format!(
            "verdict: PASS (zero contacts; certified min clearance {} >= required {}; sampled min {})",
            s.certified_min
                .as_ref()
                .map_or("n/a (nothing to compare)".to_string(), |c| mm(
                    c.lower_bound_m
                )),
            mm(report.required_clearance_m),
            s.min_clearance
                .as_ref()
                .map_or("n/a".to_string(), |c| mm(c.clearance.distance_m)),
        ),
        Some(f) => format!("verdict: FAIL: {}", failure_text(report, f)),
    };
    let _ = writeln!(out, "{verdict}");
    out
}

/// One line naming the first failure: time, pair, distance or depth.
pub fn failure_text(report: &VerifyReport, f: &FirstFailure) -> String {
    match f {
        FirstFailure::Contact(c) => contact_text(report, c),
        FirstFailure::Clearance { at: t, required_m } => format!(
            "{} clearance {} below the required {} at {} between {} ({}) and {} ({})",
            t.clearance.class.as_str(),
            mm(t.clearance.distance_m),
            mm(*required_m),
            at(report, t.time_s, t.tick),
            t.clearance.link_a,
            t.clearance.a,
            t.clearance.link_b,
            t.clearance.b
        ),
        FirstFailure::Uncertified { bound, required_m } => format!(
            "{} clearance cannot be certified >= the required {}: lower bound {} (undecided after the subdivision limit; no configuration below it was found)",
            bound.class.as_str(),
            mm(*required_m),
            certified_text(report, bound)
        ),
        FirstFailure::ModelMismatch {
            time_s,
            tick,
            residual_m,
        } => format!(
            "model mismatch at {}: Rapier's poses differ from our kinematics by {residual_m:.3e} m (tolerance {:.0e} m)",
            at(report, *time_s, *tick),
            sim::MODEL_MISMATCH_TOLERANCE_M
        ),
        FirstFailure::Tracking {
            time_s,
            tick,
            arm,
            joint_error_rad,
            tool_error_m,
        } => format!(
            "servo tracking of arm `{arm}` out of tolerance at {}: joint error {:.3} mrad, tool deviation {}",
            at(report, *time_s, *tick),
            joint_error_rad * 1e3,
            mm(*tool_error_m)
        ),
    }
}

fn timed_json(c: &Option<TimedClearance>) -> serde_json::Value {
    match c {
        None => serde_json::Value::Null,
        Some(t) => serde_json::json!({
            "time_s": t.time_s,
            "tick": t.tick,
            "class": t.clearance.class.as_str(),
            "a": &*t.clearance.a,
            "b": &*t.clearance.b,
            "link_a": &*t.clearance.link_a,
            "link_b": &*t.clearance.link_b,
            "distance_m": t.clearance.distance_m,
            "witness_a": crate::record::json::p3(&t.clearance.witness_a),
            "witness_b": crate::record::json::p3(&t.clearance.witness_b),
        }),
    }
}

fn certified_json(b: &Option<CertifiedBound>) -> serde_json::Value {
    match b {
        None => serde_json::Value::Null,
        Some(b) => serde_json::json!({
            "class": b.class.as_str(),
            "lower_bound_m": b.lower_bound_m,
            "from_tick": b.from_tick,
            "to_tick": b.to_tick,
            "from_s": b.from_s,
            "to_s": b.to_s,
            "a": &*b.a,
            "b": &*b.b,
        }),
    }
}

fn contact_json(c: &ContactEvent) -> serde_json::Value {
    serde_json::json!({
        "time_s": c.time_s,
        "tick": c.tick,
        "class": c.class.as_str(),
        "a": c.a,
        "b": c.b,
        "link_a": c.link_a,
        "link_b": c.link_b,
        "depth_m": c.depth_m,
        "point": crate::record::json::p3(&c.point_in_world),
    })
}

/// The `--report` document. Deterministic: no wall-clock times.
pub fn report_json(
    scene: &Scene,
    plan: &PlanFile,
    plan_sha256: &str,
    report: &VerifyReport,
) -> serde_json::Value {
    let s = &report.summary;
    let first = s.first_failure.as_ref().map(|f| {
        let kind = match f {
            FirstFailure::Contact(_) => "contact",
            FirstFailure::Clearance { .. } => "clearance",
            FirstFailure::Uncertified { .. } => "uncertified",
            FirstFailure::ModelMismatch { .. } => "model_mismatch",
            FirstFailure::Tracking { .. } => "tracking",
        };
        serde_json::json!({
            "kind": kind,
            "time_s": f.time_s(),
            "message": failure_text(report, f),
        })
    });
    serde_json::json!({
        "format": "workcell-verify/1",
        "scene": { "name": scene.name, "sha256": plan.scene.sha256 },
        "plan": { "sha256": plan_sha256 },
        "mode": report.mode.as_str(),
        "dt_s": report.dt_s,
        "duration_s": report.duration_s,
        "plan_ticks": report.plan_ticks,
        "plan_tick_duration_s": report.plan_tick_duration_s,
        "physics_steps": report.physics_steps,
        "subdivided_steps": report.subdivided_steps,
        "samples": s.samples,
        "required_clearance_m": report.required_clearance_m,
        "rapier_self_contacts": report.rapier_self_contacts,
        "max_clearance_residual_m": s.max_clearance_residual_m,
        "max_pose_residual_m": s.max_pose_residual_m,
        "arms": s.arms.iter().zip(&report.arm_steps).map(|(a, steps)| serde_json::json!({
            "name": a.name,
            "plan_steps": steps,
            "contacts": a.contacts,
            "min_arm": timed_json(&a.min_arm),
            "min_obstacle": timed_json(&a.min_obstacle),
            "min_self": timed_json(&a.min_self),
            "certified_arm": certified_json(&a.certified_arm),
            "certified_obstacle": certified_json(&a.certified_obstacle),
            "certified_self": certified_json(&a.certified_self),
            "max_joint_error_rad": a.max_joint_error_rad,
            "max_tool_error_m": a.max_tool_error_m,
        })).collect::<Vec<_>>(),
        "min_clearance": timed_json(&s.min_clearance),
        "certified_min": certified_json(&s.certified_min),
        "certification": {
            "interpolation": "linear in joint space between ticks",
            "evaluations": s.certification_evaluations,
            "bisections": s.certification_bisections,
        },
        "contact_samples": s.contact_samples,
        "contacts": s.contacts.iter().map(contact_json).collect::<Vec<_>>(),
        "passed": report.passed(),
        "first_failure": first,
    })
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A JUnit XML document with one test case per check. Pure and deterministic (no times).
pub fn render_junit(scene: &Scene, report: &VerifyReport) -> String {
    let s = &report.summary;
    let model_name = match report.mode {
        sim::Mode::Kinematic => "model_residual",
        sim::Mode::Servo => "servo_tracking",
    };
    let cases: [(&str, Option<String>); 3] = [
        (
            "rapier_contacts",
            s.contacts.first().map(|c| contact_text(report, c)),
        ),
        (
            "ssv_clearance",
            s.first_violation
                .as_ref()
                .map(|t| {
                    failure_text(
                        report,
                        &FirstFailure::Clearance {
                            at: t.clone(),
                            required_m: report.required_clearance_m,
                        },
                    )
                })
                .or_else(|| {
                    s.first_uncertified.as_ref().map(|b| {
                        failure_text(
                            report,
                            &FirstFailure::Uncertified {
                                bound: b.clone(),
                                required_m: report.required_clearance_m,
                            },
                        )
                    })
                }),
        ),
        (
            model_name,
            s.first_model_failure
                .as_ref()
                .map(|f| failure_text(report, f)),
        ),
    ];
    let failures = cases.iter().filter(|c| c.1.is_some()).count();
    let suite = xml_escape(&format!(
        "workcell verify {} ({})",
        scene.name,
        report.mode.as_str()
    ));
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<testsuites name="{suite}" tests="3" failures="{failures}">"#
    );
    let _ = writeln!(
        out,
        r#"  <testsuite name="{suite}" tests="3" failures="{failures}">"#
    );
    // The same certified and sampled figures as the summary, the report and the MCAP metadata.
    let figure = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
    let _ = writeln!(out, "    <properties>");
    for (name, value) in [
        (
            "required_clearance_m",
            report.required_clearance_m.to_string(),
        ),
        (
            "certified_min_m",
            figure(s.certified_min.as_ref().map(|b| b.lower_bound_m)),
        ),
        (
            "sampled_min_m",
            figure(s.min_clearance.as_ref().map(|c| c.clearance.distance_m)),
        ),
    ] {
        let _ = writeln!(
            out,
            r#"      <property name="{name}" value="{}"/>"#,
            xml_escape(&value)
        );
    }
    let _ = writeln!(out, "    </properties>");
    for (name, failure) in &cases {
        match failure {
            None => {
                let _ = writeln!(out, r#"    <testcase classname="{suite}" name="{name}"/>"#);
            }
            Some(message) => {
                let m = xml_escape(message);
                let _ = writeln!(out, r#"    <testcase classname="{suite}" name="{name}">"#);
                let _ = writeln!(out, r#"      <failure message="{m}">{m}</failure>"#);
                let _ = writeln!(out, "    </testcase>");
            }
        }
    }
    let _ = writeln!(out, "  </testsuite>");
    let _ = writeln!(out, "</testsuites>");
    out
}
