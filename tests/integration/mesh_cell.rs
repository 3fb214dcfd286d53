//! Two generated mesh arms (`mesh_gen`) facing each other in one cell, as the ROS-Industrial
//! robots will be used: `workcell fit` writes the sidecar, `plan` (default strategy) and
//! `verify` pass, and the same scene without the sidecar (fitted on load) plans the identical
//! paths. Containment is checked independently: every loaded mesh vertex, moved by the 4×4
//! FK of `mesh_robot`, lies inside the loaded SSVs (posed and measured by code written here) at
//! 50 seeded configurations. A stale sidecar (one mesh byte changed) and a shrunk shape are
//! refused, naming the mesh and the vertex. Also the `fit` flags' usage errors.

use std::path::{Path, PathBuf};

use super::mesh_gen::{joints, scratch, write_package};
use super::mesh_robot::{reference_frames, workcell};

/// Planning limits (deg) written over the generator's for joints 1–3: the paper's lattice size
/// (341 × 26 × 151 nodes at 1°), not the full 341 × 176 × 271.
const PLANNING_LIMITS_DEG: [[f64; 2]; 3] = [[-170.0, 170.0], [-65.0, -40.0], [0.0, 150.0]];

/// Writes the package under `dir` with joints 1–3 limited to [`PLANNING_LIMITS_DEG`] and a
/// two-arm scene; with `sidecar`, the arms name `my_robot.ssv.toml` (next to the scene).
fn cell(dir: &Path, sidecar: bool) -> (PathBuf, PathBuf) {
    let urdf = write_package(dir);
    let mut text = std::fs::read_to_string(&urdf).unwrap();
    for (j, lim) in joints().iter().zip(PLANNING_LIMITS_DEG) {
        let from = format!("lower=\"{}\" upper=\"{}\"", j.limits[0], j.limits[1]);
        let to = format!(
            "lower=\"{}\" upper=\"{}\"",
            lim[0].to_radians(),
            lim[1].to_radians()
        );
        assert!(text.contains(&from), "{from}");
        text = text.replace(&from, &to);
    }
    std::fs::write(&urdf, text).unwrap();
    let scene = dir.join(if sidecar {
        "cell.toml"
    } else {
        "cell_on_load.toml"
    });
    let ssv = if sidecar {
        "ssv = \"my_robot.ssv.toml\"\n"
    } else {
        ""
    };
    let arm = |name: &str, x: f64, yaw: f64, start: f64, goal: f64| {
        format!(
            "[[arm]]\nname = \"{name}\"\nrobot = \"my_robot_support/urdf/my_robot.urdf\"\n{ssv}base_xyz_mm = [{x}, 0, 0]\nbase_rpy_deg = [0, 0, {yaw}]\nstart_deg = [{start}, -50, 60, 0, -40, 0]\ngoal_deg = [{goal}, -50, 60, 0, -40, 0]\n\n"
        )
    };
    std::fs::write(
        &scene,
        format!(
            "name = \"mesh_cell\"\nsafety_margin_mm = 20.0\n\n[packages]\nmy_robot_support = \"my_robot_support\"\n\n[planning]\njoints = [1, 2, 3]\nresolution_deg = 1.0\n\n{}{}",
            arm("R1", 0.0, 0.0, 60.0, -60.0),
            arm("R2", 1600.0, 180.0, -60.0, 60.0)
        ),
    )
    .unwrap();
    (urdf, scene)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `--package-path my_robot_support=DIR` for the package `cell` wrote under `urdf`'s package.
fn package_path(urdf: &Path) -> String {
    format!(
        "my_robot_support={}",
        urdf.parent().unwrap().parent().unwrap().display()
    )
}

/// `workcell fit URDF --package-path ... --out SIDECAR`, asserting exit 0.
fn fit(urdf: &Path, sidecar: &Path) -> String {
    let pkg = package_path(urdf);
    let (code, out, err) = workcell(
        &["fit", s(urdf), "--package-path", &pkg, "--out", s(sidecar)],
        &[],
    );
    assert_eq!(code, 0, "fit: {out}{err}");
    out
}

/// The plan without its `scene` entry (the two scene files differ by their `ssv` keys).
fn plan_without_scene(path: &Path) -> serde_json::Value {
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    doc.as_object_mut().unwrap().remove("scene");
    doc
}

#[test]
fn two_mesh_arms_fit_plan_and_verify_and_fit_on_load_plans_the_same() {
    let dir = scratch("mesh_cell");
    let (urdf, scene) = cell(&dir, true);
    let sidecar = dir.join("my_robot.ssv.toml");
    let table = fit(&urdf, &sidecar);
    for link in [
        "base_link",
        "link_1",
        "link_6",
        "overlap by design",
        "estimate",
    ] {
        assert!(table.contains(link), "{link}: {table}");
    }
    // `inspect` with the sidecar lists every fitted shape with its source and ratio.
    let pkg = package_path(&urdf);
    let (code, json, err) = workcell(
        &[
            "inspect",
            s(&urdf),
            "--package-path",
            &pkg,
            "--joints-deg",
            "0,-50,60,0,-40,0",
            "--ssv",
            s(&sidecar),
            "--json",
        ],
        &[],
    );
    assert_eq!(code, 0, "inspect: {err}");
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(doc["fitted"]["source"], "sidecar");
    let shapes = doc["fitted"]["shapes"].as_array().unwrap();
    assert_eq!(shapes.len(), 7);
    assert!(
        shapes
            .iter()
            .all(|s| s["volume_ratio"].as_f64().unwrap() >= 1.0)
    );
    assert_eq!(doc["pose"]["ssvs"].as_array().unwrap().len(), 7);
    let first = std::fs::read(&sidecar).unwrap();
    fit(&urdf, &sidecar);
    assert_eq!(
        first,
        std::fs::read(&sidecar).unwrap(),
        "fit is deterministic"
    );

    let plan = dir.join("plan.json");
    let (code, out, err) = workcell(&["plan", s(&scene), "--out", s(&plan), "-q"], &[]);
    assert_eq!(code, 0, "plan: {out}{err}");
    assert!(!err.contains("on load"), "{err}");
    let (code, out, err) = workcell(&["verify", s(&scene), "--plan", s(&plan)], &[]);
    assert_eq!(code, 0, "verify: {out}{err}");
    assert!(out.contains("PASS"), "{out}");

    let (_, on_load) = cell(&dir, false);
    let plan2 = dir.join("plan_on_load.json");
    let (code, out, err) = workcell(&["plan", s(&on_load), "--out", s(&plan2), "-q"], &[]);
    assert_eq!(code, 0, "plan on load: {out}{err}");
    assert!(
        err.contains("fitted 7 links of my_robot on load in")
            && err.contains("`workcell fit` writes a sidecar to skip this"),
        "{err}"
    );
    assert_eq!(plan_without_scene(&plan), plan_without_scene(&plan2));
}

// ---- independent posing and distances ----

type M4 = [[f64; 4]; 4];

fn apply(m: &M4, p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
}

fn rotate(m: &M4, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn p3(p: &nalgebra::Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// Signed distance from `p` to the SSV posed by `m` (world), written out per kind.
fn signed_distance(m: &M4, ssv: &workcell::geometry::Ssv, p: [f64; 3]) -> f64 {
    use workcell::geometry::Ssv;
    match ssv {
        Ssv::Point(b) => norm(sub(p, apply(m, p3(&b.center)))) - b.radius,
        Ssv::Line(l) => {
            let (a, b) = (apply(m, p3(&l.a)), apply(m, p3(&l.b)));
            let d = sub(b, a);
            let t = (dot(sub(p, a), d) / dot(d, d)).clamp(0.0, 1.0);
            let c = [a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]];
            norm(sub(p, c)) - l.radius
        }
        Ssv::Rect(x) => {
            let c = apply(m, p3(&x.center));
            let u = rotate(m, [x.axes[0].x, x.axes[0].y, x.axes[0].z]);
            let v = rotate(m, [x.axes[1].x, x.axes[1].y, x.axes[1].z]);
            let w = sub(p, c);
            let su = dot(w, u).clamp(-x.half_extents[0], x.half_extents[0]);
            let sv = dot(w, v).clamp(-x.half_extents[1], x.half_extents[1]);
            let q = [
                c[0] + su * u[0] + sv * v[0],
                c[1] + su * u[1] + sv * v[1],
                c[2] + su * u[2] + sv * v[2],
            ];
            norm(sub(p, q)) - x.radius
        }
    }
}

/// `SplitMix64`, written again here.
fn next(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn every_mesh_vertex_lies_inside_the_loaded_ssvs_at_50_random_configurations() {
    let dir = scratch("mesh_cell_contained");
    let (urdf, scene) = cell(&dir, true);
    fit(&urdf, &dir.join("my_robot.ssv.toml"));
    let scene = workcell::scene::Scene::load(&scene).expect("the cell loads");
    let robot = &scene.arms[0].robot;
    assert!(robot.unfitted_meshes().is_empty());
    assert_eq!(robot.meshes.len(), 7);
    let mut rng = 2026_u64;
    let mut checked = 0usize;
    for _ in 0..50 {
        let q: [f64; 6] = std::array::from_fn(|i| {
            let j = &robot.joints[i];
            j.lower_rad + (j.upper_rad - j.lower_rad) * next(&mut rng)
        });
        let frames = reference_frames(&q);
        for mesh in &robot.meshes {
            let body = &robot.links[mesh.body];
            let world_from_body = &frames.iter().find(|(n, _)| n == body).unwrap().1;
            let shapes: Vec<_> = robot
                .shapes
                .iter()
                .filter(|s| s.link == mesh.body)
                .collect();
            assert!(!shapes.is_empty(), "{body} has SSVs");
            for v in &mesh.mesh.vertices {
                let p = apply(world_from_body, p3(v));
                let d = shapes
                    .iter()
                    .map(|s| signed_distance(world_from_body, &s.ssv, p))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    d <= 1e-9,
                    "{body}: vertex {v:?} is {d:e} m outside at {q:?}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 50 * 300, "{checked} vertices checked");
}

#[test]
fn a_stale_or_shrunk_sidecar_is_refused_naming_the_mesh_or_the_vertex() {
    let dir = scratch("mesh_cell_stale");
    let (urdf, scene) = cell(&dir, true);
    let sidecar = dir.join("my_robot.ssv.toml");
    fit(&urdf, &sidecar);
    let good = std::fs::read_to_string(&sidecar).unwrap();

    // One byte of the binary STL's header: the mesh is the same, its file is not.
    let mesh = dir.join("my_robot_support/meshes/collision/link_1.stl");
    let mut bytes = std::fs::read(&mesh).unwrap();
    bytes[0] ^= 0x20;
    std::fs::write(&mesh, &bytes).unwrap();
    let (code, _, err) = workcell(&["check", s(&scene)], &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("stale: package://my_robot_support/meshes/collision/link_1.stl has SHA-256"),
        "{err}"
    );
    bytes[0] ^= 0x20;
    std::fs::write(&mesh, &bytes).unwrap();
    let (code, _, err) = workcell(&["check", s(&scene)], &[]);
    assert_eq!(code, 0, "restored: {err}");

    // Shrink link_2's radius by 1 mm: some vertex is then outside.
    let at = good.find("name = \"link_2\"").unwrap();
    let r = at + good[at..].find("radius_mm = ").unwrap() + "radius_mm = ".len();
    let end = r + good[r..].find('\n').unwrap();
    let radius: f64 = good[r..end].parse().unwrap();
    let shrunk = format!("{}{:.6}{}", &good[..r], radius - 1.0, &good[end..]);
    std::fs::write(&sidecar, shrunk).unwrap();
    let (code, _, err) = workcell(&["plan", s(&scene), "--out", s(&dir.join("p.json"))], &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("shape `link_2` of link `link_2` does not contain vertex"),
        "{err}"
    );
    assert!(err.contains("my_robot.ssv.toml"), "{err}");
    assert!(!dir.join("p.json").exists());
}

#[test]
fn fit_flags_are_validated_and_a_robot_without_meshes_is_an_error() {
    let dir = scratch("mesh_cell_flags");
    let (urdf, _) = cell(&dir, true);
    let out = dir.join("x.ssv.toml");
    for (flag, value, want) in [
        ("--max-per-link", "0", "from 1 to 64"),
        ("--max-per-link", "65", "from 1 to 64"),
        ("--split-gain", "1", "a fraction >= 0 and < 1"),
        ("--split-gain", "-0.1", "a fraction >= 0 and < 1"),
    ] {
        let (code, _, err) = workcell(&["fit", s(&urdf), "--out", s(&out), flag, value], &[]);
        assert_eq!(code, 2, "{flag} {value}: {err}");
        assert!(err.contains(flag) && err.contains(want), "{err}");
    }
    assert!(!out.exists());
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let (code, _, err) = workcell(
        &[
            "fit",
            s(&root.join("robots/kuka_kr.urdf")),
            "--out",
            s(&out),
        ],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no link has mesh collision geometry"), "{err}");
    // Onto its own input: refused, nothing written.
    let pkg = package_path(&urdf);
    let (code, _, err) = workcell(
        &["fit", s(&urdf), "--package-path", &pkg, "--out", s(&urdf)],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    // Split links: still every piece proven and written.
    let pkg = package_path(&urdf);
    let (code, table, err) = workcell(
        &[
            "fit",
            s(&urdf),
            "--package-path",
            &pkg,
            "--out",
            s(&out),
            "--max-per-link",
            "3",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert!(table.contains("max 3 per link"), "{table}");
    // A split sidecar loads too: each piece re-clipped from the meshes and proven again.
    let (code, json, err) = workcell(
        &[
            "inspect",
            s(&urdf),
            "--package-path",
            &pkg,
            "--joints-deg",
            "0,-50,60,0,-40,0",
            "--ssv",
            s(&out),
            "--json",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    let pieces = doc["fitted"]["shapes"].as_array().unwrap().len();
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(pieces, text.matches("[[shape]]").count());
    assert!(pieces >= 7, "{pieces} pieces");
}
