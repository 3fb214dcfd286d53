//! Collision meshes of URDF links: resolving a `<mesh filename>` (`package://`, `file://`, a
//! path relative to the URDF) to a file, reading it through the one input gate
//! (`files::read_input`: size-bounded, FIFO-safe) and parsing STL, COLLADA or OBJ with
//! `mesh-loader` into a [`TriMesh`] in the link's body frame. Does not fit SSVs (that is
//! `geometry::fit`); urdf-rs never sees a filename to resolve (it would shell out to `rospack`).
//!
//! Resolution of `package://NAME/REST`, first existing file wins, in this order:
//! 1. every `--package-path NAME=DIR` given for NAME (command line), as `DIR/REST`;
//! 2. every `[packages] NAME = "DIR"` of the scene (DIR relative to the scene file);
//! 3. every directory `D` of `ROS_PACKAGE_PATH` (colon-separated): `D` itself when its name is
//!    NAME or its `package.xml` says `<name>NAME</name>`, then `D/NAME`, then every
//!    subdirectory `D/S` (sorted) whose `package.xml` says `<name>NAME</name>` (one level deep).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3};

use crate::files::{Location, at};
use crate::geometry::TriMesh;

use super::RobotError;

/// A collision mesh that could not be found or read; every variant names the robot file, the
/// `<collision>` position, the link and the URI.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// A `<mesh filename>` that resolves to no file.
    #[error(
        "{}: link `{link}` mesh `{uri}` not found; searched: {}",
        at(path, location),
        searched_list(searched)
    )]
    NotFound {
        /// The robot file.
        path: PathBuf,
        /// Line and column of the `<collision>`, when known.
        location: Option<Location>,
        /// Link name.
        link: String,
        /// The filename as written.
        uri: String,
        /// Every directory (package candidates) or path looked at, in order.
        searched: Vec<PathBuf>,
    },

    /// A mesh file that could not be read or parsed, or has bad vertices.
    #[error(
        "{}: link `{link}` mesh `{uri}`: {message}: {}",
        at(path, location),
        file.display()
    )]
    File {
        /// The robot file.
        path: PathBuf,
        /// Line and column of the `<collision>`, when known.
        location: Option<Location>,
        /// Link name.
        link: String,
        /// The filename as written.
        uri: String,
        /// The file it resolved to.
        file: PathBuf,
        /// What is wrong with it.
        message: String,
    },
}

impl MeshError {
    /// The robot file.
    pub fn path(&self) -> &Path {
        match self {
            MeshError::NotFound { path, .. } | MeshError::File { path, .. } => path,
        }
    }
}

/// `a, b, c` of the paths searched, or `no package directory` when there were none.
fn searched_list(searched: &[PathBuf]) -> String {
    if searched.is_empty() {
        return "no directory (give --package-path NAME=DIR, a [packages] table in the scene, or ROS_PACKAGE_PATH)".to_string();
    }
    let all: Vec<String> = searched.iter().map(|p| p.display().to_string()).collect();
    all.join(", ")
}

/// Where `package://` URIs are looked up (see the module doc for the order).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshSources {
    /// `--package-path NAME=DIR` from the command line, in the order given.
    pub cli: Vec<(String, PathBuf)>,
    /// The scene's `[packages]` table, directories already resolved against the scene file.
    pub scene: Vec<(String, PathBuf)>,
    /// The directories of `ROS_PACKAGE_PATH`.
    pub ros_package_path: Vec<PathBuf>,
}

/// The environment variable of ROS package directories.
pub const ROS_PACKAGE_PATH: &str = "ROS_PACKAGE_PATH";

impl MeshSources {
    /// Only `ROS_PACKAGE_PATH` (empty entries skipped).
    pub fn from_env() -> MeshSources {
        let ros_package_path = std::env::var_os(ROS_PACKAGE_PATH)
            .map(|v| {
                std::env::split_paths(&v)
                    .filter(|p| !p.as_os_str().is_empty())
                    .collect()
            })
            .unwrap_or_default();
        MeshSources {
            ros_package_path,
            ..MeshSources::default()
        }
    }

