//! The convex hull of a mesh's vertices (parry's quickhull), after our own checks for the inputs
//! quickhull cannot take (non-finite coordinates, too few distinct points, flat or collinear
//! sets), plus the hull's volume and the covariance of its surface.

use nalgebra::{Matrix3, Point3, Vector3};
use parry3d_f64::math::Vector as ParryVector;

use super::FitError;

/// A mesh piece's vertices and their convex hull, in the mesh frame (m).
#[derive(Debug, Clone)]
pub(crate) struct Hull {
    /// The hull's vertices (a subset of the input points).
    pub vertices: Vec<Point3<f64>>,
    /// The hull's triangles, outward (counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
}

/// Relative thickness below which a point set counts as flat or collinear: a set whose extent
/// across its best plane (or line) is under `DEGENERATE_RELATIVE` times its diameter has no
/// volume worth fitting (1e-9 of a 1 m link is a nanometre).
const DEGENERATE_RELATIVE: f64 = 1e-9;

/// Checks `points` (finite, at least four affinely independent) and returns their convex hull.
/// `piece` names the piece in errors.
pub(crate) fn convex_hull(points: &[Point3<f64>], piece: usize) -> Result<Hull, FitError> {
    check_points(points, piece)?;
    // Exact duplicates removed first (quickhull may refuse them), in a sorted, deterministic order.
    let mut unique = points.to_vec();
    unique.sort_by(|p, q| {
        p.x.total_cmp(&q.x)
            .then(p.y.total_cmp(&q.y))
            .then(p.z.total_cmp(&q.z))
    });
    unique.dedup();
    let input: Vec<ParryVector> = unique
        .iter()
        .map(|p| ParryVector::new(p.x, p.y, p.z))
        .collect();
    let (vertices, triangles) =
        parry3d_f64::transformation::try_convex_hull(&input).map_err(|e| FitError::Hull {
            piece,
            reason: e.to_string(),
        })?;
    let vertices: Vec<Point3<f64>> = vertices
        .iter()
        .map(|v| Point3::new(v.x, v.y, v.z))
        .collect();
    if triangles.len() < 4
        || triangles
            .iter()
            .flatten()
            .any(|&i| i as usize >= vertices.len())
    {
        return Err(FitError::Hull {
            piece,
            reason: format!(
                "quickhull returned {} triangles over {} vertices",
                triangles.len(),
                vertices.len()
            ),
        });
    }
    Ok(Hull {
        vertices,
        triangles,
    })
}

/// Refuses non-finite coordinates, empty sets and point sets without volume (all points equal,
/// collinear or coplanar to within [`DEGENERATE_RELATIVE`] of the diameter).
fn check_points(points: &[Point3<f64>], piece: usize) -> Result<(), FitError> {
    if let Some((vertex, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
    {
        return Err(FitError::NonFinite {
            piece,
            vertex,
            value: [p.x, p.y, p.z],
        });
    }
    let Some(first) = points.first() else {
        return Err(FitError::Empty { piece });
    };
    // Farthest point from the first, then farthest from that: a diameter estimate within a
    // factor 2, enough to scale the tolerance.
    let far = |from: &Point3<f64>| {
        points
            .iter()
            .copied()
            .max_by(|a, b| {
                (a - from)
                    .norm_squared()
                    .total_cmp(&(b - from).norm_squared())
            })
            .unwrap_or(*from)
    };
    let a = far(first);
    let b = far(&a);
    let diameter = (b - a).norm();
    if diameter == 0.0 {
        return Err(FitError::Degenerate {
            piece,
            shape: "a single point",
            thickness_m: 0.0,
        });
    }
    let tol = DEGENERATE_RELATIVE * diameter;
    let u = (b - a) / diameter;
    let off_line = |p: &Point3<f64>| {
        let d = p - a;
        (d - u * d.dot(&u)).norm()
    };
    let c = points
        .iter()
        .copied()
        .max_by(|p, q| off_line(p).total_cmp(&off_line(q)))
        .unwrap_or(a);
    let width = off_line(&c);
    if width <= tol {
        return Err(FitError::Degenerate {
            piece,
            shape: "collinear",
            thickness_m: width,
        });
    }
    let n = u.cross(&(c - a)).normalize();
    let thickness = points
        .iter()
        .map(|p| (p - a).dot(&n).abs())
        .fold(0.0, f64::max);
    if thickness <= tol {
        return Err(FitError::Degenerate {
            piece,
            shape: "coplanar",
            thickness_m: thickness,
        });
    }
    Ok(())
}

impl Hull {
    /// The triangle `t`'s corners.
    fn corners(&self, t: &[u32; 3]) -> [Point3<f64>; 3] {
        t.map(|i| self.vertices[i as usize])
    }

    /// Volume (m³) by the divergence theorem over the outward triangles, taken about the first
    /// vertex so the terms stay small.
    pub fn volume(&self) -> f64 {
        let o = self.vertices[0];
        let six_v: f64 = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t);
                (a - o).dot(&(b - o).cross(&(c - o)))
            })
            .sum();
        (six_v / 6.0).abs()
    }

    /// Centroid and covariance (m²) of the hull's surface, area-weighted, so the axes do not
    /// depend on how finely each face was tessellated (PQP's choice). Falls back to the vertex
    /// mean with zero covariance for a surface of zero area (never for a checked hull).
    pub fn surface_covariance(&self) -> (Point3<f64>, Matrix3<f64>) {
        let o = self.vertices[0].coords;
        let mut area = 0.0;
        let mut first = Vector3::zeros();
        let mut second = Matrix3::zeros();
        for t in &self.triangles {
            let [a, b, c] = self.corners(t).map(|p| p.coords - o);
            let w = 0.5 * (b - a).cross(&(c - a)).norm();
            let m = (a + b + c) / 3.0;
            area += w;
            first += m * w;
            // Second moment of a uniform triangle: A/12 (9 m mᵀ + a aᵀ + b bᵀ + c cᵀ).
            second += (m * m.transpose() * 9.0
                + a * a.transpose()
                + b * b.transpose()
                + c * c.transpose())
                * (w / 12.0);
        }
        if area <= 0.0 {
            return (Point3::from(o), Matrix3::zeros());
        }
        let mean = first / area;
        let cov = second / area - mean * mean.transpose();
        (Point3::from(mean + o), cov)
    }
}

