//! The human text of a replay: the `verify` summary, whose last line is the verdict, and the
//! one-line description of a failure that the summary, the report and the `JUnit` share. Pure
//! functions of a [`VerifyReport`]; no wall-clock times. Computing the verdict is `sim`.

use std::fmt::Write as _;
use std::path::Path;

use crate::scene::Scene;
use crate::sim::{self, CertifiedBound, ContactEvent, FirstFailure, TimedClearance, VerifyReport};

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

/// One line naming a Rapier contact: class, time, the two links and shapes, depth.
pub fn render_contact(report: &VerifyReport, c: &ContactEvent) -> String {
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
        render_arm(&mut out, report, arm, *steps);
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
            let _ = writeln!(out, "    {}", render_contact(report, c));
        }
    }
    let _ = writeln!(
        out,
        "  continuous-time certificate (linear joint interpolation between ticks): {} clearance evaluations, {} bisections",
        s.certification_evaluations, s.certification_bisections
    );
    let verdict = render_verdict(report);
    let _ = writeln!(out, "{verdict}");
    out
}

/// One arm's lines: contacts, the three clearance classes (sampled and certified), tracking.
fn render_arm(out: &mut String, report: &VerifyReport, arm: &sim::ArmSummary, steps: usize) {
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

/// The verdict line: PASS with the certified and sampled minimum, or FAIL with the first failure.
fn render_verdict(report: &VerifyReport) -> String {
    let s = &report.summary;
    match &s.first_failure {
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
        Some(f) => format!("verdict: FAIL: {}", render_failure(report, f)),
    }
}

/// One line naming the first failure: time, pair, distance or depth.
pub fn render_failure(report: &VerifyReport, f: &FirstFailure) -> String {
    match f {
        FirstFailure::Contact(c) => render_contact(report, c),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::fixtures;

    /// The summary of [`fixtures::pass_report`], worked out by hand from its round numbers.
    fn pass_text(scene: &Scene) -> String {
        format!(
            "verify `paper_workcell` ({}) with plan p.json: kinematic replay, dt 10.000 ms, 200 physics steps (3 subdivided) over 2.0000 s; plan 21 ticks of 0.1000 s
  R1: 20 plan steps, 0 contact(s)
    min clearance to other arms 30.000 mm at 1.0000 s (tick 10.00, plan time 1.0000 s): R1/tool – R2/upper
      certified lower bound 25.000 mm over 1.0000 s (tick 10.00, plan time 1.0000 s) .. 1.5000 s (tick 15.00, plan time 1.5000 s): R1/tool – R2/upper
    min clearance to obstacles: none
    min self clearance: none
  model residual (Rapier poses vs our FK of the plan): clearance 0.000e0 m, link origins 0.000e0 m (tolerance 1e-5 m)
  Rapier self-contacts: off (self judged by SSV distances only)
  Rapier contacts: none
  continuous-time certificate (linear joint interpolation between ticks): 7 clearance evaluations, 2 bisections
verdict: PASS (zero contacts; certified min clearance 25.000 mm >= required 20.000 mm; sampled min 30.000 mm)
",
            scene.path.display()
        )
    }

    #[test]
    fn a_pass_summary_names_every_figure_and_ends_with_the_verdict() {
        let scene = fixtures::scene();
        let got = render_verify(&scene, Path::new("p.json"), &fixtures::pass_report());
        assert_eq!(got, pass_text(&scene));
    }

    #[test]
    fn a_contact_fails_the_verdict_and_is_listed() {
        let scene = fixtures::scene();
        let got = render_verify(&scene, Path::new("p.json"), &fixtures::contact_report());
        let contact = "arm-obstacle contact at 1.5000 s (tick 15.00, plan time 1.5000 s) between R1/link6 (R1/tool) and box (box), depth 1.000 mm";
        let want = pass_text(&scene)
            .replace("R1: 20 plan steps, 0 contact(s)", "R1: 20 plan steps, 1 contact(s)")
            .replace(
                "  Rapier contacts: none\n",
                &format!(
                    "  Rapier contacts: 1 touching interval(s), 4 sample(s) with contact; first 1:\n    {contact}\n"
                ),
            )
            .replace(
                "verdict: PASS (zero contacts; certified min clearance 25.000 mm >= required 20.000 mm; sampled min 30.000 mm)",
                &format!("verdict: FAIL: {contact}"),
            );
        assert_eq!(got, want);
    }

    #[test]
    fn an_uncertified_piece_fails_with_its_bound_and_interval() {
        let scene = fixtures::scene();
        let got = render_verify(&scene, Path::new("p.json"), &fixtures::uncertified_report());
        let last = got.lines().last().expect("a verdict line");
        assert_eq!(
            last,
            "verdict: FAIL: arm-arm clearance cannot be certified >= the required 20.000 mm: lower bound 15.000 mm over 1.0000 s (tick 10.00, plan time 1.0000 s) .. 1.5000 s (tick 15.00, plan time 1.5000 s): R1/tool – R2/upper (undecided after the subdivision limit; no configuration below it was found)"
        );
        assert!(got.contains("\n      certified lower bound 15.000 mm over 1.0000 s"));
    }

    #[test]
    fn servo_replays_show_tracking_and_no_mismatch_tolerance() {
        let scene = fixtures::scene();
        let mut report = fixtures::pass_report();
        report.mode = sim::Mode::Servo;
        report.summary.arms[0].max_joint_error_rad = 0.0025;
        report.summary.arms[0].max_tool_error_m = 0.0004;
        let got = render_verify(&scene, Path::new("p.json"), &report);
        assert!(got.contains(": servo replay, dt 10.000 ms,"));
        assert!(got.contains(
            "\n    min self clearance: none\n    tracking: max joint error 2.500 mrad, max tool deviation 0.400 mm\n"
        ));
        assert!(got.contains("link origins 0.000e0 m (servo: tracking, not a mismatch)\n"));
    }

    #[test]
    fn every_failure_kind_has_its_own_line() {
        let report = fixtures::pass_report();
        let clearance = FirstFailure::Clearance {
            at: fixtures::timed(0.5, 0.0125),
            required_m: 0.02,
        };
        assert_eq!(
            render_failure(&report, &clearance),
            "arm-arm clearance 12.500 mm below the required 20.000 mm at 0.5000 s (tick 5.00, plan time 0.5000 s) between R1/link6 (R1/tool) and R2/link2 (R2/upper)"
        );
        let mismatch = FirstFailure::ModelMismatch {
            time_s: 0.25,
            tick: 2.5,
            residual_m: 2e-5,
        };
        assert_eq!(
            render_failure(&report, &mismatch),
            "model mismatch at 0.2500 s (tick 2.50, plan time 0.2500 s): Rapier's poses differ from our kinematics by 2.000e-5 m (tolerance 1e-5 m)"
        );
        let tracking = FirstFailure::Tracking {
            time_s: 1.0,
            tick: 10.0,
            arm: "R2".into(),
            joint_error_rad: 0.02,
            tool_error_m: 0.003,
        };
        assert_eq!(
            render_failure(&report, &tracking),
            "servo tracking of arm `R2` out of tolerance at 1.0000 s (tick 10.00, plan time 1.0000 s): joint error 20.000 mrad, tool deviation 3.000 mm"
        );
    }
}
