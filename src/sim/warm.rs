//! Warm-started nearest pairs for the monitor: a channel's nearest pair at one sample is
//! almost always its nearest pair at the sample before, so that pair is measured first and its
//! distance culls the others, by their bounding balls and by a lower bound remembered from
//! earlier poses (a pair's last distance minus how far its two shapes have moved since:
//! [`Odometer`], [`PairMemory`]). The answer (pair, distance, witnesses) equals
//! `collision::nearest_pair` over the same pairs in the same order, ties and NaN included;
//! only the number of exact distances computed changes. Owns no geometry kernel.

use crate::collision::{Shapes, ball_gap};
use crate::geometry::{Ssv, SsvDistance, distance_ssv_ssv};

/// A ball gap must exceed the best distance by this much (m) before a pair is skipped: the
/// value `collision::nearest_pair` uses, far above the rounding of the gap and of the exact
/// distance (< 1e-12 m at workcell scales), so a skipped pair is strictly farther than the best.
const CULL_SLACK_M: f64 = 1e-9;

/// A remembered bound is used only when it clears the best distance by [`CULL_SLACK_M`] plus
/// this many times the magnitude of the numbers it was computed from, which covers the rounding
/// of the few additions between the measurement and its use.
const MEMORY_ROUNDING: f64 = 64.0 * f64::EPSILON;

/// Per shape of one group of posed volumes (an arm's, in one stream of poses): how far its core
/// (segment, rectangle or point; the sweep radius is added) has moved in all, summed over the
/// poses seen (m), and its last pose. Any point of a shape's core moves by at most the largest
/// move of the core's vertices (the core is their convex combination, moved affinely), so a
/// distance measured earlier minus both shapes' moves since is a lower bound on the distance
/// now (the signed distance of two SSVs is 1-Lipschitz in their core points and radii).
#[derive(Debug, Clone, Default)]
pub(super) struct Odometer {
    /// Summed moves (m), one per shape.
    pub travelled_m: Vec<f64>,
    last: Vec<Ssv>,
    started: bool,
}

impl Odometer {
    /// Advances by the move from the last pose to `now` (the same shapes, in the same order).
    /// The first pose starts from zero travelled; a pose with another shape count (an arm
    /// left unposed) sets every shape's travelled distance to infinity, so nothing remembered
    /// from before is used again.
    pub(super) fn pose(&mut self, now: &[Ssv]) {
        if !self.started {
            self.started = true;
            self.travelled_m.clear();
            self.travelled_m.resize(now.len(), 0.0);
        } else if self.last.len() == now.len() {
            for ((t, before), after) in self.travelled_m.iter_mut().zip(&self.last).zip(now) {
                *t += moved(before, after);
            }
        } else {
            self.travelled_m.clear();
            self.travelled_m.resize(now.len(), f64::INFINITY);
        }
        self.last.clear();
        self.last.extend_from_slice(now);
    }
}

