//! Continuous-time certification of the planned motion between two physics samples: proves that
//! every channel's SSV clearance stays at least the required value over the whole piece of the
//! plan's polyline (linear joint interpolation between ticks), or finds a configuration below it,
//! or gives up as "undecided" (which fails the replay). Owns the bisection; the clearances come
//! from the monitor, the motion bound from `robot::motion`.
//!
//! On a piece `[a, b]` of fractional ticks (never crossing a tick, so the joints move on one
//! straight line), each arm's shapes move by at most the motion bound `D` and a self pair
//! changes distance by at most `R`. With clearances `d_a`, `d_b` at the ends and `δ` the
//! channel's bound (`D_a + D_b` between arms, `D_a` against an obstacle, `R_a` within an arm),
//! the clearance anywhere on the piece is at least `(d_a + d_b − δ) / 2` (see
//! `robot::motion::certified`). A piece whose bound is below the required clearance is halved,
//! and the midpoint is evaluated: a midpoint below the required clearance is a violation; a piece
//! still uncertain after `max_depth` halvings is undecided.
//!
//! The certificate needs only the pieces that are uncertain; the *reported* bound should also be
//! close to the true minimum. That is a second, bounded pass at the end (branch and bound per
//! channel): the `keep_lowest` pieces with the smallest bounds are halved, lowest first, until
//! the lowest bound is within `refine_m` of the least clearance evaluated so far (an upper bound
//! on the true minimum), or the evaluation budget is spent. Either way the figure reported is a
//! valid lower bound.

use std::borrow::Cow;

use nalgebra::Isometry3;

use crate::robot::motion::MotionBound;
use crate::scene::Scene;

use super::monitor::{
    CertifiedBound, Channel, Clearance, Monitor, StepClearances, TimedClearance, short_of,
};
use super::trajectory::Trajectory;

/// How hard to try.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertifyOptions {
    /// Most halvings of one piece (a physics step is split at ticks first): 2^-max_depth of a
    /// step is the finest piece. Beyond it the piece is undecided and the replay fails.
    pub max_depth: u32,
    /// Most clearance evaluations to certify one physics step, and the whole replay: beyond
    /// either the step is undecided (FAIL), so an adversarial plan that hugs the required
    /// clearance for its whole length cannot make the certificate run for hours.
    pub max_step_evaluations: usize,
    /// Clearance evaluations allowed for the whole certificate; once spent, the verdict is FAIL (uncertified).
    pub max_evaluations: usize,
    /// The reported bound of a channel is refined until it is within `refine_m` of the least
    /// clearance evaluated on that channel, halving at most `refine_depth` times below a piece of
    /// the first pass, with at most `refine_evaluations` clearance evaluations per channel, over
    /// its `keep_lowest` lowest pieces (0 turns the refinement off).
    pub refine_m: f64,
    /// Most halvings below a first-pass piece while refining.
    pub refine_depth: u32,
    /// Clearance evaluations allowed per channel while refining.
    pub refine_evaluations: usize,
    /// How many of a channel's lowest pieces are refined (0 = no refinement).
    pub keep_lowest: usize,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        CertifyOptions {
            max_depth: 24,
            max_step_evaluations: 4096,
            max_evaluations: 2_000_000,
            refine_m: 0.02e-3,
            refine_depth: 16,
            refine_evaluations: 100,
            keep_lowest: 64,
        }
    }
}

/// One end of a piece: fractional tick, replay time, configurations and their clearances
/// (borrowed from the replay at a physics sample, owned at a point the certifier evaluated).
#[derive(Clone)]
struct End<'c> {
    tick: f64,
    time_s: f64,
    q: Cow<'c, [Vec<f64>]>,
    /// Per channel index (infinity for a channel without shapes).
    d: Vec<f64>,
    clearances: Cow<'c, StepClearances>,
}

/// A certified piece of one channel, kept for the refinement pass.
#[derive(Debug, Clone)]
struct Leaf {
    from_tick: f64,
    to_tick: f64,
    from_s: f64,
    to_s: f64,
    d_from: f64,
    d_to: f64,
    lower: f64,
    depth: u32,
    /// The nearest pair at the nearer end.
    bound: CertifiedBound,
}

