//! Warm-started nearest pairs for the monitor: a channel's nearest pair at one sample is
//! almost always its nearest pair at the sample before, so that pair is measured first and its
//! distance culls the others by their bounding balls. The answer (pair, distance, witnesses)
//! equals `collision::nearest_pair` over the same pairs in the same order, ties and NaN
//! included; only the number of exact distances computed changes. Owns no geometry kernel.

use crate::collision::{Shapes, ball_gap};
use crate::geometry::{SsvDistance, distance_ssv_ssv};

/// A ball gap must exceed the best distance by this much (m) before a pair is skipped: the
/// value `collision::nearest_pair` uses, far above the rounding of the gap and of the exact
/// distance (< 1e-12 m at workcell scales), so a skipped pair is strictly farther than the best.
const CULL_SLACK_M: f64 = 1e-9;

/// The candidate pairs of one channel, by position `k` in the order the exhaustive scan visits
/// them.
#[derive(Debug, Clone, Copy)]
pub(super) enum Pairs<'p> {
    /// Every `(i, j)` with `i < n`, `j < m`, `i` slowest (`collision::all_pairs(n, m)`).
    All {
        /// Shapes of the first group.
        n: usize,
        /// Shapes of the second group.
        m: usize,
    },
    /// An explicit list (an arm's self-collision pairs).
    List(&'p [(usize, usize)]),
}

impl Pairs<'_> {
    fn len(&self) -> usize {
        match *self {
            Pairs::All { n, m } => n * m,
            Pairs::List(list) => list.len(),
        }
    }

    fn get(&self, k: usize) -> (usize, usize) {
        match *self {
            Pairs::All { m, .. } => (k / m, k % m),
            Pairs::List(list) => list[k],
        }
    }
}

