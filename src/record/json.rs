//! The JSON documents of `check --json` and `inspect --json` (documented in README.md). Plain
//! serde structs; all lengths in metres, angles in radians, matrices row-major. Field order is
//! fixed by the struct order and every list is in model or scene order, so output is stable.

use nalgebra::{Isometry3, Matrix6, Point3};
use serde::Serialize;

use crate::collision::PairClearance;
use crate::geometry::Ssv;
use crate::robot::{Kinematics, Robot, Singularity};
use crate::scene::Scene;

#[derive(Debug, Serialize)]
/// One SSV in world coordinates as written by `check --json` and `inspect --json`.
pub struct SsvJson {
    /// Shape name: `link/shape` for an arm, the obstacle name for an obstacle.
    pub name: String,
    /// `point`, `line` or `rect`.
    pub kind: &'static str,
    /// point: `[center]`; line: `[a, b]`; rect: its four corners, counter-clockwise about `axes[0] × axes[1]`.
    pub points_m: Vec<[f64; 3]>,
    /// Sweep radius (m) around the core primitive.
    pub radius_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Rect only: centre of the rectangle (m, world frame).
    pub center_m: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Rect only: the rectangle's two unit edge directions (world frame).
    pub axes: Option<[[f64; 3]; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Rect only: half lengths along `axes[0]` and `axes[1]` (m).
    pub half_extents_m: Option<[f64; 2]>,
}

/// A point as `[x, y, z]` in the units it is stored in (m here).
pub fn p3(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

impl SsvJson {
    /// The JSON form of `ssv` (already in the world frame) under `name`.
    pub fn new(name: &str, ssv: &Ssv) -> SsvJson {
        let mut out = SsvJson {
            name: name.to_string(),
            kind: ssv.kind(),
            points_m: Vec::new(),
            radius_m: ssv.radius(),
            center_m: None,
            axes: None,
            half_extents_m: None,
        };
        match ssv {
            Ssv::Point(p) => out.points_m.push(p3(&p.center)),
            Ssv::Line(l) => out.points_m.extend([p3(&l.a), p3(&l.b)]),
            Ssv::Rect(r) => {
                let (u, v) = (r.axes[0] * r.half_extents[0], r.axes[1] * r.half_extents[1]);
                for (su, sv) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
                    out.points_m.push(p3(&(r.center + u * su + v * sv)));
                }
                out.center_m = Some(p3(&r.center));
                out.axes = Some([
                    [r.axes[0].x, r.axes[0].y, r.axes[0].z],
                    [r.axes[1].x, r.axes[1].y, r.axes[1].z],
                ]);
                out.half_extents_m = Some(r.half_extents);
            }
        }
        out
    }
}

#[derive(Debug, Serialize)]
/// A named rigid frame `world_from_frame`: translation (m) and rotation.
pub struct FrameJson {
    /// Frame name, e.g. `base`, `link_3`, `flange`.
    pub name: String,
    /// Origin of the frame in the world (m).
    pub translation_m: [f64; 3],
    /// Unit quaternion [x, y, z, w].
    pub rotation_xyzw: [f64; 4],
    /// The 4x4 homogeneous matrix `world_from_frame`, row-major.
    pub matrix: [[f64; 4]; 4],
}

impl FrameJson {
    /// The JSON form of `world_from_frame`, named `name`.
    pub fn new(name: impl Into<String>, world_from_frame: &Isometry3<f64>) -> FrameJson {
        let t = world_from_frame.translation.vector;
        let q = world_from_frame.rotation.coords;
        let h = world_from_frame.to_homogeneous();
        let mut matrix = [[0.0; 4]; 4];
        for (r, row) in matrix.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x = h[(r, c)];
            }
        }
        FrameJson {
            name: name.into(),
            translation_m: [t.x, t.y, t.z],
            rotation_xyzw: [q.x, q.y, q.z, q.w],
            matrix,
        }
    }
}