/// Per channel: the lowest pieces (a max-heap by bound, at most `keep_lowest`), the lowest bound
/// of the pieces dropped from it, and the least clearance evaluated.
#[derive(Debug, Clone)]
struct ChannelLeaves {
    kept: Vec<Leaf>,
    dropped_lower: f64,
    least_evaluated: f64,
    /// Index in `kept` of its highest bound (the last of equal ones) while `kept` is full;
    /// `None` when not known yet.
    highest: Option<usize>,
}

/// Certifies the planned motion of one scene, step by step.
pub struct Certifier<'a> {
    scene: &'a Scene,
    trajectory: &'a Trajectory,
    bounds: Vec<MotionBound>,
    options: CertifyOptions,
    links: Vec<Vec<Isometry3<f64>>>,
    evaluations: usize,
    bisections: usize,
    /// Evaluations in the current step and in the whole replay.
    step_evaluations: usize,
    total_evaluations: usize,
    stop: bool,
    leaves: Vec<ChannelLeaves>,
    /// Per channel, the smallest first-pass bound recorded since [`Certifier::take_recent`]
    /// was last called (infinity where none): what the trace shows per sample.
    recent: Vec<f64>,
}

/// Whether the search over one step must stop (a violation or an undecided piece was found).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flow {
    Go,
    Stop,
}

