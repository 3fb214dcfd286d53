//! Robot models: one serial chain of revolute joints with link SSVs, named frames and collision
//! meshes, read from a DH table (TOML) or a URDF file; forward kinematics, the geometric
//! Jacobian and singularity measures.
//! Owns the link shapes in their link-body frames and which shape pairs need self-collision
//! checks; it does not compute distances (that is `geometry`) nor know about scenes.

pub mod batch;
mod chain;
mod dh;
pub mod fitted;
pub mod lanes;
pub mod mesh;
pub mod motion;
mod sidecar;
mod singularity;
pub mod suffix;
mod urdf;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Unit, Vector3};

use crate::files::{FileError, Location};
use crate::geometry::Ssv;

/// Largest magnitude of a joint limit (deg): ten turns. Beyond it the planning lattice's
/// `lower + k·step` loses the precision that start and goal must be matched to (a limit of
/// `1e300` deg leaves no digit for the step), and no revolute joint needs more.
pub const MAX_JOINT_LIMIT_DEG: f64 = 3600.0;

/// Largest magnitude of any other number in a robot file, in its unit (mm, deg, deg/s in a DH
/// file; 1000 m or rad in a URDF): a link of `1e308` mm overflows the kinematics to infinity.
pub const MAX_ROBOT_NUMBER: f64 = 1e6;

pub use chain::{Kinematics, joint_turned};
pub use sidecar::{
    MAX_PIECES_PER_LINK, MeshDigest, OVERLAP_BY_DESIGN, SelfCheck, Sidecar, SidecarError,
    SidecarShape, check_fresh, read_sidecar, recheck_containment, sha256_hex, sidecar_shapes,
    write_sidecar,
};
pub use singularity::{
    DEFAULT_SINGULARITY_THRESHOLD, Singularity, SingularityKind, SingularityMeasure, SphericalWrist,
};

/// A serial chain of `joints.len()` revolute joints, its link shapes and allowed pairs.
///
/// Frames (URDF-like, for both file kinds): link 0 is the base, placed by the caller's
/// `world_from_base`. For joint `i` (1-based) `link_{i-1}_from_link_i =
/// joints[i-1].parent_from_joint * Rot(joints[i-1].axis, q_i)`; the flange is
/// `link_n_from_flange` after the last link. The paper's DH frame `i` is
/// `link_i * parent_from_joint_{i+1}` (`i < n`) and `link_n * link_n_from_flange` (`i = n`).
///
/// The fields are public for reading; the loaders validated them and derived the spherical
/// wrist from them, so do not edit them (build a new `Robot` from a file instead).
#[derive(Debug, Clone)]
pub struct Robot {
    /// Robot name from the model file.
    pub name: String,
    /// The file this robot was read from.
    pub source: PathBuf,
    /// Revolute joints in chain order, base to flange.
    pub joints: Vec<Joint>,
    /// `dof() + 1` body names; `[0]` is the base, `[i]` is moved by joint `i`.
    pub links: Vec<String>,
    /// Collision shapes, each in its link's body frame. Names are unique.
    pub shapes: Vec<LinkShape>,
    /// Link pairs whose shapes are never checked against each other.
    pub allowed_pairs: Vec<AllowedPair>,
    /// The TCP frame in the last link's body frame: the frame [`Robot::tcp_frame`] names
    /// (by default the flange: the last frame of the main chain). Kinematics calls it the
    /// flange (`world_from_flange`); the planner's Cartesian cost and the C-space use it.
    pub link_n_from_flange: Isometry3<f64>,
    /// Every named frame: each URDF link (fixed-joint frames such as `base`, `flange`,
    /// `tool0` included) on the body it was merged into; for a DH table the bodies and
    /// `flange`. Main chain first, then the fixed branches.
    pub frames: Vec<Frame>,
    /// The name of the frame `link_n_from_flange` is (see [`Robot::with_tcp`]).
    pub tcp_frame: String,
    /// Collision meshes in their bodies' frames, in link order (see [`Robot::unfitted_meshes`]).
    pub meshes: Vec<mesh::LinkMesh>,
    /// Where the SSVs of the mesh bodies came from; while [`fitted::SsvOrigin::Primitives`]
    /// with meshes present, the robot cannot be planned ([`Robot::unfitted_meshes`]).
    pub ssv_origin: fitted::SsvOrigin,
    wrist: Option<SphericalWrist>,
}

