//! The generator of the test arm `mesh_robot` checks (and `benches/mesh_load.rs` times): a
//! Table-1-shaped arm in the ROS-Industrial layout with STL (binary and ASCII), OBJ and DAE
//! collision meshes written into a `package://` directory tree. Written here, not copied.

use std::f64::consts::FRAC_PI_2;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
