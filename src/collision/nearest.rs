//! Nearest pairs and threshold tests over groups of posed volumes, culled by their bounding
//! balls. Every shortcut is exact: the answers (including ties) equal the exhaustive ones.

use crate::geometry::{BoundingBall, Ssv, SsvDistance, distance_ssv_ssv};

/// A ball gap must exceed the best distance by this much (m) before the pair is skipped: it
/// dwarfs the rounding of the gap and of the exact distance (< 1e-12 m at workcell scales), so
/// a skipped pair is surely farther than the best and could not have replaced it.
const CULL_SLACK_M: f64 = 1e-9;

/// A group of world-frame volumes with their bounding balls (`balls[i]` encloses `ssvs[i]`).
#[derive(Debug, Clone, Copy)]
pub struct Shapes<'a> {
    /// The volumes (m, world frame).
    pub ssvs: &'a [Ssv],
    /// Their bounding balls, one per volume.
    pub balls: &'a [BoundingBall],
}

impl<'a> Shapes<'a> {
    /// The group of one volume.
    pub fn one(ssv: &'a Ssv, ball: &'a BoundingBall) -> Shapes<'a> {
        Shapes {
            ssvs: std::slice::from_ref(ssv),
            balls: std::slice::from_ref(ball),
        }
    }

    /// Number of volumes.
    pub fn len(&self) -> usize {
        self.ssvs.len()
    }

    /// True when the group has no volume.
    pub fn is_empty(&self) -> bool {
        self.ssvs.is_empty()
    }
}

/// Every index pair `(i, j)`, `i < n`, `j < m`, `i` slowest.
pub fn all_pairs(n: usize, m: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n).flat_map(move |i| (0..m).map(move |j| (i, j)))
}

/// The gap (m) between two balls, a lower bound on the distance of the volumes inside.
#[inline]
pub fn ball_gap(a: &BoundingBall, b: &BoundingBall) -> f64 {
    (a.center - b.center).norm() - a.radius - b.radius
}

/// A ball enclosing every one of `balls`, centred on their centres' bounding box (a negative
/// radius for none, so it is clear of everything).
pub fn enclosing_ball(balls: &[BoundingBall]) -> BoundingBall {
    let Some(first) = balls.first() else {
        return BoundingBall {
            center: nalgebra::Point3::origin(),
            radius: f64::NEG_INFINITY,
        };
    };
    let (mut lo, mut hi) = (first.center, first.center);
    for b in balls {
        lo = lo.inf(&b.center);
        hi = hi.sup(&b.center);
    }
    let center = nalgebra::center(&lo, &hi);
    let radius = balls
        .iter()
        .map(|b| (b.center - center).norm() + b.radius)
        .fold(0.0, f64::max);
    BoundingBall { center, radius }
}

/// The exact signed distance (m) of `a` and `b` when their balls' gap is below `exact_below`,
/// else that gap (a lower bound on the distance, itself at least `exact_below`).
#[inline]
pub fn distance_or_gap(
    a: &Ssv,
    ball_a: &BoundingBall,
    b: &Ssv,
    ball_b: &BoundingBall,
    exact_below: f64,
) -> f64 {
    let gap = ball_gap(ball_a, ball_b);
    if gap >= exact_below {
        gap
    } else {
        distance_ssv_ssv(a, b).distance
    }
}

/// The nearest of `pairs` (indices into `a` and `b`): the first strictly nearest in `pairs`
/// order, exactly as the exhaustive scan finds it. A pair whose balls are farther apart than
/// the best so far (plus 1e-9 m for rounding) is skipped without its exact distance.
pub fn nearest_pair(
    a: Shapes<'_>,
    b: Shapes<'_>,
    pairs: impl IntoIterator<Item = (usize, usize)>,
) -> Option<(usize, usize, SsvDistance)> {
    let mut best: Option<(usize, usize, SsvDistance)> = None;
    for (i, j) in pairs {
        if let Some((_, _, d)) = &best
            && ball_gap(&a.balls[i], &b.balls[j]) >= d.distance + CULL_SLACK_M
        {
            continue;
        }
        let d = distance_ssv_ssv(&a.ssvs[i], &b.ssvs[j]);
        if best
            .as_ref()
            .is_none_or(|(_, _, bd)| d.distance < bd.distance)
        {
            best = Some((i, j, d));
        }
    }
    best
}

