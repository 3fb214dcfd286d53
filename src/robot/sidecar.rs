//! The SSV sidecar file (`ROBOT.ssv.toml`): the SSVs fitted to a robot's link meshes, in link
//! frames and millimetres with the DH files' `[[shape]]` keys, each with its tightness figures
//! and proof; a header with the SHA-256 of the robot file and of every mesh (so a stale sidecar
//! is caught), the fit options, and the allowed self-collision pairs. Writes and reads it (byte-
//! identical round trip) and re-checks containment against the meshes; fitting itself lives in
//! `geometry::fit`, mesh loading elsewhere in `robot`.
//!
//! # Numbers
//!
//! Every value is written with a fixed number of decimals (lengths 6 in mm, i.e. 1 nm; volumes
//! 3 in mm³; ratios 6; unit vectors in shortest round-trip digits), and the SSV stored is the one those decimals give
//! back: [`sidecar_shapes`] rounds through the text first, clips and proves again with the
//! rounded values, and grows the radius by whole 1e-6 mm steps until the proof holds. So the
//! file's own numbers are what was proven, and [`recheck_containment`] at load repeats exactly
//! that computation.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use sha2::{Digest, Sha256};

use crate::files::{FileError, TomlSource};
use crate::geometry::fit::{
    Containment, FitOptions, LinkFit, Slab, prove_contained, slab_of, ssv_volume,
};
use crate::geometry::{LineSsv, PointSsv, RectSsv, Ssv, TriMesh};

use super::AllowedPair;

/// Format version written in the `format` key.
pub const SIDECAR_FORMAT: u32 = 1;

/// The reason written for allowed pairs found by the fit.
pub const OVERLAP_BY_DESIGN: &str = "overlap by design";

/// `|u·v|` above which a rect's axes count as not orthogonal (after the 9-decimal rounding).
const ORTHOGONAL_TOLERANCE: f64 = 1e-6;

/// Most radius-growth steps [`sidecar_shapes`] takes before reporting the proof failed.
const MAX_GROWTH_STEPS: usize = 8;

/// A sidecar's contents, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Sidecar {
    /// The robot file's name (as the scene refers to it, e.g. `kr16_2.urdf`).
    pub robot: String,
    /// SHA-256 of the robot file's bytes, lower-case hex.
    pub robot_sha256: String,
    /// Every mesh file the fit read, in the order the robot lists them.
    pub meshes: Vec<MeshDigest>,
    /// The options the shapes were fitted with.
    pub options: FitOptions,
    /// The fitted shapes, link by link, pieces in slab order.
    pub shapes: Vec<SidecarShape>,
    /// Link pairs never checked for self-collision.
    pub allowed_pairs: Vec<AllowedPair>,
    /// How the allowed pairs that overlap by design were found (`[self_check]`), when recorded.
    pub self_check: Option<SelfCheck>,
}

/// The self-collision sampling that found the "overlap by design" pairs: a pair that overlaps
/// at the zero configuration and stays closer than `margin_m` at every one of `samples` uniform
/// joint samples (`SplitMix64` from `seed`) is allowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfCheck {
    /// Random joint samples within the limits.
    pub samples: usize,
    /// The sample stream's seed.
    pub seed: u64,
    /// The distance (m) the pair must stay below at every sample.
    pub margin_m: f64,
}

/// A mesh file and its digest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshDigest {
    /// The mesh's URI as written in the robot file (`package://...`, `file://...`, relative).
    pub uri: String,
    /// SHA-256 of the file's bytes, lower-case hex.
    pub sha256: String,
}

/// One fitted SSV of a link (or of one slab of it) with its tightness figures.
#[derive(Debug, Clone, PartialEq)]
pub struct SidecarShape {
    /// Unique within the file, e.g. `link_2` or `link_2.1`.
    pub name: String,
    /// The link whose body frame the shape is in.
    pub link: String,
    /// The volume (m, link-body frame), exactly as the file's millimetres give it.
    pub ssv: Ssv,
    /// For a split link: the slab of the link's merged mesh this piece covers (m).
    pub slab: Option<Slab>,
    /// Volume (mm³) of the piece's convex hull.
    pub hull_volume_mm3: f64,
    /// Volume (mm³) of the SSV.
    pub ssv_volume_mm3: f64,
    /// `ssv_volume_mm3 / hull_volume_mm3`.
    pub volume_ratio: f64,
    /// Largest outward gap (mm), sampled (see `geometry::fit::FittedPiece::outward_gap_m`).
    pub outward_gap_mm: f64,
    /// The piece's worst vertex (mm, link frame).
    pub worst_vertex_mm: [f64; 3],
    /// Its signed distance to the SSV surface (mm; ≤ 1e-6 = the 1e-9 m tolerance).
    pub worst_distance_mm: f64,
}

