//! Scenes: the workcell file (arms, obstacles, safety margin, planning options) loaded once into
//! validated types. Clearances between them are `collision`'s.
//! Downstream code trusts a `Scene`: every value in it is finite, in range and in SI units.

mod file;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::files::{FileError, Location, TomlSource, at};
use crate::geometry::{LineSsv, PointSsv, RectSsv, Ssv};
use crate::human::Num;
use crate::robot::mesh::MeshSources;
use crate::robot::{Robot, RobotError};

pub use file::SceneFile;

/// The scene `workcell` uses when none is given.
pub const DEFAULT_SCENE: &str = "scenes/paper_workcell.toml";

/// Defaults of the `[planning]` table.
pub const DEFAULT_PLANNING_JOINTS: [usize; 3] = [0, 1, 2];
/// Lattice step (deg) of an arm without `resolution_deg`.
pub const DEFAULT_RESOLUTION_DEG: f64 = 1.0;
/// Singularity threshold of an arm without `singularity_threshold`.
pub const DEFAULT_SINGULARITY_THRESHOLD: f64 = crate::robot::DEFAULT_SINGULARITY_THRESHOLD;

/// Most planning joints one arm may have: the C-space lattice has at most three axes
/// (`cspace` builds a `Lattice<3>`).
pub const MAX_PLANNING_JOINTS: usize = 3;

/// Most arms in one scene. Coordination and every replay sample compare every pair of arms, so
/// work grows with the square of this; each arm also holds its own C-space (up to
/// `--max-nodes` nodes) in memory at once. The paper has two.
pub const MAX_ARMS: usize = 8;

/// Most obstacles in one scene: every C-space node is checked against every obstacle for each
/// of the arm's shapes. The paper has three.
pub const MAX_OBSTACLES: usize = 256;

/// Largest magnitude of a length in a scene file (mm): 1 km. Beyond this the metre-scale
/// geometry loses its sub-micrometre precision (and `1e308` overflows to infinity in squares).
pub const MAX_LENGTH_MM: f64 = 1e6;

/// Largest magnitude of an angle in a scene file (deg).
pub const MAX_ANGLE_DEG: f64 = 360.0;

/// Longest scene, arm or obstacle name: an arm's name becomes a file name (`--cspace-out
/// DIR/<arm>.ply`), which most file systems cap at 255 bytes, and every message quotes it.
pub const MAX_NAME_LEN: usize = 64;

#[derive(Debug, thiserror::Error)]
/// Why a scene could not be loaded; every variant names the file and field.
pub enum SceneError {
    #[error(transparent)]
    /// Reading, parsing or validating the scene file failed.
    File(#[from] FileError),
    /// `location` and `field` point at the arm's `robot` key, so a missing or unreadable robot
    /// file is named where the scene names it (the source names the resolved path).
    #[error(
        "{}: `{field}` of arm `{arm}`: cannot load robot model",
        at(scene, location)
    )]
    Robot {
        /// The scene file.
        scene: PathBuf,
        /// Line and column of the arm's `robot` key, when known.
        location: Option<Location>,
        /// The field path, e.g. `arm[1].robot`.
        field: String,
        /// Arm name.
        arm: String,
        #[source]
        /// Why the robot file failed.
        source: Box<RobotError>,
    },
    /// The arm's robot meshes could not be given SSVs: the sidecar its `ssv` key names is
    /// unreadable, stale or unproven, or fitting on load failed.
    #[error(
        "{}: `{field}` of arm `{arm}`: cannot give the robot's meshes SSVs",
        at(scene, location)
    )]
    Ssv {
        /// The scene file.
        scene: PathBuf,
        /// Line and column of the arm's `ssv` (or `robot`) key, when known.
        location: Option<Location>,
        /// The field path, e.g. `arm[1].ssv`.
        field: String,
        /// Arm name.
        arm: String,
        #[source]
        /// Why.
        source: Box<crate::robot::fitted::FittedError>,
    },
}

/// Planning options of one arm, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Planning {
    /// 0-based indices of the joints searched on the lattice, ascending.
    pub joints: Vec<usize>,
    /// Lattice step (rad) of every planning joint.
    pub resolution_rad: f64,
    /// Dimensionless; see `robot::Singularity`.
    pub singularity_threshold: f64,
}

#[derive(Debug, Clone)]
/// One arm of a validated scene: robot, base frame, endpoints, planning settings.
pub struct Arm {
    /// Arm name, unique in the scene.
    pub name: String,
    /// The loaded robot model.
    pub robot: Robot,
    /// The robot file as written in the scene and as resolved.
    pub robot_file: String,
    /// The robot file, resolved against the scene's directory.
    pub robot_path: PathBuf,
    /// Where the arm's base sits in the world.
    pub world_from_base: Isometry3<f64>,
    /// Start configuration (rad), one value per joint, within the limits.
    pub start_rad: Vec<f64>,
    /// Goal configuration (rad), one value per joint, within the limits.
    pub goal_rad: Vec<f64>,
    /// Planning joints, lattice resolution and singularity threshold.
    pub planning: Planning,
}

#[derive(Debug, Clone, PartialEq)]
/// The shape of a static obstacle; every kind is one SSV.
pub enum ObstacleKind {
    /// A point SSV (ball).
    Sphere,
    /// A line SSV (capsule).
    Capsule,
    /// A rectangle SSV (rounded plate).
    Platform,
    /// A box enclosed by a rectangle SSV over its two largest extents, swept by half the smallest
    /// (the paper's blocks). `size_m` are the full edge lengths in the box frame.
    Box {
        /// The box's centre frame in the world.
        world_from_box: Isometry3<f64>,
        /// Full edge lengths (m) along the box frame's x, y, z.
        size_m: [f64; 3],
    },
}

impl ObstacleKind {
    /// The kind's key in the scene file: `sphere`, `capsule`, `platform` or `box`.
    pub fn as_str(&self) -> &'static str {
        match self {
            ObstacleKind::Sphere => "sphere",
            ObstacleKind::Capsule => "capsule",
            ObstacleKind::Platform => "platform",
            ObstacleKind::Box { .. } => "box",
        }
    }
}