#[derive(Debug, Serialize)]
/// The nearest pair between two shapes: signed distance and witness points.
pub struct ClearanceJson {
    /// First shape (`arm/shape` or obstacle name).
    pub a: String,
    /// Second shape (`arm/shape` or obstacle name).
    pub b: String,
    /// Signed surface distance (m); negative = overlap.
    pub distance_m: f64,
    /// Witness point on `a`'s surface (m, world frame).
    pub witness_a_m: [f64; 3],
    /// Witness point on `b`'s surface (m, world frame).
    pub witness_b_m: [f64; 3],
}

impl ClearanceJson {
    /// `p` with its volumes named as in `scene`.
    pub fn new(p: &PairClearance, scene: &Scene) -> Self {
        ClearanceJson {
            a: p.a.name(scene).to_string(),
            b: p.b.name(scene).to_string(),
            distance_m: p.distance_m,
            witness_a_m: p3(&p.witness_a),
            witness_b_m: p3(&p.witness_b),
        }
    }
}

#[derive(Debug, Serialize)]
/// The singularity measures of one configuration and the threshold they are judged by.
pub struct SingularityJson {
    /// `det J` of the 6×6 flange Jacobian (m³/rad⁶ scale: three linear rows).
    pub det_j: f64,
    /// Yoshikawa's `sqrt(det(J Jᵀ))` (= `|det J|` for 6 joints).
    pub manipulability: f64,
    /// Shoulder measure in [0, 1] (wrist-centre distance from axis 1, normalised); 0 at the singularity.
    pub shoulder: f64,
    /// Elbow measure in [0, 1]; 0 with the elbow stretched or folded.
    pub elbow: f64,
    /// Wrist measure in [0, 1] (`|det [z4 z5 z6]|`); 0 with the wrist axes coplanar.
    pub wrist: f64,
    /// A measure below this threshold counts as singular.
    pub threshold: f64,
    /// `null` when non-singular, else `shoulder`, `elbow` or `wrist`.
    pub kind: Option<String>,
}

impl SingularityJson {
    /// The JSON form of `s`, judged against `threshold`.
    pub fn new(s: &Singularity, threshold: f64) -> Self {
        SingularityJson {
            det_j: s.det,
            manipulability: s.manipulability,
            shoulder: s.shoulder,
            elbow: s.elbow,
            wrist: s.wrist,
            threshold,
            kind: s.kind.map(|k| k.to_string()),
        }
    }
}

#[derive(Debug, Serialize)]
/// Frames and world-frame SSVs of a robot at one configuration.
pub struct PoseJson {
    /// `link_frames[i]` is `world_from_link_i` (link 0 = base), the frames the link SSVs are
    /// written in; `dh_frames[i]` is the paper's frame i (standard DH, frame 0 = base).
    pub link_frames: Vec<FrameJson>,
    /// Standard DH frames `world_from_dh_i`, frame 0 = base.
    pub dh_frames: Vec<FrameJson>,
    /// `world_from_flange`: the tool flange frame.
    pub flange: FrameJson,
    /// Every link SSV of the robot, in the world frame, in the robot's shape order.
    pub ssvs: Vec<SsvJson>,
}

impl PoseJson {
    /// The pose of `robot` from its kinematics `kin` and its world-frame `ssvs`.
    pub fn new(robot: &Robot, kin: &Kinematics, ssvs: &[Ssv]) -> PoseJson {
        PoseJson {
            link_frames: robot
                .links
                .iter()
                .zip(&kin.world_from_link)
                .map(|(n, f)| FrameJson::new(n.clone(), f))
                .collect(),
            dh_frames: kin
                .world_from_dh
                .iter()
                .enumerate()
                .map(|(i, f)| FrameJson::new(format!("dh{i}"), f))
                .collect(),
            flange: FrameJson::new("flange", &kin.world_from_flange),
            ssvs: robot
                .shapes
                .iter()
                .zip(ssvs)
                .map(|(s, v)| SsvJson::new(&s.name, v))
                .collect(),
        }
    }
}