/// A bound (m) on how far any point of `after` lies from its counterpart in `before`: the
/// largest vertex move of the core plus the change of radius; infinity when the kinds differ.
fn moved(before: &Ssv, after: &Ssv) -> f64 {
    match (before, after) {
        (Ssv::Point(x), Ssv::Point(y)) => {
            (y.center - x.center).norm() + (y.radius - x.radius).abs()
        }
        (Ssv::Line(x), Ssv::Line(y)) => {
            (y.a - x.a).norm().max((y.b - x.b).norm()) + (y.radius - x.radius).abs()
        }
        (Ssv::Rect(x), Ssv::Rect(y)) => {
            let corner = |r: &crate::geometry::RectSsv, s0: f64, s1: f64| {
                r.center
                    + r.axes[0] * (s0 * r.half_extents[0])
                    + r.axes[1] * (s1 * r.half_extents[1])
            };
            [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                .iter()
                .map(|&(s0, s1)| (corner(y, s0, s1) - corner(x, s0, s1)).norm())
                .fold(0.0, f64::max)
                + (y.radius - x.radius).abs()
        }
        _ => f64::INFINITY,
    }
}

/// Per pair position of one channel: the pair's distance lower bound when it was last looked at,
/// plus both shapes' travelled distance then (so the bound now is this minus their travelled
/// distance now); minus infinity when nothing is known.
#[derive(Debug, Clone, Default)]
pub(super) struct PairMemory {
    keys: Vec<f64>,
}

/// What [`nearest_warm`] may remember between calls: the channel's pair memory and the two
/// groups' travelled distances, one per shape.
pub(super) struct Memory<'m> {
    /// The channel's pair memory.
    pub pairs: &'m mut PairMemory,
    /// Travelled distance (m) per shape of the first group.
    pub travelled_a: &'m [f64],
    /// Travelled distance (m) per shape of the second group (zeros for a static obstacle).
    pub travelled_b: &'m [f64],
}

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
/// right after the first pair. On return `hint` holds the answer's position. With `memory`
/// (kept by the caller for this channel and one stream of poses, with the groups'
/// [`Odometer`]s advanced to the poses of `a` and `b`), pairs are also skipped by what earlier
/// calls measured.
///
/// Why the answer is the same: the first pair is measured first in both, so a NaN there gives
/// the same answer; after it, a pair is skipped only when a lower bound on its distance (its
/// ball gap, or its remembered bound less the rounding allowance) is at least the best
/// distance so far plus [`CULL_SLACK_M`], so its exact distance is strictly larger than the
/// final answer's; every other pair is measured, and the best is replaced by a strictly nearer
/// pair or an equally near one earlier in `pairs` (the exhaustive scan's tie rule).
pub(super) fn nearest_warm(
    a: Shapes<'_>,
    b: Shapes<'_>,
    pairs: Pairs<'_>,
    hint: &mut Option<usize>,
    mut memory: Option<Memory<'_>>,
) -> Option<(usize, usize, SsvDistance)> {
    let count = pairs.len();
    if count == 0 {
        return None;
    }
    if let Some(m) = memory.as_mut()
        && m.pairs.keys.len() != count
    {
        m.pairs.keys.clear();
        m.pairs.keys.resize(count, f64::NEG_INFINITY);
    }
    let (i0, j0) = pairs.get(0);
    let first = distance_ssv_ssv(&a.ssvs[i0], &b.ssvs[j0]);
    if let Some(m) = memory.as_mut() {
        m.pairs.keys[0] = first.distance + m.travelled_a[i0] + m.travelled_b[j0];
    }
    if first.distance.is_nan() {
        // `d < NaN` never holds: the exhaustive scan keeps the first pair.
        *hint = Some(0);
        return Some((i0, j0, first));
    }
    let mut best = (0usize, i0, j0, first);
    let mut visit = |k: usize, best: &mut (usize, usize, usize, SsvDistance)| {
        let (i, j) = pairs.get(k);
        let far = best.3.distance + CULL_SLACK_M;
        // The remembered bound first: it needs no square root.
        if let Some(m) = memory.as_ref() {
            let key = m.pairs.keys[k];
            let t = m.travelled_a[i] + m.travelled_b[j];
            // NaN or minus infinity (unknown) never passes.
            if key - t - MEMORY_ROUNDING * (key.abs() + t) >= far {
                return;
            }
        }
        let gap = ball_gap(&a.balls[i], &b.balls[j]);
        if gap >= far {
            if let Some(m) = memory.as_mut() {
                let t = m.travelled_a[i] + m.travelled_b[j];
                m.pairs.keys[k] = m.pairs.keys[k].max(gap + t);
            }
            return;
        }
        let d = distance_ssv_ssv(&a.ssvs[i], &b.ssvs[j]);
        if let Some(m) = memory.as_mut() {
            m.pairs.keys[k] = d.distance + m.travelled_a[i] + m.travelled_b[j];
        }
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
    use nalgebra::{Isometry3, Point3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::collision::test_support::{balls, brute_nearest as brute, random_posed};
    use crate::collision::{all_pairs, nearest_pair};
    use crate::geometry::{PointSsv, Ssv};
    use crate::robot::Robot;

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
                    let got = nearest_warm(x, y, pairs, &mut hint, None);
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
                let got = nearest_warm(sa, sb, Pairs::All { n: 1, m: 3 }, &mut hint, None);
                assert_eq!(
                    format!("{got:?}"),
                    format!("{want:?}"),
                    "NaN at {nan_at}, hint {h}"
                );
            }
        }
    }

    /// Guards the remembered bounds: two arms (and an obstacle) move along random joint-space
    /// walks with steps from tiny to large, with one arm left unposed now and then (no shapes,
    /// as when its forward kinematics fails), and at every pose the search with memory gives
    /// the exhaustive answer, bytes included, on all three kinds of channel.
    #[test]
    fn remembered_bounds_never_change_the_answer_along_random_walks() {
        let robot = Robot::from_file(&crate::robot::test_support::kuka_toml()).expect("robot");
        let self_pairs = robot.self_collision_pairs();
        let seed = 0x0d0_3e7e5_u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let base_b = Isometry3::translation(1.1, 0.2, 0.3);
        let obstacle = vec![Ssv::Point(PointSsv {
            center: Point3::new(0.6, 0.3, 0.6),
            radius: 0.1,
        })];
        let bo = balls(&obstacle);
        let mut measured = 0usize;
        for walk in 0..30 {
            let mut qa: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                .collect();
            let mut qb = qa.clone();
            let (mut odo_a, mut odo_b) = (Odometer::default(), Odometer::default());
            let mut memories = vec![PairMemory::default(); 3];
            let mut hints = [None; 3];
            for step in 0..150 {
                let scale = [1e-4, 1e-3, 1e-2, 0.2][rng.random_range(0..4)];
                for q in qa.iter_mut().chain(qb.iter_mut()) {
                    *q += rng.random_range(-scale..=scale);
                }
                let pose = |q: &[f64], base: &Isometry3<f64>| {
                    let kin = robot.forward_kinematics(base, q).expect("fk");
                    let mut out = Vec::new();
                    robot.posed_shapes(&kin, &mut out);
                    out
                };
                let a = pose(&qa, &Isometry3::identity());
                // Now and then arm b is left unposed for one sample.
                let b = if rng.random_range(0..40) == 0 {
                    Vec::new()
                } else {
                    pose(&qb, &base_b)
                };
                odo_a.pose(&a);
                odo_b.pose(&b);
                let (ba, bb) = (balls(&a), balls(&b));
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
                let zero = [0.0];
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
                        &odo_b.travelled_m[..],
                    ),
                    (
                        sa,
                        so,
                        Pairs::All { n: a.len(), m: 1 },
                        &arm_obstacle,
                        &obstacle,
                        &zero[..],
                    ),
                    (
                        sa,
                        sa,
                        Pairs::List(&self_pairs),
                        &self_pairs,
                        &a,
                        &odo_a.travelled_m[..],
                    ),
                ];
                for (c, (x, y, pairs, list, other, travelled_b)) in channels.into_iter().enumerate()
                {
                    let want = brute(&a, other, list);
                    let memory = Memory {
                        pairs: &mut memories[c],
                        travelled_a: &odo_a.travelled_m,
                        travelled_b,
                    };
                    let got = nearest_warm(x, y, pairs, &mut hints[c], Some(memory));
                    assert_eq!(
                        got, want,
                        "seed {seed:#x} walk {walk} step {step} channel {c}"
                    );
                    measured += 1;
                }
            }
        }
        assert_eq!(measured, 30 * 150 * 3);
    }
}