#[derive(Debug, Clone)]
/// One static obstacle: name, kind and its SSV in the world frame.
pub struct Obstacle {
    /// Obstacle name, unique in the scene.
    pub name: String,
    /// What the scene file declared.
    pub kind: ObstacleKind,
    /// The volume used for every distance, in the world frame.
    pub ssv: Ssv,
}

#[derive(Debug, Clone)]
/// A validated scene: arms and obstacles in world coordinates (m, rad); nothing downstream re-validates.
pub struct Scene {
    /// Scene name from its `name` key.
    pub name: String,
    /// The scene file it was loaded from.
    pub path: PathBuf,
    /// The scene file's bytes, kept so plans can name the exact scene they belong to.
    pub text: String,
    /// Minimum clearance (m) every pair must keep.
    pub safety_margin_m: f64,
    /// Arms in file order.
    pub arms: Vec<Arm>,
    /// Obstacles in file order.
    pub obstacles: Vec<Obstacle>,
}

impl Scene {
    /// Loads and validates the scene at `path`, with the robot files it names (`package://`
    /// meshes through the scene's `[packages]` and `ROS_PACKAGE_PATH`).
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Self::load_with(path, &MeshSources::from_env())
    }

    /// As [`Scene::load`], with `package://` meshes looked up in `sources` (its `cli` entries
    /// first, then the scene's `[packages]`, then its `ros_package_path`).
    pub fn load_with(path: &Path, sources: &MeshSources) -> Result<Scene, SceneError> {
        let source = TomlSource::read(path)?;
        Self::from_source_with(&source, sources)
    }

    /// Parses a scene from `text` as if it had been read from `path`: `path` names the file in
    /// messages and robot files are resolved relative to its directory (which must hold them;
    /// the scene file itself is not read). For callers that already hold the text (fuzzers).
    pub fn from_text(path: &Path, text: &str) -> Result<Scene, SceneError> {
        Self::from_source(&TomlSource::from_text(path, text))
    }

    /// Validates a parsed scene file into a [`Scene`], in phases: scene-wide values → counts
    /// of arms and obstacles → each arm (its robot file loaded) → each obstacle kind, in file
    /// order, so the first bad value in that order is the one reported.
    pub fn from_source(source: &TomlSource) -> Result<Scene, SceneError> {
        Self::from_source_with(source, &MeshSources::from_env())
    }

    /// As [`Scene::from_source`], with `package://` meshes looked up as in
    /// [`Scene::load_with`].
    pub fn from_source_with(
        source: &TomlSource,
        sources: &MeshSources,
    ) -> Result<Scene, SceneError> {
        let file: SceneFile = source.deserialize()?;
        let dir = source.path.parent().unwrap_or_else(|| Path::new("."));
        let sources = sources
            .clone()
            .with_scene(scene_packages(source, &file, dir)?);
        let v = Validator {
            source,
            sources: &sources,
        };
        let name = v.name("name", &file.name)?;
        let safety_margin_m = mm(v.non_negative("safety_margin_mm", file.safety_margin_mm)?);
        let defaults = v.planning("planning", &file.planning, None)?;
        let mut names = UniqueNames::default();
        check_counts(source, &file)?;
        let mut arms = Vec::with_capacity(file.arm.len());
        for (i, a) in file.arm.iter().enumerate() {
            arms.push(v.arm(i, a, dir, &file.planning, &defaults, &mut names)?);
        }
        let obstacles = v.obstacles(&file, &mut names)?;
        Ok(Scene {
            name,
            path: source.path.clone(),
            text: source.text.clone(),
            safety_margin_m,
            arms,
            obstacles,
        })
    }
}

/// Arm and obstacle names seen so far, with the field that used each first.
#[derive(Debug, Default)]
struct UniqueNames {
    names: Vec<(String, String)>,
}

impl UniqueNames {
    /// Records `value` for `field`, or refuses it when an earlier field used the same name.
    fn insert(&mut self, source: &TomlSource, field: String, value: &str) -> Result<(), FileError> {
        if let Some((first, _)) = self.names.iter().find(|(_, n)| n == value) {
            return Err(source.invalid(
                &field,
                format!("\"{value}\""),
                format!("a name not used before (already used by `{first}`)"),
            ));
        }
        self.names.push((field, value.to_string()));
        Ok(())
    }
}

/// Counts phase: at least one and at most [`MAX_ARMS`] arms, at most [`MAX_OBSTACLES`]
/// obstacles; checked before any robot file is read.
fn check_counts(source: &TomlSource, file: &SceneFile) -> Result<(), FileError> {
    if file.arm.is_empty() {
        return Err(source.invalid("arm", "none", "at least one [[arm]] table"));
    }
    if file.arm.len() > MAX_ARMS {
        return Err(source.invalid(
            &format!("arm[{MAX_ARMS}]"),
            format!("{} [[arm]] tables", file.arm.len()),
            format!("at most {MAX_ARMS} arms (every pair of arms is checked at every tick)"),
        ));
    }
    let kinds = [
        ("sphere", file.sphere.len()),
        ("capsule", file.capsule.len()),
        ("platform", file.platform.len()),
        ("box", file.boxes.len()),
    ];
    let obstacle_count: usize = kinds.iter().map(|(_, n)| n).sum();
    if obstacle_count > MAX_OBSTACLES {
        // Point at the first obstacle over the limit, in the order they are read.
        let (mut before, mut field) = (0, String::new());
        for (kind, n) in kinds {
            if before + n > MAX_OBSTACLES {
                field = format!("{kind}[{}]", MAX_OBSTACLES - before);
                break;
            }
            before += n;
        }
        return Err(source.invalid(
            &field,
            format!("{obstacle_count} obstacles (spheres, capsules, platforms and boxes together)"),
            format!(
                "at most {MAX_OBSTACLES} obstacles (every C-space node is checked against each)"
            ),
        ));
    }
    Ok(())
}

