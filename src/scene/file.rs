//! The scene file as written on disk: serde structs with units in the key names. Nothing here is
//! validated; `load` turns a `SceneFile` into a `Scene` once.

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// A scene file (TOML) as written; `Scene::load` validates it. Unknown keys are errors.
pub struct SceneFile {
    /// `name`: the scene's name, shown in every output.
    pub name: String,
    /// Interference threshold: two volumes closer than this are in collision.
    pub safety_margin_mm: f64,
    #[serde(default)]
    /// `[planning]`: defaults shared by every arm.
    pub planning: PlanningFile,
    #[serde(default)]
    /// `[[arm]]`: the arms, in order.
    pub arm: Vec<ArmFile>,
    #[serde(default)]
    /// `[[sphere]]`: ball obstacles.
    pub sphere: Vec<SphereFile>,
    #[serde(default)]
    /// `[[capsule]]`: capsule obstacles.
    pub capsule: Vec<CapsuleFile>,
    #[serde(default)]
    /// `[[platform]]`: rounded-plate obstacles.
    pub platform: Vec<PlatformFile>,
    #[serde(default, rename = "box")]
    /// `[[box]]`: box obstacles (each becomes one rectangle SSV).
    pub boxes: Vec<BoxFile>,
    #[serde(default)]
    /// `[packages]`: `NAME = "DIR"`, the directory of ROS package NAME for `package://` mesh
    /// URIs, relative to the scene file.
    pub packages: std::collections::BTreeMap<String, String>,
}

/// Planning options shared by every arm; an arm's own `[arm.planning]` overrides them.
#[derive(Debug, Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
pub struct PlanningFile {
    /// 1-based joint numbers searched on the lattice (default `[1, 2, 3]`).
    pub joints: Option<Vec<i64>>,
    /// Lattice step in degrees (default 1).
    pub resolution_deg: Option<f64>,
    /// Dimensionless singularity threshold (default 0.01).
    pub singularity_threshold: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    pub name: String,
    /// Robot model, `.dh.toml` or `.urdf`, relative to the scene file.
    pub robot: String,
    #[serde(default)]
    pub base_xyz_mm: Option<[f64; 3]>,
    /// Roll, pitch, yaw about fixed x, y, z (URDF convention).
    #[serde(default)]
    pub base_rpy_deg: Option<[f64; 3]>,
    pub start_deg: Vec<f64>,
    pub goal_deg: Vec<f64>,
    #[serde(default)]
    pub planning: Option<PlanningFile>,
    /// The robot frame used as the TCP (Cartesian cost, C-space points); default the last frame
    /// of the chain (the flange).
    #[serde(default)]
    pub tcp_link: Option<String>,
    /// The robot's SSV sidecar (`workcell fit --out`), relative to the scene file; without it a
    /// robot with collision meshes is fitted on load.
    #[serde(default)]
    pub ssv: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereFile {
    pub name: String,
    pub center_mm: [f64; 3],
    pub radius_mm: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleFile {
    pub name: String,
    pub a_mm: [f64; 3],
    pub b_mm: [f64; 3],
    pub radius_mm: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformFile {
    pub name: String,
    pub center_mm: [f64; 3],
    #[serde(default)]
    pub rpy_deg: Option<[f64; 3]>,
    /// Half extents of the rectangle along its local x and y.
    pub half_extents_mm: [f64; 2],
    /// Sweep radius: the platform's half thickness and the rounding of its edges.
    pub radius_mm: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxFile {
    pub name: String,
    pub center_mm: [f64; 3],
    #[serde(default)]
    pub rpy_deg: Option<[f64; 3]>,
    /// Full edge lengths along the box's local x, y, z.
    pub size_mm: [f64; 3],
}
