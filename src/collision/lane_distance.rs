//! Signed distances of point and line SSV pairs in `f64x4` lanes, for the batched
//! kernel (`collision::batch`). Each lane computes the closed form of `geometry`
//! (`distance_point_point`, `distance_point_line`, `distance_line_line`) with the same
//! operations in the same order, branches replaced by lane selects, so every lane equals the
//! scalar function on that lane's points bit for bit (tested). Rectangles are not handled here.
//!
//! # Why the lanes equal the scalar functions
//! IEEE 754 `+ − × / sqrt` are correctly rounded, lane-wise as in scalar code, and Rust never
//! contracts `a·b + c` into a fused multiply-add (the kernel calls no `mul_add`), so the same
//! sequence of operations on the same operands gives the same bits. The branches of the scalar
//! code become: every branch computed in every lane, then the one the scalar code would take
//! selected by the same comparison (`f64::clamp` is written out as its two compares). A
//! branch not taken may divide by zero in its lane; that value is discarded by the select. The
//! only differences are signs of zero, which disappear where the distance squares the gap
//! (and a `−0` result of two zero radii, which compares as `0`).
//! So the rounding bound of these distances is that of `geometry` (`< 1e-9` m), and no new
//! slack is needed: the caller's clear/blocked decisions stay those of the scalar distances on
//! the lane poses.

use crate::robot::lanes::f64x4;

use crate::geometry::{PARALLEL_SIN_SQUARED, ZERO_LENGTH_SQUARED};
use crate::robot::batch::Vec4x3;

