//! Fitting sphere-swept volumes to a link's triangle meshes, with proven containment: the convex
//! hull, the tightest ball, capsule and rounded rectangle found for it (the least volume kept),
//! optional splitting into clipped slabs, and the per-piece proof and tightness figures.
//! Works in the mesh (link-body) frame, in metres; knows nothing about files or robots.
//!
//! Each piece's SSV is proven to contain every vertex of the piece (see [`prove_contained`]);
//! the radius is grown by the measured excess plus the rounding bound whenever the fit left a
//! vertex outside, so a returned fit always proves. Results are a deterministic function of the
//! meshes and options (fixed shuffles, sequential per-link work, no hash order).

mod clip;
mod hull;
mod line;
mod prove;
mod rect;
pub mod shapes;
mod sphere;
mod volume;

use nalgebra::{Point3, Vector3};

use crate::geometry::{PointSsv, Ssv, TriMesh};

pub use prove::{
    CONTAINMENT_TOLERANCE_M, Containment, prove_contained, rounding_bound,
    signed_distance_point_ssv,
};
pub use volume::{ball_volume, capsule_volume, rect_volume, ssv_volume};

/// A line or rect is kept over a simpler kind (point < line < rect) only when its volume is at
/// least this fraction smaller: simpler volumes have cheaper distance queries, and a fraction of
/// a percent is within the fitting's own slack (an icosphere's capsule can undercut its ball by
/// a hair because the facets are inside the sphere).
pub const SIMPLER_KIND_MARGIN: f64 = 0.01;

/// Default [`FitOptions::split_gain`]: a link is split only when the pieces' total SSV volume
/// is at least 10 % below the single SSV's.
pub const DEFAULT_SPLIT_GAIN: f64 = 0.10;

/// How a link is fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// At most this many SSVs per link (≥ 1; `--max-per-link K`).
    pub max_per_link: usize,
    /// A split into `k ≥ 2` pieces is taken only when it cuts the total SSV volume by at least
    /// this fraction of the single SSV's volume (0..1).
    pub split_gain: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_per_link: 1,
            split_gain: DEFAULT_SPLIT_GAIN,
        }
    }
}

/// Why a link's meshes could not be fitted. `piece` is the piece index (0 for an unsplit link).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No vertex at all.
    #[error("piece {piece}: the mesh has no vertices")]
    Empty {
        /// Piece index.
        piece: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error(
        "piece {piece}: vertex {vertex} has a non-finite coordinate {value:?}; coordinates must be finite"
    )]
    NonFinite {
        /// Piece index.
        piece: usize,
        /// Vertex index in the merged mesh.
        vertex: usize,
        /// The vertex (m).
        value: [f64; 3],
    },
    /// A triangle indexes past the vertex list.
    #[error(
        "mesh {mesh}: triangle {triangle} has vertex index {index}, but the mesh has {vertices} vertices"
    )]
    BadIndex {
        /// Mesh index in the link's list.
        mesh: usize,
        /// Triangle index.
        triangle: usize,
        /// The bad index.
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// The points have no volume (all equal, on a line or in a plane).
    #[error(
        "piece {piece}: the vertices are {shape} (thickness {thickness_m:e} m); a fitted volume needs a solid mesh"
    )]
    Degenerate {
        /// Piece index.
        piece: usize,
        /// `a single point`, `collinear` or `coplanar`.
        shape: &'static str,
        /// Extent (m) across the line or plane.
        thickness_m: f64,
    },
    /// parry's quickhull failed.
    #[error("piece {piece}: convex hull failed: {reason}")]
    Hull {
        /// Piece index.
        piece: usize,
        /// parry's message.
        reason: String,
    },
    /// The proof failed even after growing the radius (a bug, reported rather than hidden).
    #[error(
        "piece {piece}: vertex {vertex} is {excess_m:e} m outside the fitted {kind} after growing it"
    )]
    Unproven {
        /// Piece index.
        piece: usize,
        /// The worst vertex.
        vertex: usize,
        /// Its signed distance (m).
        excess_m: f64,
        /// The SSV kind.
        kind: &'static str,
    },
}

/// One fitted SSV and the evidence that it encloses its piece of the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedPiece {
    /// The SSV, in the mesh frame (m).
    pub ssv: Ssv,
    /// `point`, `line` or `rect`.
    pub kind: &'static str,
    /// Volume (m³) of the piece's convex hull.
    pub hull_volume_m3: f64,
    /// Volume (m³) of the SSV (closed form).
    pub ssv_volume_m3: f64,
    /// `ssv_volume_m3 / hull_volume_m3` (≥ 1).
    pub ratio: f64,
    /// The proof: the piece's worst vertex and its signed distance (≤ 1e-9 m).
    pub worst_vertex: Containment,
    /// Largest outward gap (m): the maximum distance from the SSV surface to the hull, sampled
    /// over about 2 000 surface points (a lower estimate of the true value).
    pub outward_gap_m: f64,
    /// The piece's mesh (the clipped triangles for a split link; the whole link otherwise).
    pub mesh: TriMesh,
    /// For a split link, the slab of the link's merged mesh this piece was clipped to.
    pub slab: Option<Slab>,
}

