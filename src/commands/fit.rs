//! `workcell fit ROBOT.urdf --out ROBOT.ssv.toml`: fits SSVs to every mesh link of a robot,
//! finds the pairs that overlap by design, writes the sidecar and prints the per-link table.

use std::fmt::Write as _;

use anyhow::{Context as _, bail};

use crate::cli::FitArgs;
use crate::geometry::Ssv;
use crate::geometry::fit::FitOptions;
use crate::record::output::OutputSet;
use crate::robot::fitted::{DEFAULT_SELF_CHECK, fit_sidecar};
use crate::robot::{Robot, Sidecar, write_sidecar};

use super::{Outcome, print_err, print_out};

/// `workcell fit`: loads the robot with its meshes, fits and proves, writes the sidecar.
pub fn run(args: &FitArgs) -> anyhow::Result<Outcome> {
    let robot = Robot::from_file_with(&args.robot, &args.packages.sources())
        .context("cannot load the robot model")?;
    if robot.meshes.is_empty() {
        bail!(
            "no link has mesh collision geometry, nothing to fit (its primitives are used as they are): {}",
            args.robot.display()
        );
    }
    let mut inputs = vec![("robot file".to_string(), args.robot.as_path())];
    for m in &robot.meshes {
        inputs.push((format!("mesh {}", m.uri), m.path.as_path()));
    }
    let mut outputs = OutputSet::new(&inputs);
    let id = outputs.add("--out", &args.out)?;
    let options = FitOptions {
        max_per_link: args.max_per_link,
        split_gain: args.split_gain,
    };
    let started = std::time::Instant::now();
    let sidecar = fit_sidecar(&robot, &options, &DEFAULT_SELF_CHECK)
        .with_context(|| format!("cannot fit robot `{}`", robot.name))?;
    let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
    outputs
        .commit(vec![(id, write_sidecar(&sidecar).into_bytes())])
        .context("cannot write the sidecar")?;
    print_out(&render_fit(&sidecar))?;
    print_out(&format!("wrote {}\n", args.out.display()))?;
    print_err(&format!(
        "fitted {} links in {elapsed_ms:.0} ms\n",
        link_count(&sidecar)
    ));
    Ok(Outcome::Success)
}

fn link_count(sidecar: &Sidecar) -> usize {
    let mut links: Vec<&str> = sidecar.shapes.iter().map(|s| s.link.as_str()).collect();
    links.dedup();
    links.len()
}

/// `(x, y, z)` in mm with 1 decimal.
fn mm(p: &nalgebra::Point3<f64>) -> String {
    format!("({:.1}, {:.1}, {:.1})", p.x * 1e3, p.y * 1e3, p.z * 1e3)
}

/// The SSV's parameters in mm: centre, segment or rectangle, radius.
fn parameters(ssv: &Ssv) -> String {
    match ssv {
        Ssv::Point(p) => format!("c={} r={:.1}", mm(&p.center), p.radius * 1e3),
        Ssv::Line(l) => format!("{}-{} r={:.1}", mm(&l.a), mm(&l.b), l.radius * 1e3),
        Ssv::Rect(x) => format!(
            "c={} h=({:.1}, {:.1}) r={:.1}",
            mm(&x.center),
            x.half_extents[0] * 1e3,
            x.half_extents[1] * 1e3,
            x.radius * 1e3
        ),
    }
}

/// The per-shape table and the allowed pairs: deterministic text (no timings).
pub fn render_fit(sidecar: &Sidecar) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} shapes fitted to the meshes of {} (max {} per link, split gain {}):",
        sidecar.shapes.len(),
        sidecar.robot,
        sidecar.options.max_per_link,
        sidecar.options.split_gain
    );
    let _ = writeln!(
        out,
        "{:<12} {:<12} {:<5} {:>14} {:>14} {:>8} {:>12} {:>12}  parameters (mm); worst vertex (mm)",
        "shape", "link", "kind", "hull mm3", "ssv mm3", "ratio", "worst mm", "gap mm*"
    );
    for s in &sidecar.shapes {
        let _ = writeln!(
            out,
            "{:<12} {:<12} {:<5} {:>14.0} {:>14.0} {:>8.3} {:>12.6} {:>12.1}  {}; at ({:.1}, {:.1}, {:.1})",
            s.name,
            s.link,
            s.ssv.kind(),
            s.hull_volume_mm3,
            s.ssv_volume_mm3,
            s.volume_ratio,
            s.worst_distance_mm,
            s.outward_gap_mm,
            parameters(&s.ssv),
            s.worst_vertex_mm[0],
            s.worst_vertex_mm[1],
            s.worst_vertex_mm[2]
        );
    }
    let _ = writeln!(
        out,
        "worst mm: signed distance of the piece's worst vertex to its SSV (<= 0.000001 proves the hull inside);\n\
         gap mm*: largest outward gap from the SSV surface to the hull, sampled (an estimate from below)."
    );
    if let Some(c) = &sidecar.self_check {
        let _ = writeln!(
            out,
            "allowed pairs (overlap at zero and within {} mm over {} samples, seed {}):",
            c.margin_m * 1e3,
            c.samples,
            c.seed
        );
    }
    if sidecar.allowed_pairs.is_empty() {
        let _ = writeln!(out, "    none");
    }
    for p in &sidecar.allowed_pairs {
        let _ = writeln!(out, "    {} {}: {}", p.a, p.b, p.reason);
    }
    out
}
