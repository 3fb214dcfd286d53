//! Tests of the closed-form SSV distances against an independent reference.
//!
//! The reference never uses the code under test: point–segment by the perpendicular (cross
//! product) formula or the nearer endpoint, point–rectangle by the plane height or the nearest
//! edge, and every pair involving a segment or rectangle by golden-section minimisation of the
//! (convex) distance along one primitive, nested for rectangle–rectangle. Each case is generated
//! from its own seed, printed on failure, so one case can be replayed alone. A fraction of every
//! batch is a hard case: parallel / nearly parallel / collinear segments, zero lengths, zero half
//! extents, coplanar rectangles, crossing cores, touching and overlapping volumes.

use super::*;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Agreement required with the reference (m).
const TOL: f64 = 1e-9;
/// Random cases per pair type.
const CASES: u64 = 10_000;

// ---------------------------------------------------------------------------------------------
// Independent reference.

fn ref_norm(v: Vector3<f64>) -> f64 {
    (v.x * v.x + v.y * v.y + v.z * v.z).sqrt()
}

/// Distance from `q` to segment `a`–`b`: perpendicular distance if the foot of the
/// perpendicular is inside the segment, else the nearer endpoint.
fn ref_point_segment(q: Point3<f64>, a: Point3<f64>, b: Point3<f64>) -> f64 {
    let ends = ref_norm(q - a).min(ref_norm(q - b));
    let d = b - a;
    let len = ref_norm(d);
    if len == 0.0 {
        return ends;
    }
    let along = (q - a).dot(&d) / len;
    if along > 0.0 && along < len {
        ends.min(ref_norm((q - a).cross(&d)) / len)
    } else {
        ends
    }
}

/// The rectangle's corners in cyclic order (reference copy, no shared code).
fn ref_corners(r: &RectSsv) -> [Point3<f64>; 4] {
    let u = r.axes[0] * r.half_extents[0];
    let v = r.axes[1] * r.half_extents[1];
    [
        r.center - u - v,
        r.center + u - v,
        r.center + u + v,
        r.center - u + v,
    ]
}

/// Distance from `q` to the rectangle: `|height|` above the plane if `q` projects inside, else
/// the distance to the nearest edge.
fn ref_point_rect(q: Point3<f64>, r: &RectSsv) -> f64 {
    let w = q - r.center;
    let n = r.axes[0].cross(&r.axes[1]);
    if w.dot(&r.axes[0]).abs() <= r.half_extents[0] && w.dot(&r.axes[1]).abs() <= r.half_extents[1]
    {
        return w.dot(&n).abs();
    }
    let c = ref_corners(r);
    (0..4)
        .map(|k| ref_point_segment(q, c[k], c[(k + 1) % 4]))
        .fold(f64::INFINITY, f64::min)
}

/// Minimum of a convex function on `[lo, hi]` by golden-section search (interval shrinks to
/// `0.618^64 ≈ 4e-14` of its length); the ends are always evaluated too.
fn golden_min(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let mut best = f(lo).min(f(hi));
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let mut f1 = f(x1);
    let mut f2 = f(x2);
    for _ in 0..64 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - INV_PHI * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + INV_PHI * (hi - lo);
            f2 = f(x2);
        }
        best = best.min(f1).min(f2);
    }
    best
}

fn lerp(a: Point3<f64>, b: Point3<f64>, s: f64) -> Point3<f64> {
    a + (b - a) * s
}

fn ref_segment_segment(a1: Point3<f64>, b1: Point3<f64>, a2: Point3<f64>, b2: Point3<f64>) -> f64 {
    let ends = ref_point_segment(a2, a1, b1).min(ref_point_segment(b2, a1, b1));
    ends.min(golden_min(0.0, 1.0, |s| {
        ref_point_segment(lerp(a1, b1, s), a2, b2)
    }))
}

fn ref_segment_rect(a: Point3<f64>, b: Point3<f64>, r: &RectSsv) -> f64 {
    golden_min(0.0, 1.0, |s| ref_point_rect(lerp(a, b, s), r))
}