/// The covariance's eigenvectors sorted by eigenvalue, largest first (ties by index), made
/// right-handed. Deterministic: the symmetric eigen solver is sequential.
pub(crate) fn principal_axes(cov: &Matrix3<f64>) -> [Vector3<f64>; 3] {
    let eig = nalgebra::SymmetricEigen::new(*cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| {
        eig.eigenvalues[j]
            .total_cmp(&eig.eigenvalues[i])
            .then(i.cmp(&j))
    });
    let pick = |k: usize| {
        let v: Vector3<f64> = eig.eigenvectors.column(order[k]).into_owned();
        v.try_normalize(0.0).unwrap_or_else(|| Vector3::ith(k, 1.0))
    };
    let e0 = pick(0);
    let e1 = pick(1);
    let e1 = (e1 - e0 * e0.dot(&e1))
        .try_normalize(1e-12)
        .unwrap_or_else(|| any_perpendicular(&e0));
    let e2 = e0.cross(&e1);
    [e0, e1, e2]
}

/// A unit vector perpendicular to the unit vector `u`, chosen deterministically.
pub(crate) fn any_perpendicular(u: &Vector3<f64>) -> Vector3<f64> {
    let helper = if u.x.abs() <= u.y.abs() && u.x.abs() <= u.z.abs() {
        Vector3::x()
    } else if u.y.abs() <= u.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    u.cross(&helper).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Vec<Point3<f64>> {
        let mut p = Vec::new();
        for i in 0..8 {
            p.push(Point3::new(
                f64::from(i & 1) * 2.0,
                f64::from((i >> 1) & 1) * 3.0,
                f64::from((i >> 2) & 1) * 5.0,
            ));
        }
        p
    }

    #[test]
    fn box_hull_has_the_box_volume_and_axes() {
        let mut pts = cube();
        pts.push(Point3::new(1.0, 1.5, 2.5)); // interior point, dropped by the hull
        let hull = convex_hull(&pts, 0).expect("hull");
        assert!((hull.volume() - 30.0).abs() < 1e-12, "{}", hull.volume());
        let (c, cov) = hull.surface_covariance();
        assert!((c - Point3::new(1.0, 1.5, 2.5)).norm() < 1e-12);
        let axes = principal_axes(&cov);
        assert!(axes[0].z.abs() > 1.0 - 1e-12, "{:?}", axes);
        assert!(axes[2].x.abs() > 1.0 - 1e-12, "{:?}", axes);
    }

    #[test]
    fn degenerate_point_sets_are_errors() {
        let p = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
        let cases: Vec<(Vec<Point3<f64>>, &str)> = vec![
            (vec![], "empty"),
            (vec![p(1.0, 1.0, 1.0); 5], "a single point"),
            (
                vec![p(0.0, 0.0, 0.0), p(1.0, 1.0, 1.0), p(2.0, 2.0, 2.0)],
                "collinear",
            ),
            (
                vec![
                    p(0.0, 0.0, 0.0),
                    p(1.0, 0.0, 0.0),
                    p(0.0, 1.0, 0.0),
                    p(1.0, 1.0, 0.0),
                ],
                "coplanar",
            ),
            (vec![p(0.0, 0.0, 0.0), p(f64::NAN, 0.0, 0.0)], "non-finite"),
            (
                vec![p(0.0, 0.0, 0.0), p(f64::INFINITY, 0.0, 0.0)],
                "non-finite",
            ),
        ];
        for (pts, what) in cases {
            let err = convex_hull(&pts, 3).expect_err(what);
            let text = err.to_string();
            match what {
                "empty" => assert!(matches!(err, FitError::Empty { piece: 3 }), "{text}"),
                "non-finite" => assert!(matches!(err, FitError::NonFinite { .. }), "{text}"),
                shape => assert!(text.contains(shape), "{what}: {text}"),
            }
        }
    }

    #[test]
    fn duplicate_points_do_not_break_the_hull() {
        let mut pts = cube();
        pts.extend(cube());
        let hull = convex_hull(&pts, 0).expect("hull");
        assert!((hull.volume() - 30.0).abs() < 1e-12);
    }
}