/// The rectangle SSV enclosing a box of full edge lengths `size_m`, in the box frame: the
/// rectangle spans the two largest extents and the sweep radius is half the smallest. Faces
/// perpendicular to the smallest extent are exact; the four side faces bulge outward by up to
/// that radius (the SSV is conservative, never smaller than the box).
pub fn box_rect(size_m: [f64; 3]) -> RectSsv {
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| size_m[b].total_cmp(&size_m[a]));
    let axis = |k: usize| Vector3::ith(k, 1.0);
    RectSsv {
        center: Point3::origin(),
        axes: [axis(order[0]), axis(order[1])],
        half_extents: [size_m[order[0]] / 2.0, size_m[order[1]] / 2.0],
        radius: size_m[order[2]] / 2.0,
    }
}

/// `world_from_x` from a translation in millimetres and URDF roll-pitch-yaw in degrees.
pub fn pose(xyz_mm: [f64; 3], rpy_deg: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(mm(xyz_mm[0]), mm(xyz_mm[1]), mm(xyz_mm[2])),
        UnitQuaternion::from_euler_angles(
            rpy_deg[0].to_radians(),
            rpy_deg[1].to_radians(),
            rpy_deg[2].to_radians(),
        ),
    )
}

fn mm(v: f64) -> f64 {
    v * 1e-3
}

fn point_mm(p: [f64; 3]) -> Point3<f64> {
    Point3::new(mm(p[0]), mm(p[1]), mm(p[2]))
}

struct Validator<'a> {
    source: &'a TomlSource,
    /// Where `package://` meshes of the arms' robots are found.
    sources: &'a MeshSources,
}

/// The `[packages]` table: each `NAME = "DIR"` with DIR resolved against the scene's
/// directory `dir`; names and directories must be non-empty, names without `/`.
fn scene_packages(
    source: &TomlSource,
    file: &SceneFile,
    dir: &Path,
) -> Result<Vec<(String, PathBuf)>, FileError> {
    let mut packages = Vec::with_capacity(file.packages.len());
    for (name, path) in &file.packages {
        let field = format!("packages.{name}");
        if name.trim().is_empty() || name.contains('/') || name.chars().any(char::is_control) {
            return Err(source.invalid(
                &field,
                format!("{name:?}"),
                "a ROS package name (non-empty, no `/`, no control characters)",
            ));
        }
        if path.trim().is_empty() || path.chars().any(char::is_control) {
            return Err(source.invalid(
                &field,
                format!("{path:?}"),
                "the package's directory, relative to the scene file",
            ));
        }
        packages.push((name.clone(), dir.join(path)));
    }
    Ok(packages)
}