/// Why a sidecar was refused.
#[derive(Debug, thiserror::Error)]
pub enum SidecarError {
    /// Reading, parsing or a bad value (with its line and column).
    #[error(transparent)]
    File(#[from] FileError),
    /// A file the sidecar was fitted from has changed (or is new, or gone).
    #[error(
        "{}: stale: {file} has SHA-256 {found} but the sidecar was fitted to {recorded}; run `workcell fit` again",
        path.display()
    )]
    Stale {
        /// The sidecar.
        path: PathBuf,
        /// The robot file or the mesh URI that changed.
        file: String,
        /// The digest in the sidecar (`none` for a file it does not list).
        recorded: String,
        /// The digest now (`none` for a file no longer used).
        found: String,
    },
    /// A shape does not contain its piece of the link's mesh.
    #[error(
        "{}: shape `{shape}` of link `{link}` does not contain vertex {vertex} at {position_mm:?} mm: it is {excess_mm:e} mm outside (allowed: 1e-6 mm)",
        path.display()
    )]
    Unproven {
        /// The sidecar.
        path: PathBuf,
        /// The shape's name.
        shape: String,
        /// Its link.
        link: String,
        /// Vertex index in the piece's mesh.
        vertex: usize,
        /// The vertex (mm).
        position_mm: [f64; 3],
        /// Its signed distance (mm).
        excess_mm: f64,
    },
    /// A link with meshes has no shape, or a shape names a link without meshes.
    #[error("{}: link `{link}` {problem}", path.display())]
    Coverage {
        /// The sidecar.
        path: PathBuf,
        /// The link.
        link: String,
        /// What is wrong.
        problem: &'static str,
    },
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in digest {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// `x` with `decimals` decimals, never `-0.000…`.
fn fixed(x: f64, decimals: usize) -> String {
    if x == f64::INFINITY {
        return "inf".into();
    }
    if x == f64::NEG_INFINITY {
        return "-inf".into();
    }
    let s = format!("{x:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// `x` rounded the way the file writes it: the `f64` that `fixed(x, decimals)` reads back as.
fn rounded(x: f64, decimals: usize) -> f64 {
    fixed(x, decimals).parse().unwrap_or(x)
}

/// Lengths: mm with 6 decimals.
const LEN: usize = 6;
/// Volumes: mm³ with 3 decimals.
const VOL: usize = 3;
/// Ratios and the split gain: 6 decimals.
const RATIO: usize = 6;
/// m → mm.
const MM_PER_M: f64 = 1e3;
/// mm → m.
const M_PER_MM: f64 = 1e-3;

fn mm3(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z].map(|c| rounded(c * MM_PER_M, LEN))
}

fn m3(v: [f64; 3]) -> Point3<f64> {
    Point3::new(v[0], v[1], v[2]) * M_PER_MM
}

/// `v` as a unit vector: kept as it is when its squared norm is within 8ε of 1 (so a vector
/// read back from the file is not renormalised by an ulp), else normalised; `None` for zero.
fn unit(v: [f64; 3]) -> Option<Vector3<f64>> {
    settle_unit(Vector3::new(v[0], v[1], v[2]))
}

fn settle_unit(v: Vector3<f64>) -> Option<Vector3<f64>> {
    if (v.norm_squared() - 1.0).abs() <= 8.0 * f64::EPSILON {
        Some(v)
    } else {
        v.try_normalize(0.0)
    }
}

/// The in-file form of an SSV: each value in mm as written (rounded), and the SSV in metres
/// those values give back. A capsule whose ends round to one point becomes a ball.
fn rounded_ssv(ssv: &Ssv) -> Ssv {
    let r = rounded(ssv.radius() * MM_PER_M, LEN) * M_PER_MM;
    match ssv {
        Ssv::Point(p) => Ssv::Point(PointSsv {
            center: m3(mm3(&p.center)),
            radius: r,
        }),
        Ssv::Line(l) => {
            let (a, b) = (mm3(&l.a), mm3(&l.b));
            if a == b {
                Ssv::Point(PointSsv {
                    center: m3(a),
                    radius: r,
                })
            } else {
                Ssv::Line(LineSsv {
                    a: m3(a),
                    b: m3(b),
                    radius: r,
                })
            }
        }
        Ssv::Rect(x) => {
            // Settle the axes under the reader's rule, so reading them back changes nothing.
            let (mut u, mut v) = (x.axes[0], x.axes[1]);
            for _ in 0..4 {
                match rect_axes(u.into(), v.into()) {
                    Some(next) if next != (u, v) => (u, v) = next,
                    _ => break,
                }
            }
            Ssv::Rect(RectSsv {
                center: m3(mm3(&x.center)),
                axes: [u, v],
                half_extents: x
                    .half_extents
                    .map(|h| rounded(h * MM_PER_M, LEN) * M_PER_MM),
                radius: r,
            })
        }
    }
}

/// The rect's axes as the reader makes them from the file's `axis_u`, `axis_v`: `u`
/// normalised, `v` made orthogonal to it and normalised. `None` for a zero or parallel pair.
fn rect_axes(u: [f64; 3], v: [f64; 3]) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let u = unit(u)?;
    let v = unit(v)?;
    if u.dot(&v).abs() <= 8.0 * f64::EPSILON {
        return Some((u, v));
    }
    let v = settle_unit(v - u * u.dot(&v))?;
    Some((u, v))
}

/// The slab as the file gives it back: axis rounded and normalised, planes rounded in mm.
fn rounded_slab(s: &Slab) -> Slab {
    let axis = settle_unit(s.axis).unwrap_or(s.axis);
    Slab {
        axis,
        lo_m: rounded(s.lo_m * MM_PER_M, LEN) * M_PER_MM,
        hi_m: rounded(s.hi_m * MM_PER_M, LEN) * M_PER_MM,
    }
}

/// `ssv` with its radius grown by `mm` millimetres, rounded to the file's grid.
fn grown_mm(ssv: &Ssv, mm: f64) -> Ssv {
    let r = rounded(ssv.radius() * MM_PER_M + mm, LEN) * M_PER_MM;
    let mut out = *ssv;
    match &mut out {
        Ssv::Point(p) => p.radius = r,
        Ssv::Line(l) => l.radius = r,
        Ssv::Rect(x) => x.radius = r,
    }
    out
}

/// The sidecar shapes of one link from its fit: every SSV and slab rounded to the file's
/// decimals, the piece re-clipped from `link_mesh` (the link's merged mesh, as `fit_link` saw
/// it) with the rounded slab, and proven again, the radius grown in 1e-6 mm steps if the
/// rounding left a vertex outside. Names are `LINK` for one piece, `LINK.K` for several.
pub fn sidecar_shapes(
    link: &str,
    link_mesh: &TriMesh,
    fit: &LinkFit,
) -> Result<Vec<SidecarShape>, SidecarError> {
    let several = fit.pieces.len() > 1;
    let mut out = Vec::with_capacity(fit.pieces.len());
    for (k, piece) in fit.pieces.iter().enumerate() {
        let name = if several {
            format!("{link}.{k}")
        } else {
            link.to_string()
        };
        let slab = piece.slab.as_ref().map(rounded_slab);
        let clipped = slab.as_ref().map(|s| slab_of(link_mesh, s));
        let mesh = clipped.as_ref().unwrap_or(link_mesh);
        let mut ssv = rounded_ssv(&piece.ssv);
        let mut proof = prove_contained(mesh, &ssv);
        let mut steps = 0;
        let outside =
            |c: &Containment| c.worst_signed_distance_m > 0.0 || c.worst_signed_distance_m.is_nan();
        while outside(&proof) && steps < MAX_GROWTH_STEPS {
            let excess_mm = proof.worst_signed_distance_m.max(0.0) * MM_PER_M;
            ssv = grown_mm(&ssv, excess_mm + 1e-6);
            proof = prove_contained(mesh, &ssv);
            steps += 1;
        }
        if !proof.holds {
            return Err(unproven(Path::new(link), &name, link, &proof));
        }
        let ssv_volume_mm3 = ssv_volume(&ssv) * 1e9;
        let hull_volume_mm3 = piece.hull_volume_m3 * 1e9;
        out.push(SidecarShape {
            name,
            link: link.to_string(),
            ssv,
            slab,
            hull_volume_mm3: rounded(hull_volume_mm3, VOL),
            ssv_volume_mm3: rounded(ssv_volume_mm3, VOL),
            volume_ratio: rounded(ssv_volume_mm3 / hull_volume_mm3, RATIO),
            outward_gap_mm: rounded(piece.outward_gap_m * MM_PER_M, LEN),
            worst_vertex_mm: mm3(&proof.worst_vertex_position),
            worst_distance_mm: rounded(proof.worst_signed_distance_m * MM_PER_M, LEN),
        });
    }
    Ok(out)
}

fn unproven(path: &Path, shape: &str, link: &str, proof: &Containment) -> SidecarError {
    SidecarError::Unproven {
        path: path.to_path_buf(),
        shape: shape.to_string(),
        link: link.to_string(),
        vertex: proof.worst_vertex,
        position_mm: mm3(&proof.worst_vertex_position),
        excess_mm: proof.worst_signed_distance_m * MM_PER_M,
    }
}

/// A TOML basic string: quotes, backslashes and control characters escaped.
fn quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Unit vectors: shortest round-trip digits, so they read back bit for bit.
fn dir_array(v: &Vector3<f64>) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

fn array(v: &[f64], decimals: usize) -> String {
    let items: Vec<String> = v.iter().map(|x| fixed(*x, decimals)).collect();
    format!("[{}]", items.join(", "))
}

fn mm_array(p: &Point3<f64>) -> String {
    array(&mm3(p), LEN)
}

/// The sidecar as TOML text: deterministic (fixed decimals, the sidecar's own order).
pub fn write_sidecar(sidecar: &Sidecar) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# SSVs fitted to the link meshes of {} by `workcell fit`: link-body frames, mm.\n\
         # Each shape contains every vertex of its piece of the link's meshes (worst_distance_mm\n\
         # <= 0.000001); volumes in mm3; outward_gap_mm is sampled (a lower estimate).",
        sidecar.robot
    );
    let _ = writeln!(t, "format = {SIDECAR_FORMAT}");
    let _ = writeln!(t, "robot = {}", quoted(&sidecar.robot));
    let _ = writeln!(t, "robot_sha256 = {}", quoted(&sidecar.robot_sha256));
    let _ = writeln!(t, "\n[fit]");
    let _ = writeln!(t, "max_per_link = {}", sidecar.options.max_per_link);
    let _ = writeln!(
        t,
        "split_gain = {}",
        fixed(sidecar.options.split_gain, RATIO)
    );
    if let Some(c) = &sidecar.self_check {
        let _ = writeln!(
            t,
            "\n[self_check]\nsamples = {}\nseed = {}\nmargin_mm = {}",
            c.samples,
            c.seed,
            fixed(c.margin_m * MM_PER_M, LEN)
        );
    }
    for m in &sidecar.meshes {
        let _ = writeln!(
            t,
            "\n[[mesh]]\nuri = {}\nsha256 = {}",
            quoted(&m.uri),
            quoted(&m.sha256)
        );
    }
    for s in &sidecar.shapes {
        write_shape(&mut t, s);
    }
    for p in &sidecar.allowed_pairs {
        let _ = writeln!(
            t,
            "\n[[allowed_pair]]\na = {}\nb = {}\nreason = {}",
            quoted(&p.a),
            quoted(&p.b),
            quoted(&p.reason)
        );
    }
    t
}

