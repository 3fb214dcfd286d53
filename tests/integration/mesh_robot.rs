//! A Table-1-shaped arm (the dimensions of `robots/kuka_kr.urdf`) laid out the way the
//! ROS-Industrial packages publish robots, generated here (no vendor file is copied):
//! `base_link` root with a fixed `base` leaf, negative axes (`0 0 -1`, `-1 0 0`), fixed
//! `flange` and `tool0` (xyz 0.158 0 0, rpy 0 90° 0: the KR 16 convention), xacro namespace,
//! `<transmission>`, `<gazebo>`, `<safety_controller>`, `effort="0"`, and STL (binary and
//! ASCII), OBJ and DAE collision meshes in `<dir>/my_robot_support/meshes/` with a
//! `package.xml`. Tests: loading through each `package://` route, frames against an
//! independent 4×4 FK, meshes placed in their body frames, and the error paths.

use std::process::Command;

use super::mesh_gen::{
    MESH_LINKS, TOOL0_RPY, TOOL0_XYZ, ball, binary_stl, joints, link_meshes, scratch, urdf_with,
    write_package, write_package_as,
};

// ---- independent kinematics: 4x4 homogeneous matrices, written out here ----

type M4 = [[f64; 4]; 4];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            c[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn translation(t: [f64; 3]) -> M4 {
    [
        [1.0, 0.0, 0.0, t[0]],
        [0.0, 1.0, 0.0, t[1]],
        [0.0, 0.0, 1.0, t[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// `Rz(yaw) Ry(pitch) Rx(roll)` from the three elementary matrices.
fn rpy(r: [f64; 3]) -> M4 {
    let (sr, cr) = r[0].sin_cos();
    let (sp, cp) = r[1].sin_cos();
    let (sy, cy) = r[2].sin_cos();
    let rx = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, cr, -sr, 0.0],
        [0.0, sr, cr, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let ry = [
        [cp, 0.0, sp, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [-sp, 0.0, cp, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let rz = [
        [cy, -sy, 0.0, 0.0],
        [sy, cy, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    mul(&rz, &mul(&ry, &rx))
}

/// Rodrigues: rotation by `q` about the unit `axis`.
fn axis_angle(axis: [f64; 3], q: f64) -> M4 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = [axis[0] / n, axis[1] / n, axis[2] / n];
    let (s, c) = q.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// `world_from_frame` of every named frame at `q` (`base_link` at the world origin).
pub fn reference_frames(q: &[f64; 6]) -> Vec<(String, M4)> {
    let mut frames = vec![
        ("base_link".to_string(), translation([0.0; 3])),
        ("base".to_string(), translation([0.0; 3])),
    ];
    let mut world = translation([0.0; 3]);
    for (i, j) in joints().iter().enumerate() {
        world = mul(
            &world,
            &mul(
                &translation(j.xyz),
                &mul(&rpy(j.rpy), &axis_angle(j.axis, q[i])),
            ),
        );
        frames.push((format!("link_{}", i + 1), world));
    }
    frames.push(("flange".to_string(), world));
    let tool0 = mul(&world, &mul(&translation(TOOL0_XYZ), &rpy(TOOL0_RPY)));
    frames.push(("tool0".to_string(), tool0));
    frames
}

pub fn workcell(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_workcell"));
    cmd.args(args).env_remove("ROS_PACKAGE_PATH");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("the workcell binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const Q: [f64; 6] = [0.4, -0.9, 1.1, -0.7, 0.8, 2.1];

fn q_deg() -> String {
    let d: Vec<String> = Q.iter().map(|q| q.to_degrees().to_string()).collect();
    d.join(",")
}

/// `inspect --json` frames against [`reference_frames`], to 1e-9 m and 1e-9 in each
/// rotation entry.
fn assert_frames_match(json: &str) {
    let doc: serde_json::Value = serde_json::from_str(json).expect("inspect --json");
    let frames = doc["frames"].as_array().expect("frames");
    let q: [f64; 6] = std::array::from_fn(|i| doc["joints_rad"][i].as_f64().unwrap());
    for (name, want) in reference_frames(&q) {
        let got = frames
            .iter()
            .find(|f| f["frame"]["name"] == name.as_str())
            .unwrap_or_else(|| panic!("frame {name} listed"));
        let m = &got["frame"]["matrix"];
        for r in 0..3 {
            for c in 0..4 {
                let g = m[r][c].as_f64().unwrap();
                assert!(
                    (g - want[r][c]).abs() < 1e-9,
                    "{name} [{r}][{c}]: {g} vs {}",
                    want[r][c]
                );
            }
        }
    }
    assert_eq!(doc["tcp_frame"], "tool0");
    let flange = &doc["pose"]["flange"]["matrix"];
    let tool0 = reference_frames(&q).pop().unwrap().1;
    for r in 0..3 {
        for c in 0..4 {
            assert!((flange[r][c].as_f64().unwrap() - tool0[r][c]).abs() < 1e-9);
        }
    }
}

/// Each mesh's vertices in its body frame against the generator's vertices put through the
/// scale and the collision origin written here (f32 files: 1e-6 m).
fn assert_meshes_placed(robot: &workcell::robot::Robot) {
    let specs = link_meshes();
    assert_eq!(robot.meshes.len(), specs.len());
    for ((m, spec), link) in robot.meshes.iter().zip(&specs).zip(MESH_LINKS) {
        assert_eq!(m.link, link);
        assert_eq!(robot.links[m.body], link, "every mesh link is a body here");
        let origin = mul(&translation(spec.xyz), &rpy(spec.rpy));
        // Mesh loaders may reorder or duplicate vertices: compare the sets both ways.
        let want: Vec<[f64; 3]> = spec
            .mesh
            .vertices
            .iter()
            .map(|v| {
                let s = [
                    v[0] * spec.scale[0],
                    v[1] * spec.scale[1],
                    v[2] * spec.scale[2],
                ];
                std::array::from_fn(|r| {
                    origin[r][0] * s[0] + origin[r][1] * s[1] + origin[r][2] * s[2] + origin[r][3]
                })
            })
            .collect();
        let near = |a: [f64; 3], b: &nalgebra::Point3<f64>| {
            (a[0] - b.x).abs() < 1e-6 && (a[1] - b.y).abs() < 1e-6 && (a[2] - b.z).abs() < 1e-6
        };
        for v in &m.mesh.vertices {
            assert!(
                want.iter().any(|w| near(*w, v)),
                "{link}: stray vertex {v:?}"
            );
        }
        for w in &want {
            assert!(
                m.mesh.vertices.iter().any(|v| near(*w, v)),
                "{link}: missing {w:?}"
            );
        }
        assert_eq!(m.mesh.triangles.len(), spec.mesh.triangles.len(), "{link}");
    }
}

#[test]
fn the_generated_robot_loads_through_the_package_path_flag_with_frames_matching_fk() {
    let dir = scratch("cli_flag");
    let urdf = write_package(&dir);
    let pkg = format!(
        "my_robot_support={}",
        dir.join("my_robot_support").display()
    );
    let (code, out, err) = workcell(
        &[
            "inspect",
            urdf.to_str().unwrap(),
            "--joints-deg",
            &q_deg(),
            "--json",
            "--package-path",
            &pkg,
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    assert_frames_match(&out);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["meshes"].as_array().unwrap().len(), 7);
    // KUKA-style axes 4, 5, 6 meet: the spherical-wrist measures apply.
    assert!(
        doc["singularity_measure"]
            .as_str()
            .unwrap()
            .starts_with("spherical wrist")
    );

    let sources = workcell::robot::mesh::MeshSources::default()
        .with_cli(&[("my_robot_support".into(), dir.join("my_robot_support"))]);
    let robot = workcell::robot::Robot::from_file_with(&urdf, &sources).expect("loads");
    assert_meshes_placed(&robot);
    assert_eq!(robot.dof(), 6);
    let frames: Vec<&str> = robot.frames.iter().map(|f| f.name.as_str()).collect();
    assert!(
        frames.contains(&"base") && frames.contains(&"tool0"),
        "{frames:?}"
    );
}

#[test]
fn ros_package_path_finds_the_package_by_its_package_xml_one_level_deep() {
    let dir = scratch("ros_package_path");
    // The directory's name is not the package's: only package.xml says `my_robot_support`.
    let urdf = write_package_as(&dir.join("src"), "my_robot_support_pkg");
    let env_value = format!("/nonexistent:{}", dir.join("src").display());
    let (code, out, err) = workcell(
        &[
            "inspect",
            urdf.to_str().unwrap(),
            "--joints-deg",
            &q_deg(),
            "--json",
        ],
        &[("ROS_PACKAGE_PATH", &env_value)],
    );
    assert_eq!(code, 0, "{err}");
    assert_frames_match(&out);
    // Without the variable the same command names the link, the URI and that nothing was searched.
    let (code, _, err) = workcell(
        &["inspect", urdf.to_str().unwrap(), "--joints-deg", &q_deg()],
        &[],
    );
    assert_eq!(code, 1);
    assert!(
        err.contains("link `base_link`")
            && err.contains("package://my_robot_support/meshes/collision/base_link.stl"),
        "{err}"
    );
}

/// The scene's `[packages]` table resolves (relative to the scene); planning such a robot
/// is refused with the one "not fitted yet" message until SSV fitting is wired in.
#[test]
fn a_scene_packages_table_resolves_and_meshes_are_fitted_on_load() {
    let dir = scratch("scene_table");
    let urdf = write_package(&dir);
    let scene = |packages: &str| {
        format!(
            "name = \"mesh\"\nsafety_margin_mm = 10.0\n{packages}\n[[arm]]\nname = \"a\"\nrobot = \"{}\"\nstart_deg = [0, -30, 30, 0, 20, 0]\ngoal_deg = [10, -30, 30, 0, 20, 0]\n",
            urdf.display()
        )
    };
    let with_table = dir.join("with.toml");
    std::fs::write(
        &with_table,
        scene("[packages]\nmy_robot_support = \"my_robot_support\"\n"),
    )
    .unwrap();
    // Loads (the meshes fitted on load, which `check` says on stderr); the full joint ranges
    // make a C-space larger than the default --max-nodes, so the scene is not usable.
    let (code, out, err) = workcell(&["check", with_table.to_str().unwrap()], &[]);
    assert!(
        err.contains("arm `a`: fitted 7 links of my_robot on load in"),
        "{out}{err}"
    );
    assert!(!err.contains("cannot load"), "{code}: {err}");
    let without = dir.join("without.toml");
    std::fs::write(&without, scene("")).unwrap();
    let (code, _, err) = workcell(&["check", without.to_str().unwrap()], &[]);
    assert_eq!(code, 1);
    assert!(err.contains("not found"), "{err}");
}

#[test]
fn a_missing_mesh_names_the_link_the_uri_and_every_directory_searched() {
    let dir = scratch("missing");
    let urdf = write_package(&dir);
    std::fs::remove_file(dir.join("my_robot_support/meshes/collision/link_4.dae")).unwrap();
    let other = dir.join("elsewhere");
    std::fs::create_dir_all(&other).unwrap();
    let a = format!("my_robot_support={}", other.display());
    let b = format!(
        "my_robot_support={}",
        dir.join("my_robot_support").display()
    );
    let (code, _, err) = workcell(
        &[
            "inspect",
            urdf.to_str().unwrap(),
            "--joints-deg",
            "0,0,0,0,0,0",
            "--package-path",
            &a,
            "--package-path",
            &b,
        ],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    for want in [
        "link `link_4`",
        "package://my_robot_support/meshes/collision/link_4.dae",
        &other.display().to_string(),
        &dir.join("my_robot_support").display().to_string(),
        "my_robot.urdf:",
    ] {
        assert!(err.contains(want), "want {want} in {err}");
    }
}

/// Mesh files are untrusted: garbage, truncated, NaN and a FIFO each give exit 1 naming the
/// link and the file, never a panic or a hang.
#[test]
fn bad_mesh_files_are_errors_not_panics() {
    let dir = scratch("garbage");
    let urdf = write_package(&dir);
    let target = dir.join("my_robot_support/meshes/collision/link_5.stl");
    let pkg = format!(
        "my_robot_support={}",
        dir.join("my_robot_support").display()
    );
    let mut nan = binary_stl(&ball(0.1, 4, 6));
    nan[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut huge_count = binary_stl(&ball(0.1, 4, 6));
    huge_count[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "garbage",
            b"\x00\x01garbage that is no mesh at all".to_vec(),
        ),
        ("truncated", binary_stl(&ball(0.1, 4, 6))[..300].to_vec()),
        ("nan", nan),
        ("empty", Vec::new()),
        ("huge count", huge_count),
        (
            "ascii junk",
            b"solid x\n facet normal 0 0 0\n outer loop\n vertex 1 2\n".to_vec(),
        ),
    ];
    for (what, bytes) in cases {
        std::fs::write(&target, &bytes).unwrap();
        let (code, _, err) = workcell(
            &[
                "inspect",
                urdf.to_str().unwrap(),
                "--joints-deg",
                "0,0,0,0,0,0",
                "--package-path",
                &pkg,
            ],
            &[],
        );
        if what == "huge count" {
            // The count field is ignored; the triangles are read by the file's size.
            assert_eq!(code, 0, "{what}: {err}");
            continue;
        }
        assert_eq!(code, 1, "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(
            err.contains("link `link_5`") && err.contains("link_5.stl"),
            "{what}: {err}"
        );
    }
    std::fs::remove_file(&target).unwrap();
    let status = Command::new("mkfifo").arg(&target).status().unwrap();
    assert!(status.success());
    let (code, _, err) = workcell(
        &[
            "inspect",
            urdf.to_str().unwrap(),
            "--joints-deg",
            "0,0,0,0,0,0",
            "--package-path",
            &pkg,
        ],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("FIFO"), "{err}");
}

/// `tcp_link` picks a frame on the last body; an unknown one is exit 1 naming the scene's
/// line, the value and the frames allowed.
#[test]
fn tcp_link_must_name_a_frame_on_the_last_link() {
    let dir = scratch("tcp_link");
    // The same tree with small capsules instead of meshes, so the scene loads.
    let text = urdf_with(&|_| "<capsule radius=\"0.05\" length=\"0.1\"/>".to_string());
    let robot = dir.join("capsules.urdf");
    std::fs::write(&robot, &text).unwrap();
    let scene = |tcp: &str| {
        format!(
            "name = \"tcp\"\nsafety_margin_mm = 10.0\n\n[[arm]]\nname = \"a\"\nrobot = \"capsules.urdf\"\n{tcp}\nstart_deg = [0, -30, 30, 0, 20, 0]\ngoal_deg = [10, -30, 30, 0, 20, 0]\n"
        )
    };
    let good = dir.join("good.toml");
    std::fs::write(&good, scene("tcp_link = \"flange\"")).unwrap();
    let loaded = workcell::scene::Scene::load(&good).expect("tcp_link = flange loads");
    let arm = &loaded.arms[0];
    assert_eq!(arm.robot.tcp_frame, "flange");
    let kin = arm
        .robot
        .forward_kinematics(&arm.world_from_base, &Q)
        .unwrap();
    let want = &reference_frames(&Q)[8];
    assert_eq!(want.0, "flange");
    for r in 0..3 {
        assert!((kin.world_from_flange.translation.vector[r] - want.1[r][3]).abs() < 1e-9);
    }
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, scene("tcp_link = \"tool9\"")).unwrap();
    let (code, _, err) = workcell(&["check", bad.to_str().unwrap()], &[]);
    assert_eq!(code, 1, "{err}");
    for want in ["bad.toml:7:", "tool9", "link_6", "flange", "tool0"] {
        assert!(err.contains(want), "want {want} in {err}");
    }
    assert!(
        !err.contains("base_link,"),
        "only frames on the last body are allowed: {err}"
    );
}

/// Plain relative filenames resolve against the URDF's directory, `file://` URIs are absolute
/// paths; both give the same meshes as `package://`.
#[test]
fn relative_and_file_uris_resolve_without_any_package_source() {
    let dir = scratch("relative_and_file");
    let urdf = write_package(&dir);
    let meshes = dir.join("my_robot_support/meshes/collision");
    let urdf_dir = urdf.parent().unwrap().to_path_buf();
    let by_package = {
        let sources = workcell::robot::mesh::MeshSources::default()
            .with_cli(&[("my_robot_support".into(), dir.join("my_robot_support"))]);
        workcell::robot::Robot::from_file_with(&urdf, &sources).unwrap()
    };
    for (name, uri) in [
        (
            "relative.urdf",
            Box::new(|f: &str| format!("../meshes/collision/{f}")) as Box<dyn Fn(&str) -> String>,
        ),
        (
            "file_uri.urdf",
            Box::new(move |f: &str| format!("file://{}", meshes.join(f).display())),
        ),
    ] {
        let path = urdf_dir.join(name);
        std::fs::write(&path, super::mesh_gen::urdf(&*uri)).unwrap();
        let robot = workcell::robot::Robot::from_file_with(
            &path,
            &workcell::robot::mesh::MeshSources::default(),
        )
        .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert_eq!(robot.meshes.len(), by_package.meshes.len());
        for (a, b) in robot.meshes.iter().zip(&by_package.meshes) {
            assert_eq!(a.mesh, b.mesh, "{name}: {}", a.link);
            assert_eq!(
                std::fs::canonicalize(&a.path).unwrap(),
                std::fs::canonicalize(&b.path).unwrap()
            );
        }
    }
}
