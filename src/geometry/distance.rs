//! Closed-form minimum distances between sphere-swept volumes (point, line, rectangle cores).
//! Every function takes both volumes in one common frame and returns metres; nothing here
//! allocates, transforms frames or knows about robots.
//!
//! # Sign convention and exactness
//!
//! The returned `distance` is `core_distance - r1 - r2`, where `core_distance` is the exact
//! Euclidean distance between the underlying point / segment / rectangle (up to rounding,
//! < 1e-9 m at workcell scale). Negative means the volumes overlap.
//!
//! * Cores separated (`core_distance > 0`): the value is the exact signed distance for every pair
//!   type, including overlap: `-distance` is then exactly the penetration depth (the shortest
//!   translation that separates the volumes).
//! * Cores intersecting (`core_distance == 0`), the value is `-(r1 + r2)`. The true penetration
//!   depth is `r1 + r2 + core_depth`, where `core_depth` is the shortest translation separating
//!   the two cores.
//!   - point–point, point–line, line–line, point–rect: the Minkowski difference of the cores is
//!     flat (a point, segment, parallelogram or rectangle), so `core_depth == 0` and the value is
//!     still the exact signed distance.
//!   - line–rect and rect–rect: the cores can interpenetrate (`core_depth > 0`). The value is then
//!     an upper bound on the signed distance, i.e. `|distance|` is a *lower* bound on the
//!     penetration depth, short by exactly `core_depth`. The sign (overlap) is always right.

use nalgebra::{Point3, Vector3};

use super::ssv::{LineSsv, PointSsv, RectSsv, Ssv};

/// Squared segment length (m²) below which a segment is treated as its first endpoint
/// (length < 1e-15 m).
pub(crate) const ZERO_LENGTH_SQUARED: f64 = 1e-30;

/// `|d1 × d2|² <= PARALLEL_SIN_SQUARED · |d1|²·|d2|²` (angle below ~1e-15 rad) is treated as
/// parallel. Any segment parameter is then optimal to within `|d1|·1e-15` m.
pub(crate) const PARALLEL_SIN_SQUARED: f64 = 1e-30;

/// Signed distance between two sphere-swept volumes given in one common frame, with a witness
/// point on each.
///
/// `distance` (m) is the core distance minus both radii; negative means overlap (see the module
/// documentation for when it is exact). `witness_a` lies on the surface of the first volume and
/// `witness_b` on the second: each is its core's closest point moved by its radius towards the
/// other core's closest point. When the cores touch or intersect (core distance 0), both witnesses
/// are the common core point. When the cores are separated,
/// `|witness_a - witness_b| == |distance|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SsvDistance {
    /// Signed surface distance (m); negative = overlap.
    pub distance: f64,
    /// Witness on the first volume, in the common frame.
    pub witness_a: Point3<f64>,
    /// Witness on the second volume, in the common frame.
    pub witness_b: Point3<f64>,
}

impl SsvDistance {
    /// The same result with the roles of the two volumes exchanged.
    #[inline]
    #[must_use]
    fn swapped(self) -> SsvDistance {
        SsvDistance {
            distance: self.distance,
            witness_a: self.witness_b,
            witness_b: self.witness_a,
        }
    }
}

/// Builds the result from the two cores' closest points `core_a`, `core_b` and the radii.
#[inline]
fn from_core_points(core_a: Point3<f64>, core_b: Point3<f64>, ra: f64, rb: f64) -> SsvDistance {
    let ab = core_b - core_a;
    let d2 = ab.norm_squared();
    if d2 > 0.0 {
        let d = d2.sqrt();
        let u = ab / d;
        SsvDistance {
            distance: d - ra - rb,
            witness_a: core_a + u * ra,
            witness_b: core_b - u * rb,
        }
    } else {
        SsvDistance {
            distance: -ra - rb,
            witness_a: core_a,
            witness_b: core_a,
        }
    }
}

/// `x` clamped to `[0, 1]`.
#[inline(always)]
fn clamp01(x: f64) -> f64 {
    x.clamp(0.0, 1.0)
}

/// `x` clamped to `[-h, h]`. Never panics (unlike `f64::clamp` for bad `h`).
#[inline(always)]
fn clamp_sym(x: f64, h: f64) -> f64 {
    x.max(-h).min(h)
}

/// Parameter `t ∈ [0, 1]` of the point of segment `p + t·d` closest to `q`.
#[inline(always)]
fn closest_param_point_segment(q: &Point3<f64>, p: &Point3<f64>, d: &Vector3<f64>) -> f64 {
    let dd = d.norm_squared();
    if dd <= ZERO_LENGTH_SQUARED {
        0.0
    } else {
        clamp01((q - p).dot(d) / dd)
    }
}