fn ref_rect_rect(ra: &RectSsv, rb: &RectSsv) -> f64 {
    let v = ra.axes[1] * ra.half_extents[1];
    let h0 = ra.half_extents[0];
    golden_min(-h0, h0, |u| {
        let m = ra.center + ra.axes[0] * u;
        ref_segment_rect(m - v, m + v, rb)
    })
}

/// Reference distance from a point to a core.
fn ref_point_core(q: Point3<f64>, s: &Ssv) -> f64 {
    match s {
        Ssv::Point(p) => ref_norm(q - p.center),
        Ssv::Line(l) => ref_point_segment(q, l.a, l.b),
        Ssv::Rect(r) => ref_point_rect(q, r),
    }
}

/// Reference distance between two cores.
fn ref_core(a: &Ssv, b: &Ssv) -> f64 {
    match (a, b) {
        (Ssv::Point(p), _) => ref_point_core(p.center, b),
        (_, Ssv::Point(p)) => ref_point_core(p.center, a),
        (Ssv::Line(l), Ssv::Line(m)) => ref_segment_segment(l.a, l.b, m.a, m.b),
        (Ssv::Line(l), Ssv::Rect(r)) | (Ssv::Rect(r), Ssv::Line(l)) => {
            ref_segment_rect(l.a, l.b, r)
        }
        (Ssv::Rect(r), Ssv::Rect(q)) => ref_rect_rect(r, q),
    }
}

#[test]
fn reference_matches_hand_computed_values() {
    // Guards the guard: the reference itself on cases with known answers.
    let o = Point3::origin();
    let x = Point3::new(1.0, 0.0, 0.0);
    assert!((ref_point_segment(Point3::new(0.5, 2.0, 0.0), o, x) - 2.0).abs() < 1e-15);
    assert!((ref_point_segment(Point3::new(4.0, 4.0, 0.0), o, x) - 5.0).abs() < 1e-15);
    let seg = ref_segment_segment(
        Point3::new(0.0, 0.0, 1.0),
        Point3::new(0.0, 1.0, 1.0),
        Point3::new(-1.0, 0.5, 0.0),
        Point3::new(1.0, 0.5, 0.0),
    );
    assert!((seg - 1.0).abs() < 1e-12, "{seg}");
    let r = rect(o, Vector3::x(), Vector3::y(), 1.0, 2.0, 0.0);
    let Ssv::Rect(r) = r else { unreachable!() };
    assert!((ref_point_rect(Point3::new(0.5, 1.0, -3.0), &r) - 3.0).abs() < 1e-15);
    assert!((ref_point_rect(Point3::new(4.0, 6.0, 0.0), &r) - 5.0).abs() < 1e-15);
    let q = Ssv::Rect(RectSsv {
        center: Point3::new(3.0, 0.0, 0.5),
        axes: [Vector3::z(), Vector3::y()],
        half_extents: [0.25, 1.0],
        radius: 0.0,
    });
    let d = ref_core(&Ssv::Rect(r), &q);
    assert!((d - 4.0625f64.sqrt()).abs() < 1e-12, "{d}");
}

// ---------------------------------------------------------------------------------------------
// Generators.

fn point(c: Point3<f64>, r: f64) -> Ssv {
    Ssv::Point(PointSsv {
        center: c,
        radius: r,
    })
}

fn line(a: Point3<f64>, b: Point3<f64>, r: f64) -> Ssv {
    Ssv::Line(LineSsv { a, b, radius: r })
}

fn rect(c: Point3<f64>, e0: Vector3<f64>, e1: Vector3<f64>, h0: f64, h1: f64, r: f64) -> Ssv {
    Ssv::Rect(RectSsv {
        center: c,
        axes: [e0, e1],
        half_extents: [h0, h1],
        radius: r,
    })
}

fn with_radius(s: Ssv, r: f64) -> Ssv {
    match s {
        Ssv::Point(p) => Ssv::Point(PointSsv { radius: r, ..p }),
        Ssv::Line(l) => Ssv::Line(LineSsv { radius: r, ..l }),
        Ssv::Rect(q) => Ssv::Rect(RectSsv { radius: r, ..q }),
    }
}