#[derive(Debug, Serialize)]
/// One joint's name, limits (rad) and velocity limit (rad/s).
pub struct JointJson {
    /// Joint name from the robot file.
    pub name: String,
    /// Lower limit (rad).
    pub lower_rad: f64,
    /// Upper limit (rad).
    pub upper_rad: f64,
    /// Velocity limit (rad/s).
    pub velocity_rad_s: f64,
}

impl JointJson {
    /// Every joint of `robot`, in chain order.
    pub fn list(robot: &Robot) -> Vec<JointJson> {
        robot
            .joints
            .iter()
            .map(|j| JointJson {
                name: j.name.clone(),
                lower_rad: j.lower_rad,
                upper_rad: j.upper_rad,
                velocity_rad_s: j.velocity_rad_s,
            })
            .collect()
    }
}

/// The six rows of `m`, row-major.
pub fn matrix6_rows(m: &Matrix6<f64>) -> Vec<[f64; 6]> {
    (0..6)
        .map(|r| {
            let mut row = [0.0; 6];
            for (c, x) in row.iter_mut().enumerate() {
                *x = m[(r, c)];
            }
            row
        })
        .collect()
}

/// `check --json`.
#[derive(Debug, Serialize)]
pub struct CheckJson {
    /// The scene's name, file and margin.
    pub scene: SceneJson,
    /// Every arm, in scene order.
    pub arms: Vec<ArmJson>,
    /// Every obstacle, in scene order.
    pub obstacles: Vec<ObstacleJson>,
    /// Start and goal of every arm, with their clearances (arm order, then start before goal).
    pub endpoints: Vec<EndpointJson>,
    /// True exactly when the planner could start on this scene (the readiness check passed).
    pub usable: bool,
    /// Why the scene is unusable, one sentence each; empty when `usable`.
    pub problems: Vec<String>,
}

#[derive(Debug, Serialize)]
/// The scene's identity and safety margin.
pub struct SceneJson {
    /// Scene name from its `name` key.
    pub name: String,
    /// The scene file as given on the command line.
    pub path: String,
    /// Minimum clearance (m) every pair must keep.
    pub safety_margin_m: f64,
}

#[derive(Debug, Serialize)]
/// One arm of the scene: robot, base frame, endpoints and planning settings.
pub struct ArmJson {
    /// Arm name from the scene.
    pub name: String,
    /// Robot name from its model file.
    pub robot: String,
    /// The robot file the arm was loaded from.
    pub robot_path: String,
    /// Number of joints.
    pub dof: usize,
    /// Every joint with its limits, in chain order.
    pub joints: Vec<JointJson>,
    /// `world_from_base`: where the arm's base sits.
    pub world_from_base: FrameJson,
    /// Start configuration (rad), one value per joint.
    pub start_rad: Vec<f64>,
    /// Goal configuration (rad), one value per joint.
    pub goal_rad: Vec<f64>,
    /// 0-based indices of the joints the lattice plans over.
    pub planning_joints: Vec<usize>,
    /// Lattice step (rad) of every planning joint.
    pub resolution_rad: f64,
    /// Singularity threshold the C-space builder blocks nodes below.
    pub singularity_threshold: f64,
}

#[derive(Debug, Serialize)]
/// One static obstacle: its SSV and, for a box, its size and frame.
pub struct ObstacleJson {
    /// Obstacle name from the scene.
    pub name: String,
    /// `sphere`, `capsule`, `platform` or `box`.
    pub kind: &'static str,
    /// The obstacle's SSV in the world frame.
    pub ssv: SsvJson,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Box only: full edge lengths (m) along the box frame's x, y, z.
    pub box_size_m: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Box only: `world_from_box`, the box's centre frame.
    pub world_from_box: Option<FrameJson>,
}