/// Parameters `(s, t) ∈ [0,1]²` of the closest points of segments `p1 + s·d1` and `p2 + t·d2`
/// (Ericson, *Real-Time Collision Detection*, 5.1.9). The unconstrained `s` is computed from
/// cross products, `s = ((p2 - p1) × d2)·n / |n|²` with `n = d1 × d2`, whose error stays at
/// rounding level times `1/sin θ` instead of the `1/sin² θ` of the textbook `(bf - ce)/(ae - b²)`;
/// this keeps nearly parallel segments exact.
#[inline(always)]
fn closest_params_segment_segment(
    p1: &Point3<f64>,
    d1: &Vector3<f64>,
    p2: &Point3<f64>,
    d2: &Vector3<f64>,
) -> (f64, f64) {
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    if a <= ZERO_LENGTH_SQUARED {
        if e <= ZERO_LENGTH_SQUARED {
            return (0.0, 0.0);
        }
        return (0.0, clamp01(f / e));
    }
    let c = d1.dot(&r);
    if e <= ZERO_LENGTH_SQUARED {
        return (clamp01(-c / a), 0.0);
    }
    let b = d1.dot(d2);
    let n = d1.cross(d2);
    let nn = n.norm_squared();
    let s = if nn > PARALLEL_SIN_SQUARED * a * e {
        clamp01(-(r.cross(d2)).dot(&n) / nn)
    } else {
        0.0
    };
    let t_num = b * s + f;
    if t_num < 0.0 {
        (clamp01(-c / a), 0.0)
    } else if t_num > e {
        (clamp01((b - c) / a), 1.0)
    } else {
        (s, t_num / e)
    }
}

/// Closest points `(on segment, on segment)` of `p1 + s·d1` and `p2 + t·d2`.
#[inline(always)]
fn closest_points_segment_segment(
    p1: &Point3<f64>,
    d1: &Vector3<f64>,
    p2: &Point3<f64>,
    d2: &Vector3<f64>,
) -> (Point3<f64>, Point3<f64>) {
    let (s, t) = closest_params_segment_segment(p1, d1, p2, d2);
    (p1 + d1 * s, p2 + d2 * t)
}

/// Closest point of the rectangle core of `rect` to `q`.
#[inline(always)]
fn closest_point_rect(q: &Point3<f64>, rect: &RectSsv) -> Point3<f64> {
    let w = q - rect.center;
    let u = clamp_sym(w.dot(&rect.axes[0]), rect.half_extents[0]);
    let v = clamp_sym(w.dot(&rect.axes[1]), rect.half_extents[1]);
    rect.center + rect.axes[0] * u + rect.axes[1] * v
}

/// The rectangle's four corners (in cyclic order) and its two edge vectors
/// (`2·h0·axes[0]`, `2·h1·axes[1]`).
#[inline(always)]
fn rect_corners(rect: &RectSsv) -> ([Point3<f64>; 4], [Vector3<f64>; 2]) {
    let e0 = rect.axes[0] * (2.0 * rect.half_extents[0]);
    let e1 = rect.axes[1] * (2.0 * rect.half_extents[1]);
    let c0 = rect.center - (e0 + e1) * 0.5;
    ([c0, c0 + e0, c0 + e0 + e1, c0 + e1], [e0, e1])
}

/// The point where segment `p + t·d` (with endpoint heights `hp`, `hq` above the rectangle's
/// plane) crosses the rectangle, if it does so transversally. Segments lying in the plane
/// (`hp == hq == 0`) report `None`; the edge and endpoint candidates cover them.
#[inline(always)]
fn segment_crossing_rect(
    p: &Point3<f64>,
    d: &Vector3<f64>,
    hp: f64,
    hq: f64,
    rect: &RectSsv,
) -> Option<Point3<f64>> {
    if hp * hq <= 0.0 && hp != hq {
        let x = p + d * (hp / (hp - hq));
        let w = x - rect.center;
        if w.dot(&rect.axes[0]).abs() <= rect.half_extents[0]
            && w.dot(&rect.axes[1]).abs() <= rect.half_extents[1]
        {
            return Some(x);
        }
    }
    None
}

/// Keeps `(x, y)` in `best` if it is closer than the current best.
#[inline(always)]
fn keep_closer(best: &mut (f64, Point3<f64>, Point3<f64>), x: Point3<f64>, y: Point3<f64>) {
    let d2 = (y - x).norm_squared();
    if d2 < best.0 {
        *best = (d2, x, y);
    }
}