fn rand_point(rng: &mut ChaCha8Rng) -> Point3<f64> {
    Point3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
}

fn rand_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = rand_point(rng).coords;
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A random unit vector perpendicular to unit `v`.
fn rand_perp(rng: &mut ChaCha8Rng, v: &Vector3<f64>) -> Vector3<f64> {
    loop {
        let w = v.cross(&rand_unit(rng));
        let n = w.norm();
        if n > 0.1 {
            return w / n;
        }
    }
}

/// `v` turned by `angle` about a random axis perpendicular to it.
fn turned(rng: &mut ChaCha8Rng, v: &Vector3<f64>, angle: f64) -> Vector3<f64> {
    let len = v.norm();
    if len == 0.0 {
        return *v;
    }
    let k = rand_perp(rng, &(v / len));
    v * angle.cos() + k.cross(v) * angle.sin()
}

/// An angle of 1e-6..1e-12 rad, log-uniform.
fn tiny_angle(rng: &mut ChaCha8Rng) -> f64 {
    10f64.powf(-rng.random_range(6.0..12.0))
}

/// `v` turned by a tiny angle (1e-6..1e-12 rad) about a random perpendicular axis.
fn turned_tiny(rng: &mut ChaCha8Rng, v: &Vector3<f64>) -> Vector3<f64> {
    let angle = tiny_angle(rng);
    turned(rng, v, angle)
}

fn rand_segment(rng: &mut ChaCha8Rng) -> (Point3<f64>, Point3<f64>) {
    (rand_point(rng), rand_point(rng))
}

/// A random rectangle core (radius 0); sometimes with zero half extents.
fn rand_rect(rng: &mut ChaCha8Rng) -> RectSsv {
    let e0 = rand_unit(rng);
    let e1 = rand_perp(rng, &e0);
    let mut h = [rng.random_range(0.0..0.6), rng.random_range(0.0..0.6)];
    match rng.random_range(0..10) {
        0 => h[0] = 0.0,
        1 => h[1] = 0.0,
        2 => h = [0.0, 0.0],
        _ => {}
    }
    RectSsv {
        center: rand_point(rng),
        axes: [e0, e1],
        half_extents: h,
        radius: 0.0,
    }
}

/// A random point of the rectangle (`edge`: on its boundary).
fn point_in_rect(rng: &mut ChaCha8Rng, r: &RectSsv, edge: bool) -> Point3<f64> {
    let mut u: f64 = rng.random_range(-1.0..=1.0);
    let mut v: f64 = rng.random_range(-1.0..=1.0);
    if edge {
        if rng.random_bool(0.5) {
            u = u.signum();
        } else {
            v = v.signum();
        }
    }
    r.center + r.axes[0] * (u * r.half_extents[0]) + r.axes[1] * (v * r.half_extents[1])
}

fn gen_point_point(rng: &mut ChaCha8Rng) -> (Ssv, Ssv, &'static str) {
    let a = rand_point(rng);
    match rng.random_range(0..4) {
        0 => (point(a, 0.0), point(a, 0.0), "coincident"),
        1 => {
            let b = a + rand_unit(rng) * 10f64.powf(-rng.random_range(6.0..14.0));
            (point(a, 0.0), point(b, 0.0), "nearly coincident")
        }
        _ => (point(a, 0.0), point(rand_point(rng), 0.0), "generic"),
    }
}

fn gen_point_line(rng: &mut ChaCha8Rng) -> (Ssv, Ssv, &'static str) {
    let (a, b) = rand_segment(rng);
    match rng.random_range(0..8) {
        0 => (point(rand_point(rng), 0.0), line(a, a, 0.0), "zero-length"),
        1 => (
            point(lerp(a, b, rng.random()), 0.0),
            line(a, b, 0.0),
            "on segment",
        ),
        2 => {
            let s = rng.random_range(-1.0..2.0);
            (point(lerp(a, b, s), 0.0), line(a, b, 0.0), "on the line")
        }
        3 => (point(b, 0.0), line(a, b, 0.0), "at endpoint"),
        4 => {
            let d = (b - a).normalize();
            let q = lerp(a, b, rng.random()) + rand_perp(rng, &d) * rng.random_range(0.0..0.5);
            (point(q, 0.0), line(a, b, 0.0), "perpendicular foot inside")
        }
        _ => (point(rand_point(rng), 0.0), line(a, b, 0.0), "generic"),
    }
}