impl<'a> Certifier<'a> {
    pub fn new(
        scene: &'a Scene,
        trajectory: &'a Trajectory,
        options: CertifyOptions,
    ) -> Certifier<'a> {
        Certifier {
            scene,
            trajectory,
            bounds: scene
                .arms
                .iter()
                .map(|a| MotionBound::new(&a.robot))
                .collect(),
            options,
            links: vec![Vec::new(); scene.arms.len()],
            evaluations: 0,
            bisections: 0,
            step_evaluations: 0,
            total_evaluations: 0,
            stop: false,
            leaves: Vec::new(),
            recent: Vec::new(),
        }
    }

    /// Per channel, the smallest lower bound of the pieces recorded since the last call (the
    /// first pass, before the refinement of [`Certifier::finish`], which only raises bounds);
    /// infinity for a channel without a piece. Resets the record. Observation only: the
    /// verdict and the reported bounds do not depend on it.
    pub fn take_recent(&mut self, channels: usize) -> Vec<f64> {
        let mut out = std::mem::take(&mut self.recent);
        out.resize(channels, f64::INFINITY);
        out
    }

    /// Our FK of the planned configuration at fractional tick `tick` and its clearances.
    fn evaluate(&mut self, monitor: &mut Monitor<'_>, tick: f64, time_s: f64) -> End<'static> {
        let q = self.trajectory.configuration_at_tick(tick);
        for ((arm, qa), links) in self.scene.arms.iter().zip(&q).zip(self.links.iter_mut()) {
            links.clear();
            if let Ok(kin) = arm.robot.forward_kinematics(&arm.world_from_base, qa) {
                links.extend(kin.world_from_link);
            }
        }
        let clearances = monitor.planned_clearances(&self.links);
        self.evaluations += 1;
        self.step_evaluations += 1;
        self.total_evaluations += 1;
        end_of(
            tick,
            time_s,
            Cow::Owned(q),
            Cow::Owned(clearances),
            monitor.channels().len(),
        )
    }

    /// As [`Certifier::evaluate`] for channel `c` alone (the refinement follows one channel):
    /// the other channels' clearances are left out (infinity in `d`), so only the channel's arms
    /// are posed. Channel `c`'s clearance is the same as in a full evaluation; it counts as one
    /// evaluation too.
    fn evaluate_channel(
        &mut self,
        monitor: &mut Monitor<'_>,
        c: usize,
        tick: f64,
        time_s: f64,
    ) -> End<'static> {
        let q = self.trajectory.configuration_at_tick(tick);
        for a in monitor.channel_arms(c) {
            let (arm, links) = (&self.scene.arms[a], &mut self.links[a]);
            links.clear();
            if let Ok(kin) = arm.robot.forward_kinematics(&arm.world_from_base, &q[a]) {
                links.extend(kin.world_from_link);
            }
        }
        let clearances = StepClearances {
            channels: monitor
                .planned_channel_clearance(&self.links, c)
                .into_iter()
                .collect(),
        };
        self.evaluations += 1;
        self.step_evaluations += 1;
        self.total_evaluations += 1;
        end_of(
            tick,
            time_s,
            Cow::Owned(q),
            Cow::Owned(clearances),
            monitor.channels().len(),
        )
    }

    /// Certifies the planned motion from the sample at (`tick0`, `time0_s`), whose planned
    /// configuration is `q0` (the trajectory's at `tick0`) and planned clearances `plan0`, to
    /// the one at (`tick1`, `time1_s`) with `q1` and `plan1`. Records the
    /// certified bounds, violations and undecided pieces in `monitor`. Once one has failed, later
    /// steps are not certified any more (the verdict is FAIL; the bounds reported are those of
    /// the part before).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        monitor: &mut Monitor<'_>,
        (tick0, time0_s, q0, plan0): (f64, f64, &[Vec<f64>], &StepClearances),
        (tick1, time1_s, q1, plan1): (f64, f64, &[Vec<f64>], &StepClearances),
    ) {
        if self.stop {
            return;
        }
        self.step_evaluations = 0;
        let channels = monitor.channels().len();
        let first = end_of(
            tick0,
            time0_s,
            Cow::Borrowed(q0),
            Cow::Borrowed(plan0),
            channels,
        );
        let last = end_of(
            tick1,
            time1_s,
            Cow::Borrowed(q1),
            Cow::Borrowed(plan1),
            channels,
        );
        let required = monitor.required_m();
        for end in [&first, &last] {
            if report_below(monitor, end, required) {
                self.stop = true;
                return;
            }
        }
        // Split at the ticks strictly inside the step: each piece is one straight line.
        let mut ends = vec![first];
        let mut k = tick0.floor() + 1.0;
        while k < tick1 {
            let t = time_at(tick0, time0_s, tick1, time1_s, k);
            let e = self.evaluate(monitor, k, t);
            if report_below(monitor, &e, required) {
                self.stop = true;
                return;
            }
            ends.push(e);
            k += 1.0;
        }
        ends.push(last);
        let span = (tick0, time0_s, tick1, time1_s);
        for w in ends.windows(2) {
            if self.piece(monitor, span, &w[0], &w[1], 0) == Flow::Stop {
                self.stop = true;
                break;
            }
        }
        let (e, b) = (self.evaluations, self.bisections);
        monitor.count_certification(e, b);
        self.evaluations = 0;
        self.bisections = 0;
    }

    /// Channel `c`'s entry of [`Certifier::channel_bounds`], computed alone (same operations,
    /// same value).
    fn channel_bound(&self, monitor: &Monitor<'_>, c: usize, a: &End<'_>, b: &End<'_>) -> f64 {
        let moved = |arm: usize| self.bounds[arm].displacement(&a.q[arm], &b.q[arm]);
        match monitor.channels()[c] {
            Channel::Arms(x, y) => moved(x) + moved(y),
            Channel::Obstacle(x, _) => moved(x),
            Channel::Own(x) => monitor
                .self_pairs(x)
                .iter()
                .map(|&(i, k)| self.bounds[x].relative_displacement(i, k, &a.q[x], &b.q[x]))
                .fold(0.0, f64::max),
        }
    }

    /// Per channel: the bound `δ` on how much its clearance can change over the piece.
    fn channel_bounds(&self, monitor: &Monitor<'_>, a: &End<'_>, b: &End<'_>) -> Vec<f64> {
        let moved: Vec<f64> = self
            .bounds
            .iter()
            .enumerate()
            .map(|(arm, m)| m.displacement(&a.q[arm], &b.q[arm]))
            .collect();
        monitor
            .channels()
            .iter()
            .map(|ch| match *ch {
                Channel::Arms(x, y) => moved[x] + moved[y],
                Channel::Obstacle(x, _) => moved[x],
                Channel::Own(x) => monitor
                    .self_pairs(x)
                    .iter()
                    .map(|&(i, k)| self.bounds[x].relative_displacement(i, k, &a.q[x], &b.q[x]))
                    .fold(0.0, f64::max),
            })
            .collect()
    }

    fn piece(
        &mut self,
        monitor: &mut Monitor<'_>,
        span: (f64, f64, f64, f64),
        a: &End<'_>,
        b: &End<'_>,
        depth: u32,
    ) -> Flow {
        if b.tick <= a.tick {
            // A piece without motion (the last sample, or a plan that never moves): its
            // clearance is the exact one at its ends.
            let exact: Vec<f64> = a.d.iter().zip(&b.d).map(|(x, y)| x.min(*y)).collect();
            self.record(monitor, a, b, &exact);
            return Flow::Go;
        }
        let required = monitor.required_m();
        let delta = self.channel_bounds(monitor, a, b);
        let lower: Vec<f64> = (0..delta.len())
            .map(|c| lower_bound(a.d[c], b.d[c], delta[c]))
            .collect();
        let uncertain = lower.iter().any(|l| short_of(*l, required));
        if !uncertain {
            self.record(monitor, a, b, &lower);
            return Flow::Go;
        }
        let o = &self.options;
        if depth >= o.max_depth
            || self.step_evaluations >= o.max_step_evaluations
            || self.total_evaluations >= o.max_evaluations
        {
            self.record(monitor, a, b, &lower);
            {
                let c = (0..lower.len())
                    .filter(|c| short_of(lower[*c], required))
                    .min_by(|x, y| lower[*x].total_cmp(&lower[*y]))
                    .unwrap_or(0);
                if let Some(bound) = bound_of(a, b, c, lower[c]) {
                    monitor.uncertified(bound);
                }
                return Flow::Stop;
            }
        }
        self.bisections += 1;
        let mid_tick = 0.5 * (a.tick + b.tick);
        let (t0, s0, t1, s1) = span;
        let mid = self.evaluate(monitor, mid_tick, time_at(t0, s0, t1, s1, mid_tick));
        if report_below(monitor, &mid, required) {
            // What is known of the rest of the piece is the unrefined bound.
            self.record(monitor, a, b, &lower);
            return Flow::Stop;
        }
        if self.piece(monitor, span, a, &mid, depth + 1) == Flow::Stop {
            self.record(monitor, a, b, &lower);
            return Flow::Stop;
        }
        self.piece(monitor, span, &mid, b, depth + 1)
    }

    /// Keeps the piece's bound of every channel among that channel's lowest pieces.
    fn record(&mut self, monitor: &Monitor<'_>, a: &End<'_>, b: &End<'_>, lower: &[f64]) {
        let channels = monitor.channels().len();
        if self.leaves.len() < channels {
            self.leaves.resize(
                channels,
                ChannelLeaves {
                    kept: Vec::new(),
                    dropped_lower: f64::INFINITY,
                    least_evaluated: f64::INFINITY,
                    highest: None,
                },
            );
        }
        for (c, l) in lower.iter().enumerate() {
            if !l.is_finite() {
                continue;
            }
            let Some(near) = nearer_clearance(a, b, c) else {
                continue;
            };
            // Built only when kept: most pieces are far above a channel's lowest ones.
            let leaf = || Leaf {
                from_tick: a.tick,
                to_tick: b.tick,
                from_s: a.time_s,
                to_s: b.time_s,
                d_from: a.d[c],
                d_to: b.d[c],
                lower: *l,
                depth: 0,
                bound: bound_from(near, a, b, *l),
            };
            if self.recent.len() <= c {
                self.recent.resize(c + 1, f64::INFINITY);
            }
            self.recent[c] = self.recent[c].min(*l);
            let slot = &mut self.leaves[c];
            slot.least_evaluated = slot.least_evaluated.min(a.d[c]).min(b.d[c]);
            keep_lowest(slot, *l, leaf, self.options.keep_lowest.max(1));
        }
    }

    /// The refinement pass (see the module doc), then every channel's bound to the monitor.
    pub fn finish(mut self, monitor: &mut Monitor<'_>) {
        let leaves = std::mem::take(&mut self.leaves);
        for (c, mut slot) in leaves.into_iter().enumerate() {
            let bound = self.refine(monitor, c, &mut slot);
            if let Some(mut bound) = bound {
                // A dropped piece may hold a lower (unrefined) bound than the refined ones.
                if slot.dropped_lower < bound.lower_bound_m {
                    bound.lower_bound_m = slot.dropped_lower;
                }
                monitor.certified(bound);
            }
        }
        let (e, b) = (self.evaluations, self.bisections);
        monitor.count_certification(e, b);
    }

    /// Branch and bound on channel `c`'s kept pieces: halves the lowest until its bound is within
    /// `refine_m` of the least clearance evaluated, or a limit is reached; returns the lowest.
    fn refine(
        &mut self,
        monitor: &mut Monitor<'_>,
        c: usize,
        slot: &mut ChannelLeaves,
    ) -> Option<CertifiedBound> {
        let o = self.options;
        let mut spent = 0;
        loop {
            let lowest = slot
                .kept
                .iter()
                .enumerate()
                .min_by(|x, y| x.1.lower.total_cmp(&y.1.lower))
                .map(|(i, _)| i)?;
            let leaf = &slot.kept[lowest];
            let tight = leaf.lower >= slot.least_evaluated - o.refine_m;
            if tight
                || leaf.depth >= o.refine_depth
                || spent >= o.refine_evaluations
                || o.keep_lowest == 0
            {
                return Some(CertifiedBound {
                    lower_bound_m: leaf.lower,
                    from_tick: leaf.from_tick,
                    to_tick: leaf.to_tick,
                    from_s: leaf.from_s,
                    to_s: leaf.to_s,
                    ..leaf.bound.clone()
                });
            }
            let leaf = slot.kept.swap_remove(lowest);
            let mid_tick = 0.5 * (leaf.from_tick + leaf.to_tick);
            let mid_s = 0.5 * (leaf.from_s + leaf.to_s);
            let mid = self.evaluate_channel(monitor, c, mid_tick, mid_s);
            spent += 1;
            self.bisections += 1;
            slot.least_evaluated = slot.least_evaluated.min(mid.d[c]);
            // The piece's own ends need only their configurations (the trajectory's, exact) and
            // this channel's clearance, kept in the leaf.
            let stored = |tick: f64, time_s: f64, d: f64| {
                let mut ds = vec![f64::INFINITY; mid.d.len()];
                ds[c] = d;
                End {
                    tick,
                    time_s,
                    q: Cow::Owned(self.trajectory.configuration_at_tick(tick)),
                    d: ds,
                    clearances: Cow::Owned(StepClearances {
                        channels: Vec::new(),
                    }),
                }
            };
            let from = stored(leaf.from_tick, leaf.from_s, leaf.d_from);
            let to = stored(leaf.to_tick, leaf.to_s, leaf.d_to);
            for (a, b) in [(&from, &mid), (&mid, &to)] {
                let delta = self.channel_bound(monitor, c, a, b);
                let lower = lower_bound(a.d[c], b.d[c], delta);
                // Named after the nearer end: the midpoint's pair, or the parent's.
                let bound = if mid.d[c] <= a.d[c].min(b.d[c]) {
                    bound_of(a, b, c, lower)
                } else {
                    None
                }
                .unwrap_or_else(|| CertifiedBound {
                    lower_bound_m: lower,
                    from_tick: a.tick,
                    to_tick: b.tick,
                    from_s: a.time_s,
                    to_s: b.time_s,
                    ..leaf.bound.clone()
                });
                slot.kept.push(Leaf {
                    from_tick: a.tick,
                    to_tick: b.tick,
                    from_s: a.time_s,
                    to_s: b.time_s,
                    d_from: a.d[c],
                    d_to: b.d[c],
                    lower,
                    depth: leaf.depth + 1,
                    bound,
                });
            }
        }
    }
}

