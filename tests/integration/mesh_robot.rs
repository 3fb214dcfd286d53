//! A Table-1-shaped arm (the dimensions of `robots/kuka_kr.urdf`) laid out the way the
//! ROS-Industrial packages publish robots, generated here (no vendor file is copied):
//! `base_link` root with a fixed `base` leaf, negative axes (`0 0 -1`, `-1 0 0`), fixed
//! `flange` and `tool0` (xyz 0.158 0 0, rpy 0 90° 0: the KR 16 convention), xacro namespace,
//! `<transmission>`, `<gazebo>`, `<safety_controller>`, `effort="0"`, and STL (binary and
//! ASCII), OBJ and DAE collision meshes in `<dir>/my_robot_support/meshes/` with a
//! `package.xml`. Tests: loading through each `package://` route, frames against an
//! independent 4×4 FK, meshes placed in their body frames, and the error paths.

use std::f64::consts::FRAC_PI_2;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A mesh as plain vertices and triangles, in the file's own units.
#[derive(Clone)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[usize; 3]>,
}

/// An axis-aligned box from `lo` to `hi`.
pub fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> Mesh {
    let mut vertices = Vec::new();
    for k in 0..8 {
        vertices.push([
            if k & 1 == 0 { lo[0] } else { hi[0] },
            if k & 2 == 0 { lo[1] } else { hi[1] },
            if k & 4 == 0 { lo[2] } else { hi[2] },
        ]);
    }
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        vertices,
        triangles,
    }
}