    /// These sources with `cli` as the command-line entries.
    #[must_use]
    pub fn with_cli(mut self, cli: &[(String, PathBuf)]) -> MeshSources {
        self.cli = cli.to_vec();
        self
    }

    /// These sources with `scene` as the scene's entries.
    #[must_use]
    pub fn with_scene(mut self, scene: Vec<(String, PathBuf)>) -> MeshSources {
        self.scene = scene;
        self
    }
}

/// One collision mesh of a link, loaded and placed in its body's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMesh {
    /// The URDF link whose `<collision>` it is.
    pub link: String,
    /// Index into `Robot::links` of the body it moves with.
    pub body: usize,
    /// The `<mesh filename>` as written.
    pub uri: String,
    /// The file it resolved to.
    pub path: PathBuf,
    /// The triangles in the body frame (m): collision `<origin>`, `scale` and the fixed-joint
    /// merge transforms applied.
    pub mesh: TriMesh,
}

/// A `<mesh>` collision found by the URDF loader, to be resolved and read.
#[derive(Debug, Clone)]
pub(crate) struct PendingMesh {
    /// The URDF link.
    pub link: String,
    /// Its body index.
    pub body: usize,
    /// The mesh's own frame in the body frame.
    pub body_from_mesh: Isometry3<f64>,
    /// `<mesh filename>` as written.
    pub uri: String,
    /// `<mesh scale>`, per axis of the mesh frame.
    pub scale: [f64; 3],
    /// Where the `<collision>` element is.
    pub location: Option<Location>,
}

/// Resolves and reads every pending mesh of the URDF at `urdf`, in order.
pub(crate) fn load_all(
    urdf: &Path,
    pending: &[PendingMesh],
    sources: &MeshSources,
) -> Result<Vec<LinkMesh>, RobotError> {
    pending.iter().map(|p| load_one(urdf, p, sources)).collect()
}

fn load_one(urdf: &Path, p: &PendingMesh, sources: &MeshSources) -> Result<LinkMesh, RobotError> {
    let dir = urdf.parent().unwrap_or_else(|| Path::new("."));
    let path = resolve(&p.uri, dir, sources).map_err(|searched| {
        RobotError::Mesh(Box::new(MeshError::NotFound {
            path: urdf.to_path_buf(),
            location: p.location,
            link: p.link.clone(),
            uri: p.uri.clone(),
            searched,
        }))
    })?;
    let bad = |message: String| {
        RobotError::Mesh(Box::new(MeshError::File {
            path: urdf.to_path_buf(),
            location: p.location,
            link: p.link.clone(),
            uri: p.uri.clone(),
            file: path.clone(),
            message,
        }))
    };
    let bytes = crate::files::read_input(&path).map_err(|e| bad(format!("{e:#}")))?;
    let mesh = parse(&path, &bytes).map_err(bad)?;
    let mesh = placed(mesh, p).map_err(bad)?;
    Ok(LinkMesh {
        link: p.link.clone(),
        body: p.body,
        uri: p.uri.clone(),
        path,
        mesh,
    })
}

/// The file `uri` names, or every place looked at (package directories, or the one path)
/// when no file is there.
pub fn resolve(uri: &str, urdf_dir: &Path, sources: &MeshSources) -> Result<PathBuf, Vec<PathBuf>> {
    if let Some(rest) = uri.strip_prefix("package://") {
        let (name, rest) = rest.split_once('/').unwrap_or((rest, ""));
        let mut searched = Vec::new();
        for dir in package_dirs(name, sources) {
            let candidate = dir.join(rest);
            // Anything there (a FIFO, a directory) is taken: the input gate then says what it is.
            if candidate.exists() {
                return Ok(candidate);
            }
            searched.push(dir);
        }
        return Err(searched);
    }
    let path = match uri.strip_prefix("file://") {
        Some(absolute) => PathBuf::from(absolute),
        None => urdf_dir.join(uri),
    };
    if path.is_file() {
        Ok(path)
    } else {
        Err(vec![path])
    }
}

