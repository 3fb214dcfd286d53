//! The tightest capsule (line SSV) found for a point set: for an axis direction, the axis goes
//! through the centre of the projections' minimal enclosing circle; for each radius the shortest
//! segment on that axis covering every point is exact, and a 1-D search over the radius picks
//! the least volume. The direction starts from the covariance axes and is refined by a pattern
//! search on the sphere of directions.

use nalgebra::{Point2, Point3, Rotation3, Vector3};

use super::hull::any_perpendicular;
use super::minimise_scalar;
use super::sphere::min_circle;
use super::volume::capsule_volume;
use crate::geometry::LineSsv;

/// Pattern-search steps (rad): start, and the step below which the direction is left alone.
const DIRECTION_STEP_START: f64 = 0.1;
/// See [`DIRECTION_STEP_START`].
const DIRECTION_STEP_END: f64 = 2e-4;

/// The best capsule for `points` over the starting `axes` and their refinement, with its volume.
pub(crate) fn fit_line(points: &[Point3<f64>], axes: &[Vector3<f64>; 3]) -> (LineSsv, f64) {
    let mut best = axes
        .iter()
        .map(|u| (*u, capsule_for_direction(points, u)))
        .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
        .unwrap_or((axes[0], capsule_for_direction(points, &axes[0])));
    let mut step = DIRECTION_STEP_START;
    while step >= DIRECTION_STEP_END {
        let u = best.0;
        let v = any_perpendicular(&u);
        let w = u.cross(&v);
        let mut improved = false;
        for axis in [v, w, -v, -w] {
            let rot = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), step);
            let cand = (rot * u).normalize();
            let fit = capsule_for_direction(points, &cand);
            if fit.1 < best.1.1 {
                best = (cand, fit);
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    best.1
}

/// The least-volume capsule whose axis has direction `u` (unit), with its volume.
fn capsule_for_direction(points: &[Point3<f64>], u: &Vector3<f64>) -> (LineSsv, f64) {
    let v = any_perpendicular(u);
    let w = u.cross(&v);
    let flat: Vec<Point2<f64>> = points
        .iter()
        .map(|p| Point2::new(p.coords.dot(&v), p.coords.dot(&w)))
        .collect();
    let circle = min_circle(&flat);
    // (axial coordinate, radial distance) of every point about the axis.
    let tr: Vec<(f64, f64)> = points
        .iter()
        .zip(&flat)
        .map(|(p, q)| (p.coords.dot(u), (q - circle.center).norm()))
        .collect();
    let rho = tr.iter().map(|x| x.1).fold(0.0, f64::max);
    let (tmin, tmax) = tr
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x.0), hi.max(x.0))
        });
    // At this radius a ball on the axis holds everything, so longer radii only cost volume.
    let r_hi = rho.hypot(0.5 * (tmax - tmin)) * (1.0 + 1e-9);
    let ends = |r: f64| {
        let mut t0 = f64::INFINITY;
        let mut t1 = f64::NEG_INFINITY;
        for &(t, q) in &tr {
            let s = (r * r - q * q).max(0.0).sqrt();
            t0 = t0.min(t + s);
            t1 = t1.max(t - s);
        }
        if t1 < t0 {
            let m = 0.5 * (t0 + t1);
            (m, m)
        } else {
            (t0, t1)
        }
    };
    let volume = |r: f64| {
        let (t0, t1) = ends(r);
        capsule_volume(t1 - t0, r)
    };
    let r = minimise_scalar(&volume, rho, r_hi);
    let (t0, t1) = ends(r);
    let base = Point3::from(v * circle.center.x + w * circle.center.y);
    let capsule = LineSsv {
        a: base + u * t0,
        b: base + u * t1,
        radius: r,
    };
    (capsule, volume(r))
}