/// The part of a mesh between two planes across a unit axis: `lo_m <= p·axis <= hi_m` (m,
/// mesh frame); `lo_m` may be −∞ and `hi_m` +∞ (the end slabs are open).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    /// Unit direction across the planes.
    pub axis: Vector3<f64>,
    /// Lower plane (m along `axis`), or −∞.
    pub lo_m: f64,
    /// Upper plane (m along `axis`), or +∞.
    pub hi_m: f64,
}

/// The triangles of `mesh` clipped to `slab` (new vertices on the planes), as the fit and the
/// load-time re-check both compute them.
pub fn slab_of(mesh: &TriMesh, slab: &Slab) -> TriMesh {
    clip::slab(mesh, &slab.axis, slab.lo_m, slab.hi_m)
}

/// The fitted SSVs of one link, in the link-body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkFit {
    /// One piece per SSV, in slab order along the split axis.
    pub pieces: Vec<FittedPiece>,
}

impl LinkFit {
    /// Total SSV volume (m³).
    pub fn ssv_volume_m3(&self) -> f64 {
        self.pieces.iter().map(|p| p.ssv_volume_m3).sum()
    }
}

/// Fits a link's meshes (merged into one point set, mesh frame): one SSV, or with
/// `max_per_link ≥ 2` up to that many over clipped slabs along the principal axis when that
/// saves [`FitOptions::split_gain`] of the volume. Every piece is proven inside its SSV.
pub fn fit_link(meshes: &[TriMesh], options: &FitOptions) -> Result<LinkFit, FitError> {
    let mesh = merge(meshes)?;
    let single = fit_piece(&mesh, 0)?;
    let single_volume = single.0.ssv_volume_m3;
    let (_, cov) = single.1.surface_covariance();
    let axis = hull::principal_axes(&cov)[0];
    let (lo, hi) = single
        .1
        .vertices
        .iter()
        .map(|p| p.coords.dot(&axis))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), d| {
            (l.min(d), h.max(d))
        });
    let mut best = vec![single];
    let mut best_volume = single_volume * (1.0 - options.split_gain);
    for k in 2..=options.max_per_link {
        let cuts: Vec<f64> = (1..k)
            .map(|i| lo + (hi - lo) * i as f64 / k as f64)
            .collect();
        let Ok(pieces) = fit_split(&mesh, &axis, &cuts) else {
            continue;
        };
        let v: f64 = pieces.iter().map(|p| p.0.ssv_volume_m3).sum();
        if v <= best_volume {
            best_volume = v;
            best = pieces;
        }
    }
    Ok(with_gaps(best))
}

/// The chosen pieces with their outward gaps, measured only now (the sampling is the costliest
/// step, and rejected candidates do not need it).
fn with_gaps(pieces: Vec<(FittedPiece, hull::Hull)>) -> LinkFit {
    LinkFit {
        pieces: pieces
            .into_iter()
            .map(|(mut piece, hull)| {
                piece.outward_gap_m =
                    prove::outward_gap(&piece.ssv, &hull.vertices, &hull.triangles)
                        .unwrap_or(f64::NAN);
                piece
            })
            .collect(),
    }
}

/// Fits each slab of `mesh` between `cuts` along `axis`; empty slabs are dropped.
fn fit_split(
    mesh: &TriMesh,
    axis: &Vector3<f64>,
    cuts: &[f64],
) -> Result<Vec<(FittedPiece, hull::Hull)>, FitError> {
    let mut pieces = Vec::new();
    for (k, part) in clip::split_mesh(mesh, axis, cuts).into_iter().enumerate() {
        if part.is_empty() {
            continue;
        }
        let mut piece = fit_piece(&part, pieces.len())?;
        piece.0.slab = Some(Slab {
            axis: *axis,
            lo_m: if k == 0 {
                f64::NEG_INFINITY
            } else {
                cuts[k - 1]
            },
            hi_m: cuts.get(k).copied().unwrap_or(f64::INFINITY),
        });
        pieces.push(piece);
    }
    Ok(pieces)
}

/// The meshes as one (vertices concatenated, triangle indices checked and offset): the point
/// set a link is fitted to.
pub fn merge(meshes: &[TriMesh]) -> Result<TriMesh, FitError> {
    let mut out = TriMesh::default();
    for (m, mesh) in meshes.iter().enumerate() {
        let base = out.vertices.len() as u32;
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= mesh.vertices.len()) {
                return Err(FitError::BadIndex {
                    mesh: m,
                    triangle: t,
                    index,
                    vertices: mesh.vertices.len(),
                });
            }
            out.triangles.push(tri.map(|i| i + base));
        }
        out.vertices.extend(&mesh.vertices);
    }
    Ok(out)
}

