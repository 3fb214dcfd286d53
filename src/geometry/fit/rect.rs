//! The tightest rounded rectangle (rect SSV) found for a point set, PQP-style: the rectangle lies
//! in the plane of two covariance axes, the radius starts at half the extent along the third;
//! for each radius the rectangle is the smallest one along its axes that holds the points whose
//! projection falls beside it, then grown (per point, along the cheaper axis) until every point
//! is covered; a 1-D search over the radius and one over the in-plane angle pick the least
//! volume. Each of the three covariance axes is tried as the normal.

use nalgebra::{Point3, Rotation3, Unit, Vector3};

use super::minimise_scalar;
use super::volume::rect_volume;
use crate::geometry::RectSsv;

/// The best rounded rectangle for `points` over the three choices of normal among `axes` and
/// the in-plane rotation, with its volume.
pub(crate) fn fit_rect(points: &[Point3<f64>], axes: &[Vector3<f64>; 3]) -> (RectSsv, f64) {
    let frames = [
        [axes[0], axes[1], axes[2]],
        [axes[0], axes[2], axes[1]],
        [axes[1], axes[2], axes[0]],
    ];
    let best_frame = frames
        .iter()
        .map(|f| (*f, rect_for_frame(points, f)))
        .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
        .unwrap_or((frames[0], rect_for_frame(points, &frames[0])));
    let [e0, e1, n] = best_frame.0;
    let unit_n = Unit::new_normalize(n);
    let rotated = |theta: f64| {
        let rot = Rotation3::from_axis_angle(&unit_n, theta);
        [rot * e0, rot * e1, n]
    };
    let quarter = std::f64::consts::FRAC_PI_4;
    let theta = minimise_scalar(
        &|theta: f64| rect_for_frame(points, &rotated(theta)).1,
        -quarter,
        quarter,
    );
    let turned = rect_for_frame(points, &rotated(theta));
    if turned.1 < best_frame.1.1 {
        turned
    } else {
        best_frame.1
    }
}

/// The least-volume rounded rectangle with edge directions `frame[0]`, `frame[1]` and normal
/// `frame[2]` (orthonormal), with its volume.
fn rect_for_frame(points: &[Point3<f64>], frame: &[Vector3<f64>; 3]) -> (RectSsv, f64) {
    let local: Vec<[f64; 3]> = points
        .iter()
        .map(|p| frame.map(|e| p.coords.dot(&e)))
        .collect();
    let (zlo, zhi) = local
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
            (lo.min(q[2]), hi.max(q[2]))
        });
    let zc = 0.5 * (zlo + zhi);
    let r_min = 0.5 * (zhi - zlo);
    let (xlo, xhi, ylo, yhi) = local.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |a, q| (a.0.min(q[0]), a.1.max(q[0]), a.2.min(q[1]), a.3.max(q[1])),
    );
    // At this radius the ball around the box centre holds everything.
    let r_hi = (0.5 * (xhi - xlo)).hypot(0.5 * (yhi - ylo)).hypot(r_min) * (1.0 + 1e-9);
    let volume = |r: f64| {
        let b = bounds_for_radius(&local, zc, r);
        rect_volume(0.5 * (b[1] - b[0]), 0.5 * (b[3] - b[2]), r)
    };
    let r = minimise_scalar(&volume, r_min, r_hi);
    let b = bounds_for_radius(&local, zc, r);
    let c = frame[0] * (0.5 * (b[0] + b[1])) + frame[1] * (0.5 * (b[2] + b[3])) + frame[2] * zc;
    let rect = RectSsv {
        center: Point3::from(c),
        axes: [frame[0], frame[1]],
        half_extents: [0.5 * (b[1] - b[0]), 0.5 * (b[3] - b[2])],
        radius: r,
    };
    (rect, volume(r))
}

/// The rectangle `[x0, x1, y0, y1]` (local coordinates) that, swept by radius `r` at height
/// `zc`, covers every point: first the tightest bounds for points beside an edge, then grown
/// per uncovered corner point along whichever axis adds less volume. Growing never uncovers a
/// point already covered, so one pass suffices.
fn bounds_for_radius(local: &[[f64; 3]], zc: f64, r: f64) -> [f64; 4] {
    let slack: Vec<f64> = local
        .iter()
        .map(|q| (r * r - (q[2] - zc) * (q[2] - zc)).max(0.0).sqrt())
        .collect();
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for (q, s) in local.iter().zip(&slack) {
        b[0] = b[0].min(q[0] + s);
        b[1] = b[1].max(q[0] - s);
        b[2] = b[2].min(q[1] + s);
        b[3] = b[3].max(q[1] - s);
    }
    for k in [0, 2] {
        if b[k] > b[k + 1] {
            let m = 0.5 * (b[k] + b[k + 1]);
            b[k] = m;
            b[k + 1] = m;
        }
    }
    for (q, &s) in local.iter().zip(&slack) {
        let dx = (b[0] - q[0]).max(q[0] - b[1]).max(0.0);
        let dy = (b[2] - q[1]).max(q[1] - b[3]).max(0.0);
        if dx * dx + dy * dy <= s * s {
            continue;
        }
        // Shrink dx to sqrt(s² − dy²) (grow along x) or dy to sqrt(s² − dx²) (grow along y).
        let grow_x = dx - (s * s - dy * dy).max(0.0).sqrt();
        let grow_y = dy - (s * s - dx * dx).max(0.0).sqrt();
        let (w, h) = (b[1] - b[0], b[3] - b[2]);
        // Volume added per unit growth of an extent: the slab and the two edge half-cylinders.
        let cost_x = grow_x * (2.0 * r * h + std::f64::consts::PI * r * r);
        let cost_y = grow_y * (2.0 * r * w + std::f64::consts::PI * r * r);
        if cost_x <= cost_y {
            if q[0] < b[0] {
                b[0] -= grow_x;
            } else {
                b[1] += grow_x;
            }
        } else if q[1] < b[2] {
            b[2] -= grow_y;
        } else {
            b[3] += grow_y;
        }
    }
    b
}
