//! The containment proof of a mesh in an SSV (every vertex's exact signed distance to the SSV
//! surface, the worst one named) and the outward-gap estimate (how far the SSV surface reaches
//! beyond the mesh's convex hull). Knows nothing about how the SSV was fitted.
//!
//! # Why vertices suffice, and the rounding bound
//!
//! An SSV is convex, so it contains the convex hull of any set of its points; the hull of the
//! mesh's vertices contains every triangle. The proof therefore checks *every mesh vertex*
//! (not only the vertices quickhull kept, so a hull that dropped a point cannot fool it). Each
//! signed distance is `|p − core(p)| − r`, with `core(p)` the closest core point from the
//! closed-form kernel in `geometry::distance`: a fixed sequence of at most about 40 roundings
//! on coordinates of magnitude at most `M` (the largest absolute coordinate of the vertex, the
//! core and the radius), so its error is below [`rounding_bound`] `= 64·ε·M` (ε = 2⁻⁵²):
//! 1.4e-13 m for a 10 m scene, far below the 1e-9 m tolerance.

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as ParryVector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::ConvexPolyhedron;

use crate::geometry::{PointSsv, Ssv, TriMesh, distance_ssv_ssv};

/// Signed distance (m) a vertex may have to the SSV surface and still count as inside.
pub const CONTAINMENT_TOLERANCE_M: f64 = 1e-9;

/// The outcome of checking a mesh's vertices against one SSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Containment {
    /// Index (into the mesh's `vertices`) of the vertex farthest out; 0 for an empty mesh.
    pub worst_vertex: usize,
    /// That vertex's position (m, mesh frame).
    pub worst_vertex_position: Point3<f64>,
    /// Its signed distance (m) to the SSV surface: negative inside, positive outside.
    pub worst_signed_distance_m: f64,
    /// True when `worst_signed_distance_m <= CONTAINMENT_TOLERANCE_M`.
    pub holds: bool,
}

/// Bound (m) on the rounding error of one signed distance with magnitudes up to `magnitude` m
/// (see the module documentation).
pub fn rounding_bound(magnitude: f64) -> f64 {
    64.0 * f64::EPSILON * magnitude.max(1.0)
}

/// Signed distance (m) from `p` to the surface of `ssv` (both in one frame); negative inside.
pub fn signed_distance_point_ssv(p: &Point3<f64>, ssv: &Ssv) -> f64 {
    let probe = Ssv::Point(PointSsv {
        center: *p,
        radius: 0.0,
    });
    distance_ssv_ssv(&probe, ssv).distance
}

/// Checks every vertex of `mesh` against `ssv` (both in the mesh frame) and names the worst.
/// Because the SSV is convex, `holds` proves the mesh's convex hull, hence every triangle, lies
/// inside (to the tolerance). An empty mesh holds trivially.
pub fn prove_contained(mesh: &TriMesh, ssv: &Ssv) -> Containment {
    let mut worst = Containment {
        worst_vertex: 0,
        worst_vertex_position: mesh
            .vertices
            .first()
            .copied()
            .unwrap_or_else(Point3::origin),
        worst_signed_distance_m: f64::NEG_INFINITY,
        holds: true,
    };
    for (k, p) in mesh.vertices.iter().enumerate() {
        let d = signed_distance_point_ssv(p, ssv);
        // A NaN distance is taken as the worst, and then fails the proof.
        if d.is_nan() || d > worst.worst_signed_distance_m {
            worst.worst_vertex = k;
            worst.worst_vertex_position = *p;
            worst.worst_signed_distance_m = d;
        }
    }
    worst.holds = worst.worst_signed_distance_m <= CONTAINMENT_TOLERANCE_M;
    worst
}

/// Largest absolute coordinate (m) among the mesh's vertices and the SSV's defining points and
/// radius: the `M` of the rounding bound.
pub(crate) fn magnitude(mesh: &TriMesh, ssv: &Ssv) -> f64 {
    let b = ssv.bounding_ball();
    mesh.vertices
        .iter()
        .map(|p| p.coords.amax())
        .fold(b.center.coords.amax() + b.radius, f64::max)
}

/// Directions on the unit sphere, evenly spread (Fibonacci lattice).
fn fibonacci_directions(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let s = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * k as f64;
            Vector3::new(s * phi.cos(), s * phi.sin(), z)
        })
        .collect()
}

