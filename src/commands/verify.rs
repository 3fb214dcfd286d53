//! `workcell verify SCENE --plan PLAN.json`: replays the plan in Rapier, prints a readable
//! summary (pure `render_verify`) and, on request, a JSON report. Exit 0 pass, 4 failed.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context as _;

use crate::cli::{ReplayArgs, VerifyArgs};
use crate::record::plan::PlanFile;
use crate::record::write_atomically;
use crate::scene::Scene;
use crate::sim::{self, ContactEvent, FirstFailure, ReplayOptions, TimedClearance, VerifyReport};

use super::Outcome;

pub fn run(args: &VerifyArgs) -> anyhow::Result<Outcome> {
    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    verify(&scene, &args.plan, &args.replay, args.quiet)
}

/// Reads a plan file (no checks against a scene yet).
pub fn read_plan(path: &Path) -> anyhow::Result<PlanFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the plan {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("not a workcell plan: {}", path.display()))
}

/// The replay options the command line asks for.
pub fn options(args: &ReplayArgs) -> ReplayOptions {
    ReplayOptions {
        mode: args.mode.into(),
        dt_s: args.dt,
        min_clearance_m: args.min_clearance_mm.map(|mm| mm * 1e-3),
        max_steps: args.max_steps,
        ..ReplayOptions::default()
    }
}

/// Refuses, before the trace or the Rapier world is allocated, a replay whose step count or
/// in-memory records exceed their limits; returns the replay's duration (s). A bad `--dt` is
/// left to the replay, which names it.
fn replay_budget(
    scene: &Scene,
    plan: &PlanFile,
    plan_path: &Path,
    args: &ReplayArgs,
) -> anyhow::Result<f64> {
    let context = || format!("cannot verify the plan {}", plan_path.display());
    // The trajectory indexes the plan by the scene's arms and joints: validate first.
    sim::validate_plan(scene, plan).with_context(context)?;
    let duration_s = sim::Trajectory::new(scene, plan).duration_s();
    if args.dt.is_finite() && args.dt > 0.0 {
        let estimate = sim::ReplayEstimate::new(scene, duration_s, args.dt);
        estimate
            .check_steps(args.max_steps)
            .and_then(|()| {
                estimate.check_records(args.mcap.is_some(), args.plot.is_some(), args.max_trace_mb)
            })
            .with_context(context)?;
    }
    Ok(duration_s)
}

/// Verifies the plan at `plan_path` against `scene`; shared by `verify` and `run`.
pub fn verify(
    scene: &Scene,
    plan_path: &Path,
    args: &ReplayArgs,
    quiet: bool,
) -> anyhow::Result<Outcome> {
    let plan = read_plan(plan_path)?;
    let duration_s = replay_budget(scene, &plan, plan_path, args)?;
    let started = std::time::Instant::now();
    let mut trace = match &args.mcap {
        Some(_) => Some(sim::McapTrace::new(scene)?),
        None => None,
    };
    // Clearance histories for `--plot`: per pair class and arm, the smallest distance of each
    // sample. A BTreeMap keeps the series in a fixed order.
    let mut histories: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    let want_plot = args.plot.is_some();
    // A progress bar on stderr for replays that run longer than a second (not with --quiet or
    // when stderr is not a terminal).
    let show_progress = !quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let total_s = duration_s;
    let mut last_drawn = std::time::Duration::ZERO;
    let mut drawn = false;
    let report = sim::replay_with(scene, &plan, &options(args), &mut |view| {
        let wall = started.elapsed();
        if show_progress
            && wall > std::time::Duration::from_secs(1)
            && wall - last_drawn > std::time::Duration::from_millis(100)
        {
            const WIDTH: usize = 30;
            let fraction = (view.time_s / total_s.max(1e-9)).clamp(0.0, 1.0);
            let filled = (fraction * WIDTH as f64) as usize;
            eprint!(
                "\rreplay [{}{}] {:>3.0}%  {:.2}/{:.2} s",
                "#".repeat(filled),
                " ".repeat(WIDTH - filled),
                fraction * 100.0,
                view.time_s,
                total_s
            );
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
        eprintln!();
    }
    let elapsed = started.elapsed();
    if let (Some(path), Some(trace)) = (&args.mcap, trace) {
        let bytes = trace.finish(&report, &plan.scene.sha256)?;
        write_atomically(path, &bytes)
            .with_context(|| format!("cannot write the mcap trace {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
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
        write_atomically(path, svg.as_bytes())
            .with_context(|| format!("cannot write the plot {}", path.display()))?;
    }
    let text = render_verify(scene, plan_path, &report);
    if quiet {
        if let Some(last) = text.lines().last() {
            println!("{last}");
        }
    } else {
        print!("{text}");
        eprintln!(
            "replay took {:.0} ms ({:.0}x real time)",
            elapsed.as_secs_f64() * 1e3,
            report.duration_s / elapsed.as_secs_f64().max(1e-9)
        );
    }
    if let Some(path) = &args.junit {
        write_atomically(path, render_junit(scene, &report).as_bytes())
            .with_context(|| format!("cannot write the JUnit file {}", path.display()))?;
    }
    if let Some(path) = &args.report {
        let mut json = serde_json::to_string_pretty(&report_json(scene, &plan, &report))?;
        json.push('\n');
        write_atomically(path, json.as_bytes())
            .with_context(|| format!("cannot write the report to {}", path.display()))?;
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
        for (what, c) in [
            ("min clearance to other arms", &arm.min_arm),
            ("min clearance to obstacles", &arm.min_obstacle),
            ("min self clearance", &arm.min_self),
        ] {
            let _ = writeln!(out, "    {}", clearance_line(report, what, c));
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
    let verdict = match &s.first_failure {
        None => format!(
            "verdict: PASS (zero contacts; min clearance {} >= required {})",
            s.min_clearance
                .as_ref()
                .map_or("n/a".to_string(), |c| mm(c.clearance.distance_m)),
            mm(report.required_clearance_m)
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
pub fn report_json(scene: &Scene, plan: &PlanFile, report: &VerifyReport) -> serde_json::Value {
    let s = &report.summary;
    let first = s.first_failure.as_ref().map(|f| {
        let kind = match f {
            FirstFailure::Contact(_) => "contact",
            FirstFailure::Clearance { .. } => "clearance",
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
            "max_joint_error_rad": a.max_joint_error_rad,
            "max_tool_error_m": a.max_tool_error_m,
        })).collect::<Vec<_>>(),
        "min_clearance": timed_json(&s.min_clearance),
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
            s.first_violation.as_ref().map(|t| {
                failure_text(
                    report,
                    &FirstFailure::Clearance {
                        at: t.clone(),
                        required_m: report.required_clearance_m,
                    },
                )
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