impl Validator<'_> {
    /// Arm phase: takes `[[arm]]` number `i`, loads its robot (relative to `dir`) and returns
    /// the arm with its base pose, start and goal in radians (within the limits, planning
    /// joints on the lattice) and its planning options (its own table or the scene's).
    fn arm(
        &self,
        i: usize,
        a: &file::ArmFile,
        dir: &Path,
        scene_planning: &file::PlanningFile,
        defaults: &Planning,
        names: &mut UniqueNames,
    ) -> Result<Arm, SceneError> {
        let source = self.source;
        let f = |k: &str| format!("arm[{i}].{k}");
        let name = self.name(&f("name"), &a.name)?;
        names.insert(source, f("name"), &name)?;
        // A control character (NUL, newline) would reach the path and the terminal raw.
        if a.robot.trim().is_empty() || a.robot.chars().any(char::is_control) {
            return Err(source
                .invalid(
                    &f("robot"),
                    format!("{:?}", a.robot),
                    "a path to a .dh.toml or .urdf robot file, without control characters",
                )
                .into());
        }
        let robot_path = dir.join(&a.robot);
        let robot =
            Robot::from_file_with(&robot_path, self.sources).map_err(|e| SceneError::Robot {
                scene: source.path.clone(),
                location: source.locate(&f("robot")),
                field: f("robot"),
                arm: name.clone(),
                source: Box::new(e),
            })?;
        let robot = self.ssvs(&f, a.ssv.as_deref(), dir, &name, robot)?;
        let robot = self.tcp(&f("tcp_link"), a.tcp_link.as_deref(), robot)?;
        let xyz = self.length3(&f("base_xyz_mm"), a.base_xyz_mm.unwrap_or([0.0; 3]))?;
        let rpy = self.angle3(&f("base_rpy_deg"), a.base_rpy_deg.unwrap_or([0.0; 3]))?;
        let world_from_base = pose(xyz, rpy);
        let start_rad = self.joint_vector(&f("start_deg"), &a.start_deg, &robot)?;
        let goal_rad = self.joint_vector(&f("goal_deg"), &a.goal_deg, &robot)?;
        let prefix = f("");
        let inherit = Some((defaults, robot.dof(), prefix.as_str()));
        let planning = match &a.planning {
            Some(p) => self.planning(&f("planning"), p, inherit)?,
            None => self.planning("planning", scene_planning, inherit)?,
        };
        for (key, q) in [("start_deg", &start_rad), ("goal_deg", &goal_rad)] {
            self.on_lattice(&f(key), q, &robot, &planning)?;
        }
        Ok(Arm {
            name,
            robot,
            robot_file: a.robot.clone(),
            robot_path,
            world_from_base,
            start_rad,
            goal_rad,
            planning,
        })
    }

    /// The arm's mesh SSVs: from the sidecar `ssv` names (relative to `dir`), else fitted on
    /// load when the robot has meshes (`Robot::unfitted_meshes` is empty afterwards, the
    /// one condition planning relies on).
    fn ssvs(
        &self,
        f: &dyn Fn(&str) -> String,
        ssv: Option<&str>,
        dir: &Path,
        arm: &str,
        robot: Robot,
    ) -> Result<Robot, SceneError> {
        let source = self.source;
        let key = if ssv.is_some() { "ssv" } else { "robot" };
        let err = |e: crate::robot::fitted::FittedError| SceneError::Ssv {
            scene: source.path.clone(),
            location: source.locate(&f(key)),
            field: f(key),
            arm: arm.to_string(),
            source: Box::new(e),
        };
        match ssv {
            Some(file) => {
                if file.trim().is_empty() || file.chars().any(char::is_control) {
                    return Err(source
                        .invalid(
                            &f("ssv"),
                            format!("{file:?}"),
                            "a path to the robot's .ssv.toml sidecar (written by `workcell fit`), without control characters",
                        )
                        .into());
                }
                crate::robot::fitted::load_sidecar(robot, &dir.join(file)).map_err(err)
            }
            None => crate::robot::fitted::fit_on_load(robot).map_err(err),
        }
    }

    /// The arm's TCP: the frame `tcp_link` names (one on the robot's last body), or the
    /// robot's default (the last frame of its chain) when absent.
    fn tcp(&self, field: &str, tcp_link: Option<&str>, robot: Robot) -> Result<Robot, FileError> {
        let Some(frame) = tcp_link else {
            return Ok(robot);
        };
        let allowed: Vec<String> = robot.tcp_candidates().map(|f| f.name.clone()).collect();
        robot.with_tcp(frame).ok_or_else(|| {
            self.source.invalid(
                field,
                format!("\"{}\"", crate::human::echo(frame)),
                format!(
                    "one of the frames on the robot's last link: {}",
                    allowed.join(", ")
                ),
            )
        })
    }

    /// Obstacles phase: every `[[sphere]]`, `[[capsule]]`, `[[platform]]` and `[[box]]`, in
    /// that order, as world-frame SSVs in metres.
    fn obstacles(
        &self,
        file: &SceneFile,
        names: &mut UniqueNames,
    ) -> Result<Vec<Obstacle>, FileError> {
        let mut obstacles = Vec::new();
        for (i, s) in file.sphere.iter().enumerate() {
            obstacles.push(self.sphere(i, s, names)?);
        }
        for (i, c) in file.capsule.iter().enumerate() {
            obstacles.push(self.capsule(i, c, names)?);
        }
        for (i, p) in file.platform.iter().enumerate() {
            obstacles.push(self.platform(i, p, names)?);
        }
        for (i, b) in file.boxes.iter().enumerate() {
            obstacles.push(self.box_obstacle(i, b, names)?);
        }
        Ok(obstacles)
    }

    /// `[[sphere]]` number `i` as a point SSV.
    fn sphere(
        &self,
        i: usize,
        s: &file::SphereFile,
        names: &mut UniqueNames,
    ) -> Result<Obstacle, FileError> {
        let f = |k: &str| format!("sphere[{i}].{k}");
        let name = self.name(&f("name"), &s.name)?;
        names.insert(self.source, f("name"), &name)?;
        let c = self.length3(&f("center_mm"), s.center_mm)?;
        let radius = mm(self.positive(&f("radius_mm"), s.radius_mm)?);
        Ok(Obstacle {
            name,
            kind: ObstacleKind::Sphere,
            ssv: Ssv::Point(PointSsv {
                center: point_mm(c),
                radius,
            }),
        })
    }

    /// `[[capsule]]` number `i` as a line SSV between two distinct ends.
    fn capsule(
        &self,
        i: usize,
        c: &file::CapsuleFile,
        names: &mut UniqueNames,
    ) -> Result<Obstacle, FileError> {
        let f = |k: &str| format!("capsule[{i}].{k}");
        let name = self.name(&f("name"), &c.name)?;
        names.insert(self.source, f("name"), &name)?;
        let a = self.length3(&f("a_mm"), c.a_mm)?;
        let b = self.length3(&f("b_mm"), c.b_mm)?;
        if a == b {
            return Err(self.source.invalid(
                &f("b_mm"),
                format!("{b:?}"),
                "an end point different from a_mm (use a [[sphere]] for a ball)",
            ));
        }
        let radius = mm(self.positive(&f("radius_mm"), c.radius_mm)?);
        Ok(Obstacle {
            name,
            kind: ObstacleKind::Capsule,
            ssv: Ssv::Line(LineSsv {
                a: point_mm(a),
                b: point_mm(b),
                radius,
            }),
        })
    }

    /// `[[platform]]` number `i` as a rect SSV in its local x-y plane, posed in the world.
    fn platform(
        &self,
        i: usize,
        p: &file::PlatformFile,
        names: &mut UniqueNames,
    ) -> Result<Obstacle, FileError> {
        let f = |k: &str| format!("platform[{i}].{k}");
        let name = self.name(&f("name"), &p.name)?;
        names.insert(self.source, f("name"), &name)?;
        let c = self.length3(&f("center_mm"), p.center_mm)?;
        let rpy = self.angle3(&f("rpy_deg"), p.rpy_deg.unwrap_or([0.0; 3]))?;
        let hx = self.non_negative(&f("half_extents_mm[0]"), p.half_extents_mm[0])?;
        let hy = self.non_negative(&f("half_extents_mm[1]"), p.half_extents_mm[1])?;
        let radius = mm(self.positive(&f("radius_mm"), p.radius_mm)?);
        let world_from_rect = pose(c, rpy);
        Ok(Obstacle {
            name,
            kind: ObstacleKind::Platform,
            ssv: Ssv::Rect(RectSsv {
                center: Point3::origin(),
                axes: [Vector3::x(), Vector3::y()],
                half_extents: [mm(hx), mm(hy)],
                radius,
            })
            .transformed(&world_from_rect),
        })
    }

    /// `[[box]]` number `i` as the rect SSV of [`box_rect`], posed in the world.
    fn box_obstacle(
        &self,
        i: usize,
        b: &file::BoxFile,
        names: &mut UniqueNames,
    ) -> Result<Obstacle, FileError> {
        let f = |k: &str| format!("box[{i}].{k}");
        let name = self.name(&f("name"), &b.name)?;
        names.insert(self.source, f("name"), &name)?;
        let c = self.length3(&f("center_mm"), b.center_mm)?;
        let rpy = self.angle3(&f("rpy_deg"), b.rpy_deg.unwrap_or([0.0; 3]))?;
        let mut size_m = [0.0; 3];
        for (k, s) in b.size_mm.iter().enumerate() {
            size_m[k] = mm(self.positive(&f(&format!("size_mm[{k}]")), *s)?);
        }
        let world_from_box = pose(c, rpy);
        Ok(Obstacle {
            name,
            kind: ObstacleKind::Box {
                world_from_box,
                size_m,
            },
            ssv: Ssv::Rect(box_rect(size_m)).transformed(&world_from_box),
        })
    }

    fn name(&self, field: &str, value: &str) -> Result<String, FileError> {
        let ok = !value.is_empty()
            && value.len() <= MAX_NAME_LEN
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok {
            return Ok(value.to_string());
        }
        // A name of thousands of characters is shown by its start and its length.
        let shown = match value.char_indices().nth(MAX_NAME_LEN) {
            Some((cut, _)) => format!(
                "\"{}...\" ({} characters)",
                &value[..cut],
                value.chars().count()
            ),
            None => format!("{value:?}"),
        };
        Err(self.source.invalid(
            field,
            shown,
            format!(
                "a non-empty name of at most {MAX_NAME_LEN} ASCII letters, digits, '_' and '-'"
            ),
        ))
    }

    fn finite(&self, field: &str, value: f64) -> Result<f64, FileError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.source.invalid(field, value, "a finite number"))
        }
    }

    /// Three lengths in millimetres, each finite and within ±[`MAX_LENGTH_MM`].
    fn length3(&self, field: &str, value: [f64; 3]) -> Result<[f64; 3], FileError> {
        for (k, x) in value.iter().enumerate() {
            self.bounded(&format!("{field}[{k}]"), *x)?;
        }
        Ok(value)
    }

    /// Three angles in degrees, each finite and within ±[`MAX_ANGLE_DEG`].
    fn angle3(&self, field: &str, value: [f64; 3]) -> Result<[f64; 3], FileError> {
        for (k, x) in value.iter().enumerate() {
            let f = format!("{field}[{k}]");
            let x = self.finite(&f, *x)?;
            if x.abs() > MAX_ANGLE_DEG {
                return Err(self.source.invalid(
                    &f,
                    x,
                    format!("an angle in [-{MAX_ANGLE_DEG}, {MAX_ANGLE_DEG}] degrees"),
                ));
            }
        }
        Ok(value)
    }

    /// A finite number within ±[`MAX_LENGTH_MM`]: every length of a scene, and no other value
    /// checked here comes near that bound.
    fn bounded(&self, field: &str, value: f64) -> Result<f64, FileError> {
        let value = self.finite(field, value)?;
        if value.abs() > MAX_LENGTH_MM {
            return Err(self.source.invalid(
                field,
                value,
                format!("a finite number within ±{MAX_LENGTH_MM} (mm: 1 km)"),
            ));
        }
        Ok(value)
    }

    fn positive(&self, field: &str, value: f64) -> Result<f64, FileError> {
        let value = self.bounded(field, value)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.source.invalid(field, value, "a number greater than 0"))
        }
    }

    fn non_negative(&self, field: &str, value: f64) -> Result<f64, FileError> {
        let value = self.bounded(field, value)?;
        if value >= 0.0 {
            Ok(value)
        } else {
            Err(self.source.invalid(field, value, "a number of at least 0"))
        }
    }

    /// A joint vector in degrees → radians, one value per joint, each within the joint's limits.
    fn joint_vector(&self, field: &str, deg: &[f64], robot: &Robot) -> Result<Vec<f64>, FileError> {
        if deg.len() != robot.dof() {
            return Err(self.source.invalid(
                field,
                format!("{deg:?} ({} values)", deg.len()),
                format!(
                    "{} values, one per joint of `{}` ({})",
                    robot.dof(),
                    robot.name,
                    robot.source.display()
                ),
            ));
        }
        let mut rad = Vec::with_capacity(deg.len());
        for (k, (&d, joint)) in deg.iter().zip(&robot.joints).enumerate() {
            let f = format!("{field}[{k}]");
            let d = self.finite(&f, d)?;
            let (lo, hi) = (joint.lower_rad.to_degrees(), joint.upper_rad.to_degrees());
            // Degrees written with a few decimals round-trip through radians with ~1e-13 error.
            if d < lo - 1e-9 || d > hi + 1e-9 {
                return Err(self.source.invalid(
                    &f,
                    d,
                    format!(
                        "an angle within the limits of joint `{}`: [{}, {}] deg",
                        joint.name,
                        Num(lo),
                        Num(hi)
                    ),
                ));
            }
            rad.push(d.to_radians().clamp(joint.lower_rad, joint.upper_rad));
        }
        Ok(rad)
    }

    /// Planning joints of start and goal must be lattice values `lower + k·step`: the planner
    /// searches the lattice and its paths begin and end exactly at the scene's configurations.
    fn on_lattice(
        &self,
        field: &str,
        q: &[f64],
        robot: &Robot,
        planning: &Planning,
    ) -> Result<(), FileError> {
        let step = planning.resolution_rad;
        for &j in &planning.joints {
            let lower = robot.joints[j].lower_rad;
            let k = ((q[j] - lower) / step).round();
            if (lower + k * step - q[j]).abs() > 1e-9 {
                let below = lower + ((q[j] - lower) / step).floor() * step;
                return Err(self.source.invalid(
                    &format!("{field}[{j}]"),
                    q[j].to_degrees(),
                    format!(
                        "a value on the planning lattice of joint `{}` (lower limit {} deg plus a multiple of {} deg, e.g. {} or {})",
                        robot.joints[j].name,
                        Num(lower.to_degrees()),
                        Num(step.to_degrees()),
                        Num(below.to_degrees()),
                        Num((below + step).to_degrees())
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `arm` is `None` while reading the scene-wide table itself, else the defaults, the arm's
    /// DOF and its field prefix (`arm[1].`): every joint index is checked against that DOF.
    fn planning(
        &self,
        field: &str,
        p: &file::PlanningFile,
        arm: Option<(&Planning, usize, &str)>,
    ) -> Result<Planning, FileError> {
        let base = match arm {
            Some((d, _, _)) => d.clone(),
            None => Planning {
                joints: DEFAULT_PLANNING_JOINTS.to_vec(),
                resolution_rad: DEFAULT_RESOLUTION_DEG.to_radians(),
                singularity_threshold: DEFAULT_SINGULARITY_THRESHOLD,
            },
        };
        let mut out = base;
        let dof = arm.map(|(_, n, _)| n);
        let range = |dof: Option<usize>| match dof {
            Some(n) => format!(
                "distinct 1-based joint numbers from 1 to {n}, at most {MAX_PLANNING_JOINTS} of them"
            ),
            None => format!(
                "distinct 1-based joint numbers, at most {MAX_PLANNING_JOINTS} of them (the C-space lattice has at most {MAX_PLANNING_JOINTS} axes)"
            ),
        };
        if let Some(joints) = &p.joints {
            let f = format!("{field}.joints");
            if joints.is_empty() {
                return Err(self
                    .source
                    .invalid(&f, "[]", "at least one 1-based joint number"));
            }
            if joints.len() > MAX_PLANNING_JOINTS {
                return Err(self.source.invalid(
                    &f,
                    format!("{joints:?} ({} joints)", joints.len()),
                    range(dof),
                ));
            }
            let mut idx = Vec::with_capacity(joints.len());
            for (k, &j) in joints.iter().enumerate() {
                let limit = dof.map_or(u64::MAX, |n| n as u64);
                if j < 1 || j as u64 > limit || idx.contains(&((j - 1) as usize)) {
                    return Err(self.source.invalid(&format!("{f}[{k}]"), j, range(dof)));
                }
                idx.push((j - 1) as usize);
            }
            idx.sort_unstable();
            out.joints = idx;
        } else if let Some((_, n, prefix)) = arm
            && let Some(&j) = out.joints.iter().find(|&&j| j >= n)
        {
            // Inherited joints (the scene's [planning] table or the built-in [1, 2, 3]) that
            // this arm's robot does not have: the arm needs its own [arm.planning] joints.
            let inherited: Vec<usize> = out.joints.iter().map(|j| j + 1).collect();
            return Err(self.source.invalid(
                &format!("{prefix}planning.joints"),
                format!("{inherited:?} (inherited; joint {} does not exist)", j + 1),
                format!(
                    "{}; the robot has {n} joint(s): give this arm its own [arm.planning] joints",
                    range(dof)
                ),
            ));
        }
        if let Some(r) = p.resolution_deg {
            let f = format!("{field}.resolution_deg");
            let r = self.positive(&f, r)?;
            if r > 90.0 {
                return Err(self.source.invalid(&f, r, "a step in (0, 90] degrees"));
            }
            out.resolution_rad = r.to_radians();
        }
        if let Some(t) = p.singularity_threshold {
            let f = format!("{field}.singularity_threshold");
            let t = self.non_negative(&f, t)?;
            if t >= 1.0 {
                return Err(self
                    .source
                    .invalid(&f, t, "a dimensionless threshold in [0, 1)"));
            }
            out.singularity_threshold = t;
        }
        Ok(out)
    }
}

/// Shared by the unit tests of every layer above `scene`.
#[cfg(test)]
pub(crate) mod test_support {
    use super::Scene;

    /// The shipped paper scene, loaded from `scenes/paper_workcell.toml`.
    pub fn paper_scene() -> Scene {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_workcell.toml");
        Scene::load(&path).expect("the shipped paper scene loads")
    }

    /// Every shipped scene file (`scenes/*.toml`), sorted.
    pub fn shipped_scene_files() -> Vec<std::path::PathBuf> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("scenes/")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        files
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_text(planning: &str, arm_planning: &str) -> String {
        let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml");
        format!(
            "name = \"t\"\nsafety_margin_mm = 20.0\n{planning}\n[[arm]]\nname = \"R1\"\nrobot = \"{}\"\nstart_deg = [0.0, -40.0, -180.0, 0.0, -135.0, 0.0]\ngoal_deg = [60.0, -40.0, -180.0, 0.0, -135.0, 0.0]\n{arm_planning}",
            robot.display()
        )
    }

    fn load(text: &str) -> Result<Scene, SceneError> {
        Scene::from_source(&TomlSource::from_text(Path::new("t.toml"), text))
    }

    fn invalid(text: &str) -> (String, String) {
        match load(text) {
            Err(SceneError::File(FileError::Invalid { field, allowed, .. })) => (field, allowed),
            other => panic!("expected an invalid field, got {other:?}"),
        }
    }

    /// More than the lattice's three axes is refused wherever it is written; three is fine.
    #[test]
    fn planning_joints_are_at_most_the_lattice_axes() {
        let (field, allowed) = invalid(&scene_text("[planning]\njoints = [1, 2, 3, 4]\n", ""));
        assert_eq!(field, "planning.joints");
        assert!(allowed.contains("at most 3"), "{allowed}");
        let (field, _) = invalid(&scene_text("", "[arm.planning]\njoints = [1, 2, 4, 5]\n"));
        assert_eq!(field, "arm[0].planning.joints");
        let scene = load(&scene_text("", "[arm.planning]\njoints = [6, 4, 5]\n")).expect("loads");
        assert_eq!(scene.arms[0].planning.joints, vec![3, 4, 5]);
    }

    /// Scene-wide joints are checked against each arm's DOF (here 6): joint 7 is named with the
    /// range the robot allows.
    #[test]
    fn scene_wide_joints_are_checked_per_arm() {
        let (field, allowed) = invalid(&scene_text("[planning]\njoints = [1, 7]\n", ""));
        assert_eq!(field, "planning.joints[1]");
        assert!(allowed.contains("from 1 to 6"), "{allowed}");
    }

    #[test]
    fn lengths_and_angles_are_bounded() {
        let text = scene_text("", "base_xyz_mm = [0.0, 2e6, 0.0]\n");
        let (field, allowed) = invalid(&text);
        assert_eq!(field, "arm[0].base_xyz_mm[1]");
        assert!(allowed.contains("1 km"), "{allowed}");
        let (field, _) = invalid(&scene_text("", "base_rpy_deg = [0.0, 0.0, 720.0]\n"));
        assert_eq!(field, "arm[0].base_rpy_deg[2]");
        load(&scene_text(
            "",
            "base_xyz_mm = [0.0, 1e6, 0.0]\nbase_rpy_deg = [0.0, 0.0, -360.0]\n",
        ))
        .expect("the bounds themselves are allowed");
    }

    fn shipped() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_SCENE)
    }

    /// The fuzzers and mutation tests load scenes through `from_text`; it must resolve robots
    /// relative to the given path exactly as `load` does, or they would test another loader.
    #[test]
    fn from_text_gives_the_same_scene_as_load() {
        let path = shipped();
        let text = std::fs::read_to_string(&path).expect("shipped scene");
        let a = Scene::load(&path).expect("loads from the file");
        let b = Scene::from_text(&path, &text).expect("loads from the text");
        assert_eq!(a.text, b.text);
        assert_eq!(a.path, b.path);
        assert_eq!(a.arms.len(), b.arms.len());
        for (x, y) in a.arms.iter().zip(&b.arms) {
            assert_eq!(x.robot_path, y.robot_path);
            assert_eq!(x.start_rad, y.start_rad);
            assert_eq!(x.goal_rad, y.goal_rad);
            assert_eq!(x.planning, y.planning);
        }
        assert_eq!(a.obstacles.len(), b.obstacles.len());
    }

    #[test]
    fn from_text_names_the_given_path_and_resolves_robots_beside_it() {
        let text = std::fs::read_to_string(shipped()).expect("shipped scene");
        let elsewhere = Path::new("/nonexistent/dir/s.toml");
        let err = Scene::from_text(elsewhere, &text).unwrap_err();
        let mut message = err.to_string();
        let mut source = std::error::Error::source(&err);
        while let Some(e) = source {
            message = format!("{message}: {e}");
            source = e.source();
        }
        assert!(
            message.starts_with("/nonexistent/dir/s.toml:21:9: `arm[0].robot` of arm `R1`"),
            "{message}"
        );
        assert!(
            message.contains("/nonexistent/dir/../robots/kuka_kr.dh.toml"),
            "{message}"
        );
    }
    /// A scene written here line by line, so the tests below know each key's line and column.
    /// Line numbers (1-based) are noted where a test relies on them.
    fn minimal_scene(sphere_radius: &str) -> String {
        let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml");
        [
            "name = \"cell\"".to_string(),                                    // 1
            "safety_margin_mm = 25.0".to_string(),                            // 2
            "[[arm]]".to_string(),                                            // 3
            "name = \"R1\"".to_string(),                                      // 4
            format!("robot = \"{}\"", robot.display()),                       // 5
            "base_xyz_mm = [1000.0, -500.0, 250.0]".to_string(),              // 6
            "base_rpy_deg = [90.0, 0.0, 90.0]".to_string(),                   // 7
            "start_deg = [0.0, -40.0, -180.0, 0.0, -135.0, 0.0]".to_string(), // 8
            "goal_deg = [60.0, -40.0, -180.0, 0.0, -135.0, 0.0]".to_string(), // 9
            "[[sphere]]".to_string(),                                         // 10
            "name = \"ball\"".to_string(),                                    // 11
            "center_mm = [100.0, 200.0, 300.0]".to_string(),                  // 12
            format!("radius_mm = {sphere_radius}"),                           // 13
            "[[capsule]]".to_string(),                                        // 14
            "name = \"rod\"".to_string(),                                     // 15
            "a_mm = [0.0, 0.0, 0.0]".to_string(),                             // 16
            "b_mm = [0.0, 0.0, 1000.0]".to_string(),                          // 17
            "radius_mm = 10.0".to_string(),                                   // 18
            "[[platform]]".to_string(),                                       // 19
            "name = \"table\"".to_string(),                                   // 20
            "center_mm = [0.0, 0.0, -20.0]".to_string(),                      // 21
            "rpy_deg = [0.0, 90.0, 0.0]".to_string(),                         // 22
            "half_extents_mm = [300.0, 200.0]".to_string(),                   // 23
            "radius_mm = 20.0".to_string(),                                   // 24
            "[[box]]".to_string(),                                            // 25
            "name = \"block\"".to_string(),                                   // 26
            "center_mm = [0.0, 0.0, 500.0]".to_string(),                      // 27
            "size_mm = [400.0, 200.0, 100.0]".to_string(),                    // 28
        ]
        .join("\n")
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12
    }

    fn close_point(p: &Point3<f64>, q: [f64; 3]) -> bool {
        (p - Point3::from(q)).norm() <= 1e-12
    }

    /// Every millimetre becomes a metre and every degree a radian exactly once: the values
    /// below are the file's numbers divided by 1000 or times π/180, worked by hand.
    #[test]
    fn a_minimal_scene_loads_in_si_units() {
        let scene = load(&minimal_scene("50.0")).expect("loads");
        assert_eq!(scene.name, "cell");
        assert!(close(scene.safety_margin_m, 0.025));
        assert_eq!(scene.arms.len(), 1);
        let arm = &scene.arms[0];
        assert_eq!(arm.name, "R1");
        assert_eq!(arm.robot.dof(), 6);
        // -40° = -2π/9, -135° = -3π/4, 60° = π/3.
        let pi = std::f64::consts::PI;
        let start = [0.0, -2.0 * pi / 9.0, -pi, 0.0, -3.0 * pi / 4.0, 0.0];
        for (got, want) in arm.start_rad.iter().zip(start) {
            assert!(close(*got, want), "{:?}", arm.start_rad);
        }
        assert!(close(arm.goal_rad[0], pi / 3.0));
        // The defaults: joints 1, 2, 3 (0-based 0, 1, 2), a 1° step, threshold 0.01.
        assert_eq!(arm.planning.joints, vec![0, 1, 2]);
        assert!(close(arm.planning.resolution_rad, pi / 180.0));
        assert_eq!(arm.planning.singularity_threshold, 0.01);

        let kinds: Vec<&str> = scene.obstacles.iter().map(|o| o.kind.as_str()).collect();
        assert_eq!(kinds, ["sphere", "capsule", "platform", "box"]);
        let Ssv::Point(ball) = scene.obstacles[0].ssv else {
            panic!("the sphere is a point SSV");
        };
        assert!(close_point(&ball.center, [0.1, 0.2, 0.3]) && close(ball.radius, 0.05));
        let Ssv::Line(rod) = scene.obstacles[1].ssv else {
            panic!("the capsule is a line SSV");
        };
        assert!(close_point(&rod.a, [0.0; 3]) && close_point(&rod.b, [0.0, 0.0, 1.0]));
        assert!(close(rod.radius, 0.01));
        // Ry(90°) takes x to -z and keeps y: the table stands on edge, 2 cm below the origin.
        let Ssv::Rect(table) = scene.obstacles[2].ssv else {
            panic!("the platform is a rect SSV");
        };
        assert!(close_point(&table.center, [0.0, 0.0, -0.02]));
        assert!((table.axes[0] - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        assert!((table.axes[1] - Vector3::y()).norm() < 1e-12);
        assert!(close(table.half_extents[0], 0.3) && close(table.half_extents[1], 0.2));
        assert!(close(table.radius, 0.02));
        // A 400 × 200 × 100 mm block: the rect spans x and y (half 0.2 m, 0.1 m), radius 0.05 m.
        let Ssv::Rect(block) = scene.obstacles[3].ssv else {
            panic!("the box is a rect SSV");
        };
        assert!(close_point(&block.center, [0.0, 0.0, 0.5]));
        assert_eq!(block.axes, [Vector3::x(), Vector3::y()]);
        assert!(close(block.half_extents[0], 0.2) && close(block.half_extents[1], 0.1));
        assert!(close(block.radius, 0.05));
        let ObstacleKind::Box { size_m, .. } = &scene.obstacles[3].kind else {
            panic!("a box kind");
        };
        assert!(close(size_m[0], 0.4) && close(size_m[1], 0.2) && close(size_m[2], 0.1));
    }

    /// `base_rpy_deg = [90, 0, 90]` is `Rz(90°)·Rx(90°)`: x → y, y → z, z → x (worked by hand:
    /// Rx(90°) takes y to z and z to -y, then Rz(90°) takes x to y and -y to x), and
    /// `base_xyz_mm = [1000, -500, 250]` is the translation (1, -0.5, 0.25) m.
    #[test]
    fn world_from_base_is_the_hand_computed_transform() {
        let scene = load(&minimal_scene("50.0")).expect("loads");
        let world_from_base = scene.arms[0].world_from_base;
        let p = world_from_base * Point3::new(0.1, 0.2, 0.3);
        assert!(close_point(&p, [1.0 + 0.3, -0.5 + 0.1, 0.25 + 0.2]), "{p}");
        let rotation = world_from_base.rotation.to_rotation_matrix();
        let want = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        assert!((rotation.matrix() - want).norm() < 1e-12, "{rotation}");
        assert!(
            (world_from_base.translation.vector - Vector3::new(1.0, -0.5, 0.25)).norm() < 1e-12
        );
    }

    /// The error for a bad value names the field and where it is written.
    fn invalid_at(text: &str) -> (String, Option<Location>, String) {
        match load(text) {
            Err(SceneError::File(FileError::Invalid {
                field,
                location,
                value,
                ..
            })) => (field, location, value),
            other => panic!("expected an invalid field, got {other:?}"),
        }
    }

    #[test]
    fn bad_values_are_refused_with_their_field_line_and_column() {
        // `radius_mm = ` is 12 characters: the value starts in column 13 of line 13.
        for bad in ["-5.0", "0.0", "nan", "2e6"] {
            let (field, location, value) = invalid_at(&minimal_scene(bad));
            assert_eq!(field, "sphere[0].radius_mm", "{bad}");
            assert_eq!(
                location,
                Some(Location {
                    line: 13,
                    column: 13
                }),
                "{bad}"
            );
            if bad == "-5.0" {
                assert_eq!(value, "-5");
            }
        }
        // An array element: `base_xyz_mm = [1000.0, ` is 23 characters, element 1 in column 24.
        let text = minimal_scene("50.0").replace("-500.0", "inf");
        let (field, location, _) = invalid_at(&text);
        assert_eq!(field, "arm[0].base_xyz_mm[1]");
        assert_eq!(
            location,
            Some(Location {
                line: 6,
                column: 24
            })
        );
        // A negative margin, line 2, after `safety_margin_mm = ` (19 characters).
        let text = minimal_scene("50.0").replace("25.0", "-1.0");
        let (field, location, _) = invalid_at(&text);
        assert_eq!(field, "safety_margin_mm");
        assert_eq!(
            location,
            Some(Location {
                line: 2,
                column: 20
            })
        );
        // A capsule whose ends coincide; a name used twice is named where it is used again.
        let text = minimal_scene("50.0").replace("[0.0, 0.0, 1000.0]", "[0.0, 0.0, 0.0]");
        let (field, location, _) = invalid_at(&text);
        assert_eq!(field, "capsule[0].b_mm");
        assert_eq!(location.map(|l| l.line), Some(17));
        let text = minimal_scene("50.0").replace("name = \"block\"", "name = \"ball\"");
        let (field, location, value) = invalid_at(&text);
        assert_eq!(field, "box[0].name");
        assert_eq!(location.map(|l| l.line), Some(26));
        assert_eq!(value, "\"ball\"");
        // A start off the joint limits of joint 2 ([-55, -30] deg).
        let text =
            minimal_scene("50.0").replace("start_deg = [0.0, -40.0", "start_deg = [0.0, -60.0");
        let (field, location, _) = invalid_at(&text);
        assert_eq!(field, "arm[0].start_deg[1]");
        assert_eq!(location.map(|l| l.line), Some(8));
    }
}
