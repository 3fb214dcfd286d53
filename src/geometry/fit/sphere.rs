//! Minimal enclosing balls (3-D) and circles (2-D): Welzl's algorithm in its iterative,
//! nested-loop form, over a deterministically shuffled copy of the points (expected linear time).

use nalgebra::{Matrix3, Point2, Point3, Vector3};

/// Relative slack of the "already inside" test, so rounding does not make the recursion chase
/// points on the boundary; the prover grows the final radius by any real excess.
const INSIDE_RELATIVE: f64 = 1e-12;

/// A ball or circle: centre and radius.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ball<P> {
    /// Centre.
    pub center: P,
    /// Radius, ≥ 0.
    pub radius: f64,
}

/// The deterministic permutation Welzl's expected-linear bound needs: Fisher–Yates driven by
/// `SplitMix64` from a fixed seed, so the same points always give the same ball.
fn shuffled<T: Copy>(points: &[T]) -> Vec<T> {
    let mut out = points.to_vec();
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for i in (1..out.len()).rev() {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let j = (z % (i as u64 + 1)) as usize;
        out.swap(i, j);
    }
    out
}

/// The smallest ball enclosing `points` (m). `points` must be non-empty.
pub(crate) fn min_ball(points: &[Point3<f64>]) -> Ball<Point3<f64>> {
    let pts = shuffled(points);
    let scale = pts
        .iter()
        .map(|p| p.coords.amax())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let slack = INSIDE_RELATIVE * scale;
    let inside = |b: &Ball<Point3<f64>>, p: &Point3<f64>| (p - b.center).norm() <= b.radius + slack;
    let mut b = ball1(pts[0]);
    for i in 1..pts.len() {
        if inside(&b, &pts[i]) {
            continue;
        }
        b = ball1(pts[i]);
        for j in 0..i {
            if inside(&b, &pts[j]) {
                continue;
            }
            b = ball2(pts[i], pts[j]);
            for k in 0..j {
                if inside(&b, &pts[k]) {
                    continue;
                }
                b = ball3(pts[i], pts[j], pts[k]);
                for l in 0..k {
                    if !inside(&b, &pts[l]) {
                        b = ball4(pts[i], pts[j], pts[k], pts[l]);
                    }
                }
            }
        }
    }
    b
}

fn ball1(p: Point3<f64>) -> Ball<Point3<f64>> {
    Ball {
        center: p,
        radius: 0.0,
    }
}

fn ball2(a: Point3<f64>, b: Point3<f64>) -> Ball<Point3<f64>> {
    Ball {
        center: nalgebra::center(&a, &b),
        radius: 0.5 * (b - a).norm(),
    }
}

/// The smallest ball with `a`, `b`, `c` on its boundary: their circumcircle, or for (nearly)
/// collinear points the ball on the farthest pair.
fn ball3(a: Point3<f64>, b: Point3<f64>, c: Point3<f64>) -> Ball<Point3<f64>> {
    let u = b - a;
    let v = c - a;
    let w = u.cross(&v);
    let w2 = w.norm_squared();
    if w2 <= 1e-30 * u.norm_squared() * v.norm_squared() {
        return widest_pair([a, b, c].as_slice());
    }
    let off = (v.cross(&w) * u.norm_squared() + w.cross(&u) * v.norm_squared()) / (2.0 * w2);
    Ball {
        center: a + off,
        radius: off.norm(),
    }
}

/// The ball on the farthest pair of `pts`.
fn widest_pair(pts: &[Point3<f64>]) -> Ball<Point3<f64>> {
    let mut best = ball1(pts[0]);
    for (i, p) in pts.iter().enumerate() {
        for q in &pts[i + 1..] {
            let b = ball2(*p, *q);
            if b.radius > best.radius {
                best = b;
            }
        }
    }
    best
}

/// The ball with `a`, `b`, `c`, `d` on its boundary (their circumsphere); for (nearly)
/// coplanar points, the smallest of the balls through three of them that holds the fourth.
fn ball4(a: Point3<f64>, b: Point3<f64>, c: Point3<f64>, d: Point3<f64>) -> Ball<Point3<f64>> {
    let (u, v, w) = (b - a, c - a, d - a);
    let m = Matrix3::from_rows(&[u.transpose(), v.transpose(), w.transpose()]) * 2.0;
    let rhs = Vector3::new(u.norm_squared(), v.norm_squared(), w.norm_squared());
    let det = m.determinant();
    let scale = u.norm() * v.norm() * w.norm() * 8.0;
    if det.abs() > 1e-12 * scale
        && let Some(off) = m.lu().solve(&rhs)
    {
        return Ball {
            center: a + off,
            radius: off.norm(),
        };
    }
    let all = [a, b, c, d];
    let mut best: Option<Ball<Point3<f64>>> = None;
    for skip in 0..4 {
        let tri: Vec<Point3<f64>> = (0..4).filter(|&k| k != skip).map(|k| all[k]).collect();
        let ball = ball3(tri[0], tri[1], tri[2]);
        let holds = (all[skip] - ball.center).norm() <= ball.radius * (1.0 + 1e-12);
        if holds && best.is_none_or(|b| ball.radius < b.radius) {
            best = Some(ball);
        }
    }
    best.unwrap_or_else(|| widest_pair(&all))
}