/// Whether any pair of `a` × `b` is closer than `threshold` (m). The ball test only skips
/// pairs whose balls are farther apart than the threshold, whose exact distance is then larger
/// too, so the answer equals the exhaustive one.
pub fn any_closer_than(a: Shapes<'_>, b: Shapes<'_>, threshold: f64) -> bool {
    a.ssvs.iter().zip(a.balls).any(|(x, bx)| {
        b.ssvs.iter().zip(b.balls).any(|(y, by)| {
            // The slack keeps rounding in the ball radii from skipping a pair at the threshold.
            let reach = bx.radius + by.radius + threshold + CULL_SLACK_M;
            (bx.center - by.center).norm_squared() < reach * reach
                && distance_ssv_ssv(x, y).distance < threshold
        })
    })
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::collision::test_support::{balls, brute_nearest, random_posed};
    use crate::robot::Robot;

    /// Guards the culling: a pair skipped by its balls must never be the exhaustive answer,
    /// ties included (the second arm repeats its shapes, so every distance occurs twice and the
    /// first of the two must win).
    #[test]
    fn culled_nearest_pair_equals_brute_force_on_random_posed_arms() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let self_pairs = robot.self_collision_pairs();
        let seed = 0x00c0_11de_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut culled_any = 0usize;
        for case in 0..400 {
            let spread = if case % 2 == 0 { 0.5 } else { 2.0 };
            let a = random_posed(&robot, &mut rng, spread);
            let mut b = random_posed(&robot, &mut rng, spread);
            b.extend_from_slice(&b.clone());
            let (ba, bb) = (balls(&a), balls(&b));
            let sa = Shapes {
                ssvs: &a,
                balls: &ba,
            };
            let sb = Shapes {
                ssvs: &b,
                balls: &bb,
            };
            let pairs: Vec<(usize, usize)> = all_pairs(a.len(), b.len()).collect();
            let got =
                nearest_pair(sa, sb, pairs.iter().copied()).map(|(i, j, d)| (i, j, d.distance));
            let want = brute_nearest(&a, &b, &pairs).map(|(i, j, d)| (i, j, d.distance));
            assert_eq!(got, want, "seed {seed:#x} case {case}: arm against arm");
            let got = nearest_pair(sa, sa, self_pairs.iter().copied())
                .map(|(i, j, d)| (i, j, d.distance));
            let want = brute_nearest(&a, &a, &self_pairs).map(|(i, j, d)| (i, j, d.distance));
            assert_eq!(got, want, "seed {seed:#x} case {case}: self pairs");
            if let Some((_, _, best)) = want {
                culled_any += pairs
                    .iter()
                    .filter(|&&(i, j)| ball_gap(&ba[i], &bb[j]) >= best + CULL_SLACK_M)
                    .count();
            }
        }
        // The test is only worth something if culling actually skipped pairs.
        assert!(
            culled_any > 1000,
            "seed {seed:#x}: only {culled_any} pairs culled"
        );
    }

    /// `any_closer_than` against every pair's exact distance, at thresholds just below, at
    /// and just above the true minimum (where a culling error would show).
    #[test]
    fn any_closer_than_equals_the_exhaustive_test() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let seed = 0x0a11_c105_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..300 {
            let a = random_posed(&robot, &mut rng, 1.5);
            let b = random_posed(&robot, &mut rng, 1.5);
            let (ba, bb) = (balls(&a), balls(&b));
            let sa = Shapes {
                ssvs: &a,
                balls: &ba,
            };
            let sb = Shapes {
                ssvs: &b,
                balls: &bb,
            };
            let all: Vec<f64> = all_pairs(a.len(), b.len())
                .map(|(i, j)| distance_ssv_ssv(&a[i], &b[j]).distance)
                .collect();
            let min = all.iter().copied().fold(f64::INFINITY, f64::min);
            let offset = rng.random_range(-0.3..=0.3);
            for threshold in [min - 1e-6, min, min + 1e-12, min + 1e-6, min + offset, 0.02] {
                let want = all.iter().any(|d| *d < threshold);
                assert_eq!(
                    any_closer_than(sa, sb, threshold),
                    want,
                    "seed {seed:#x} case {case}: threshold {threshold} (min {min})"
                );
            }
        }
    }

    /// Hand-worked: a 2 m segment along x (ball: radius 1 at the origin) and a unit sphere at
    /// y = 3 are 2 m apart, their balls 1 m; below a gap of 1 m the gap is returned, else the
    /// exact distance.
    #[test]
    fn distance_or_gap_returns_the_gap_only_at_or_above_the_limit() {
        let a = Ssv::Line(crate::geometry::LineSsv {
            a: nalgebra::Point3::new(-1.0, 0.0, 0.0),
            b: nalgebra::Point3::new(1.0, 0.0, 0.0),
            radius: 0.0,
        });
        let b = Ssv::Point(crate::geometry::PointSsv {
            center: nalgebra::Point3::new(0.0, 3.0, 0.0),
            radius: 1.0,
        });
        let (ba, bb) = (a.bounding_ball(), b.bounding_ball());
        assert_eq!(ball_gap(&ba, &bb), 1.0);
        assert_eq!(distance_or_gap(&a, &ba, &b, &bb, 1.5), 2.0);
        assert_eq!(distance_or_gap(&a, &ba, &b, &bb, 1.0), 1.0);
        assert_eq!(distance_or_gap(&a, &ba, &b, &bb, 0.5), 1.0);
    }
}