/// Adds the piece with bound `lower` (made by `leaf`) to the lowest `k` pieces of its channel;
/// the highest one beyond `k` is dropped, keeping its bound in `dropped_lower`.
///
/// The same as pushing the leaf and then removing the last of the highest bounds
/// (`max_by(total_cmp)`, `swap_remove`): when the new bound is at least the kept highest, the
/// new leaf is that last highest and goes, so it is never built; else it takes the place of the
/// kept highest.
fn keep_lowest(slot: &mut ChannelLeaves, lower: f64, leaf: impl FnOnce() -> Leaf, k: usize) {
    if slot.kept.len() < k {
        slot.kept.push(leaf());
        slot.highest = None;
        return;
    }
    let h = match slot.highest {
        Some(h) => h,
        None => highest(&slot.kept),
    };
    if lower.total_cmp(&slot.kept[h].lower).is_ge() {
        slot.dropped_lower = slot.dropped_lower.min(lower);
        slot.highest = Some(h);
    } else {
        let dropped = std::mem::replace(&mut slot.kept[h], leaf());
        slot.dropped_lower = slot.dropped_lower.min(dropped.lower);
        slot.highest = Some(highest(&slot.kept));
    }
}

/// Index of the last of the highest bounds in `kept` (non-empty), as `max_by(total_cmp)`.
fn highest(kept: &[Leaf]) -> usize {
    kept.iter()
        .enumerate()
        .max_by(|x, y| x.1.lower.total_cmp(&y.1.lower))
        .map_or(0, |(i, _)| i)
}