/// `v` in the rectangle's frame: components along `axes[0]`, `axes[1]` and the normal `n`.
#[inline(always)]
fn in_rect_frame(v: &Vector3<f64>, rect: &RectSsv, n: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.dot(&rect.axes[0]), v.dot(&rect.axes[1]), v.dot(n))
}

/// Segment `p + s·d` against one rectangle edge, all in the rectangle's frame: the edge runs
/// along coordinate `ALONG` over `[-h, h]`, at coordinate `across_value` on the other in-plane
/// axis and 0 on the normal. Returns `s` and the edge point. This is the segment–segment
/// closed form specialised to an axis-aligned edge: the unconstrained `s` minimises the two
/// components perpendicular to the edge; if the matching edge point falls outside `[-h, h]`,
/// the edge end is taken and `s` recomputed for it.
#[inline(always)]
fn closest_segment_rect_edge<const ALONG: usize>(
    p: &Vector3<f64>,
    d: &Vector3<f64>,
    h: f64,
    across_value: f64,
) -> (f64, Vector3<f64>) {
    let along = ALONG;
    let across = 1 - ALONG;
    let (py, pz) = (p[across] - across_value, p.z);
    let (dy, dz) = (d[across], d.z);
    let perp = dy * dy + dz * dz;
    let dd = perp + d[along] * d[along];
    let mut s = if perp > PARALLEL_SIN_SQUARED * dd {
        clamp01(-(py * dy + pz * dz) / perp)
    } else {
        0.0
    };
    let x = p[along] + s * d[along];
    let xc = clamp_sym(x, h);
    let mut q = Vector3::zeros();
    q[along] = xc;
    q[across] = across_value;
    if xc != x {
        s = closest_param_point_segment(&Point3::from(q), &Point3::from(*p), d);
    }
    (s, q)
}

/// Closest points `(on segment, on rectangle)` of segment `p + t·d` and the rectangle core:
/// the crossing point if the segment crosses the rectangle, else the best of the two
/// endpoint–face and four segment–edge candidates (computed in the rectangle's frame).
#[inline(always)]
fn closest_points_segment_rect(
    p: &Point3<f64>,
    d: &Vector3<f64>,
    rect: &RectSsv,
) -> (Point3<f64>, Point3<f64>) {
    let n = rect.axes[0].cross(&rect.axes[1]);
    let pl = in_rect_frame(&(p - rect.center), rect, &n);
    let dl = in_rect_frame(d, rect, &n);
    let [h0, h1] = rect.half_extents;

    let (hp, hq) = (pl.z, pl.z + dl.z);
    if hp * hq <= 0.0 && hp != hq {
        let t = hp / (hp - hq);
        let x = pl + dl * t;
        if x.x.abs() <= h0 && x.y.abs() <= h1 {
            let x = p + d * t;
            return (x, x);
        }
    }

    let on_face = |q: &Vector3<f64>| Vector3::new(clamp_sym(q.x, h0), clamp_sym(q.y, h1), 0.0);
    let q0 = on_face(&pl);
    let mut best = ((pl - q0).norm_squared(), 0.0, q0);
    let pl1 = pl + dl;
    let q1 = on_face(&pl1);
    let d2 = (pl1 - q1).norm_squared();
    if d2 < best.0 {
        best = (d2, 1.0, q1);
    }
    let edges = [
        closest_segment_rect_edge::<0>(&pl, &dl, h0, -h1),
        closest_segment_rect_edge::<0>(&pl, &dl, h0, h1),
        closest_segment_rect_edge::<1>(&pl, &dl, h1, -h0),
        closest_segment_rect_edge::<1>(&pl, &dl, h1, h0),
    ];
    for (s, q) in edges {
        let d2 = (pl + dl * s - q).norm_squared();
        if d2 < best.0 {
            best = (d2, s, q);
        }
    }
    let (_, s, q) = best;
    (
        p + d * s,
        rect.center + rect.axes[0] * q.x + rect.axes[1] * q.y,
    )
}

/// Signed distance (m) between two balls in one frame; negative = overlap. Exact in all cases.
#[inline]
pub fn distance_point_point(a: &PointSsv, b: &PointSsv) -> SsvDistance {
    from_core_points(a.center, b.center, a.radius, b.radius)
}

/// Signed distance (m) between a ball and a capsule in one frame; negative = overlap. Exact in
/// all cases, including a zero-length segment.
#[inline]
pub fn distance_point_line(a: &PointSsv, b: &LineSsv) -> SsvDistance {
    let d = b.b - b.a;
    let t = closest_param_point_segment(&a.center, &b.a, &d);
    from_core_points(a.center, b.a + d * t, a.radius, b.radius)
}

