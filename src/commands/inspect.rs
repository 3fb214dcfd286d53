//! `workcell inspect ROBOT --joints-deg ...`: one robot model at one configuration.

use std::fmt::Write as _;

use anyhow::{Context as _, bail};
use nalgebra::Isometry3;

use crate::cli::InspectArgs;
use crate::human::Num;
use crate::record::json::{
    FittedJson, FrameJson, InspectJson, JointJson, MeshJson, NamedFrameJson, PoseJson,
    SingularityJson, matrix6_rows,
};
use crate::robot::Robot;

use super::Outcome;

/// Parses `--joints-deg` against the robot's joints: count, finiteness and limits.
pub fn parse_joints_deg(text: &str, robot: &Robot) -> anyhow::Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != robot.dof() {
        bail!(
            "--joints-deg `{text}`: {} value(s) given, expected {} (one per joint of `{}`, {})",
            parts.len(),
            robot.dof(),
            robot.name,
            robot.source.display()
        );
    }
    let mut q = Vec::with_capacity(parts.len());
    for (k, (p, joint)) in parts.iter().zip(&robot.joints).enumerate() {
        let d: f64 = p
            .parse()
            .ok()
            .filter(|d: &f64| d.is_finite())
            .with_context(|| {
                format!(
                    "--joints-deg value {} `{p}`: expected a finite number of degrees",
                    k + 1
                )
            })?;
        let (lo, hi) = (joint.lower_rad.to_degrees(), joint.upper_rad.to_degrees());
        if d < lo - 1e-9 || d > hi + 1e-9 {
            bail!(
                "--joints-deg value {} = {} deg: outside the limits of joint `{}`, [{}, {}] deg ({})",
                k + 1,
                Num(d),
                joint.name,
                Num(lo),
                Num(hi),
                robot.source.display()
            );
        }
        q.push(d.to_radians().clamp(joint.lower_rad, joint.upper_rad));
    }
    Ok(q)
}

/// `workcell inspect`: one robot at one configuration.
pub fn run(args: &InspectArgs) -> anyhow::Result<Outcome> {
    let robot = Robot::from_file_with(&args.robot, &args.packages.sources())
        .context("cannot load the robot model")?;
    // The same SSVs a scene would give it: the sidecar's, else fitted on load.
    let robot = match &args.ssv {
        Some(path) => crate::robot::fitted::load_sidecar(robot, path),
        None => crate::robot::fitted::fit_on_load(robot),
    }
    .context("cannot give the robot's meshes SSVs")?;
    if let Some(notice) = robot.ssv_origin.notice(&robot.name) {
        super::print_err(&format!("{notice}\n"));
    }
    let q = parse_joints_deg(&args.joints_deg, &robot)?;
    let t = args.singularity_threshold;
    if !(0.0..1.0).contains(&t) {
        bail!(
            "--singularity-threshold {}: expected a dimensionless threshold in [0, 1)",
            Num(t)
        );
    }
    let kin = robot.forward_kinematics(&Isometry3::identity(), &q)?;
    let mut ssvs = Vec::new();
    robot.posed_shapes(&kin, &mut ssvs);
    let jacobian = robot.jacobian(&kin);
    let singularity = robot.singularity(&kin, t);
    let doc = InspectJson {
        robot: robot.name.clone(),
        path: robot.source.display().to_string(),
        dof: robot.dof(),
        joints: JointJson::list(&robot),
        joints_rad: q,
        pose: PoseJson::new(&robot, &kin, &ssvs),
        jacobian: matrix6_rows(&jacobian),
        singularity: singularity.as_ref().map(|s| SingularityJson::new(s, t)),
        frames: robot
            .frames
            .iter()
            .map(|f| NamedFrameJson {
                body: robot.links.get(f.body).cloned().unwrap_or_default(),
                frame: FrameJson::new(
                    f.name.clone(),
                    &(kin.world_from_link[f.body] * f.body_from_frame),
                ),
            })
            .collect(),
        tcp_frame: robot.tcp_frame.clone(),
        singularity_measure: robot.singularity_measure().to_string(),
        jacobian_measure: singularity.as_ref().map(|s| s.jacobian),
        meshes: robot
            .meshes
            .iter()
            .map(|m| MeshJson {
                link: m.link.clone(),
                uri: m.uri.clone(),
                path: m.path.display().to_string(),
                vertices: m.mesh.vertices.len(),
                triangles: m.mesh.triangles.len(),
            })
            .collect(),
        fitted: FittedJson::new(&robot.ssv_origin),
    };
    if args.json {
        let mut text = serde_json::to_string_pretty(&doc)?;
        text.push('\n');
        super::print_out(&text)?;
    } else {
        super::print_out(&render_inspect(&doc))?;
    }
    Ok(Outcome::Success)
}