/// A named frame fixed to one body of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The URDF link name (or `flange` / the body name for a DH table).
    pub name: String,
    /// Index into [`Robot::links`] of the body the frame moves with.
    pub body: usize,
    /// The frame in that body's frame.
    pub body_from_frame: Isometry3<f64>,
}

/// One revolute joint. Limits apply to the joint variable `q`; the joint turns by
/// `q + offset_rad` (the DH `θ = q + theta_offset`; 0 for URDF).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name from the model file.
    pub name: String,
    /// The joint frame at `q = 0` in the parent link's body frame (URDF `<origin>`).
    pub parent_from_joint: Isometry3<f64>,
    /// The rotation axis in the joint frame (= the child link's body frame), unit length.
    pub axis: Unit<Vector3<f64>>,
    /// Added to `q` before rotating (rad).
    pub offset_rad: f64,
    /// Lower limit (rad).
    pub lower_rad: f64,
    /// Upper limit (rad).
    pub upper_rad: f64,
    /// Largest joint speed (rad/s), > 0.
    pub velocity_rad_s: f64,
    /// Largest joint acceleration (rad/s²), > 0, when the file gives one.
    pub acceleration_rad_s2: Option<f64>,
    /// Largest joint torque (N·m), >= 0, when the file gives one.
    pub effort_nm: Option<f64>,
}

/// One sphere-swept volume attached to a link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkShape {
    /// Unique within the robot, e.g. `link2_capsule`.
    pub name: String,
    /// Index into [`Robot::links`].
    pub link: usize,
    /// The volume in that link's body frame (m).
    pub ssv: Ssv,
}

impl LinkShape {
    /// The volume in the world frame, for link body frames `world_from_link` (`[0]` the base);
    /// unmoved when its link has no frame there.
    #[inline]
    pub fn posed(&self, world_from_link: &[Isometry3<f64>]) -> Ssv {
        match world_from_link.get(self.link) {
            Some(world_from_link) => self.ssv.transformed(world_from_link),
            None => self.ssv,
        }
    }
}

/// Two links whose shapes are not checked against each other, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AllowedPair {
    /// Link names, as in [`Robot::links`].
    pub a: String,
    /// Second link of the pair.
    pub b: String,
    /// Why contact between the two is allowed (from the robot file).
    pub reason: String,
}