/// Signed distance (m) between a ball and a rounded rectangle in one frame; negative = overlap.
/// Exact in all cases, including zero half extents.
#[inline]
pub fn distance_point_rect(a: &PointSsv, b: &RectSsv) -> SsvDistance {
    from_core_points(
        a.center,
        closest_point_rect(&a.center, b),
        a.radius,
        b.radius,
    )
}

/// Signed distance (m) between two capsules in one frame; negative = overlap. Exact in all
/// cases, including zero-length, parallel, nearly parallel and collinear segments.
#[inline]
pub fn distance_line_line(a: &LineSsv, b: &LineSsv) -> SsvDistance {
    let da = a.b - a.a;
    let db = b.b - b.a;
    let (x, y) = closest_points_segment_segment(&a.a, &da, &b.a, &db);
    from_core_points(x, y, a.radius, b.radius)
}

/// Signed distance (m) between a capsule and a rounded rectangle in one frame; negative =
/// overlap. Exact while the cores are apart; when the segment crosses the rectangle the value is
/// `-(r1 + r2)`, which under-states the penetration depth (see the module docs).
#[inline]
pub fn distance_line_rect(a: &LineSsv, b: &RectSsv) -> SsvDistance {
    let d = a.b - a.a;
    let (x, y) = closest_points_segment_rect(&a.a, &d, b);
    from_core_points(x, y, a.radius, b.radius)
}

/// Signed distance (m) between two rounded rectangles in one frame; negative = overlap. Exact
/// while the cores are apart; when the rectangles intersect the value is `-(r1 + r2)`, which
/// under-states the penetration depth (see the module docs).
#[inline]
pub fn distance_rect_rect(a: &RectSsv, b: &RectSsv) -> SsvDistance {
    let (x, y) = closest_points_rect_rect(a, b);
    from_core_points(x, y, a.radius, b.radius)
}

/// Closest points `(on a, on b)` of two rectangle cores: a crossing point if an edge of one
/// crosses the other, else the best of the 16 edge–edge and 8 vertex–face candidates. `b`'s
/// edges are taken one by one against `a` with the segment–rectangle routine (crossings,
/// `b`'s vertices on `a`'s face, all edge pairs); `a`'s crossings and vertices are added.
#[inline(always)]
fn closest_points_rect_rect(a: &RectSsv, b: &RectSsv) -> (Point3<f64>, Point3<f64>) {
    let (ca, [ea0, ea1]) = rect_corners(a);
    let (cb, [eb0, eb1]) = rect_corners(b);
    // Edge k runs from corner k to corner k+1.
    let edges_a = [ea0, ea1, -ea0, -ea1];
    let edges_b = [eb0, eb1, -eb0, -eb1];

    let nb = b.axes[0].cross(&b.axes[1]);
    let ha: [f64; 4] = core::array::from_fn(|k| (ca[k] - b.center).dot(&nb));
    for k in 0..4 {
        if let Some(x) = segment_crossing_rect(&ca[k], &edges_a[k], ha[k], ha[(k + 1) % 4], b) {
            return (x, x);
        }
    }

    let y = closest_point_rect(&ca[0], b);
    let mut best = ((y - ca[0]).norm_squared(), ca[0], y);
    for corner in &ca[1..] {
        keep_closer(&mut best, *corner, closest_point_rect(corner, b));
    }
    for (corner, edge) in cb.iter().zip(&edges_b) {
        let (y, x) = closest_points_segment_rect(corner, edge, a);
        keep_closer(&mut best, x, y);
    }
    (best.1, best.2)
}

/// Distance between any two sphere-swept volumes in one common frame; `witness_a` is on `a`.
/// Dispatches to the pair functions above (reversed pairs swap the witnesses).
#[inline]
pub fn distance_ssv_ssv(a: &Ssv, b: &Ssv) -> SsvDistance {
    match (a, b) {
        (Ssv::Point(a), Ssv::Point(b)) => distance_point_point(a, b),
        (Ssv::Point(a), Ssv::Line(b)) => distance_point_line(a, b),
        (Ssv::Point(a), Ssv::Rect(b)) => distance_point_rect(a, b),
        (Ssv::Line(a), Ssv::Point(b)) => distance_point_line(b, a).swapped(),
        (Ssv::Line(a), Ssv::Line(b)) => distance_line_line(a, b),
        (Ssv::Line(a), Ssv::Rect(b)) => distance_line_rect(a, b),
        (Ssv::Rect(a), Ssv::Point(b)) => distance_point_rect(b, a).swapped(),
        (Ssv::Rect(a), Ssv::Line(b)) => distance_line_rect(b, a).swapped(),
        (Ssv::Rect(a), Ssv::Rect(b)) => distance_rect_rect(a, b),
    }
}

#[cfg(test)]
mod tests;