#[derive(Debug, Serialize)]
/// One arm at its start or goal, with every clearance `check` reports.
pub struct EndpointJson {
    /// Arm name.
    pub arm: String,
    /// `start` or `goal`; other arms are at the same endpoint.
    pub endpoint: &'static str,
    /// The configuration (rad), one value per joint.
    pub joints_rad: Vec<f64>,
    /// Frames and SSVs at that configuration.
    pub pose: PoseJson,
    /// Clearance to each obstacle, in scene order.
    pub obstacle_clearances: Vec<ClearanceJson>,
    /// Clearance to each other arm at the same endpoint, in scene order.
    pub arm_clearances: Vec<ClearanceJson>,
    /// Nearest pair among the arm's own non-adjacent shapes; `None` when no pair is checked.
    pub self_clearance: Option<ClearanceJson>,
    /// `null` when the robot has no spherical wrist.
    pub singularity: Option<SingularityJson>,
}

#[derive(Debug, Serialize)]
/// One named robot frame at the inspected configuration.
pub struct NamedFrameJson {
    /// The body (a link of `pose.link_frames`) the frame moves with.
    pub body: String,
    /// The frame in the world.
    pub frame: FrameJson,
}

#[derive(Debug, Serialize)]
/// One loaded collision mesh.
pub struct MeshJson {
    /// The URDF link.
    pub link: String,
    /// `<mesh filename>` as written.
    pub uri: String,
    /// The file it resolved to.
    pub path: String,
    /// Vertex count.
    pub vertices: usize,
    /// Triangle count.
    pub triangles: usize,
}

/// The `check --json` document for `scene`: arms, obstacles, endpoint clearances and readiness.
pub fn check_json(
    scene: &Scene,
    reports: &[crate::collision::EndpointReport],
    problems: &[crate::collision::Problem],
) -> CheckJson {
    use crate::scene::ObstacleKind;
    CheckJson {
        scene: SceneJson {
            name: scene.name.clone(),
            path: scene.path.display().to_string(),
            safety_margin_m: scene.safety_margin_m,
        },
        arms: scene
            .arms
            .iter()
            .map(|a| ArmJson {
                name: a.name.clone(),
                robot: a.robot.name.clone(),
                robot_path: a.robot_path.display().to_string(),
                dof: a.robot.dof(),
                joints: JointJson::list(&a.robot),
                world_from_base: FrameJson::new("base", &a.world_from_base),
                start_rad: a.start_rad.clone(),
                goal_rad: a.goal_rad.clone(),
                planning_joints: a.planning.joints.iter().map(|j| j + 1).collect(),
                resolution_rad: a.planning.resolution_rad,
                singularity_threshold: a.planning.singularity_threshold,
            })
            .collect(),
        obstacles: scene
            .obstacles
            .iter()
            .map(|o| {
                let (box_size_m, world_from_box) = match &o.kind {
                    ObstacleKind::Box {
                        world_from_box,
                        size_m,
                    } => (Some(*size_m), Some(FrameJson::new("box", world_from_box))),
                    _ => (None, None),
                };
                ObstacleJson {
                    name: o.name.clone(),
                    kind: o.kind.as_str(),
                    ssv: SsvJson::new(&o.name, &o.ssv),
                    box_size_m,
                    world_from_box,
                }
            })
            .collect(),
        endpoints: reports
            .iter()
            .map(|r| {
                let arm = &scene.arms[r.arm];
                EndpointJson {
                    arm: arm.name.clone(),
                    endpoint: r.endpoint.as_str(),
                    joints_rad: r.posed.q.clone(),
                    pose: PoseJson::new(&arm.robot, &r.posed.kin, &r.posed.ssvs),
                    obstacle_clearances: r
                        .clearance
                        .obstacles
                        .iter()
                        .map(|p| ClearanceJson::new(p, scene))
                        .collect(),
                    arm_clearances: r
                        .clearance
                        .other_arms
                        .iter()
                        .map(|p| ClearanceJson::new(p, scene))
                        .collect(),
                    self_clearance: r
                        .clearance
                        .self_collision
                        .as_ref()
                        .map(|p| ClearanceJson::new(p, scene)),
                    singularity: r
                        .singularity
                        .as_ref()
                        .map(|s| SingularityJson::new(s, arm.planning.singularity_threshold)),
                }
            })
            .collect(),
        usable: problems.is_empty(),
        problems: problems
            .iter()
            .map(std::string::ToString::to_string)
            .collect(),
    }
}