/// Points on the surface of `ssv`: support points `core(d) + r·d` for evenly spread directions
/// `d`, plus the flat and cylindrical parts (which support points reach only for single
/// directions) on regular grids.
pub(crate) fn surface_samples(ssv: &Ssv) -> Vec<Point3<f64>> {
    const DIRECTIONS: usize = 400;
    const ALONG: usize = 17;
    const AROUND: usize = 24;
    let dirs = fibonacci_directions(DIRECTIONS);
    let mut out = Vec::new();
    match ssv {
        Ssv::Point(p) => out.extend(dirs.iter().map(|d| p.center + d * p.radius)),
        Ssv::Line(l) => {
            let u = l.b - l.a;
            out.extend(
                dirs.iter()
                    .map(|d| if d.dot(&u) >= 0.0 { l.b } else { l.a } + d * l.radius),
            );
            let v = super::hull::any_perpendicular(&u.try_normalize(0.0).unwrap_or(Vector3::x()));
            let w = u.normalize().cross(&v);
            for i in 0..ALONG {
                let q = l.a + u * (i as f64 / (ALONG - 1) as f64);
                for j in 0..AROUND {
                    let a = std::f64::consts::TAU * j as f64 / AROUND as f64;
                    out.push(q + (v * a.cos() + w * a.sin()) * l.radius);
                }
            }
        }
        Ssv::Rect(r) => {
            let [a0, a1] = r.axes;
            let n = a0.cross(&a1);
            let [h0, h1] = r.half_extents;
            let sign = |x: f64| if x >= 0.0 { 1.0 } else { -1.0 };
            out.extend(dirs.iter().map(|d| {
                r.center
                    + a0 * (sign(d.dot(&a0)) * h0)
                    + a1 * (sign(d.dot(&a1)) * h1)
                    + d * r.radius
            }));
            let grid = |k: usize| 2.0 * k as f64 / (ALONG - 1) as f64 - 1.0;
            for i in 0..ALONG {
                for j in 0..ALONG {
                    let q = r.center + a0 * (grid(i) * h0) + a1 * (grid(j) * h1);
                    out.push(q + n * r.radius);
                    out.push(q - n * r.radius);
                }
            }
            // Edges: along each edge, a half circle of directions facing out.
            for (out_dir, along, h_out, h_along) in [
                (a0, a1, h0, h1),
                (-a0, a1, h0, h1),
                (a1, a0, h1, h0),
                (-a1, a0, h1, h0),
            ] {
                for i in 0..ALONG {
                    let q = r.center + out_dir * h_out + along * (grid(i) * h_along);
                    for j in 0..AROUND {
                        let phi = std::f64::consts::PI * (j as f64 / (AROUND - 1) as f64 - 0.5);
                        out.push(q + (out_dir * phi.cos() + n * phi.sin()) * r.radius);
                    }
                }
            }
        }
    }
    out
}

/// Estimate (m) of the largest outward gap: the maximum, over [`surface_samples`] of the SSV,
/// of the distance to the convex hull (`hull_vertices`, `hull_triangles`), each exact to
/// parry's GJK tolerance. A sampled maximum, so it can only under-state the true gap; `None`
/// when parry cannot build the polyhedron.
///
/// Branch and bound, with the same result as GJK on every sample: a ball of radius `r` about
/// the vertices' centroid `c` lies inside the hull (`r` is the centroid's least distance to a
/// face plane), so a sample `p` is at most `|p − c| − r` from the hull. Samples are measured in
/// decreasing order of that bound until it falls to the largest distance found. Why not GJK for
/// every sample: parry's polyhedron support map scans every hull vertex, and on FANUC's CR-35iA
/// (55 000 triangles) that took 46 % of `workcell fit`'s 2.2 s.
pub(crate) fn outward_gap(
    ssv: &Ssv,
    hull_vertices: &[Point3<f64>],
    hull_triangles: &[[u32; 3]],
) -> Option<f64> {
    let pts: Vec<ParryVector> = hull_vertices
        .iter()
        .map(|p| ParryVector::new(p.x, p.y, p.z))
        .collect();
    let poly = ConvexPolyhedron::from_convex_mesh(pts, hull_triangles)?;
    let (centroid, planes) = face_planes(hull_vertices, hull_triangles);
    // The inscribed ball's radius, a little smaller against rounding (so the bounds stay
    // bounds); 0 when the centroid is not strictly inside.
    let inner = planes
        .iter()
        .map(|(n, d)| d - n.dot(&centroid))
        .fold(f64::INFINITY, f64::min);
    let inner = if inner.is_finite() && inner > 0.0 {
        inner * (1.0 - 1e-9)
    } else {
        0.0
    };
    let samples = surface_samples(ssv);
    let mut order: Vec<(f64, usize)> = samples
        .iter()
        .enumerate()
        .map(|(i, p)| ((p.coords - centroid).norm() - inner, i))
        .collect();
    order.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
    let mut gap = 0.0f64;
    for (bound, i) in order {
        if bound <= gap {
            break;
        }
        let p = samples[i];
        gap = gap.max(poly.distance_to_local_point(ParryVector::new(p.x, p.y, p.z), true));
    }
    Some(gap)
}

/// The vertices' centroid and the hull's face planes as (outward unit normal, offset): a point
/// `p` is `n·p − d` outside the plane. Normals are turned to face away from the centroid, so the
/// triangles' winding does not matter; degenerate triangles are skipped.
fn face_planes(
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> (Vector3<f64>, Vec<(Vector3<f64>, f64)>) {
    let n = vertices.len().max(1) as f64;
    let centroid = vertices
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + p.coords)
        / n;
    let planes = triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| vertices.get(i as usize).copied());
            let (a, b, c) = (a?, b?, c?);
            let normal = (b - a).cross(&(c - a));
            let len = normal.norm();
            if len == 0.0 || !len.is_finite() {
                return None;
            }
            let mut normal = normal / len;
            if normal.dot(&(centroid - a.coords)) > 0.0 {
                normal = -normal;
            }
            Some((normal, normal.dot(&a.coords)))
        })
        .collect();
    (centroid, planes)
}