/// Fits one piece: hull, the three candidate kinds, the choice, the proof (growing the radius
/// if needed) and the tightness figures.
/// The gap is left NaN for [`with_gaps`]; the hull is returned for it.
fn fit_piece(mesh: &TriMesh, piece: usize) -> Result<(FittedPiece, hull::Hull), FitError> {
    let hull = hull::convex_hull(&mesh.vertices, piece)?;
    let (_, cov) = hull.surface_covariance();
    let axes = hull::principal_axes(&cov);
    let ssv = choose_kind(&hull.vertices, &axes);
    let (ssv, worst) = proven(mesh, ssv, piece)?;
    let hull_volume_m3 = hull.volume();
    let ssv_volume_m3 = ssv_volume(&ssv);
    let piece = FittedPiece {
        ssv,
        kind: ssv.kind(),
        hull_volume_m3,
        ssv_volume_m3,
        ratio: ssv_volume_m3 / hull_volume_m3,
        worst_vertex: worst,
        outward_gap_m: f64::NAN,
        mesh: mesh.clone(),
        slab: None,
    };
    Ok((piece, hull))
}

/// The least-volume SSV among the ball, the capsule and the rounded rectangle, where a more
/// complex kind must win by [`SIMPLER_KIND_MARGIN`].
fn choose_kind(points: &[Point3<f64>], axes: &[Vector3<f64>; 3]) -> Ssv {
    let ball = sphere::min_ball(points);
    let mut best = (
        Ssv::Point(PointSsv {
            center: ball.center,
            radius: ball.radius,
        }),
        ball_volume(ball.radius),
    );
    let (capsule, v) = line::fit_line(points, axes);
    if v < best.1 * (1.0 - SIMPLER_KIND_MARGIN) {
        best = (Ssv::Line(capsule), v);
    }
    let (rect, v) = rect::fit_rect(points, axes);
    if v < best.1 * (1.0 - SIMPLER_KIND_MARGIN) {
        best = (Ssv::Rect(rect), v);
    }
    best.0
}

/// Proves `ssv` holds every vertex of `mesh`; if the worst vertex is out by `e > 0`, grows the
/// radius by `e` plus the rounding bound and proves again.
fn proven(mesh: &TriMesh, ssv: Ssv, piece: usize) -> Result<(Ssv, Containment), FitError> {
    let first = prove_contained(mesh, &ssv);
    let ssv = if first.worst_signed_distance_m > 0.0 {
        grown(
            &ssv,
            first.worst_signed_distance_m + rounding_bound(prove::magnitude(mesh, &ssv)),
        )
    } else {
        ssv
    };
    let proof = prove_contained(mesh, &ssv);
    if !proof.holds {
        return Err(FitError::Unproven {
            piece,
            vertex: proof.worst_vertex,
            excess_m: proof.worst_signed_distance_m,
            kind: ssv.kind(),
        });
    }
    Ok((ssv, proof))
}

/// `ssv` with its radius increased by `by` (m).
fn grown(ssv: &Ssv, by: f64) -> Ssv {
    let mut out = *ssv;
    match &mut out {
        Ssv::Point(p) => p.radius += by,
        Ssv::Line(l) => l.radius += by,
        Ssv::Rect(r) => r.radius += by,
    }
    out
}

/// Samples of [`minimise_scalar`]'s scan, denser towards `lo` (where the optimum radius
/// usually is: at or just above the smallest feasible one).
const SCAN_SAMPLES: usize = 24;
/// Golden-section iterations after the scan (bracket shrinks by 0.618 each).
const GOLDEN_ITERATIONS: usize = 32;

/// An `x ∈ [lo, hi]` with small `f(x)`: a scan of [`SCAN_SAMPLES`] points (quadratic spacing
/// from `lo`), then golden-section search in the bracket around the best sample. Exact for
/// unimodal `f`; otherwise the best bracket the scan saw. Deterministic.
pub(crate) fn minimise_scalar(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return lo;
    }
    let at = |k: usize| {
        let s = k as f64 / (SCAN_SAMPLES - 1) as f64;
        lo + (hi - lo) * s * s
    };
    let values: Vec<f64> = (0..SCAN_SAMPLES).map(|k| f(at(k))).collect();
    let k = (0..SCAN_SAMPLES)
        .min_by(|&i, &j| values[i].total_cmp(&values[j]))
        .unwrap_or(0);
    let (mut a, mut b) = (at(k.saturating_sub(1)), at((k + 1).min(SCAN_SAMPLES - 1)));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..GOLDEN_ITERATIONS {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    let mut best = (at(k), values[k]);
    for (x, v) in [(c, fc), (d, fd)] {
        if v < best.1 {
            best = (x, v);
        }
    }
    best.0
}

#[cfg(test)]
mod tests;
