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
/// the best so far (plus [`CULL_SLACK_M`]) is skipped without its exact distance.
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