/// A closed cylinder of radius `r` along `axis` (0 = x, 2 = z) from `from` to `to`.
pub fn cylinder(r: f64, axis: usize, from: f64, to: f64, segments: usize) -> Mesh {
    let (u, v) = match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let mut vertices = Vec::new();
    for end in [from, to] {
        for s in 0..segments {
            let a = std::f64::consts::TAU * s as f64 / segments as f64;
            let mut p = [0.0; 3];
            p[axis] = end;
            p[u] = r * a.cos();
            p[v] = r * a.sin();
            vertices.push(p);
        }
    }
    let mut c0 = [0.0; 3];
    c0[axis] = from;
    let mut c1 = [0.0; 3];
    c1[axis] = to;
    vertices.push(c0);
    vertices.push(c1);
    let (bottom, top) = (2 * segments, 2 * segments + 1);
    let mut triangles = Vec::new();
    for s in 0..segments {
        let n = (s + 1) % segments;
        triangles.push([s, n, segments + n]);
        triangles.push([s, segments + n, segments + s]);
        triangles.push([bottom, n, s]);
        triangles.push([top, segments + s, segments + n]);
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// A UV sphere of radius `r` about the origin (the rounded wrist).
pub fn ball(r: f64, stacks: usize, slices: usize) -> Mesh {
    let mut vertices = vec![[0.0, 0.0, r], [0.0, 0.0, -r]];
    for i in 1..stacks {
        let phi = std::f64::consts::PI * i as f64 / stacks as f64;
        for j in 0..slices {
            let th = std::f64::consts::TAU * j as f64 / slices as f64;
            vertices.push([
                r * phi.sin() * th.cos(),
                r * phi.sin() * th.sin(),
                r * phi.cos(),
            ]);
        }
    }
    let ring = |i: usize, j: usize| 2 + (i - 1) * slices + j % slices;
    let mut triangles = Vec::new();
    for j in 0..slices {
        triangles.push([0, ring(1, j), ring(1, j + 1)]);
        triangles.push([1, ring(stacks - 1, j + 1), ring(stacks - 1, j)]);
    }
    for i in 1..stacks - 1 {
        for j in 0..slices {
            triangles.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            triangles.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

pub fn binary_stl(mesh: &Mesh) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        out.extend_from_slice(&[0u8; 12]);
        for &i in t {
            for c in mesh.vertices[i] {
                out.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

pub fn ascii_stl(mesh: &Mesh) -> String {
    let mut out = String::from("solid part\n");
    for t in &mesh.triangles {
        out.push_str("  facet normal 0 0 0\n    outer loop\n");
        for &i in t {
            let v = mesh.vertices[i];
            let _ = writeln!(out, "      vertex {:e} {:e} {:e}", v[0], v[1], v[2]);
        }
        out.push_str("    endloop\n  endfacet\n");
    }
    out.push_str("endsolid part\n");
    out
}

pub fn obj(mesh: &Mesh) -> String {
    let mut out = String::from("# generated\no part\n");
    for v in &mesh.vertices {
        let _ = writeln!(out, "v {} {} {}", v[0], v[1], v[2]);
    }
    for t in &mesh.triangles {
        let _ = writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    out
}

pub fn dae(mesh: &Mesh) -> String {
    let positions: Vec<String> = mesh
        .vertices
        .iter()
        .flat_map(|v| v.iter().map(ToString::to_string))
        .collect();
    let indices: Vec<String> = mesh
        .triangles
        .iter()
        .flat_map(|t| t.iter().map(ToString::to_string))
        .collect();
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="part-mesh" name="part">
      <mesh>
        <source id="part-positions">
          <float_array id="part-positions-array" count="{np}">{p}</float_array>
          <technique_common><accessor source="#part-positions-array" count="{nv}" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
          </accessor></technique_common>
        </source>
        <vertices id="part-vertices"><input semantic="POSITION" source="#part-positions"/></vertices>
        <triangles count="{nt}"><input semantic="VERTEX" source="#part-vertices" offset="0"/><p>{i}</p></triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="part" name="part"><instance_geometry url="#part-mesh"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"##,
        np = positions.len(),
        p = positions.join(" "),
        nv = mesh.vertices.len(),
        nt = mesh.triangles.len(),
        i = indices.join(" "),
    )
}

/// One revolute joint of the generated arm: parent origin `xyz`, `rpy`, axis, limits (rad).
pub struct JointSpec {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub axis: [f64; 3],
    pub limits: [f64; 2],
}

fn deg(d: [f64; 2]) -> [f64; 2] {
    [d[0].to_radians(), d[1].to_radians()]
}

/// The arm's six joints: Table 1's 280/715, 615 and 540 mm in the ROS-Industrial KUKA layout
/// (zero pose: upper arm and forearm along x), with KUKA's negative axes.
pub fn joints() -> [JointSpec; 6] {
    [
        JointSpec {
            xyz: [0.0, 0.0, 0.0],
            rpy: [0.0; 3],
            axis: [0.0, 0.0, -1.0],
            limits: deg([-170.0, 170.0]),
        },
        JointSpec {
            xyz: [0.28, 0.0, 0.715],
            rpy: [0.0; 3],
            axis: [0.0, 1.0, 0.0],
            limits: deg([-115.0, 60.0]),
        },
        JointSpec {
            xyz: [0.615, 0.0, 0.0],
            rpy: [0.0; 3],
            axis: [0.0, 1.0, 0.0],
            limits: deg([-120.0, 150.0]),
        },
        JointSpec {
            xyz: [0.0, 0.0, 0.0],
            rpy: [0.0; 3],
            axis: [-1.0, 0.0, 0.0],
            limits: deg([-170.0, 170.0]),
        },
        JointSpec {
            xyz: [0.54, 0.0, 0.0],
            rpy: [0.0; 3],
            axis: [0.0, -1.0, 0.0],
            limits: deg([-120.0, 120.0]),
        },
        JointSpec {
            xyz: [0.0, 0.0, 0.0],
            rpy: [0.0; 3],
            axis: [-1.0, 0.0, 0.0],
            limits: deg([-350.0, 350.0]),
        },
    ]
}

/// `tool0` in `flange`: KUKA's `$FLANGE` convention on the KR 16.
pub const TOOL0_XYZ: [f64; 3] = [0.158, 0.0, 0.0];
pub const TOOL0_RPY: [f64; 3] = [0.0, FRAC_PI_2, 0.0];

/// One link's collision mesh: file name, the mesh, `scale`, collision origin xyz/rpy.
pub struct LinkMeshSpec {
    pub file: &'static str,
    pub mesh: Mesh,
    pub scale: [f64; 3],
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

/// Meshes of `base_link`, `link_1` … `link_6`, in their link frames (after scale and origin).
pub fn link_meshes() -> Vec<LinkMeshSpec> {
    let none = [0.0; 3];
    vec![
        LinkMeshSpec {
            file: "base_link.stl",
            mesh: cuboid([-0.25, -0.25, 0.0], [0.25, 0.25, 0.3]),
            scale: [1.0; 3],
            xyz: none,
            rpy: none,
        },
        // Written in millimetres, scaled by 0.001 (as many vendor meshes are).
        LinkMeshSpec {
            file: "link_1.stl",
            mesh: cylinder(150.0, 2, 300.0, 700.0, 24),
            scale: [0.001; 3],
            xyz: none,
            rpy: none,
        },
        LinkMeshSpec {
            file: "link_2_ascii.stl",
            mesh: cuboid([-0.05, -0.1, -0.1], [0.665, 0.1, 0.1]),
            scale: [1.0; 3],
            xyz: none,
            rpy: none,
        },
        LinkMeshSpec {
            file: "link_3.obj",
            mesh: cylinder(0.11, 0, -0.1, 0.1, 20),
            scale: [1.0; 3],
            xyz: none,
            rpy: none,
        },
        LinkMeshSpec {
            file: "link_4.dae",
            mesh: cuboid([0.0, -0.075, -0.075], [0.45, 0.075, 0.075]),
            scale: [1.0; 3],
            xyz: none,
            rpy: none,
        },
        LinkMeshSpec {
            file: "link_5.stl",
            mesh: ball(0.1, 8, 12),
            scale: [1.0; 3],
            xyz: none,
            rpy: none,
        },
        // A z cylinder turned onto x by the collision origin, stretched by a non-uniform scale.
        LinkMeshSpec {
            file: "link_6_ascii.stl",
            mesh: cylinder(0.06, 2, 0.0, 0.1, 16),
            scale: [1.0, 1.0, 1.58],
            xyz: [0.0, 0.0, 0.0],
            rpy: [0.0, FRAC_PI_2, 0.0],
        },
    ]
}

/// Names of the URDF links carrying `link_meshes()`, in order.
pub const MESH_LINKS: [&str; 7] = [
    "base_link",
    "link_1",
    "link_2",
    "link_3",
    "link_4",
    "link_5",
    "link_6",
];

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// The URDF text; `uri(file)` makes each mesh filename (`package://…`, relative, `file://`).
pub fn urdf(uri: &dyn Fn(&str) -> String) -> String {
    urdf_with(&|m: &LinkMeshSpec| {
        format!(
            "<mesh filename=\"{}\" scale=\"{}\"/>",
            uri(m.file),
            v3(m.scale)
        )
    })
}

/// The URDF text with `geometry(mesh)` as each link's collision geometry (visuals are small
/// spheres).
pub fn urdf_with(geometry: &dyn Fn(&LinkMeshSpec) -> String) -> String {
    let meshes = link_meshes();
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<robot name=\"my_robot\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n",
    );
    for (name, m) in MESH_LINKS.iter().zip(&meshes) {
        let _ = writeln!(
            out,
            "  <link name=\"{name}\">\n    <visual><geometry><sphere radius=\"0.01\"/></geometry><material name=\"grey\"><color rgba=\"0.5 0.5 0.5 1\"/></material></visual>\n    <collision><origin xyz=\"{xyz}\" rpy=\"{rpy}\"/><geometry>{g}</geometry><material name=\"grey\"/></collision>\n  </link>",
            g = geometry(m),
            xyz = v3(m.xyz),
            rpy = v3(m.rpy),
        );
    }
    for leaf in ["base", "flange", "tool0"] {
        let _ = writeln!(out, "  <link name=\"{leaf}\"/>");
    }
    let _ = writeln!(
        out,
        "  <joint name=\"base_link-base\" type=\"fixed\"><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><parent link=\"base_link\"/><child link=\"base\"/></joint>"
    );
    for (i, j) in joints().iter().enumerate() {
        let _ = writeln!(
            out,
            "  <joint name=\"joint_a{n}\" type=\"revolute\">\n    <origin xyz=\"{xyz}\" rpy=\"{rpy}\"/><parent link=\"{p}\"/><child link=\"link_{n}\"/><axis xyz=\"{a}\"/>\n    <limit lower=\"{lo}\" upper=\"{hi}\" effort=\"0\" velocity=\"3.0\"/>\n    <safety_controller soft_lower_limit=\"{lo}\" soft_upper_limit=\"{hi}\" k_position=\"100\" k_velocity=\"2\"/>\n  </joint>",
            n = i + 1,
            xyz = v3(j.xyz),
            rpy = v3(j.rpy),
            p = MESH_LINKS[i],
            a = v3(j.axis),
            lo = j.limits[0],
            hi = j.limits[1],
        );
    }
    let _ = writeln!(
        out,
        "  <joint name=\"joint_a6-flange\" type=\"fixed\"><parent link=\"link_6\"/><child link=\"flange\"/><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/></joint>\n  <joint name=\"flange-tool0\" type=\"fixed\"><parent link=\"flange\"/><child link=\"tool0\"/><origin xyz=\"{}\" rpy=\"{}\"/></joint>",
        v3(TOOL0_XYZ),
        v3(TOOL0_RPY)
    );
    out.push_str("  <transmission name=\"trans_a1\"><type>transmission_interface/SimpleTransmission</type><joint name=\"joint_a1\"><hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface></joint></transmission>\n");
    out.push_str("  <gazebo reference=\"link_1\"><material>Gazebo/Orange</material></gazebo>\n");
    out.push_str("</robot>\n");
    out
}

/// Writes `<root>/my_robot_support/{package.xml, meshes/collision/*, urdf/my_robot.urdf}`
/// (mesh URIs `package://my_robot_support/meshes/collision/FILE`) and returns the URDF path.
pub fn write_package(root: &Path) -> PathBuf {
    write_package_as(root, "my_robot_support")
}

/// As [`write_package`], with the package directory called `dir_name` (its `package.xml`
/// still names `my_robot_support`).
pub fn write_package_as(root: &Path, dir_name: &str) -> PathBuf {
    let pkg = root.join(dir_name);
    let meshes = pkg.join("meshes/collision");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::write(
        pkg.join("package.xml"),
        "<?xml version=\"1.0\"?>\n<package format=\"2\">\n  <name>my_robot_support</name>\n  <version>0.1.0</version>\n</package>\n",
    )
    .unwrap();
    for m in link_meshes() {
        let path = meshes.join(m.file);
        if m.file.ends_with("_ascii.stl") {
            std::fs::write(path, ascii_stl(&m.mesh)).unwrap();
        } else if m.file.ends_with(".stl") {
            std::fs::write(path, binary_stl(&m.mesh)).unwrap();
        } else if m.file.ends_with(".obj") {
            std::fs::write(path, obj(&m.mesh)).unwrap();
        } else {
            std::fs::write(path, dae(&m.mesh)).unwrap();
        }
    }
    let urdf_path = pkg.join("urdf/my_robot.urdf");
    let text = urdf(&|f| format!("package://my_robot_support/meshes/collision/{f}"));
    std::fs::write(&urdf_path, text).unwrap();
    urdf_path
}

/// A fresh directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("mesh_robot")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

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
fn a_scene_packages_table_resolves_and_unfitted_meshes_refuse_planning() {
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
    for cmd in ["check", "plan"] {
        let (code, _, err) = workcell(&[cmd, with_table.to_str().unwrap()], &[]);
        assert_eq!(code, 1, "{cmd}: {err}");
        assert!(
            err.contains(
                "link base_link has mesh collision geometry; SSVs must be fitted (not wired yet)"
            ),
            "{cmd}: {err}"
        );
        assert!(err.contains("with.toml:"), "{err}");
    }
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