fn write_shape(t: &mut String, s: &SidecarShape) {
    let _ = writeln!(
        t,
        "\n[[shape]]\nname = {}\nlink = {}",
        quoted(&s.name),
        quoted(&s.link)
    );
    match &s.ssv {
        Ssv::Point(p) => {
            let _ = writeln!(t, "kind = \"point\"\ncenter_mm = {}", mm_array(&p.center));
        }
        Ssv::Line(l) => {
            let _ = writeln!(
                t,
                "kind = \"line\"\nfrom_mm = {}\nto_mm = {}",
                mm_array(&l.a),
                mm_array(&l.b)
            );
        }
        Ssv::Rect(r) => {
            let _ = writeln!(
                t,
                "kind = \"rect\"\ncenter_mm = {}\naxis_u = {}\naxis_v = {}\nhalf_extents_mm = {}",
                mm_array(&r.center),
                dir_array(&r.axes[0]),
                dir_array(&r.axes[1]),
                array(&r.half_extents.map(|h| h * MM_PER_M), LEN)
            );
        }
    }
    let _ = writeln!(t, "radius_mm = {}", fixed(s.ssv.radius() * MM_PER_M, LEN));
    if let Some(slab) = &s.slab {
        let _ = writeln!(
            t,
            "slab_axis = {}\nslab_mm = {}",
            dir_array(&slab.axis),
            array(&[slab.lo_m * MM_PER_M, slab.hi_m * MM_PER_M], LEN)
        );
    }
    let _ = writeln!(
        t,
        "hull_volume_mm3 = {}\nssv_volume_mm3 = {}\nvolume_ratio = {}\noutward_gap_mm = {}\nworst_vertex_mm = {}\nworst_distance_mm = {}",
        fixed(s.hull_volume_mm3, VOL),
        fixed(s.ssv_volume_mm3, VOL),
        fixed(s.volume_ratio, RATIO),
        fixed(s.outward_gap_mm, LEN),
        array(&s.worst_vertex_mm, LEN),
        fixed(s.worst_distance_mm, LEN)
    );
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SidecarFile {
    format: u32,
    robot: String,
    robot_sha256: String,
    fit: FitEntry,
    #[serde(default)]
    self_check: Option<SelfCheckEntry>,
    #[serde(rename = "mesh", default)]
    meshes: Vec<MeshEntry>,
    #[serde(rename = "shape", default)]
    shapes: Vec<ShapeEntry>,
    #[serde(rename = "allowed_pair", default)]
    allowed_pairs: Vec<AllowedPairEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitEntry {
    max_per_link: usize,
    split_gain: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SelfCheckEntry {
    samples: usize,
    seed: u64,
    margin_mm: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshEntry {
    uri: String,
    sha256: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapeEntry {
    name: String,
    link: String,
    kind: String,
    center_mm: Option<[f64; 3]>,
    from_mm: Option<[f64; 3]>,
    to_mm: Option<[f64; 3]>,
    axis_u: Option<[f64; 3]>,
    axis_v: Option<[f64; 3]>,
    half_extents_mm: Option<[f64; 2]>,
    radius_mm: f64,
    slab_axis: Option<[f64; 3]>,
    slab_mm: Option<[f64; 2]>,
    hull_volume_mm3: f64,
    ssv_volume_mm3: f64,
    volume_ratio: f64,
    outward_gap_mm: f64,
    worst_vertex_mm: [f64; 3],
    worst_distance_mm: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AllowedPairEntry {
    a: String,
    b: String,
    reason: String,
}

/// Largest `max_per_link` a sidecar may record.
pub const MAX_PIECES_PER_LINK: usize = 64;

/// Reads a sidecar's `text` (from `path`, named in errors): TOML with unknown keys refused,
/// then every value checked, each error naming the field with its line and column.
pub fn read_sidecar(path: &Path, text: &str) -> Result<Sidecar, SidecarError> {
    let src = TomlSource::from_text(path, text);
    let file: SidecarFile = src.deserialize()?;
    if file.format != SIDECAR_FORMAT {
        return Err(src
            .invalid("format", file.format, format!("{SIDECAR_FORMAT}"))
            .into());
    }
    check_sha(&src, "robot_sha256", &file.robot_sha256)?;
    if file.fit.max_per_link == 0 || file.fit.max_per_link > MAX_PIECES_PER_LINK {
        return Err(src
            .invalid(
                "fit.max_per_link",
                file.fit.max_per_link,
                format!("a whole number from 1 to {MAX_PIECES_PER_LINK}"),
            )
            .into());
    }
    if !(0.0..1.0).contains(&file.fit.split_gain) {
        return Err(src
            .invalid(
                "fit.split_gain",
                file.fit.split_gain,
                "a fraction >= 0 and < 1",
            )
            .into());
    }
    let self_check = match &file.self_check {
        None => None,
        Some(c) => {
            if !(c.margin_mm.is_finite() && c.margin_mm >= 0.0) {
                return Err(src
                    .invalid("self_check.margin_mm", c.margin_mm, "a distance >= 0 (mm)")
                    .into());
            }
            Some(SelfCheck {
                samples: c.samples,
                seed: c.seed,
                margin_m: c.margin_mm * M_PER_MM,
            })
        }
    };
    for (k, m) in file.meshes.iter().enumerate() {
        check_sha(&src, &format!("mesh[{k}].sha256"), &m.sha256)?;
    }
    let mut names = BTreeSet::new();
    let mut shapes = Vec::with_capacity(file.shapes.len());
    for (k, s) in file.shapes.iter().enumerate() {
        if !names.insert(s.name.as_str()) {
            return Err(src
                .invalid(
                    &format!("shape[{k}].name"),
                    &s.name,
                    "a shape name not used before",
                )
                .into());
        }
        shapes.push(read_shape(&src, k, s)?);
    }
    Ok(Sidecar {
        robot: file.robot,
        robot_sha256: file.robot_sha256,
        meshes: file
            .meshes
            .into_iter()
            .map(|m| MeshDigest {
                uri: m.uri,
                sha256: m.sha256,
            })
            .collect(),
        options: FitOptions {
            max_per_link: file.fit.max_per_link,
            split_gain: file.fit.split_gain,
        },
        shapes,
        allowed_pairs: file
            .allowed_pairs
            .into_iter()
            .map(|p| AllowedPair {
                a: p.a,
                b: p.b,
                reason: p.reason,
            })
            .collect(),
        self_check,
    })
}

fn check_sha(src: &TomlSource, field: &str, sha: &str) -> Result<(), SidecarError> {
    if sha.len() == 64
        && sha
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
    {
        Ok(())
    } else {
        Err(src
            .invalid(field, sha, "64 lower-case hex digits (a SHA-256)")
            .into())
    }
}

/// Shape `k`: its SSV (m), slab and figures, every number checked.
fn read_shape(src: &TomlSource, k: usize, s: &ShapeEntry) -> Result<SidecarShape, SidecarError> {
    let f = |key: &str| format!("shape[{k}].{key}");
    let finite = |key: &str, v: &[f64]| -> Result<(), SidecarError> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(c) if v.len() > 1 => Err(src
                .invalid(&f(&format!("{key}[{c}]")), v[c], "a finite number")
                .into()),
            Some(c) => Err(src.invalid(&f(key), v[c], "a finite number").into()),
            None => Ok(()),
        }
    };
    let need = |key: &str, v: Option<[f64; 3]>| -> Result<[f64; 3], SidecarError> {
        let v = v.ok_or_else(|| {
            src.invalid(
                &f("kind"),
                format!("{:?}", s.kind),
                format!("a {} shape also needs `{key}`", s.kind),
            )
        })?;
        finite(key, &v)?;
        Ok(v)
    };
    finite("radius_mm", &[s.radius_mm])?;
    if s.radius_mm <= 0.0 {
        return Err(src
            .invalid(&f("radius_mm"), s.radius_mm, "a radius > 0")
            .into());
    }
    let radius = s.radius_mm * M_PER_MM;
    let present = [
        ("center_mm", s.center_mm.is_some()),
        ("from_mm", s.from_mm.is_some()),
        ("to_mm", s.to_mm.is_some()),
        ("axis_u", s.axis_u.is_some()),
        ("axis_v", s.axis_v.is_some()),
        ("half_extents_mm", s.half_extents_mm.is_some()),
    ];
    let uses: &[&str] = match s.kind.as_str() {
        "point" => &["center_mm"],
        "line" => &["from_mm", "to_mm"],
        "rect" => &["center_mm", "axis_u", "axis_v", "half_extents_mm"],
        other => {
            return Err(src
                .invalid(
                    &f("kind"),
                    format!("{other:?}"),
                    "one of \"point\", \"line\", \"rect\"",
                )
                .into());
        }
    };
    if let Some((key, _)) = present.iter().find(|(key, p)| *p && !uses.contains(key)) {
        return Err(src
            .invalid(&f(key), "given", format!("not used by a {} shape", s.kind))
            .into());
    }
    let ssv = match s.kind.as_str() {
        "point" => Ssv::Point(PointSsv {
            center: m3(need("center_mm", s.center_mm)?),
            radius,
        }),
        "line" => {
            let (a, b) = (need("from_mm", s.from_mm)?, need("to_mm", s.to_mm)?);
            if a == b {
                return Err(src
                    .invalid(
                        &f("to_mm"),
                        format!("{b:?} (same as from_mm)"),
                        "a point different from from_mm",
                    )
                    .into());
            }
            Ssv::Line(LineSsv {
                a: m3(a),
                b: m3(b),
                radius,
            })
        }
        _ => read_rect(src, k, s, need("center_mm", s.center_mm)?, radius)?,
    };
    let slab = read_slab(src, k, s)?;
    for (key, v) in [
        ("hull_volume_mm3", s.hull_volume_mm3),
        ("ssv_volume_mm3", s.ssv_volume_mm3),
        ("volume_ratio", s.volume_ratio),
        ("outward_gap_mm", s.outward_gap_mm),
    ] {
        finite(key, &[v])?;
        if v < 0.0 {
            return Err(src.invalid(&f(key), v, "a number >= 0").into());
        }
    }
    finite("worst_vertex_mm", &s.worst_vertex_mm)?;
    finite("worst_distance_mm", &[s.worst_distance_mm])?;
    Ok(SidecarShape {
        name: s.name.clone(),
        link: s.link.clone(),
        ssv,
        slab,
        hull_volume_mm3: s.hull_volume_mm3,
        ssv_volume_mm3: s.ssv_volume_mm3,
        volume_ratio: s.volume_ratio,
        outward_gap_mm: s.outward_gap_mm,
        worst_vertex_mm: s.worst_vertex_mm,
        worst_distance_mm: s.worst_distance_mm,
    })
}

fn read_rect(
    src: &TomlSource,
    k: usize,
    s: &ShapeEntry,
    center: [f64; 3],
    radius: f64,
) -> Result<Ssv, SidecarError> {
    let f = |key: &str| format!("shape[{k}].{key}");
    let missing = |key: &str| {
        src.invalid(
            &f("kind"),
            "\"rect\"",
            format!("a rect shape also needs `{key}`"),
        )
    };
    let u = s.axis_u.ok_or_else(|| missing("axis_u"))?;
    let v = s.axis_v.ok_or_else(|| missing("axis_v"))?;
    let h = s
        .half_extents_mm
        .ok_or_else(|| missing("half_extents_mm"))?;
    for (key, vals) in [
        ("axis_u", &u[..]),
        ("axis_v", &v[..]),
        ("half_extents_mm", &h[..]),
    ] {
        if let Some(c) = vals.iter().position(|x| !x.is_finite()) {
            return Err(src
                .invalid(&f(&format!("{key}[{c}]")), vals[c], "a finite number")
                .into());
        }
    }
    if unit(u).is_none() {
        return Err(src
            .invalid(&f("axis_u"), format!("{u:?}"), "a non-zero direction")
            .into());
    }
    let dot = unit(u).zip(unit(v)).map(|(a, b)| a.dot(&b).abs());
    if dot.is_none_or(|d| d > ORTHOGONAL_TOLERANCE) {
        return Err(src
            .invalid(
                &f("axis_v"),
                format!("{v:?}"),
                "a non-zero direction orthogonal to axis_u",
            )
            .into());
    }
    if let Some(c) = h.iter().position(|x| *x < 0.0) {
        return Err(src
            .invalid(
                &f(&format!("half_extents_mm[{c}]")),
                h[c],
                "a half extent >= 0",
            )
            .into());
    }
    let Some((u, v)) = rect_axes(u, v) else {
        return Err(src
            .invalid(
                &f("axis_v"),
                format!("{v:?}"),
                "a direction orthogonal to axis_u",
            )
            .into());
    };
    Ok(Ssv::Rect(RectSsv {
        center: m3(center),
        axes: [u, v],
        half_extents: h.map(|x| x * M_PER_MM),
        radius,
    }))
}

fn read_slab(src: &TomlSource, k: usize, s: &ShapeEntry) -> Result<Option<Slab>, SidecarError> {
    let f = |key: &str| format!("shape[{k}].{key}");
    match (s.slab_axis, s.slab_mm) {
        (None, None) => Ok(None),
        (Some(_), None) => Err(src
            .invalid(&f("slab_axis"), "given", "together with slab_mm")
            .into()),
        (None, Some(_)) => Err(src
            .invalid(&f("slab_mm"), "given", "together with slab_axis")
            .into()),
        (Some(axis), Some([lo, hi])) => {
            if let Some(c) = axis.iter().position(|x| !x.is_finite()) {
                return Err(src
                    .invalid(&f(&format!("slab_axis[{c}]")), axis[c], "a finite number")
                    .into());
            }
            let Some(u) = unit(axis) else {
                return Err(src
                    .invalid(&f("slab_axis"), format!("{axis:?}"), "a non-zero direction")
                    .into());
            };
            if lo.is_nan()
                || hi.is_nan()
                || lo >= hi
                || lo == f64::INFINITY
                || hi == f64::NEG_INFINITY
            {
                return Err(src
                    .invalid(
                        &f("slab_mm"),
                        format!("[{lo}, {hi}]"),
                        "[lo, hi] with lo < hi (lo may be -inf, hi inf)",
                    )
                    .into());
            }
            Ok(Some(Slab {
                axis: u,
                lo_m: lo * M_PER_MM,
                hi_m: hi * M_PER_MM,
            }))
        }
    }
}

/// Compares the digests the sidecar at `path` recorded with the files now: the robot file's
/// `robot_sha256` and every mesh in `meshes` (URI and digest, in any order). The first
/// difference is an error naming the file.
pub fn check_fresh(
    sidecar: &Sidecar,
    path: &Path,
    robot_sha256: &str,
    meshes: &[MeshDigest],
) -> Result<(), SidecarError> {
    let stale = |file: &str, recorded: &str, found: &str| SidecarError::Stale {
        path: path.to_path_buf(),
        file: file.to_string(),
        recorded: recorded.to_string(),
        found: found.to_string(),
    };
    if sidecar.robot_sha256 != robot_sha256 {
        return Err(stale(&sidecar.robot, &sidecar.robot_sha256, robot_sha256));
    }
    let recorded: BTreeMap<&str, &str> = sidecar
        .meshes
        .iter()
        .map(|m| (m.uri.as_str(), m.sha256.as_str()))
        .collect();
    let now: BTreeMap<&str, &str> = meshes
        .iter()
        .map(|m| (m.uri.as_str(), m.sha256.as_str()))
        .collect();
    for (uri, sha) in &now {
        match recorded.get(uri) {
            Some(r) if r == sha => {}
            Some(r) => return Err(stale(uri, r, sha)),
            None => return Err(stale(uri, "none", sha)),
        }
    }
    if let Some((uri, sha)) = recorded.iter().find(|(uri, _)| !now.contains_key(*uri)) {
        return Err(stale(uri, sha, "none"));
    }
    Ok(())
}

/// Proves every shape of the sidecar at `path` against its piece of its link's merged mesh
/// (`link_meshes`: link name → the link's meshes merged, link frame, as `fit_link` merges
/// them): the slab re-clipped, every vertex within 1e-9 m. Every link with a mesh needs a
/// shape and every shape's link a mesh.
pub fn recheck_containment(
    sidecar: &Sidecar,
    path: &Path,
    link_meshes: &BTreeMap<String, TriMesh>,
) -> Result<(), SidecarError> {
    let coverage = |link: &str, problem| SidecarError::Coverage {
        path: path.to_path_buf(),
        link: link.to_string(),
        problem,
    };
    for link in link_meshes.keys() {
        if !sidecar.shapes.iter().any(|s| &s.link == link) {
            return Err(coverage(
                link,
                "has collision meshes but no shape in the sidecar",
            ));
        }
    }
    for s in &sidecar.shapes {
        let Some(mesh) = link_meshes.get(&s.link) else {
            return Err(coverage(
                &s.link,
                "has a shape in the sidecar but no collision mesh",
            ));
        };
        let proof = match &s.slab {
            Some(slab) => prove_contained(&slab_of(mesh, slab), &s.ssv),
            None => prove_contained(mesh, &s.ssv),
        };
        if !proof.holds {
            return Err(unproven(path, &s.name, &s.link, &proof));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::fit::shapes::{box_mesh, cylinder_mesh, icosphere_mesh, translated};
    use crate::geometry::fit::{fit_link, merge};

    /// Three links: a capsule-like cylinder, a box, and an L split in two.
    fn links() -> Vec<(String, TriMesh, FitOptions)> {
        let one = FitOptions::default();
        let two = FitOptions {
            max_per_link: 2,
            ..FitOptions::default()
        };
        let bar = translated(&box_mesh([1.0, 0.1, 0.1], 2), Vector3::new(0.5, 0.0, 0.05));
        let up = translated(&box_mesh([0.1, 0.1, 0.6], 2), Vector3::new(0.95, 0.0, 0.4));
        let l = merge(&[bar, up]).expect("merge");
        vec![
            ("link_1".into(), cylinder_mesh(0.08, 0.5, 48, 4), one),
            (
                "link_2".into(),
                translated(&box_mesh([0.5, 0.2, 0.1], 3), Vector3::new(0.1, 0.2, 0.3)),
                one,
            ),
            ("link_3".into(), l, two),
            ("link_4".into(), icosphere_mesh(0.07, 2), one),
        ]
    }

    fn sidecar() -> (Sidecar, BTreeMap<String, TriMesh>) {
        let mut shapes = Vec::new();
        let mut meshes = BTreeMap::new();
        for (link, mesh, opts) in links() {
            let fit = fit_link(std::slice::from_ref(&mesh), &opts).expect("fit");
            shapes.extend(sidecar_shapes(&link, &mesh, &fit).expect("shapes"));
            meshes.insert(link, mesh);
        }
        let sidecar = Sidecar {
            robot: "arm \"x\".urdf".into(),
            robot_sha256: sha256_hex(b"robot"),
            meshes: vec![
                MeshDigest {
                    uri: "package://arm/meshes/link_1.stl".into(),
                    sha256: sha256_hex(b"one"),
                },
                MeshDigest {
                    uri: "package://arm/meshes/link_2.stl".into(),
                    sha256: sha256_hex(b"two"),
                },
            ],
            options: FitOptions {
                max_per_link: 2,
                ..FitOptions::default()
            },
            shapes,
            allowed_pairs: vec![AllowedPair {
                a: "link_1".into(),
                b: "link_2".into(),
                reason: OVERLAP_BY_DESIGN.into(),
            }],
            self_check: Some(SelfCheck {
                samples: 2000,
                seed: 7,
                margin_m: 0.02,
            }),
        };
        (sidecar, meshes)
    }

    #[test]
    fn write_read_round_trip_is_byte_identical_and_proves_again() {
        let (sc, meshes) = sidecar();
        assert_eq!(
            sc.shapes.len(),
            5,
            "{:?}",
            sc.shapes.iter().map(|s| &s.name).collect::<Vec<_>>()
        );
        let kinds: Vec<&str> = sc.shapes.iter().map(|s| s.ssv.kind()).collect();
        assert_eq!(&kinds[..2], ["line", "rect"]);
        assert_eq!(kinds[4], "point");
        let text = write_sidecar(&sc);
        let path = Path::new("arm.ssv.toml");
        let back = read_sidecar(path, &text).expect("reads");
        assert_eq!(back, sc);
        assert_eq!(write_sidecar(&back), text);
        recheck_containment(&back, path, &meshes).expect("proves");
        for s in &back.shapes {
            assert!(
                s.worst_distance_mm <= 0.0,
                "{}: {}",
                s.name,
                s.worst_distance_mm
            );
            assert!(s.volume_ratio >= 1.0, "{}: {}", s.name, s.volume_ratio);
        }
        assert!(text.contains("reason = \"overlap by design\""));
        assert!(text.contains("robot = \"arm \\\"x\\\".urdf\""), "{text}");
    }

    #[test]
    fn a_moved_vertex_fails_the_recheck_naming_shape_and_vertex() {
        let (sc, mut meshes) = sidecar();
        let m = meshes.get_mut("link_2").expect("link_2");
        // Pushed 20 % further out from the box's centre: off the rect's surface.
        let c = Point3::new(0.1, 0.2, 0.3);
        m.vertices[5] = c + (m.vertices[5] - c) * 1.2;
        let err = recheck_containment(&sc, Path::new("arm.ssv.toml"), &meshes).expect_err("moved");
        let text = err.to_string();
        assert!(
            matches!(err, SidecarError::Unproven { vertex: 5, .. }),
            "{text}"
        );
        assert!(
            text.contains("shape `link_2` of link `link_2`") && text.contains("arm.ssv.toml"),
            "{text}"
        );
        // A link with meshes but no shape, and a shape without meshes.
        let (sc, mut meshes) = sidecar();
        meshes.insert("link_9".into(), box_mesh([0.1, 0.1, 0.1], 1));
        let err = recheck_containment(&sc, Path::new("a"), &meshes).expect_err("uncovered");
        assert!(
            err.to_string()
                .contains("link `link_9` has collision meshes but no shape"),
            "{err}"
        );
        meshes.remove("link_9");
        meshes.remove("link_1");
        let err = recheck_containment(&sc, Path::new("a"), &meshes).expect_err("no mesh");
        assert!(
            err.to_string()
                .contains("link `link_1` has a shape in the sidecar but no collision mesh"),
            "{err}"
        );
    }

    #[test]
    fn stale_digests_name_the_changed_file() {
        let (sc, _) = sidecar();
        let path = Path::new("arm.ssv.toml");
        let meshes = sc.meshes.clone();
        check_fresh(&sc, path, &sc.robot_sha256, &meshes).expect("fresh");
        let err = check_fresh(&sc, path, &sha256_hex(b"other"), &meshes).expect_err("robot");
        assert!(
            err.to_string()
                .contains("stale: arm \"x\".urdf has SHA-256"),
            "{err}"
        );
        let mut changed = meshes.clone();
        changed[1].sha256 = sha256_hex(b"changed");
        let err = check_fresh(&sc, path, &sc.robot_sha256, &changed).expect_err("mesh");
        assert!(
            err.to_string().contains("package://arm/meshes/link_2.stl"),
            "{err}"
        );
        let err = check_fresh(&sc, path, &sc.robot_sha256, &meshes[..1]).expect_err("gone");
        assert!(
            err.to_string().contains("link_2.stl has SHA-256 none"),
            "{err}"
        );
    }

    #[test]
    fn sha256_matches_the_published_test_vector() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    /// Replaces the first `from` in `text` and reads the result, expecting an error that
    /// mentions every one of `needles`.
    fn bad(text: &str, from: &str, to: &str, needles: &[&str]) {
        assert!(text.contains(from), "fixture lacks {from:?}");
        let changed = text.replacen(from, to, 1);
        let err = read_sidecar(Path::new("arm.ssv.toml"), &changed).expect_err(to);
        let msg = err.to_string();
        for n in needles {
            assert!(msg.contains(n), "{to:?}: {msg}");
        }
    }

    #[test]
    fn bad_values_are_named_with_line_and_column() {
        let (sc, _) = sidecar();
        let text = write_sidecar(&sc);
        let line_of = |needle: &str| {
            text.lines()
                .position(|l| l.starts_with(needle))
                .expect("line")
                + 1
        };
        let radius_line = line_of("radius_mm");
        bad(
            &text,
            "radius_mm = ",
            "radius_mm = -",
            &[
                "shape[0].radius_mm",
                &format!("{radius_line}:13"),
                "a radius > 0",
            ],
        );
        bad(
            &text,
            "kind = \"line\"",
            "kind = \"cone\"",
            &["shape[0].kind", "\"cone\"", "one of"],
        );
        bad(
            &text,
            "robot_sha256 = \"",
            "robot_sha256 = \"X",
            &["robot_sha256", "64 lower-case hex"],
        );
        bad(
            &text,
            "max_per_link = 2",
            "max_per_link = 0",
            &["fit.max_per_link", "from 1 to 64"],
        );
        bad(
            &text,
            "split_gain = 0.100000",
            "split_gain = 1.5",
            &["fit.split_gain"],
        );
        bad(&text, "format = 1", "format = 2", &["format"]);
        bad(
            &text,
            "volume_ratio = ",
            "colour = 1\nvolume_ratio = ",
            &["colour"],
        );
        bad(
            &text,
            "slab_mm = [-inf, ",
            "slab_mm = [inf, ",
            &["shape[2].slab_mm", "lo < hi"],
        );
        bad(
            &text,
            "kind = \"point\"\ncenter_mm",
            "kind = \"point\"\nfrom_mm = [0.0, 0.0, 0.0]\ncenter_mm",
            &["shape[4].from_mm", "not used by a point shape"],
        );
        let u = text
            .lines()
            .find(|l| l.starts_with("axis_u = "))
            .expect("a rect");
        let v = text
            .lines()
            .find(|l| l.starts_with("axis_v = "))
            .expect("a rect");
        bad(
            &text,
            v,
            &u.replace("axis_u", "axis_v"),
            &["shape[1].axis_v", "orthogonal to axis_u"],
        );
    }
}