/// Why a robot file was rejected, or a call got the wrong number of joint values.
///
/// TOML (DH) files report through [`FileError`] (syntax, unknown keys, wrong types and bad
/// values, each with line and column). URDF files report bad values as [`FileError::Invalid`]
/// too (field paths like `joint[a2].limit.lower`, position of the element), and structural
/// problems with the variants below.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    /// Reading or parsing the file failed.
    File(#[from] FileError),

    #[error("unsupported robot file extension {extension:?} (allowed: .toml for a DH table, .urdf or .xml for URDF): {}", path.display())]
    /// The robot file is neither `.toml` (DH) nor `.urdf`/`.xml`.
    UnsupportedExtension {
        /// The robot file.
        path: PathBuf,
        /// Its extension.
        extension: String,
    },

    /// The URDF text is not well-formed XML.
    #[error("{}: malformed xml: {message}", at(path, location))]
    Xml {
        /// The robot file.
        path: PathBuf,
        /// Line and column, when known.
        location: Option<Location>,
        /// The XML parser's message.
        message: String,
    },

    /// Well-formed XML that urdf-rs does not accept as URDF (e.g. a missing required
    /// attribute). urdf-rs reports no position; `location` is the `<robot>` element's.
    #[error("{}: not a valid urdf: {message}", at(path, location))]
    Urdf {
        /// The robot file.
        path: PathBuf,
        /// Line and column, when known.
        location: Option<Location>,
        /// The URDF parser's message.
        message: String,
    },

    /// A joint names a parent or child link that no `<link>` defines.
    #[error(
        "{}: joint `{joint}` refers to undefined {role} link `{link}`",
        at(path, location)
    )]
    MissingLink {
        /// The robot file.
        path: PathBuf,
        /// Line and column of the joint, when known.
        location: Option<Location>,
        /// Joint name.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The link name that is not defined.
        link: String,
    },

    /// A movable joint other than `revolute` (only revolute joints with limits, and fixed
    /// joints, are supported).
    #[error(
        "{}: joint `{joint}` has type `{joint_type}` (allowed: revolute, fixed)",
        at(path, location)
    )]
    UnsupportedJoint {
        /// The robot file.
        path: PathBuf,
        /// Line and column of the joint, when known.
        location: Option<Location>,
        /// Joint name.
        joint: String,
        /// The URDF joint type found.
        joint_type: String,
    },

    /// A revolute joint without `<limit>` or without one of its required attributes.
    #[error(
        "{}: joint `{joint}` has no {what} (a revolute joint needs <limit lower upper velocity>)",
        at(path, location)
    )]
    MissingLimit {
        /// The robot file.
        path: PathBuf,
        /// Line and column of the joint, when known.
        location: Option<Location>,
        /// Joint name.
        joint: String,
        /// The missing limit (`lower`, `upper`, `velocity`, ...).
        what: &'static str,
    },

    /// The links and joints do not form one serial chain from a single root to one tip.
    #[error("{}: not a serial chain: {detail}", at(path, location))]
    NotSerialChain {
        /// The robot file.
        path: PathBuf,
        /// Line and column, when known.
        location: Option<Location>,
        /// How the links fail to form one chain.
        detail: String,
    },

    /// Something in the URDF that the model would otherwise silently ignore and so get wrong:
    /// a `<mimic>` joint (it would be planned as an independent joint) or unexpanded xacro
    /// (`<xacro:...>` elements, `${...}` or `$(...)` in attributes).
    #[error("{}: {construct}: {allowed}", at(path, location))]
    UnsupportedConstruct {
        /// The robot file.
        path: PathBuf,
        /// Line and column, when known.
        location: Option<Location>,
        /// The construct found.
        construct: String,
        /// What is supported instead.
        allowed: &'static str,
    },

    /// A collision geometry we cannot represent as an SSV.
    #[error(
        "{}: link `{link}` collision {index} is a {geometry} (allowed: sphere, capsule, box, mesh)",
        at(path, location)
    )]
    UnsupportedGeometry {
        /// The robot file.
        path: PathBuf,
        /// Line and column, when known.
        location: Option<Location>,
        /// Link name.
        link: String,
        /// 0-based index of the collision element in the link.
        index: usize,
        /// The geometry type found.
        geometry: &'static str,
    },

    /// A collision mesh that is missing or unreadable.
    #[error(transparent)]
    Mesh(Box<mesh::MeshError>),

    /// Kinematics called with a joint vector of the wrong length.
    #[error("expected {expected} joint values, got {got}")]
    JointCount {
        /// The robot's joint count.
        expected: usize,
        /// Values given.
        got: usize,
    },
}

/// The lower-case extension of `path` (empty when it has none), which picks the file format.
fn file_extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

pub(crate) fn at(path: &Path, location: &Option<Location>) -> String {
    match location {
        Some(l) => format!("{}:{}", path.display(), l),
        None => path.display().to_string(),
    }
}

impl RobotError {
    /// The file the error is about, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            RobotError::File(e) => Some(e.path()),
            RobotError::UnsupportedExtension { path, .. }
            | RobotError::Xml { path, .. }
            | RobotError::Urdf { path, .. }
            | RobotError::MissingLink { path, .. }
            | RobotError::UnsupportedJoint { path, .. }
            | RobotError::MissingLimit { path, .. }
            | RobotError::NotSerialChain { path, .. }
            | RobotError::UnsupportedGeometry { path, .. }
            | RobotError::UnsupportedConstruct { path, .. } => Some(path),
            RobotError::Mesh(e) => Some(e.path()),
            RobotError::JointCount { .. } => None,
        }
    }
}

/// The name of a DH table's flange frame (and of its default TCP).
pub const DH_FLANGE_FRAME: &str = "flange";

/// Longest robot, link, joint or shape name in a robot file.
pub const MAX_MODEL_NAME_LEN: usize = 128;

/// What a name in a robot file must be, for messages.
pub const MODEL_NAME_RULE: &str =
    "a non-empty name of at most 128 characters without control characters";

