//! Splitting a mesh into slabs across one axis: every triangle is clipped at the cut planes
//! (Sutherland–Hodgman against the slab's two half-spaces) and each slab keeps its clipped
//! polygons, fan-triangulated, with the new vertices on the planes. So the pieces' triangles
//! cover the original surface, and a proof per piece covers the whole link.
//!
//! A cut vertex is computed from its edge's endpoints in a canonical order (the endpoint with
//! the smaller coordinate along the axis first), so both slabs of a cut edge get the same point,
//! bit for bit: the pieces meet without a gap.

use nalgebra::{Point3, Vector3};

use crate::geometry::TriMesh;

/// The slabs of `mesh` across the unit `axis` between consecutive `cuts` (increasing
/// coordinates along `axis`, m; the first slab is open below, the last above): `cuts.len() + 1`
/// meshes, some possibly empty.
pub(crate) fn split_mesh(mesh: &TriMesh, axis: &Vector3<f64>, cuts: &[f64]) -> Vec<TriMesh> {
    let mut pieces = Vec::with_capacity(cuts.len() + 1);
    for k in 0..=cuts.len() {
        let lo = if k == 0 {
            f64::NEG_INFINITY
        } else {
            cuts[k - 1]
        };
        let hi = cuts.get(k).copied().unwrap_or(f64::INFINITY);
        pieces.push(slab(mesh, axis, lo, hi));
    }
    pieces
}

/// The part of `mesh` with `lo <= p·axis <= hi`.
pub(crate) fn slab(mesh: &TriMesh, axis: &Vector3<f64>, lo: f64, hi: f64) -> TriMesh {
    let mut out = TriMesh::default();
    for t in 0..mesh.triangles.len() {
        let Some(tri) = mesh.triangle(t) else {
            continue;
        };
        let poly: Vec<Tagged> = (0..3).map(|i| (tri[i], [i, i])).collect();
        let poly = clip_polygon(poly, &tri, axis, lo, false);
        let poly = clip_polygon(poly, &tri, axis, hi, true);
        if poly.len() < 3 {
            continue;
        }
        let base = out.vertices.len() as u32;
        out.vertices.extend(poly.iter().map(|v| v.0));
        for i in 1..poly.len() as u32 - 1 {
            out.triangles.push([base, base + i, base + i + 1]);
        }
    }
    out
}

/// A polygon vertex and the triangle corners it lies between: `[i, i]` is corner `i` itself,
/// `[i, j]` a point on the edge `i`–`j`.
type Tagged = (Point3<f64>, [usize; 2]);

/// Keeps the part of the convex polygon `poly` (inside triangle `tri`) with `p·axis >= plane`
/// (or `<=` when `below`). A polygon edge that crosses a plane always lies along an edge of the
/// triangle (edges made by an earlier cut lie in that cut's plane), and the crossing is computed
/// from that triangle edge's own endpoints, so every slab cuts an edge at the same point.
fn clip_polygon(
    poly: Vec<Tagged>,
    tri: &[Point3<f64>; 3],
    axis: &Vector3<f64>,
    plane: f64,
    below: bool,
) -> Vec<Tagged> {
    if !plane.is_finite() {
        return poly;
    }
    let keep = |p: &Point3<f64>| {
        let d = p.coords.dot(axis);
        if below { d <= plane } else { d >= plane }
    };
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (ka, kb) = (keep(&a.0), keep(&b.0));
        if ka {
            out.push(a);
        }
        if ka != kb {
            let mut corners = [a.1[0], a.1[1], b.1[0], b.1[1]];
            corners.sort_unstable();
            let mut distinct = corners.to_vec();
            distinct.dedup();
            let cut = match distinct[..] {
                [i, j] => (cut_point(tri[i], tri[j], axis, plane), [i, j]),
                _ => (cut_point(a.0, b.0, axis, plane), a.1),
            };
            out.push(cut);
        }
    }
    out
}

/// The point where segment `a`–`b` crosses the plane `p·axis = plane`, computed from the
/// endpoints in canonical order so the same edge always gives the same point.
fn cut_point(a: Point3<f64>, b: Point3<f64>, axis: &Vector3<f64>, plane: f64) -> Point3<f64> {
    let (da, db) = (a.coords.dot(axis), b.coords.dot(axis));
    let (p, q, dp, dq) = if (da, a.x, a.y, a.z) <= (db, b.x, b.y, b.z) {
        (a, b, da, db)
    } else {
        (b, a, db, da)
    };
    let t = if dq == dp {
        0.0
    } else {
        ((plane - dp) / (dq - dp)).clamp(0.0, 1.0)
    };
    p + (q - p) * t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::fit::shapes::{cylinder_mesh as cylinder, mesh_area as area};

    #[test]
    fn slabs_cover_the_surface_and_every_vertex() {
        // Independent check: total area is preserved and each original vertex is a vertex of
        // some piece (it lies in exactly one slab or on a cut).
        let mesh = cylinder(0.1, 1.0, 24, 5);
        let axis = Vector3::z();
        let cuts = [-0.2, 0.05, 0.3];
        let pieces = split_mesh(&mesh, &axis, &cuts);
        assert_eq!(pieces.len(), 4);
        let total: f64 = pieces.iter().map(area).sum();
        assert!(
            (total - area(&mesh)).abs() < 1e-12 * area(&mesh),
            "{total} vs {}",
            area(&mesh)
        );
        for v in &mesh.vertices {
            assert!(pieces.iter().any(|p| p.vertices.contains(v)), "{v:?} lost");
        }
        for (k, p) in pieces.iter().enumerate() {
            let lo = if k == 0 {
                f64::NEG_INFINITY
            } else {
                cuts[k - 1]
            };
            let hi = cuts.get(k).copied().unwrap_or(f64::INFINITY);
            for v in &p.vertices {
                assert!(v.z >= lo - 1e-15 && v.z <= hi + 1e-15, "piece {k}: {v:?}");
            }
        }
    }

    #[test]
    fn shared_cut_edges_give_identical_points() {
        let tri = TriMesh {
            vertices: vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1.0, 0.3, 0.7),
                Point3::new(0.2, 1.0, 0.1),
            ],
            triangles: vec![[0, 1, 2]],
        };
        let axis = Vector3::new(1.0, 1.0, 0.0).normalize();
        let pieces = split_mesh(&tri, &axis, &[0.6]);
        let on_plane = |m: &TriMesh| {
            let mut v: Vec<_> = m
                .vertices
                .iter()
                .filter(|p| !tri.vertices.contains(p))
                .copied()
                .collect();
            v.sort_by(|a, b| a.x.total_cmp(&b.x));
            v
        };
        assert_eq!(on_plane(&pieces[0]).len(), 2);
        assert_eq!(on_plane(&pieces[0]), on_plane(&pieces[1]));
    }
}