fn end_of<'c>(
    tick: f64,
    time_s: f64,
    q: Cow<'c, [Vec<f64>]>,
    clearances: Cow<'c, StepClearances>,
    channels: usize,
) -> End<'c> {
    let mut d = vec![f64::INFINITY; channels];
    for c in &clearances.channels {
        if let Some(slot) = d.get_mut(c.channel) {
            *slot = c.distance_m;
        }
    }
    End {
        tick,
        time_s,
        q,
        d,
        clearances,
    }
}

/// `(d_a + d_b − δ) / 2`, never above the smaller end (the ends are exact).
fn lower_bound(da: f64, db: f64, delta: f64) -> f64 {
    if !(da.is_finite() && db.is_finite()) {
        return da.min(db);
    }
    (0.5 * (da + db - delta)).min(da.min(db))
}

/// The first channel below `required` (or not a number), if any (the smallest of them).
fn below(c: &StepClearances, required: f64) -> Option<&Clearance> {
    c.channels
        .iter()
        .filter(|c| short_of(c.distance_m, required))
        .min_by(|x, y| x.distance_m.total_cmp(&y.distance_m))
}

/// Hands the smallest clearance of `end` below `required` to the monitor as a violation;
/// whether there was one.
fn report_below(monitor: &mut Monitor<'_>, end: &End<'_>, required: f64) -> bool {
    match below(&end.clearances, required) {
        Some(c) => {
            monitor.violation(TimedClearance {
                time_s: end.time_s,
                tick: end.tick,
                clearance: c.clone(),
            });
            true
        }
        None => false,
    }
}