/// Whether `name` may name a robot, link, joint or shape. Names reach the terminal, the plan
/// file and the trace: an empty one is unreadable in messages (`one of the links base, ,
/// link2`), and a control character (newline, ESC) would forge lines or recolour the terminal.
pub fn model_name_ok(name: &str) -> bool {
    !name.trim().is_empty()
        && name.chars().count() <= MAX_MODEL_NAME_LEN
        && !name.chars().any(char::is_control)
}

impl Robot {
    /// Reads a robot: `.toml` is a DH table, `.urdf` or `.xml` is URDF. `package://` mesh
    /// URIs are looked up in `ROS_PACKAGE_PATH` only ([`Robot::from_file_with`] adds more).
    pub fn from_file(path: &Path) -> Result<Robot, RobotError> {
        Self::from_file_with(path, &mesh::MeshSources::from_env())
    }

    /// As [`Robot::from_file`], resolving `package://` mesh URIs through `sources`.
    pub fn from_file_with(path: &Path, sources: &mesh::MeshSources) -> Result<Robot, RobotError> {
        let extension = file_extension(path);
        match extension.as_str() {
            "toml" => dh::read(path),
            "urdf" | "xml" => urdf::read(path, sources),
            // A directory (`robots/`) has no extension either; say what it is, not that its
            // extension is wrong.
            _ if path.is_dir() => Err(RobotError::File(FileError::NotRegular {
                path: path.to_path_buf(),
                kind: "directory",
            })),
            _ => Err(RobotError::UnsupportedExtension {
                path: path.to_path_buf(),
                extension,
            }),
        }
    }

    /// Parses a robot from `text` as if it had been read from `path`: the extension picks the
    /// format as in [`Robot::from_file`], and `path` is used only in messages and as
    /// [`Robot::source`]. For callers that already hold the text (fuzzers, tests).
    pub fn from_text(path: &Path, text: &str) -> Result<Robot, RobotError> {
        match file_extension(path).as_str() {
            "toml" => dh::from_source(&crate::files::TomlSource::from_text(path, text)),
            "urdf" | "xml" => urdf::from_text_with(path, text, &mesh::MeshSources::from_env()),
            extension => Err(RobotError::UnsupportedExtension {
                path: path.to_path_buf(),
                extension: extension.to_string(),
            }),
        }
    }

    /// Assembles a robot from validated parts and derives the spherical wrist.
    fn assemble(
        name: String,
        source: PathBuf,
        joints: Vec<Joint>,
        links: Vec<String>,
        shapes: Vec<LinkShape>,
        allowed_pairs: Vec<AllowedPair>,
        link_n_from_flange: Isometry3<f64>,
    ) -> Robot {
        let mut frames: Vec<Frame> = links
            .iter()
            .enumerate()
            .map(|(body, name)| Frame {
                name: name.clone(),
                body,
                body_from_frame: Isometry3::identity(),
            })
            .collect();
        frames.push(Frame {
            name: DH_FLANGE_FRAME.to_string(),
            body: links.len().saturating_sub(1),
            body_from_frame: link_n_from_flange,
        });
        let mut robot = Robot {
            name,
            source,
            joints,
            links,
            shapes,
            allowed_pairs,
            link_n_from_flange,
            frames,
            tcp_frame: DH_FLANGE_FRAME.to_string(),
            meshes: Vec::new(),
            ssv_origin: fitted::SsvOrigin::Primitives,
            wrist: None,
        };
        robot.wrist = SphericalWrist::detect(&robot);
        robot
    }

    /// The frames a TCP may be: those on the last body (the one the last joint moves).
    pub fn tcp_candidates(&self) -> impl Iterator<Item = &Frame> {
        let last = self.dof();
        self.frames.iter().filter(move |f| f.body == last)
    }

    /// This robot with its TCP (`link_n_from_flange`, `world_from_flange`) at the frame
    /// called `frame`; `None` when no frame of that name is on the last body
    /// ([`Robot::tcp_candidates`]).
    pub fn with_tcp(mut self, frame: &str) -> Option<Robot> {
        let found = self.tcp_candidates().find(|f| f.name == frame)?.clone();
        self.link_n_from_flange = found.body_from_frame;
        self.tcp_frame = found.name;
        Some(self)
    }