/// `a·b` as nalgebra's `Vector3::dot` computes it: `(x + y) + z`.
#[inline(always)]
fn dot(a: &Vec4x3, b: &Vec4x3) -> f64x4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a − b` per component.
#[inline(always)]
fn sub(a: &Vec4x3, b: &Vec4x3) -> Vec4x3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `p + d·t` per component (nalgebra's `p + d * t`).
#[inline(always)]
fn along(p: &Vec4x3, d: &Vec4x3, t: f64x4) -> Vec4x3 {
    [p[0] + d[0] * t, p[1] + d[1] * t, p[2] + d[2] * t]
}

/// `a × b` as nalgebra's `Vector3::cross`.
#[inline(always)]
fn cross(a: &Vec4x3, b: &Vec4x3) -> Vec4x3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `f64::clamp(x, 0.0, 1.0)` per lane, its two compares written out (NaN stays NaN).
#[inline(always)]
fn clamp01(x: f64x4) -> f64x4 {
    let x = x.simd_lt(f64x4::ZERO).bitselect(f64x4::ZERO, x);
    x.simd_gt(f64x4::ONE).bitselect(f64x4::ONE, x)
}

/// `from_core_points(core_a, core_b, ra, rb).distance`: `|core_b − core_a| − ra − rb` (for
/// coincident cores `sqrt(0) − ra − rb`, the same bits as the scalar `−ra − rb`).
#[inline(always)]
fn from_core_points(core_a: &Vec4x3, core_b: &Vec4x3, ra: f64, rb: f64) -> f64x4 {
    let ab = sub(core_b, core_a);
    dot(&ab, &ab).sqrt() - f64x4::splat(ra) - f64x4::splat(rb)
}

/// Per lane, `geometry::distance_point_point` of balls at `a` (radius `ra`) and `b` (`rb`), m.
#[inline(always)]
pub(crate) fn distance_point_point_lanes(a: &Vec4x3, ra: f64, b: &Vec4x3, rb: f64) -> f64x4 {
    from_core_points(a, b, ra, rb)
}

/// Per lane, `geometry::distance_point_line` of the ball at `c` (radius `rc`) and the capsule
/// `[a, b]` (radius `rl`), m (the ball's radius is subtracted first, as there).
#[inline(always)]
pub(crate) fn distance_point_line_lanes(
    c: &Vec4x3,
    rc: f64,
    a: &Vec4x3,
    b: &Vec4x3,
    rl: f64,
) -> f64x4 {
    let d = sub(b, a);
    // closest_param_point_segment(c, a, d).
    let dd = dot(&d, &d);
    let t = clamp01(dot(&sub(c, a), &d) / dd);
    let t = dd
        .simd_le(f64x4::splat(ZERO_LENGTH_SQUARED))
        .bitselect(f64x4::ZERO, t);
    from_core_points(c, &along(a, &d, t), rc, rl)
}

/// Per lane, `geometry::distance_line_line` of the capsules `[a0, a1]` (radius `ra`) and
/// `[b0, b1]` (radius `rb`), m: Ericson's segment parameters with the cross-product `s`, every
/// branch of `closest_params_segment_segment` as a select.
#[inline(always)]
pub(crate) fn distance_line_line_lanes(
    a0: &Vec4x3,
    a1: &Vec4x3,
    ra: f64,
    b0: &Vec4x3,
    b1: &Vec4x3,
    rb: f64,
) -> f64x4 {
    let (d1, d2) = (sub(a1, a0), sub(b1, b0));
    let r = sub(a0, b0);
    let a = dot(&d1, &d1);
    let e = dot(&d2, &d2);
    let f = dot(&d2, &r);
    let c = dot(&d1, &r);
    let zero_len = f64x4::splat(ZERO_LENGTH_SQUARED);
    let (a_point, e_point) = (a.simd_le(zero_len), e.simd_le(zero_len));

    // Both segments proper: the general case.
    let b = dot(&d1, &d2);
    let n = cross(&d1, &d2);
    let nn = dot(&n, &n);
    let skew = nn.simd_gt(f64x4::splat(PARALLEL_SIN_SQUARED) * a * e);
    let s = skew.bitselect(clamp01(-dot(&cross(&r, &d2), &n) / nn), f64x4::ZERO);
    let t_num = b * s + f;
    let (below, above) = (t_num.simd_lt(f64x4::ZERO), t_num.simd_gt(e));
    let s_general = below.bitselect(clamp01(-c / a), above.bitselect(clamp01((b - c) / a), s));
    let t_general = below.bitselect(f64x4::ZERO, above.bitselect(f64x4::ONE, t_num / e));

    // Degenerate segments (a point): the scalar code's early returns.
    let t_first_point = e_point.bitselect(f64x4::ZERO, clamp01(f / e));
    let s_second_point = clamp01(-c / a);
    let s = a_point.bitselect(f64x4::ZERO, e_point.bitselect(s_second_point, s_general));
    let t = a_point.bitselect(t_first_point, e_point.bitselect(f64x4::ZERO, t_general));
    from_core_points(&along(a0, &d1, s), &along(b0, &d2, t), ra, rb)
}

#[cfg(test)]
mod tests {
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::geometry::{
        LineSsv, PointSsv, distance_line_line, distance_point_line, distance_point_point,
    };
    use crate::robot::batch::LANES;

    fn lanes3(p: &[Point3<f64>; LANES]) -> Vec4x3 {
        std::array::from_fn(|k| f64x4::from(std::array::from_fn::<f64, LANES, _>(|l| p[l][k])))
    }

    fn random_point(rng: &mut ChaCha8Rng, scale: f64) -> Point3<f64> {
        Point3::new(
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
        )
    }

    /// A segment of one of the adversarial kinds: random, nearly parallel to `other`, exactly
    /// parallel, collinear, zero length, tiny, or sharing an endpoint with `other`.
    fn segment(
        rng: &mut ChaCha8Rng,
        kind: usize,
        other: &(Point3<f64>, Point3<f64>),
    ) -> (Point3<f64>, Point3<f64>) {
        let p = random_point(rng, 1.5);
        let dir = other.1 - other.0;
        let tiny = |rng: &mut ChaCha8Rng, s: f64| {
            Vector3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        match kind {
            0 => (p, random_point(rng, 1.5)),
            1 => (p, p + dir * rng.random_range(-2.0..2.0) + tiny(rng, 1e-9)),
            2 => (p, p + dir * 0.5),
            3 => {
                let t = rng.random_range(-1.0..2.0);
                (other.0 + dir * t, other.0 + dir * (t + 0.7))
            }
            4 => (p, p),
            5 => (p, p + tiny(rng, 1e-15)),
            6 => (other.1, p),
            _ => (p, p + dir * 1e-8 + tiny(rng, 1e-20)),
        }
    }

    /// Guards the module's claim: every lane of the three lane distances equals the scalar
    /// `geometry` function on that lane's points, bit for bit, on 2·10⁶ random and adversarial
    /// pairs (parallel, nearly parallel, collinear, zero-length, tiny, shared endpoints,
    /// crossing), including the radius order of a point–line pair.
    #[test]
    fn lane_distances_equal_the_scalar_closed_forms_bit_for_bit() {
        let seed = 0x1a9e_0001;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut kinds = [0usize; 8];
        for case in 0..500_000 {
            let firsts: [(Point3<f64>, Point3<f64>); LANES] = std::array::from_fn(|_| {
                segment(&mut rng, 0, &(Point3::origin(), Point3::origin()))
            });
            let seconds: [(Point3<f64>, Point3<f64>); LANES] = std::array::from_fn(|l| {
                let kind = (case + l) % 8;
                kinds[kind] += 1;
                segment(&mut rng, kind, &firsts[l])
            });
            let (ra, rb) = (rng.random_range(0.0..0.2), rng.random_range(0.0..0.2));
            let a0 = lanes3(&firsts.map(|s| s.0));
            let a1 = lanes3(&firsts.map(|s| s.1));
            let b0 = lanes3(&seconds.map(|s| s.0));
            let b1 = lanes3(&seconds.map(|s| s.1));
            let ll = distance_line_line_lanes(&a0, &a1, ra, &b0, &b1, rb).to_array();
            let pl = distance_point_line_lanes(&a0, ra, &b0, &b1, rb).to_array();
            let pp = distance_point_point_lanes(&a0, ra, &b1, rb).to_array();
            for l in 0..LANES {
                let la = LineSsv {
                    a: firsts[l].0,
                    b: firsts[l].1,
                    radius: ra,
                };
                let lb = LineSsv {
                    a: seconds[l].0,
                    b: seconds[l].1,
                    radius: rb,
                };
                let pa = PointSsv {
                    center: firsts[l].0,
                    radius: ra,
                };
                let pb = PointSsv {
                    center: seconds[l].1,
                    radius: rb,
                };
                let want_ll = distance_line_line(&la, &lb).distance;
                let want_pl = distance_point_line(&pa, &lb).distance;
                let want_pp = distance_point_point(&pa, &pb).distance;
                let what = format!("seed {seed:#x} case {case} lane {l}: {la:?} {lb:?}");
                assert_eq!(ll[l].to_bits(), want_ll.to_bits(), "line-line {what}");
                assert_eq!(pl[l].to_bits(), want_pl.to_bits(), "point-line {what}");
                assert_eq!(pp[l].to_bits(), want_pp.to_bits(), "point-point {what}");
            }
        }
        assert!(kinds.iter().all(|&k| k > 100_000), "{kinds:?}");
    }
}
