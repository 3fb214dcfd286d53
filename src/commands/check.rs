//! `workcell check SCENE`: validate a scene and report what a planner would start from.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;

use crate::cli::CheckArgs;
use crate::collision::{EndpointReport, PairClearance, Problem};
use crate::record::json::check_json;
use crate::scene::{DEFAULT_SCENE, Scene};

use super::Outcome;

/// `workcell check`: validates a scene and reports its clearances and readiness.
pub fn run(args: &CheckArgs) -> anyhow::Result<Outcome> {
    let path = args
        .scene
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_SCENE));
    let scene =
        Scene::load_with(&path, &args.packages.sources()).context("cannot load the scene")?;
    super::print_fit_notices(&scene);
    // The same function `plan` calls before it starts: "usable" means the planner can start.
    let (reports, problems) = super::readiness(&scene, args.max_nodes)?;
    if args.json {
        let doc = check_json(&scene, &reports, &problems);
        let mut text = serde_json::to_string_pretty(&doc)?;
        text.push('\n');
        super::print_out(&text)?;
    } else {
        super::print_out(&render_check(&scene, &reports, &problems))?;
    }
    if problems.is_empty() {
        Ok(Outcome::Success)
    } else {
        for p in &problems {
            super::print_err(&format!("error: {p} ({})\n", scene.path.display()));
        }
        Ok(Outcome::Unusable)
    }
}

fn mm3(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{:.1}", x * 1e3)).collect();
    format!("({})", parts.join(", "))
}

fn deg(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{:.2}", x.to_degrees())).collect();
    format!("[{}]", parts.join(", "))
}

fn pair_line(out: &mut String, scene: &Scene, label: &str, p: &PairClearance, margin_m: f64) {
    let flag = if p.distance_m < margin_m {
        "  < margin"
    } else {
        ""
    };
    let _ = writeln!(
        out,
        "    {label:<22} {:>9.1} mm  {} <-> {}{flag}",
        p.distance_m * 1e3,
        p.a.name(scene),
        p.b.name(scene)
    );
}

/// The human-readable report. Pure, so tests can compare it.
pub fn render_check(scene: &Scene, reports: &[EndpointReport], problems: &[Problem]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "scene `{}` ({})", scene.name, scene.path.display());
    let _ = writeln!(
        out,
        "safety margin {:.1} mm; {} arm(s), {} obstacle(s)",
        scene.safety_margin_m * 1e3,
        scene.arms.len(),
        scene.obstacles.len()
    );
    for arm in &scene.arms {
        render_arm(&mut out, arm);
    }
    render_obstacles(&mut out, scene);
    for r in reports {
        render_endpoint(&mut out, scene, r);
    }
    if problems.is_empty() {
        let _ = writeln!(out, "\nscene is usable");
    } else {
        let _ = writeln!(out, "\nscene is NOT usable:");
        for p in problems {
            let _ = writeln!(out, "    {p}");
        }
    }
    out
}

/// One arm: robot, base pose, joint limits and planning settings.
fn render_arm(out: &mut String, arm: &crate::scene::Arm) {
    let t = arm.world_from_base.translation.vector;
    let (r, p, y) = arm.world_from_base.rotation.euler_angles();
    let _ = writeln!(
        out,
        "\narm `{}`: robot `{}` ({}), {} DOF, base at {} mm, rpy {} deg",
        arm.name,
        arm.robot.name,
        arm.robot_path.display(),
        arm.robot.dof(),
        mm3(&[t.x, t.y, t.z]),
        deg(&[r, p, y]),
    );
    let _ = writeln!(out, "    joint      lower deg  upper deg  max deg/s");
    for j in &arm.robot.joints {
        let _ = writeln!(
            out,
            "    {:<8} {:>10.1} {:>10.1} {:>10.1}",
            j.name,
            j.lower_rad.to_degrees(),
            j.upper_rad.to_degrees(),
            j.velocity_rad_s.to_degrees()
        );
    }
    let joints: Vec<String> = arm
        .planning
        .joints
        .iter()
        .map(|j| (j + 1).to_string())
        .collect();
    let _ = writeln!(
        out,
        "    planning joints {} at {:.3} deg; singularity threshold {}",
        joints.join(","),
        arm.planning.resolution_rad.to_degrees(),
        arm.planning.singularity_threshold
    );
}

