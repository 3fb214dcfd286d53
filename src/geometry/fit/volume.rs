//! Closed-form volumes (m³) of the three sphere-swept volumes.
//!
//! A rectangle of half extents `h0`, `h1` swept by a ball of radius `r` is the union of the
//! slab `2h0 × 2h1 × 2r`, four half-cylinders of radius `r` along the edges (total length
//! `4(h0 + h1)`, so `π r² · 2(h0 + h1)`), and four quarter-spheres at the corners that together
//! make one ball: `V = 8 h0 h1 r + 2π r² (h0 + h1) + 4/3 π r³`. With `h1 = 0` it is the capsule
//! `π r² L + 4/3 π r³` of length `L = 2 h0`, and with both zero the ball.

use std::f64::consts::PI;

use crate::geometry::Ssv;

/// Volume (m³) of a ball of radius `r`.
pub fn ball_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// Volume (m³) of a capsule: segment length `length`, radius `r`.
pub fn capsule_volume(length: f64, r: f64) -> f64 {
    PI * r * r * length + ball_volume(r)
}

/// Volume (m³) of a rounded rectangle with half extents `h0`, `h1` and radius `r`.
pub fn rect_volume(h0: f64, h1: f64, r: f64) -> f64 {
    8.0 * h0 * h1 * r + 2.0 * PI * r * r * (h0 + h1) + ball_volume(r)
}

/// Volume (m³) of any SSV.
pub fn ssv_volume(ssv: &Ssv) -> f64 {
    match ssv {
        Ssv::Point(p) => ball_volume(p.radius),
        Ssv::Line(l) => capsule_volume((l.b - l.a).norm(), l.radius),
        Ssv::Rect(r) => rect_volume(r.half_extents[0], r.half_extents[1], r.radius),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{LineSsv, PointSsv, RectSsv, distance_ssv_ssv};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};

    /// Monte Carlo estimate of an SSV's volume: the fraction of uniform samples in its bounding
    /// box that lie inside, by the independent distance kernel (not the formula under test).
    fn monte_carlo(ssv: &Ssv, lo: Point3<f64>, hi: Point3<f64>, seed: u64) -> (f64, f64) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = 400_000;
        let mut hits = 0u32;
        for _ in 0..n {
            let p = Point3::new(
                rng.random_range(lo.x..hi.x),
                rng.random_range(lo.y..hi.y),
                rng.random_range(lo.z..hi.z),
            );
            let probe = Ssv::Point(PointSsv {
                center: p,
                radius: 0.0,
            });
            if distance_ssv_ssv(&probe, ssv).distance <= 0.0 {
                hits += 1;
            }
        }
        let box_v = (hi - lo).product();
        let frac = f64::from(hits) / f64::from(n);
        // Standard error of the estimate.
        let sigma = box_v * (frac * (1.0 - frac) / f64::from(n)).sqrt();
        (box_v * frac, sigma)
    }

    #[test]
    fn closed_forms_match_monte_carlo() {
        let axes = [
            Vector3::new(1.0, 1.0, 0.0).normalize(),
            Vector3::new(-1.0, 1.0, 0.5).normalize(),
        ];
        let axes = [axes[0], axes[0].cross(&axes[1]).cross(&axes[0]).normalize()];
        let cases = [
            Ssv::Point(PointSsv {
                center: Point3::new(0.1, 0.2, 0.3),
                radius: 0.4,
            }),
            Ssv::Line(LineSsv {
                a: Point3::new(-0.5, 0.1, 0.0),
                b: Point3::new(0.4, -0.2, 0.3),
                radius: 0.25,
            }),
            Ssv::Rect(RectSsv {
                center: Point3::new(0.0, 0.0, 0.1),
                axes,
                half_extents: [0.5, 0.3],
                radius: 0.1,
            }),
            Ssv::Rect(RectSsv {
                center: Point3::origin(),
                axes,
                half_extents: [0.2, 0.0],
                radius: 0.3,
            }),
        ];
        for (k, ssv) in cases.iter().enumerate() {
            let b = ssv.bounding_ball();
            let e = Vector3::repeat(b.radius);
            let (mc, sigma) = monte_carlo(ssv, b.center - e, b.center + e, k as u64);
            let exact = ssv_volume(ssv);
            assert!(
                (mc - exact).abs() < 4.0 * sigma,
                "case {k}: mc {mc} ± {sigma}, formula {exact}"
            );
        }
    }

    #[test]
    fn degenerate_rect_is_capsule_and_ball() {
        assert!((rect_volume(0.3, 0.0, 0.2) - capsule_volume(0.6, 0.2)).abs() < 1e-15);
        assert!((rect_volume(0.0, 0.0, 0.2) - ball_volume(0.2)).abs() < 1e-15);
    }
}