fn gen_point_rect(rng: &mut ChaCha8Rng) -> (Ssv, Ssv, &'static str) {
    let r = rand_rect(rng);
    let n = r.axes[0].cross(&r.axes[1]);
    let (q, kind) = match rng.random_range(0..6) {
        0 => (point_in_rect(rng, &r, false), "in rectangle"),
        1 => (point_in_rect(rng, &r, true), "on edge"),
        2 => (
            point_in_rect(rng, &r, false) + n * rng.random_range(-0.5..0.5),
            "above interior",
        ),
        3 => {
            let w = rand_point(rng) - r.center;
            (r.center + (w - n * w.dot(&n)) * 2.0, "in plane")
        }
        _ => (rand_point(rng), "generic"),
    };
    (point(q, 0.0), Ssv::Rect(r), kind)
}

fn gen_line_line(rng: &mut ChaCha8Rng) -> (Ssv, Ssv, &'static str) {
    let (a1, b1) = rand_segment(rng);
    let d1 = b1 - a1;
    let offset = |rng: &mut ChaCha8Rng| rand_unit(rng) * 10f64.powf(-rng.random_range(0.5..9.0));
    match rng.random_range(0..12) {
        0 => {
            let a2 = a1 + offset(rng);
            let b2 = a2 + d1 * rng.random_range(-2.0..2.0);
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "parallel")
        }
        1 => {
            let a2 = lerp(a1, b1, rng.random_range(-1.0..1.0)) + offset(rng);
            let scaled = d1 * rng.random_range(-2.0..2.0);
            let b2 = a2 + turned_tiny(rng, &scaled);
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "nearly parallel")
        }
        2 => {
            let a2 = lerp(a1, b1, rng.random_range(-0.5..1.5));
            let b2 = lerp(a1, b1, rng.random_range(-0.5..1.5));
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "collinear")
        }
        3 => {
            let (a2, b2) = rand_segment(rng);
            match rng.random_range(0..3) {
                0 => (line(a1, a1, 0.0), line(a2, b2, 0.0), "first zero-length"),
                1 => (line(a1, b1, 0.0), line(a2, a2, 0.0), "second zero-length"),
                _ => (line(a1, a1, 0.0), line(a2, a2, 0.0), "both zero-length"),
            }
        }
        4 => {
            let x = lerp(a1, b1, rng.random());
            let d2 = rand_unit(rng);
            let a2 = x - d2 * rng.random_range(0.0..1.0);
            let b2 = x + d2 * rng.random_range(0.0..1.0);
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "crossing")
        }
        5 => {
            let x = lerp(a1, b1, rng.random());
            let d2 = turned_tiny(rng, &d1);
            let a2 = x - d2 * rng.random_range(0.0..1.0);
            let b2 = x + d2 * rng.random_range(0.0..1.0);
            (
                line(a1, b1, 0.0),
                line(a2, b2, 0.0),
                "crossing nearly parallel",
            )
        }
        6 => {
            let a2 = a1 + d1 * rng.random_range(-0.5..1.5) + offset(rng);
            let b2 = a2 + turned_tiny(rng, &d1) * rng.random_range(-1.0..1.0);
            let b2 = if rng.random_bool(0.5) {
                b2
            } else {
                a2 + (b2 - a2) * 1e-3
            };
            (
                line(a1, b1, 0.0),
                line(a2, b2, 0.0),
                "nearly parallel, short",
            )
        }
        7 => {
            let a2 = b1;
            let b2 = a2 + rand_unit(rng);
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "shared endpoint")
        }
        8 => {
            let a2 = rand_point(rng);
            let b2 = a2 + rand_unit(rng) * 1e-12;
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "nearly zero-length")
        }
        _ => {
            let (a2, b2) = rand_segment(rng);
            (line(a1, b1, 0.0), line(a2, b2, 0.0), "generic")
        }
    }
}