/// Replay time of fractional tick `tick` inside a physics step, by linear interpolation between
/// the step's ends (the time is for reporting; the certificate is over ticks).
fn time_at(tick0: f64, time0_s: f64, tick1: f64, time1_s: f64, tick: f64) -> f64 {
    if tick1 > tick0 {
        time0_s + (tick - tick0) / (tick1 - tick0) * (time1_s - time0_s)
    } else {
        time0_s
    }
}

/// The bound of channel `c` over the piece `a`–`b`, named after the nearest pair at the nearer
/// end; `None` for a channel without shapes.
fn bound_of(a: &End<'_>, b: &End<'_>, c: usize, lower_bound_m: f64) -> Option<CertifiedBound> {
    if !lower_bound_m.is_finite() {
        return None;
    }
    Some(bound_from(nearer_clearance(a, b, c)?, a, b, lower_bound_m))
}

/// Channel `c`'s nearest pair at the nearer end of the piece `a`–`b` (`None` for a channel
/// without shapes).
fn nearer_clearance<'e>(a: &'e End<'_>, b: &'e End<'_>, c: usize) -> Option<&'e Clearance> {
    let near = if a.d[c] <= b.d[c] { a } else { b };
    near.clearances.channels.iter().find(|x| x.channel == c)
}

/// The bound `lower_bound_m` over the piece `a`–`b`, named after the pair `cl`.
fn bound_from(cl: &Clearance, a: &End<'_>, b: &End<'_>, lower_bound_m: f64) -> CertifiedBound {
    CertifiedBound {
        class: cl.class,
        arm_a: cl.arm_a,
        arm_b: cl.arm_b,
        lower_bound_m,
        from_tick: a.tick,
        to_tick: b.tick,
        from_s: a.time_s,
        to_s: b.time_s,
        a: cl.a.clone(),
        b: cl.b.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lower_bound_is_the_midpoint_test_capped_by_the_ends() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(close(lower_bound(0.10, 0.10, 0.04), 0.08));
        assert!(close(lower_bound(0.10, 0.02, 0.0), 0.02));
        assert!(close(lower_bound(0.03, 0.03, 0.05), 0.005));
        assert_eq!(
            lower_bound(f64::INFINITY, f64::INFINITY, 1.0),
            f64::INFINITY
        );
    }

    #[test]
    fn time_inside_a_step_is_linear_in_ticks() {
        assert_eq!(time_at(2.0, 1.0, 3.0, 2.0, 2.5), 1.5);
        assert_eq!(time_at(2.0, 1.0, 2.0, 2.0, 2.0), 1.0);
    }

    /// The lazy `keep_lowest` (leaf built only when kept, highest index cached) against the
    /// plain rule it replaced (push, then `swap_remove` the last of the highest bounds), on
    /// random bounds with many ties: the same leaves in the same order, the same dropped bound.
    #[test]
    fn lazy_keep_lowest_equals_push_then_drop_the_highest() {
        use rand::{Rng, SeedableRng};
        let leaf = |lower: f64, id: f64| Leaf {
            from_tick: id,
            to_tick: id,
            from_s: 0.0,
            to_s: 0.0,
            d_from: 0.0,
            d_to: 0.0,
            lower,
            depth: 0,
            bound: CertifiedBound {
                class: super::super::monitor::PairClass::ArmArm,
                arm_a: 0,
                arm_b: Some(1),
                lower_bound_m: lower,
                from_tick: id,
                to_tick: id,
                from_s: 0.0,
                to_s: 0.0,
                a: "a".into(),
                b: "b".into(),
            },
        };
        let empty = || ChannelLeaves {
            kept: Vec::new(),
            dropped_lower: f64::INFINITY,
            least_evaluated: f64::INFINITY,
            highest: None,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1ea7_u64);
        for case in 0..200 {
            let k = rng.random_range(1..8);
            let (mut lazy, mut plain) = (empty(), empty());
            for n in 0..60 {
                // Few distinct values, so ties with the highest are common.
                let lower = f64::from(rng.random_range(0..6u8)) * 0.01;
                keep_lowest(&mut lazy, lower, || leaf(lower, f64::from(n)), k);
                plain.kept.push(leaf(lower, f64::from(n)));
                if plain.kept.len() > k {
                    let i = plain
                        .kept
                        .iter()
                        .enumerate()
                        .max_by(|x, y| x.1.lower.total_cmp(&y.1.lower))
                        .map(|(i, _)| i)
                        .expect("non-empty");
                    let dropped = plain.kept.swap_remove(i);
                    plain.dropped_lower = plain.dropped_lower.min(dropped.lower);
                }
                let ids =
                    |s: &ChannelLeaves| s.kept.iter().map(|l| l.from_tick).collect::<Vec<_>>();
                assert_eq!(ids(&lazy), ids(&plain), "case {case} k {k} after {n}");
                assert_eq!(lazy.dropped_lower, plain.dropped_lower, "case {case}");
            }
        }
    }
}