/// The nearest of `pairs` between `a` and `b`, exactly as `collision::nearest_pair` finds it
/// visiting `pairs` in order (the first strictly nearest; a NaN first pair is kept, later NaNs
/// never win), with `hint` (a position in `pairs`, e.g. the previous sample's answer) measured
/// right after the first pair. On return `hint` holds the answer's position.
///
/// Why the answer is the same: the first pair is measured first in both, so a NaN there gives
/// the same answer; after it, a pair is skipped only when its ball gap is at least the best
/// distance so far plus [`CULL_SLACK_M`], so its exact distance is strictly larger than the
/// final answer's; every other pair is measured, and the best is replaced by a strictly nearer
/// pair or an equally near one earlier in `pairs` (the exhaustive scan's tie rule).
pub(super) fn nearest_warm(
    a: Shapes<'_>,
    b: Shapes<'_>,
    pairs: Pairs<'_>,
    hint: &mut Option<usize>,
) -> Option<(usize, usize, SsvDistance)> {
    let count = pairs.len();
    if count == 0 {
        return None;
    }
    let (i0, j0) = pairs.get(0);
    let first = distance_ssv_ssv(&a.ssvs[i0], &b.ssvs[j0]);
    if first.distance.is_nan() {
        // `d < NaN` never holds: the exhaustive scan keeps the first pair.
        *hint = Some(0);
        return Some((i0, j0, first));
    }
    let mut best = (0usize, i0, j0, first);
    let visit = |k: usize, best: &mut (usize, usize, usize, SsvDistance)| {
        let (i, j) = pairs.get(k);
        if ball_gap(&a.balls[i], &b.balls[j]) >= best.3.distance + CULL_SLACK_M {
            return;
        }
        let d = distance_ssv_ssv(&a.ssvs[i], &b.ssvs[j]);
        if d.distance < best.3.distance || (d.distance == best.3.distance && k < best.0) {
            *best = (k, i, j, d);
        }
    };
    let warm = hint.filter(|&h| h > 0 && h < count);
    if let Some(h) = warm {
        visit(h, &mut best);
    }
    for k in 1..count {
        if Some(k) != warm {
            visit(k, &mut best);
        }
    }
    *hint = Some(best.0);
    Some((best.1, best.2, best.3))
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::collision::{all_pairs, nearest_pair};
    use crate::geometry::{BoundingBall, PointSsv, Ssv};
    use crate::robot::Robot;

    /// The robot's shapes at a random configuration and a random base within `spread_m`.
    fn random_posed(robot: &Robot, rng: &mut ChaCha8Rng, spread_m: f64) -> Vec<Ssv> {
        let q: Vec<f64> = robot
            .joints
            .iter()
            .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
            .collect();
        let mut t = || rng.random_range(-spread_m..=spread_m);
        let base = Isometry3::from_parts(
            Translation3::new(t(), t(), t()),
            UnitQuaternion::from_euler_angles(t(), t(), t()),
        );
        let kin = robot.forward_kinematics(&base, &q).expect("fk");
        let mut out = Vec::new();
        robot.posed_shapes(&kin, &mut out);
        out
    }

    fn balls(ssvs: &[Ssv]) -> Vec<BoundingBall> {
        ssvs.iter().map(Ssv::bounding_ball).collect()
    }

    /// The exhaustive answer: every pair's exact distance in order, the first strictly smallest
    /// kept (a NaN first pair stays), independent of any culling.
    fn brute(
        a: &[Ssv],
        b: &[Ssv],
        pairs: &[(usize, usize)],
    ) -> Option<(usize, usize, SsvDistance)> {
        let mut best: Option<(usize, usize, SsvDistance)> = None;
        for &(i, j) in pairs {
            let d = distance_ssv_ssv(&a[i], &b[j]);
            if best
                .as_ref()
                .is_none_or(|(_, _, bd)| d.distance < bd.distance)
            {
                best = Some((i, j, d));
            }
        }
        best
    }

    /// Guards the warm start: with any hint (none, the right answer, a random pair, out of
    /// range), the pair and the bytes of its distance and witnesses equal the exhaustive scan's
    /// and `collision::nearest_pair`'s, on random posed arms whose second group repeats its
    /// shapes (every distance occurs twice, so the earlier of the two must win the tie), for
    /// arm-arm, arm-obstacle and self pairs.
    #[test]
    fn warm_nearest_equals_the_exhaustive_scan_for_any_hint() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let self_pairs = robot.self_collision_pairs();
        let seed = 0x3a7e_5eed_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..500 {
            let spread = [0.3, 1.0, 2.5][case % 3];
            let a = random_posed(&robot, &mut rng, spread);
            let mut b = random_posed(&robot, &mut rng, spread);
            b.extend_from_slice(&b.clone());
            let obstacle = vec![Ssv::Point(PointSsv {
                center: Point3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ),
                radius: rng.random_range(0.0..0.3),
            })];
            let (ba, bb, bo) = (balls(&a), balls(&b), balls(&obstacle));
            let sa = Shapes {
                ssvs: &a,
                balls: &ba,
            };
            let sb = Shapes {
                ssvs: &b,
                balls: &bb,
            };
            let so = Shapes {
                ssvs: &obstacle,
                balls: &bo,
            };
            let arm_arm: Vec<(usize, usize)> = all_pairs(a.len(), b.len()).collect();
            let arm_obstacle: Vec<(usize, usize)> = all_pairs(a.len(), 1).collect();
            let channels = [
                (
                    sa,
                    sb,
                    Pairs::All {
                        n: a.len(),
                        m: b.len(),
                    },
                    &arm_arm,
                    &b,
                ),
                (
                    sa,
                    so,
                    Pairs::All { n: a.len(), m: 1 },
                    &arm_obstacle,
                    &obstacle,
                ),
                (sa, sa, Pairs::List(&self_pairs), &self_pairs, &a),
            ];
            for (x, y, pairs, list, other) in channels {
                let want = brute(&a, other, list);
                let culled = nearest_pair(x, y, list.iter().copied());
                assert_eq!(culled, want, "seed {seed:#x} case {case}: nearest_pair");
                let right = list
                    .iter()
                    .position(|p| want.as_ref().is_some_and(|w| (w.0, w.1) == *p));
                let hints = [
                    None,
                    right,
                    Some(rng.random_range(0..list.len())),
                    Some(usize::MAX),
                ];
                for mut hint in hints {
                    let got = nearest_warm(x, y, pairs, &mut hint);
                    assert_eq!(got, want, "seed {seed:#x} case {case} hint {hint:?}");
                    assert_eq!(
                        hint, right,
                        "seed {seed:#x} case {case}: the answer's position"
                    );
                }
            }
        }
    }

    /// A NaN first pair is the exhaustive answer (nothing compares below NaN); a NaN later pair
    /// never wins, whatever the hint.
    #[test]
    fn nan_pairs_answer_as_the_exhaustive_scan() {
        let ball = |x: f64, r: f64| {
            Ssv::Point(PointSsv {
                center: Point3::new(x, 0.0, 0.0),
                radius: r,
            })
        };
        let a = vec![ball(0.0, 0.1)];
        for nan_at in 0..3 {
            let mut b = vec![ball(1.0, 0.1), ball(2.0, 0.1), ball(0.5, 0.1)];
            b[nan_at] = ball(f64::NAN, 0.1);
            let (ba, bb) = (balls(&a), balls(&b));
            let sa = Shapes {
                ssvs: &a,
                balls: &ba,
            };
            let sb = Shapes {
                ssvs: &b,
                balls: &bb,
            };
            let list: Vec<(usize, usize)> = all_pairs(1, 3).collect();
            let want = brute(&a, &b, &list);
            for h in 0..3 {
                let mut hint = Some(h);
                let got = nearest_warm(sa, sb, Pairs::All { n: 1, m: 3 }, &mut hint);
                assert_eq!(
                    format!("{got:?}"),
                    format!("{want:?}"),
                    "NaN at {nan_at}, hint {h}"
                );
            }
        }
    }
}