fn gen_line_rect(rng: &mut ChaCha8Rng) -> (Ssv, Ssv, &'static str) {
    let r = rand_rect(rng);
    let n = r.axes[0].cross(&r.axes[1]);
    let (a, b, kind) = match rng.random_range(0..11) {
        0 => {
            let h = if rng.random_bool(0.3) {
                0.0
            } else {
                rng.random_range(-0.5..0.5)
            };
            let a = point_in_rect(rng, &r, false) + r.axes[0] * 0.5 + n * h;
            let d = rand_perp(rng, &n) * rng.random_range(0.0..1.5);
            (a, a + d, "parallel to plane")
        }
        1 => {
            let w = rand_point(rng) - r.center;
            let a = r.center + (w - n * w.dot(&n));
            let w = rand_point(rng) - r.center;
            let b = r.center + (w - n * w.dot(&n));
            (a, b, "in plane")
        }
        2 | 3 => {
            let x = point_in_rect(rng, &r, false);
            let d = rand_unit(rng);
            (
                x - d * rng.random_range(0.0..1.0),
                x + d * rng.random_range(0.0..1.0),
                "crossing",
            )
        }
        4 => {
            let x = point_in_rect(rng, &r, true);
            let d = rand_unit(rng);
            (x, x + d * rng.random_range(0.0..1.0), "touching an edge")
        }
        5 => {
            let a = rand_point(rng);
            (a, a, "zero-length")
        }
        6 => {
            // Nearly parallel to, and near, an edge.
            let c = ref_corners(&r);
            let k = rng.random_range(0..4);
            let e = c[(k + 1) % 4] - c[k];
            let off = rand_unit(rng) * 10f64.powf(-rng.random_range(0.5..9.0));
            let a = lerp(c[k], c[(k + 1) % 4], rng.random_range(-0.5..1.0)) + off;
            let d = turned_tiny(rng, &e) * rng.random_range(-1.5..1.5);
            (a, a + d, "nearly parallel to an edge")
        }
        7 => {
            // Ends just above and below the plane near the boundary.
            let x = point_in_rect(rng, &r, true) + r.axes[0] * rng.random_range(-1e-6..1e-6);
            let d = n * rng.random_range(1e-9..1e-3) + rand_perp(rng, &n) * 1e-3;
            (x - d, x + d, "short, through the boundary")
        }
        _ => {
            let (a, b) = rand_segment(rng);
            (a, b, "generic")
        }
    };
    (line(a, b, 0.0), Ssv::Rect(r), kind)
}

fn gen_rect_rect(rng: &mut ChaCha8Rng) -> (Ssv, Ssv, &'static str) {
    let ra = rand_rect(rng);
    let n = ra.axes[0].cross(&ra.axes[1]);
    let mut rb = rand_rect(rng);
    let kind = match rng.random_range(0..11) {
        0 | 1 => {
            // Coplanar: B in A's plane, any in-plane rotation and offset.
            let t = rng.random_range(0.0..std::f64::consts::TAU);
            let e0 = ra.axes[0] * t.cos() + ra.axes[1] * t.sin();
            rb.axes = [e0, n.cross(&e0)];
            let w = rand_point(rng) - ra.center;
            rb.center = ra.center + (w - n * w.dot(&n));
            "coplanar"
        }
        2 => {
            rb.axes = ra.axes;
            rb.center = point_in_rect(rng, &ra, false) + n * rng.random_range(-0.3..0.3);
            "parallel planes"
        }
        3 | 4 => {
            rb.center =
                point_in_rect(rng, &ra, false) + rand_unit(rng) * rng.random_range(0.0..0.2);
            "crossing"
        }
        5 => {
            // Edges nearly parallel: B is A turned by a tiny angle and shifted.
            let angle = tiny_angle(rng);
            let e0 = turned(rng, &ra.axes[0], angle);
            let e1 = turned(rng, &ra.axes[1], angle);
            let e1 = (e1 - e0 * e0.dot(&e1)).normalize();
            rb.axes = [e0, e1];
            rb.center = ra.center
                + ra.axes[0] * (2.0 * ra.half_extents[0] + rng.random_range(-0.1..0.1))
                + rand_unit(rng) * 10f64.powf(-rng.random_range(0.5..9.0));
            rb.half_extents = ra.half_extents;
            "nearly parallel edges"
        }
        6 => {
            // T: B perpendicular to A, one edge of B on A's face.
            let e0 = rand_perp(rng, &n);
            rb.axes = [e0, n];
            rb.center = point_in_rect(rng, &ra, false) + n * rb.half_extents[1];
            "T, touching"
        }
        7 => {
            rb = ra;
            "identical"
        }
        8 => {
            let angle = tiny_angle(rng);
            let e0 = turned(rng, &ra.axes[0], angle);
            let e1 = (ra.axes[1] - e0 * e0.dot(&ra.axes[1])).normalize();
            rb.axes = [e0, e1];
            rb.center = ra.center
                + n * rng.random_range(-1e-6..1e-6)
                + ra.axes[0] * rng.random_range(-1.0..1.0);
            "nearly coplanar"
        }
        _ => "generic",
    };
    (Ssv::Rect(ra), Ssv::Rect(rb), kind)
}