/// The smallest circle enclosing the 2-D `points`. `points` must be non-empty.
pub(crate) fn min_circle(points: &[Point2<f64>]) -> Ball<Point2<f64>> {
    let pts = shuffled(points);
    let scale = pts
        .iter()
        .map(|p| p.coords.amax())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let slack = INSIDE_RELATIVE * scale;
    let inside = |b: &Ball<Point2<f64>>, p: &Point2<f64>| (p - b.center).norm() <= b.radius + slack;
    let mut b = Ball {
        center: pts[0],
        radius: 0.0,
    };
    for i in 1..pts.len() {
        if inside(&b, &pts[i]) {
            continue;
        }
        b = Ball {
            center: pts[i],
            radius: 0.0,
        };
        for j in 0..i {
            if inside(&b, &pts[j]) {
                continue;
            }
            b = Ball {
                center: nalgebra::center(&pts[i], &pts[j]),
                radius: 0.5 * (pts[i] - pts[j]).norm(),
            };
            for k in 0..j {
                if !inside(&b, &pts[k]) {
                    b = circle3(pts[i], pts[j], pts[k]);
                }
            }
        }
    }
    b
}

/// The circumcircle of three points, or for (nearly) collinear points the circle on the
/// farthest pair.
fn circle3(a: Point2<f64>, b: Point2<f64>, c: Point2<f64>) -> Ball<Point2<f64>> {
    let (u, v) = (b - a, c - a);
    let d = 2.0 * (u.x * v.y - u.y * v.x);
    if d.abs() <= 1e-15 * u.norm_squared().max(v.norm_squared()) {
        let pairs = [(a, b), (a, c), (b, c)];
        let (p, q) = pairs
            .into_iter()
            .max_by(|x, y| (x.1 - x.0).norm().total_cmp(&(y.1 - y.0).norm()))
            .unwrap_or((a, b));
        return Ball {
            center: nalgebra::center(&p, &q),
            radius: 0.5 * (q - p).norm(),
        };
    }
    let (u2, v2) = (u.norm_squared(), v.norm_squared());
    let off = nalgebra::Vector2::new(v.y * u2 - u.y * v2, u.x * v2 - v.x * u2) / d;
    Ball {
        center: a + off,
        radius: off.norm(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn regular_tetrahedron_ball_is_its_circumsphere() {
        // Corners of a regular tetrahedron inscribed in the unit sphere around (1, 2, 3).
        let c = Point3::new(1.0, 2.0, 3.0);
        let s = 1.0 / 3f64.sqrt();
        let pts: Vec<Point3<f64>> = [
            [1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, -1.0, 1.0],
        ]
        .iter()
        .map(|v| c + Vector3::new(v[0], v[1], v[2]) * s)
        .collect();
        let b = min_ball(&pts);
        assert!((b.radius - 1.0).abs() < 1e-12, "{}", b.radius);
        assert!((b.center - c).norm() < 1e-12);
    }

    #[test]
    fn random_points_in_a_ball_with_two_antipodes_give_that_ball() {
        // The minimum ball of points inside the unit ball that include two antipodal points on
        // its surface is exactly the unit ball (the diameter forces it).
        for seed in 0..20u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut pts = vec![Point3::new(0.6, 0.0, 0.8), Point3::new(-0.6, 0.0, -0.8)];
            while pts.len() < 500 {
                let v = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                if v.norm() < 1.0 {
                    pts.push(Point3::from(v));
                }
            }
            let b = min_ball(&pts);
            assert!((b.radius - 1.0).abs() < 1e-9, "seed {seed}: {}", b.radius);
            assert!(b.center.coords.norm() < 1e-9, "seed {seed}");
        }
    }

    #[test]
    fn random_point_sets_are_enclosed_and_minimal_by_brute_force() {
        // Independent reference: the minimum ball is the smallest enclosing ball among all balls
        // defined by 2, 3 or 4 of the points (brute force over a small set).
        for seed in 0..30u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + seed);
            let pts: Vec<Point3<f64>> = (0..9)
                .map(|_| {
                    Point3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-0.5..0.5),
                    )
                })
                .collect();
            let encloses = |b: &Ball<Point3<f64>>| {
                pts.iter()
                    .all(|p| (p - b.center).norm() <= b.radius * (1.0 + 1e-12) + 1e-15)
            };
            let mut best = f64::INFINITY;
            let n = pts.len();
            for i in 0..n {
                for j in i + 1..n {
                    let cands =
                        std::iter::once(ball2(pts[i], pts[j])).chain((j + 1..n).flat_map(|k| {
                            std::iter::once(ball3(pts[i], pts[j], pts[k])).chain(
                                (k + 1..n)
                                    .map(move |l| (k, l))
                                    .map(|(k, l)| ball4(pts[i], pts[j], pts[k], pts[l])),
                            )
                        }));
                    for b in cands {
                        if encloses(&b) {
                            best = best.min(b.radius);
                        }
                    }
                }
            }
            let b = min_ball(&pts);
            assert!(encloses(&b), "seed {seed}");
            assert!(
                (b.radius - best).abs() <= 1e-9 * best,
                "seed {seed}: {} vs {best}",
                b.radius
            );
        }
    }

    #[test]
    fn circle_of_a_square_and_of_a_triangle() {
        let sq = [
            Point2::new(0.0, 0.0),
            Point2::new(2.0, 0.0),
            Point2::new(2.0, 2.0),
            Point2::new(0.0, 2.0),
            Point2::new(1.0, 1.0),
        ];
        let c = min_circle(&sq);
        assert!((c.radius - 2f64.sqrt()).abs() < 1e-12);
        assert!((c.center - Point2::new(1.0, 1.0)).norm() < 1e-12);
        // Obtuse triangle: the circle is on the longest side.
        let tri = [
            Point2::new(0.0, 0.0),
            Point2::new(4.0, 0.0),
            Point2::new(2.0, 0.5),
        ];
        let c = min_circle(&tri);
        assert!((c.radius - 2.0).abs() < 1e-12);
    }
}