/// Candidate directories of package `name`, in precedence order (module doc).
fn package_dirs(name: &str, sources: &MeshSources) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    for (n, dir) in sources.cli.iter().chain(&sources.scene) {
        if n == name {
            dirs.push(dir.clone());
        }
    }
    for d in &sources.ros_package_path {
        if d.file_name().is_some_and(|f| f == name) || package_name(d).as_deref() == Some(name) {
            dirs.push(d.clone());
        }
        let nested = d.join(name);
        if nested.is_dir() {
            dirs.push(nested);
        }
        let mut subdirs: Vec<PathBuf> = std::fs::read_dir(d)
            .map(|entries| {
                entries
                    .filter_map(Result::ok)
                    .map(|e| e.path())
                    .filter(|p| p.is_dir())
                    .collect()
            })
            .unwrap_or_default();
        subdirs.sort();
        dirs.extend(
            subdirs
                .into_iter()
                .filter(|s| package_name(s).as_deref() == Some(name)),
        );
    }
    dirs.dedup();
    dirs
}

/// The `<name>` in `dir/package.xml`, if it has one (read through the input gate).
fn package_name(dir: &Path) -> Option<String> {
    let manifest = dir.join("package.xml");
    if !manifest.is_file() {
        return None;
    }
    let text = crate::files::read_input_text(&manifest).ok()?;
    let start = text.find("<name>")? + "<name>".len();
    let end = start + text.get(start..)?.find("</name>")?;
    Some(text.get(start..end)?.trim().to_string())
}

/// Parses `bytes` by the extension of `path`: `.stl` (binary or ASCII), `.dae`, `.obj`.
fn parse(path: &Path, bytes: &[u8]) -> Result<TriMesh, String> {
    let extension = super::file_extension(path);
    let scene = match extension.as_str() {
        "stl" => mesh_loader::stl::from_slice(bytes),
        "dae" => mesh_loader::collada::from_slice(bytes),
        // Materials are not needed: the `.mtl` files are never read.
        "obj" => mesh_loader::obj::from_slice(bytes, Some(path), |_| {
            Err::<Vec<u8>, _>(std::io::Error::other("materials are not read"))
        }),
        _ => {
            return Err(format!(
                "unsupported mesh extension {extension:?} (allowed: .stl, .dae, .obj)"
            ));
        }
    }
    .map_err(|e| format!("not a valid .{extension} mesh: {e}"))?;
    let mut mesh = TriMesh::default();
    for m in &scene.meshes {
        let offset = u32::try_from(mesh.vertices.len()).map_err(|_| "too many vertices")?;
        for face in &m.faces {
            if face.iter().any(|&v| v as usize >= m.vertices.len()) {
                return Err(format!(
                    "a triangle indexes vertex {} of {}",
                    face.iter().max().copied().unwrap_or(0),
                    m.vertices.len()
                ));
            }
            let shifted = face.map(|v| v.checked_add(offset));
            let [Some(a), Some(b), Some(c)] = shifted else {
                return Err("too many vertices".to_string());
            };
            mesh.triangles.push([a, b, c]);
        }
        mesh.vertices.extend(
            m.vertices
                .iter()
                .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))),
        );
    }
    if mesh.is_empty() {
        return Err("the mesh has no triangles".to_string());
    }
    Ok(mesh)
}

/// `mesh` scaled and moved into its body frame; every coordinate must stay finite and within
/// the URDF length bound.
fn placed(mut mesh: TriMesh, p: &PendingMesh) -> Result<TriMesh, String> {
    let limit = super::MAX_ROBOT_NUMBER * 1e-3;
    for v in &mut mesh.vertices {
        let scaled = Point3::new(v.x * p.scale[0], v.y * p.scale[1], v.z * p.scale[2]);
        let placed = p.body_from_mesh * scaled;
        if !placed.iter().all(|c| c.is_finite() && c.abs() <= limit) {
            return Err(format!(
                "vertex ({}, {}, {}) is not finite or beyond ±{limit} m",
                v.x, v.y, v.z
            ));
        }
        *v = placed;
    }
    Ok(mesh)
}