// ---------------------------------------------------------------------------------------------
// Checker.

/// Gives the cores radii: independent (most cases), touching (distance exactly 0) or
/// overlapping volumes.
fn assign_radii(rng: &mut ChaCha8Rng, a: Ssv, b: Ssv, core: f64) -> (Ssv, Ssv, &'static str) {
    let (ra, rb, mode) = match rng.random_range(0..10) {
        0 | 1 => {
            let ra = core * rng.random::<f64>();
            (ra, core - ra, "touching")
        }
        2 | 3 => {
            let total = core + rng.random_range(0.0..0.1);
            let ra = total * rng.random::<f64>();
            (ra, total - ra, "overlapping")
        }
        4 => (0.0, 0.0, "zero radii"),
        _ => (
            rng.random_range(0.0..0.15),
            rng.random_range(0.0..0.15),
            "random radii",
        ),
    };
    (with_radius(a, ra), with_radius(b, rb), mode)
}

/// Runs `CASES` seeded cases of one pair type through `f` and checks distance, witnesses,
/// symmetry and dispatch. `f` must be the typed pair function under test.
fn check_pair_type(
    name: &str,
    seed_base: u64,
    generate: fn(&mut ChaCha8Rng) -> (Ssv, Ssv, &'static str),
    f: fn(&Ssv, &Ssv) -> SsvDistance,
) {
    let mut worst = 0.0f64;
    let mut by_kind = std::collections::BTreeMap::<&str, u32>::new();
    for case in 0..CASES {
        let seed = seed_base + case;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (a, b, kind) = generate(&mut rng);
        *by_kind.entry(kind).or_default() += 1;
        let core = ref_core(&a, &b);
        let (a, b, mode) = assign_radii(&mut rng, a, b, core);
        let (rad_a, rad_b) = (a.radius(), b.radius());
        let expected = core - rad_a - rad_b;
        let ctx = format!("{name} seed {seed} ({kind}, {mode}): a {a:?} b {b:?}");

        let got = f(&a, &b);
        let err = (got.distance - expected).abs();
        worst = worst.max(err);
        assert!(
            err <= TOL,
            "{ctx}: distance {} reference {expected} (error {err:e})",
            got.distance
        );

        // Witnesses lie in their volumes, on the surfaces when the cores are apart, and are
        // |distance| apart (or one common core point).
        let wa = ref_point_core(got.witness_a, &a);
        let wb = ref_point_core(got.witness_b, &b);
        assert!(
            wa <= rad_a + TOL,
            "{ctx}: witness_a {wa} from core a, radius {rad_a}"
        );
        assert!(
            wb <= rad_b + TOL,
            "{ctx}: witness_b {wb} from core b, radius {rad_b}"
        );
        if core > 1e-6 {
            assert!(
                (wa - rad_a).abs() <= TOL,
                "{ctx}: witness_a {wa} off surface {rad_a}"
            );
            assert!(
                (wb - rad_b).abs() <= TOL,
                "{ctx}: witness_b {wb} off surface {rad_b}"
            );
        }
        let gap = (got.witness_a - got.witness_b).norm();
        if got.witness_a == got.witness_b && got.distance == -rad_a - rad_b {
            // Cores touch: both witnesses are the common core point.
            assert!(
                ref_point_core(got.witness_a, &b) <= TOL,
                "{ctx}: common point not on core b"
            );
        } else {
            assert!(
                (gap - got.distance.abs()).abs() <= TOL,
                "{ctx}: witnesses {gap} apart, distance {}",
                got.distance
            );
        }

        // Dispatch: same answer in this order, witnesses swapped in the other.
        assert_eq!(distance_ssv_ssv(&a, &b), got, "{ctx}: dispatch");
        let back = distance_ssv_ssv(&b, &a);
        if a.kind() == b.kind() {
            assert!(
                (back.distance - got.distance).abs() <= TOL,
                "{ctx}: asymmetric {} vs {}",
                back.distance,
                got.distance
            );
        } else {
            assert_eq!(back, got.swapped(), "{ctx}: reversed dispatch");
        }
    }
    assert!(
        by_kind.len() >= 3,
        "{name}: generator produced only {by_kind:?}"
    );
    eprintln!("{name}: {CASES} cases, worst error {worst:e} m, kinds {by_kind:?}");
}

#[test]
fn point_point_matches_reference() {
    check_pair_type("point-point", 1_000_000, gen_point_point, |a, b| {
        match (a, b) {
            (Ssv::Point(a), Ssv::Point(b)) => distance_point_point(a, b),
            _ => unreachable!(),
        }
    });
}

#[test]
fn point_line_matches_reference() {
    check_pair_type("point-line", 2_000_000, gen_point_line, |a, b| {
        match (a, b) {
            (Ssv::Point(a), Ssv::Line(b)) => distance_point_line(a, b),
            _ => unreachable!(),
        }
    });
}

#[test]
fn point_rect_matches_reference() {
    check_pair_type("point-rect", 3_000_000, gen_point_rect, |a, b| {
        match (a, b) {
            (Ssv::Point(a), Ssv::Rect(b)) => distance_point_rect(a, b),
            _ => unreachable!(),
        }
    });
}

#[test]
fn line_line_matches_reference() {
    check_pair_type("line-line", 4_000_000, gen_line_line, |a, b| match (a, b) {
        (Ssv::Line(a), Ssv::Line(b)) => distance_line_line(a, b),
        _ => unreachable!(),
    });
}

#[test]
fn line_rect_matches_reference() {
    check_pair_type("line-rect", 5_000_000, gen_line_rect, |a, b| match (a, b) {
        (Ssv::Line(a), Ssv::Rect(b)) => distance_line_rect(a, b),
        _ => unreachable!(),
    });
}

#[test]
fn rect_rect_matches_reference() {
    check_pair_type("rect-rect", 6_000_000, gen_rect_rect, |a, b| match (a, b) {
        (Ssv::Rect(a), Ssv::Rect(b)) => distance_rect_rect(a, b),
        _ => unreachable!(),
    });
}

// ---------------------------------------------------------------------------------------------
// Hand-computed cases and contracts.

#[test]
fn hand_computed_distances() {
    let o = Point3::origin();
    // Two parallel capsules 1 m apart, radii 0.1 and 0.2.
    let l1 = LineSsv {
        a: o,
        b: Point3::new(2.0, 0.0, 0.0),
        radius: 0.1,
    };
    let l2 = LineSsv {
        a: Point3::new(1.0, 1.0, 0.0),
        b: Point3::new(5.0, 1.0, 0.0),
        radius: 0.2,
    };
    let d = distance_line_line(&l1, &l2);
    assert!((d.distance - 0.7).abs() < 1e-15, "{d:?}");
    assert!((d.witness_a.y - 0.1).abs() < 1e-15 && (d.witness_b.y - 0.8).abs() < 1e-15);
    // A ball 2 m above the centre of a 1x1 rounded square of radius 0.5.
    let r = RectSsv {
        center: o,
        axes: [Vector3::x(), Vector3::y()],
        half_extents: [0.5, 0.5],
        radius: 0.5,
    };
    let p = PointSsv {
        center: Point3::new(0.2, -0.1, 2.0),
        radius: 0.25,
    };
    let d = distance_point_rect(&p, &r);
    assert!((d.distance - 1.25).abs() < 1e-15, "{d:?}");
    assert_eq!(d.witness_b, Point3::new(0.2, -0.1, 0.5));
    // A capsule piercing the rectangle: cores intersect at (0.1, 0.2, 0).
    let l = LineSsv {
        a: Point3::new(0.1, 0.2, -1.0),
        b: Point3::new(0.1, 0.2, 1.0),
        radius: 0.05,
    };
    let d = distance_line_rect(&l, &r);
    assert_eq!(d.distance, -0.55);
    assert_eq!(d.witness_a, Point3::new(0.1, 0.2, 0.0));
    assert_eq!(d.witness_a, d.witness_b);
    // Perpendicular rectangles, 0.3 m between A's face and B's lower edge.
    let q = RectSsv {
        center: Point3::new(0.0, 0.0, 1.3),
        axes: [Vector3::y(), Vector3::z()],
        half_extents: [2.0, 1.0],
        radius: 0.0,
    };
    let d = distance_rect_rect(&r, &q);
    assert!((d.distance - (0.3 - 0.5)).abs() < 1e-15, "{d:?}");
}

#[test]
fn intersecting_flat_cores_give_exact_depth() {
    // Line–line with crossing cores: -(r1 + r2) is the exact signed distance (the Minkowski
    // difference of two segments is flat), so a shift of r1 + r2 + δ along the common normal
    // separates the volumes by exactly δ.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..1000 {
        let x = rand_point(&mut rng);
        let (u, v) = (rand_unit(&mut rng), rand_unit(&mut rng));
        let (r1, r2, delta) = (0.1, 0.05, 1e-3);
        let a = LineSsv {
            a: x - u,
            b: x + u * 0.5,
            radius: r1,
        };
        let b = LineSsv {
            a: x - v * 0.3,
            b: x + v,
            radius: r2,
        };
        assert!(
            (distance_line_line(&a, &b).distance + r1 + r2).abs() < 1e-12,
            "case {case}"
        );
        let n = u.cross(&v).normalize() * (r1 + r2 + delta);
        let b = LineSsv {
            a: b.a + n,
            b: b.b + n,
            radius: r2,
        };
        let d = distance_line_line(&a, &b).distance;
        assert!((d - delta).abs() < 1e-12, "case {case}: {d}");
    }
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let o = Point3::origin();
    let ball = PointSsv {
        center: o,
        radius: 0.0,
    };
    let dot = LineSsv {
        a: o,
        b: o,
        radius: 0.0,
    };
    let flat = RectSsv {
        center: o,
        axes: [Vector3::x(), Vector3::y()],
        half_extents: [0.0, 0.0],
        radius: 0.0,
    };
    let all = [Ssv::Point(ball), Ssv::Line(dot), Ssv::Rect(flat)];
    for a in &all {
        for b in &all {
            let d = distance_ssv_ssv(a, b);
            assert_eq!(d.distance, 0.0, "{} {}", a.kind(), b.kind());
            assert_eq!(d.witness_a, o);
            assert_eq!(d.witness_b, o);
        }
    }
    // Invalid input (negative half extents, NaN) must not panic either; the value is unspecified.
    let bad = RectSsv {
        half_extents: [-1.0, f64::NAN],
        ..flat
    };
    let _ = distance_rect_rect(&bad, &flat);
    let _ = distance_point_rect(&ball, &bad);
    let _ = distance_line_rect(
        &LineSsv {
            a: o,
            b: Point3::new(f64::NAN, 0.0, 0.0),
            radius: 0.0,
        },
        &bad,
    );
}