fn v3(v: &[f64; 3]) -> String {
    format!(
        "({:>9.2}, {:>9.2}, {:>9.2})",
        v[0] * 1e3,
        v[1] * 1e3,
        v[2] * 1e3
    )
}

/// The human text of `doc`.
pub fn render_inspect(doc: &InspectJson) -> String {
    let mut out = String::new();
    let deg: Vec<String> = doc
        .joints_rad
        .iter()
        .map(|q| format!("{:.3}", q.to_degrees()))
        .collect();
    let _ = writeln!(out, "robot `{}` ({}), {} DOF", doc.robot, doc.path, doc.dof);
    let _ = writeln!(out, "joints [{}] deg\n", deg.join(", "));
    let _ = writeln!(
        out,
        "link frames (world_from_link, mm; rotation as quaternion xyzw):"
    );
    for f in &doc.pose.link_frames {
        let r = f.rotation_xyzw;
        let _ = writeln!(
            out,
            "    {:<10} {}  [{:.4}, {:.4}, {:.4}, {:.4}]",
            f.name,
            v3(&f.translation_m),
            r[0],
            r[1],
            r[2],
            r[3]
        );
    }
    let _ = writeln!(out, "DH frames (paper's frames 0..n, mm):");
    for f in &doc.pose.dh_frames {
        let _ = writeln!(out, "    {:<10} {}", f.name, v3(&f.translation_m));
    }
    let _ = writeln!(
        out,
        "flange          {}",
        v3(&doc.pose.flange.translation_m)
    );
    let _ = writeln!(
        out,
        "named frames (world, mm; body in brackets), TCP = `{}`:",
        doc.tcp_frame
    );
    for f in &doc.frames {
        let r = f.frame.rotation_xyzw;
        let _ = writeln!(
            out,
            "    {:<18} [{}] {}  [{:.4}, {:.4}, {:.4}, {:.4}]",
            f.frame.name,
            f.body,
            v3(&f.frame.translation_m),
            r[0],
            r[1],
            r[2],
            r[3]
        );
    }
    if !doc.meshes.is_empty() {
        let _ = writeln!(out, "collision meshes:");
        for m in &doc.meshes {
            let _ = writeln!(
                out,
                "    {:<18} {} ({} triangles, {} vertices) {}",
                m.link, m.uri, m.triangles, m.vertices, m.path
            );
        }
    }
    if let Some(f) = &doc.fitted {
        let from = f
            .sidecar
            .as_deref()
            .map_or(String::new(), |p| format!(" {p}"));
        let _ = writeln!(
            out,
            "mesh SSVs ({}{from}; ratio = SSV volume / hull volume, gap sampled):",
            f.source
        );
        for s in &f.shapes {
            let _ = writeln!(
                out,
                "    {:<18} [{}] {:<5} ratio {:.3}  worst vertex {:.6} mm  gap {:.1} mm",
                s.name, s.link, s.kind, s.volume_ratio, s.worst_distance_mm, s.outward_gap_mm
            );
        }
    }
    let _ = writeln!(out, "\nlink SSVs in world (mm):");
    for s in &doc.pose.ssvs {
        let pts: Vec<String> = s.points_m.iter().map(v3).collect();
        let _ = writeln!(
            out,
            "    {:<18} {:<5} r {:>6.1}  {}",
            s.name,
            s.kind,
            s.radius_m * 1e3,
            pts.join(" ")
        );
    }
    let _ = writeln!(
        out,
        "\nJacobian at the flange (rows vx vy vz [m/rad], wx wy wz):"
    );
    for row in &doc.jacobian {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:>9.4}")).collect();
        let _ = writeln!(out, "    {}", cells.join(" "));
    }
    let _ = writeln!(out, "\nsingularity measure: {}", doc.singularity_measure);
    if let Some(j) = doc.jacobian_measure {
        let _ = writeln!(out, "jacobian measure {j:.6}");
    }
    let Some(s) = &doc.singularity else {
        let _ = writeln!(
            out,
            "\nsingularity measures: not available (no spherical wrist)"
        );
        return out;
    };
    let _ = writeln!(
        out,
        "\ndet J {:.6e}   manipulability {:.6e}\nshoulder {:.4}  elbow {:.4}  wrist {:.4}  (threshold {}) -> {}",
        s.det_j,
        s.manipulability,
        s.shoulder,
        s.elbow,
        s.wrist,
        s.threshold,
        s.kind
            .as_deref()
            .map_or("non-singular".to_string(), |k| format!("{k} singular"))
    );
    out
}