    /// The collision meshes that have no SSVs yet: all of them until a sidecar or a fit on
    /// load ([`fitted`]) gave them SSVs, none after. Scene loading fits on load, so a scene's
    /// robots never have any; planning code may rely on that.
    pub fn unfitted_meshes(&self) -> &[mesh::LinkMesh] {
        match self.ssv_origin {
            fitted::SsvOrigin::Primitives => &self.meshes,
            _ => &[],
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The spherical wrist (axes 4, 5, 6 meeting in one point) of a 6-joint arm, if it has one.
    pub fn spherical_wrist(&self) -> Option<&SphericalWrist> {
        self.wrist.as_ref()
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l == name)
    }

    /// Writes the world-frame SSVs of all shapes, in [`Robot::shapes`] order, into `out`
    /// (cleared first; no allocation once `out` has the capacity).
    pub fn posed_shapes(&self, kin: &Kinematics, out: &mut Vec<Ssv>) {
        self.posed_shapes_at(&kin.world_from_link, out);
    }

    /// As [`Robot::posed_shapes`] for link body frames `world_from_link` (`[0]` the base)
    /// given directly, e.g. the poses a physics engine reports.
    pub fn posed_shapes_at(&self, world_from_link: &[Isometry3<f64>], out: &mut Vec<Ssv>) {
        out.clear();
        out.extend(self.shapes.iter().map(|s| s.posed(world_from_link)));
    }

    /// Shape-index pairs `(i, j)`, `i < j`, that need a self-collision check: shapes on two
    /// different, non-adjacent links (`|link_i - link_j| > 1`) that are not an allowed pair.
    /// Sorted.
    pub fn self_collision_pairs(&self) -> Vec<(usize, usize)> {
        let allowed = |a: usize, b: usize| {
            self.allowed_pairs.iter().any(|p| {
                let (pa, pb) = (self.link_index(&p.a), self.link_index(&p.b));
                (pa == Some(a) && pb == Some(b)) || (pa == Some(b) && pb == Some(a))
            })
        };
        let mut pairs = Vec::new();
        for (i, si) in self.shapes.iter().enumerate() {
            for (j, sj) in self.shapes.iter().enumerate().skip(i + 1) {
                if si.link.abs_diff(sj.link) > 1 && !allowed(si.link, sj.link) {
                    pairs.push((i, j));
                }
            }
        }
        pairs.sort_unstable();
        pairs
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use std::path::PathBuf;

    /// The shipped DH file.
    pub fn kuka_toml() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.dh.toml")
    }

    /// The shipped URDF file.
    pub fn kuka_urdf() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_kr.urdf")
    }

    /// `text` with the `nth` (0-based) occurrence of `from` replaced by `to`.
    pub fn replace_nth(text: &str, from: &str, to: &str, nth: usize) -> String {
        let (i, _) = text
            .match_indices(from)
            .nth(nth)
            .unwrap_or_else(|| panic!("`{from}` occurs fewer than {} times", nth + 1));
        format!("{}{}{}", &text[..i], to, &text[i + from.len()..])
    }
}

#[cfg(test)]
mod from_text_tests {
    use std::path::Path;

    use super::test_support::{kuka_toml, kuka_urdf};
    use super::*;

    /// `from_text` is what the fuzzers and the mutation tests call instead of `from_file`; if it
    /// parsed differently, their "never panics" would say nothing about the real loader.
    #[test]
    fn from_text_gives_the_same_robot_as_from_file() {
        for path in [kuka_toml(), kuka_urdf()] {
            let text = std::fs::read_to_string(&path).expect("shipped robot");
            let a = Robot::from_file(&path).expect("loads from the file");
            let b = Robot::from_text(&path, &text).expect("loads from the text");
            assert_eq!(a.joints, b.joints, "{}", path.display());
            assert_eq!(a.shapes, b.shapes, "{}", path.display());
            assert_eq!(a.links, b.links, "{}", path.display());
            assert_eq!(a.source, b.source);
        }
    }

    #[test]
    fn from_text_names_the_given_path_and_checks_its_extension() {
        let err = Robot::from_text(Path::new("arm.dh.toml"), "name = 1").unwrap_err();
        assert!(err.to_string().starts_with("arm.dh.toml:1:"), "{err}");
        let err = Robot::from_text(Path::new("arm.stl"), "").unwrap_err();
        assert!(
            matches!(&err, RobotError::UnsupportedExtension { extension, .. } if extension == "stl"),
            "{err}"
        );
    }
}