/// `inspect --json`.
#[derive(Debug, Serialize)]
pub struct InspectJson {
    /// Robot name from its model file.
    pub robot: String,
    /// The robot file as given on the command line.
    pub path: String,
    /// Number of joints.
    pub dof: usize,
    /// Every joint with its limits, in chain order.
    pub joints: Vec<JointJson>,
    /// The configuration inspected (rad), one value per joint.
    pub joints_rad: Vec<f64>,
    /// Frames and SSVs at that configuration (base at the world origin).
    pub pose: PoseJson,
    /// Geometric Jacobian at the flange origin in the world (= base) frame: rows vx, vy, vz (m/rad),
    /// wx, wy, wz (rad/rad); one column per joint.
    pub jacobian: Vec<[f64; 6]>,
    /// `null` when the robot has no spherical wrist.
    pub singularity: Option<SingularityJson>,
    /// Every named frame of the robot (URDF links, fixed frames included) in the world, with
    /// the body it moves with.
    pub frames: Vec<NamedFrameJson>,
    /// The TCP frame's name (`pose.flange` is its pose).
    pub tcp_frame: String,
    /// Which singularity measure decides for this robot.
    pub singularity_measure: String,
    /// The normalised Jacobian measure in [0, 1] (see `Singularity::jacobian`).
    pub jacobian_measure: Option<f64>,
    /// Collision meshes, in link order.
    pub meshes: Vec<MeshJson>,
    /// Where the meshes' SSVs came from and how tight they are; absent for a robot without
    /// meshes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fitted: Option<FittedJson>,
}

/// The mesh SSVs of an `inspect`ed robot.
#[derive(Debug, Serialize)]
pub struct FittedJson {
    /// `sidecar` or `fitted on load`.
    pub source: String,
    /// The sidecar file, when one was read.
    pub sidecar: Option<String>,
    /// One entry per fitted SSV.
    pub shapes: Vec<FittedShapeJson>,
}

/// One fitted SSV's figures.
#[derive(Debug, Serialize)]
pub struct FittedShapeJson {
    /// Shape name (`LINK` or `LINK.K`).
    pub name: String,
    /// The link it is on.
    pub link: String,
    /// `point`, `line` or `rect`.
    pub kind: String,
    /// SSV volume over hull volume.
    pub volume_ratio: f64,
    /// Signed distance (mm) of the worst mesh vertex (≤ 1e-6: proven inside).
    pub worst_distance_mm: f64,
    /// Largest outward gap (mm), sampled (an estimate from below).
    pub outward_gap_mm: f64,
}

impl FittedJson {
    /// The figures of `origin`, `None` for a robot's own primitives.
    pub fn new(origin: &crate::robot::fitted::SsvOrigin) -> Option<FittedJson> {
        use crate::robot::fitted::SsvOrigin;
        let (source, sidecar, shapes) = match origin {
            SsvOrigin::Primitives => return None,
            SsvOrigin::Sidecar { path, shapes } => {
                ("sidecar", Some(path.display().to_string()), shapes)
            }
            SsvOrigin::FittedOnLoad { shapes, .. } => ("fitted on load", None, shapes),
        };
        Some(FittedJson {
            source: source.to_string(),
            sidecar,
            shapes: shapes
                .iter()
                .map(|s| FittedShapeJson {
                    name: s.name.clone(),
                    link: s.link.clone(),
                    kind: s.kind.to_string(),
                    volume_ratio: s.volume_ratio,
                    worst_distance_mm: s.worst_distance_mm,
                    outward_gap_mm: s.outward_gap_mm,
                })
                .collect(),
        })
    }
}