/// The obstacles with their SSV kind, radius and points.
fn render_obstacles(out: &mut String, scene: &Scene) {
    let _ = writeln!(out, "\nobstacles:");
    for o in &scene.obstacles {
        let ssv = crate::record::json::SsvJson::new(&o.name, &o.ssv);
        let pts: Vec<String> = ssv.points_m.iter().map(|p| mm3(p)).collect();
        let _ = writeln!(
            out,
            "    {:<14} {:<9} {:<5} radius {:.1} mm, points {} mm",
            o.name,
            o.kind.as_str(),
            o.ssv.kind(),
            o.ssv.radius() * 1e3,
            pts.join(" ")
        );
    }
}

/// One arm's start or goal: configuration, flange, clearances and singularity measures.
fn render_endpoint(out: &mut String, scene: &Scene, r: &EndpointReport) {
    let arm = &scene.arms[r.arm];
    let _ = writeln!(
        out,
        "\n{} {} {} deg, flange at {} mm",
        arm.name,
        r.endpoint.as_str(),
        deg(&r.posed.q),
        mm3(r.posed.kin.world_from_flange.translation.vector.as_slice()),
    );
    for c in &r.clearance.obstacles {
        pair_line(
            out,
            scene,
            &format!("obstacle {}", c.b.name(scene)),
            c,
            scene.safety_margin_m,
        );
    }
    for (c, other) in r
        .clearance
        .other_arms
        .iter()
        .zip(scene.arms.iter().enumerate().filter(|(j, _)| *j != r.arm))
    {
        let label = format!("arm {} ({})", other.1.name, r.endpoint.as_str());
        pair_line(out, scene, &label, c, scene.safety_margin_m);
    }
    if let Some(c) = &r.clearance.self_collision {
        pair_line(out, scene, "self", c, scene.safety_margin_m);
    }
    let Some(s) = &r.singularity else {
        let _ = writeln!(out, "    singularity: not available (no spherical wrist)");
        return;
    };
    let _ = writeln!(
        out,
        "    singularity: det J {:.4e}, manipulability {:.4e}, shoulder {:.3}, elbow {:.3}, wrist {:.3} -> {}",
        s.det,
        s.manipulability,
        s.shoulder,
        s.elbow,
        s.wrist,
        s.kind
            .map_or("non-singular".to_string(), |k| format!("{k} singular"))
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    fn pair(distance_m: f64) -> PairClearance {
        PairClearance {
            // R1's `link6_tool` (shape 6 of the KUKA model) and `block` (obstacle 2).
            a: crate::collision::ShapeRef { arm: 0, shape: 6 },
            b: crate::collision::VolumeRef::Obstacle(crate::collision::ObstacleRef { index: 2 }),
            distance_m,
            witness_a: nalgebra::Point3::origin(),
            witness_b: nalgebra::Point3::origin(),
        }
    }

    #[test]
    fn a_pair_below_the_margin_is_flagged() {
        let scene = shipped();
        let mut out = String::new();
        pair_line(&mut out, &scene, "obstacle block", &pair(0.0125), 0.02);
        pair_line(&mut out, &scene, "obstacle block", &pair(0.02), 0.02);
        assert_eq!(
            out,
            "    obstacle block              12.5 mm  R1/link6_tool <-> block  < margin\n    \
             obstacle block              20.0 mm  R1/link6_tool <-> block\n"
        );
    }

    #[test]
    fn a_check_summary_opens_with_the_scene_and_ends_with_its_verdict() {
        let scene = shipped();
        let usable = render_check(&scene, &[], &[]);
        let head = format!(
            "scene `paper_workcell` ({})\nsafety margin 20.0 mm; 2 arm(s), 3 obstacle(s)\n",
            scene.path.display()
        );
        assert!(usable.starts_with(&head), "{usable}");
        assert!(usable.contains("\narm `R1`: robot `"));
        assert!(usable.contains("\nobstacles:\n    sphere_a "));
        assert!(usable.ends_with("\n\nscene is usable\n"));

        let problems = [
            Problem::Collision {
                arm: "R1".into(),
                endpoint: "start",
                a: "R1/link6_tool".into(),
                b: "block".into(),
                distance_m: 0.0125,
                margin_m: 0.02,
            },
            Problem::CSpace {
                arm: "R2".into(),
                reason: "arm `R2`: too large".into(),
            },
        ];
        let unusable = render_check(&scene, &[], &problems);
        assert!(unusable.ends_with(
            "\n\nscene is NOT usable:\n    arm `R1` at its start: `R1/link6_tool` and `block` are 12.5 mm apart, closer than the safety margin of 20.0 mm\n    arm `R2`: too large\n"
        ));
    }
}
