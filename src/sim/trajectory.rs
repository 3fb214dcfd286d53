//! Plan ticks as a timed trajectory: the plan's joint-space polyline (linear between ticks, all
//! arms on one clock) with one common time scaling, so the configurations that meet in the plan
//! still meet. Owns only timing; it does not step physics or judge clearance.
//!
//! Time scaling: consecutive tick intervals whose stacked joint displacement (all arms) points
//! the same way (within 1e-6 rad of angle) form one straight segment; every other corner is a
//! direction change of the joint velocity, which no finite acceleration can do at speed, so the
//! arms come to rest there. Each segment gets a rest-to-rest trapezoidal (or triangular) profile
//! of its length whose peak rate and acceleration keep every joint of every arm within its
//! velocity limit and, where the robot file gives one, its acceleration limit. Holding ticks
//! (no joint moves) take no time.

use crate::plan::Plan;
use crate::scene::Scene;

/// `sin²` of the largest angle between two tick displacements merged into one segment.
const COLLINEAR_SIN_SQUARED: f64 = 1e-12;

/// One rest-to-rest straight segment over ticks `first..=last`.
#[derive(Debug, Clone)]
struct Segment {
    first: usize,
    last: usize,
    start_s: f64,
    /// Arc length (stacked joint space, rad) at each tick from `first`, starting at 0.
    cumulative: Vec<f64>,
    /// Peak rate (rad/s of arc length) and acceleration (rad/s²).
    peak: f64,
    accel: Option<f64>,
    duration_s: f64,
}

impl Segment {
    fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// Arc length and its rate at time `t` (s) from the segment start.
    fn progress(&self, t: f64) -> (f64, f64) {
        let l = self.length();
        let t = t.clamp(0.0, self.duration_s);
        match self.accel {
            None => ((self.peak * t).min(l), self.peak),
            Some(a) => {
                let t_acc = self.peak / a;
                if 2.0 * t_acc >= self.duration_s {
                    // Triangular: accelerate for half the time, then brake.
                    let half = 0.5 * self.duration_s;
                    if t <= half {
                        (0.5 * a * t * t, a * t)
                    } else {
                        let r = self.duration_s - t;
                        (l - 0.5 * a * r * r, a * r)
                    }
                } else if t <= t_acc {
                    (0.5 * a * t * t, a * t)
                } else if t <= self.duration_s - t_acc {
                    (0.5 * a * t_acc * t_acc + self.peak * (t - t_acc), self.peak)
                } else {
                    let r = self.duration_s - t;
                    (l - 0.5 * a * r * r, a * r)
                }
            }
        }
    }
}

/// Where every arm is at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Replay time (s) of the sample.
    pub time_s: f64,
    /// Fractional plan tick (0 ..= ticks − 1): `tick × plan.tick_duration_s` is the plan's own
    /// clock.
    pub tick: f64,
    /// `[arm][joint]` (rad).
    pub q: Vec<Vec<f64>>,
    /// `[arm][joint]` (rad/s).
    pub qdot: Vec<Vec<f64>>,
}

/// The timed plan.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// `[tick][arm][joint]`.
    ticks: Vec<Vec<Vec<f64>>>,
    segments: Vec<Segment>,
    duration_s: f64,
}

fn stacked_delta(ticks: &[Vec<Vec<f64>>], k: usize) -> Vec<f64> {
    ticks[k + 1]
        .iter()
        .zip(&ticks[k])
        .flat_map(|(b, a)| b.iter().zip(a).map(|(x, y)| x - y))
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Trajectory {
    /// The trajectory of a plan (checked against `scene` when it was made).
    pub fn new(scene: &Scene, plan: &Plan) -> Trajectory {
        let ticks: Vec<Vec<Vec<f64>>> = (0..plan.ticks())
            .map(|t| {
                plan.arms()
                    .iter()
                    .map(|a| a.joints_rad()[t].clone())
                    .collect()
            })
            .collect();
        Trajectory::from_ticks(scene, ticks)
    }

    /// The trajectory through `ticks` (`[tick][arm][joint]`, at least one tick, each with the
    /// scene's arms and joint counts), timed by the scene's joint limits.
    fn from_ticks(scene: &Scene, ticks: Vec<Vec<Vec<f64>>>) -> Trajectory {
        let n = ticks.len();
        // Per stacked joint: velocity and acceleration limits.
        let limits: Vec<(f64, Option<f64>)> = scene
            .arms
            .iter()
            .flat_map(|a| {
                a.robot
                    .joints
                    .iter()
                    .map(|j| (j.velocity_rad_s, j.acceleration_rad_s2))
            })
            .collect();

        let mut segments: Vec<Segment> = Vec::new();
        let mut k = 0;
        let mut start_s = 0.0;
        while k + 1 < n {
            let d = stacked_delta(&ticks, k);
            let len = dot(&d, &d).sqrt();
            if len == 0.0 {
                k += 1;
                continue;
            }
            let first = k;
            let mut cumulative = vec![0.0, len];
            k += 1;
            while k + 1 < n {
                let e = stacked_delta(&ticks, k);
                let (de, ee) = (dot(&d, &e), dot(&e, &e));
                let collinear = de > 0.0
                    && (len * len * ee - de * de) <= COLLINEAR_SIN_SQUARED * len * len * ee;
                if !collinear {
                    break;
                }
                let last = cumulative.last().copied().unwrap_or(0.0);
                cumulative.push(last + ee.sqrt());
                k += 1;
            }
            // Rates along the unit direction d/len.
            let mut peak = f64::INFINITY;
            let mut accel: Option<f64> = None;
            let mut unlimited_accel = false;
            for (di, (v, a)) in d.iter().zip(&limits) {
                let r = di.abs() / len;
                if r == 0.0 {
                    continue;
                }
                peak = peak.min(v / r);
                match a {
                    Some(a) => accel = Some(accel.map_or(a / r, |x: f64| x.min(a / r))),
                    None => unlimited_accel = true,
                }
            }
            let _ = unlimited_accel; // a joint without a limit constrains nothing
            let l = cumulative.last().copied().unwrap_or(0.0);
            let duration_s = match accel {
                None => l / peak,
                Some(a) => {
                    if l >= peak * peak / a {
                        l / peak + peak / a
                    } else {
                        2.0 * (l / a).sqrt()
                    }
                }
            };
            segments.push(Segment {
                first,
                last: k,
                start_s,
                cumulative,
                peak,
                accel,
                duration_s,
            });
            start_s += duration_s;
        }
        Trajectory {
            ticks,
            segments,
            duration_s: start_s,
        }
    }

    /// Duration (s) from the first to the last tick.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Number of ticks (configurations).
    pub fn tick_count(&self) -> usize {
        self.ticks.len()
    }

    /// Planned configurations at tick `k` (clamped).
    pub fn tick(&self, k: usize) -> &[Vec<f64>] {
        &self.ticks[k.min(self.ticks.len() - 1)]
    }

    /// The replay time (s) at which the plan reaches tick `k`.
    pub fn time_of_tick(&self, k: usize) -> f64 {
        for s in &self.segments {
            if k <= s.first {
                return s.start_s;
            }
            if k <= s.last {
                // Invert the profile by bisection (monotone).
                let target = s.cumulative[k - s.first];
                let (mut lo, mut hi) = (0.0, s.duration_s);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if s.progress(mid).0 < target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return s.start_s + hi;
            }
        }
        self.duration_s
    }

    /// The planned configurations at fractional tick `s` (clamped): the plan's polyline, linear
    /// between ticks. This is the interpolation every verdict is certified over.
    pub fn configuration_at_tick(&self, s: f64) -> Vec<Vec<f64>> {
        self.at_tick(s, None, 0.0).q
    }

    /// Where every arm is at `time_s` (clamped to the trajectory).
    pub fn sample(&self, time_s: f64) -> Sample {
        let t = time_s.clamp(0.0, self.duration_s);
        let last_tick = self.ticks.len() - 1;
        let idx = self
            .segments
            .partition_point(|s| s.start_s + s.duration_s < t);
        let Some(seg) = self.segments.get(idx) else {
            return self.at_tick(last_tick as f64, None, time_s);
        };
        let (u, rate) = seg.progress(t - seg.start_s);
        // Tick interval containing arc length u.
        let i = seg
            .cumulative
            .partition_point(|c| *c <= u)
            .saturating_sub(1)
            .min(seg.cumulative.len() - 2);
        let (c0, c1) = (seg.cumulative[i], seg.cumulative[i + 1]);
        let f = if c1 > c0 {
            ((u - c0) / (c1 - c0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let k = seg.first + i;
        // d q / d u along this interval is (q_{k+1} − q_k) / (c1 − c0).
        self.at_tick(k as f64 + f, Some(rate / (c1 - c0)), time_s)
    }

    /// Configuration at fractional tick `s`, with joint rates `(q_{k+1} − q_k) · tick_rate`.
    fn at_tick(&self, s: f64, tick_rate: Option<f64>, time_s: f64) -> Sample {
        let last = self.ticks.len() - 1;
        let s = s.clamp(0.0, last as f64);
        let k = (s.floor() as usize).min(last.saturating_sub(1));
        let f = if last == 0 { 0.0 } else { s - k as f64 };
        let a = &self.ticks[k];
        let b = &self.ticks[(k + 1).min(last)];
        let rate = tick_rate.unwrap_or(0.0);
        let q = a
            .iter()
            .zip(b)
            .map(|(qa, qb)| qa.iter().zip(qb).map(|(x, y)| x + (y - x) * f).collect())
            .collect();
        let qdot = a
            .iter()
            .zip(b)
            .map(|(qa, qb)| qa.iter().zip(qb).map(|(x, y)| (y - x) * rate).collect())
            .collect();
        Sample {
            time_s,
            tick: s,
            q,
            qdot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    /// Guards the time scaling: sampled densely, no joint exceeds its velocity or acceleration
    /// limit, every tick is reached, and the path passes through the planned configurations.
    #[test]
    fn time_scaling_respects_limits_and_passes_through_ticks() {
        let scene = scene();
        let s0: Vec<Vec<f64>> = scene.arms.iter().map(|a| a.start_rad.clone()).collect();
        let g: Vec<Vec<f64>> = scene.arms.iter().map(|a| a.goal_rad.clone()).collect();
        let mid: Vec<Vec<f64>> = s0
            .iter()
            .zip(&g)
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect())
            .collect();
        let mut bent = mid.clone();
        bent[0][1] += 0.05;
        // Two collinear halves (start → mid → goal), then a corner, then a hold.
        let ticks = vec![
            s0.clone(),
            mid.clone(),
            g.clone(),
            bent.clone(),
            bent.clone(),
        ];
        let tr = Trajectory::from_ticks(&scene, ticks.clone());
        assert_eq!(
            tr.segments.len(),
            2,
            "start-mid-goal is one straight segment"
        );
        for (k, t) in ticks.iter().enumerate() {
            let s = tr.sample(tr.time_of_tick(k));
            for (qa, qb) in s.q.iter().zip(t) {
                for (x, y) in qa.iter().zip(qb) {
                    assert!((x - y).abs() < 1e-9, "tick {k}: {x} vs {y}");
                }
            }
        }
        let dt = 1e-4;
        let n = (tr.duration_s() / dt) as usize;
        let mut prev_v: Option<Vec<Vec<f64>>> = None;
        for i in 0..=n {
            let s = tr.sample(i as f64 * dt);
            for (a, arm) in scene.arms.iter().enumerate() {
                for (j, joint) in arm.robot.joints.iter().enumerate() {
                    let v = s.qdot[a][j];
                    assert!(
                        v.abs() <= joint.velocity_rad_s * (1.0 + 1e-9),
                        "velocity {v}"
                    );
                    if let (Some(pv), Some(acc)) = (&prev_v, joint.acceleration_rad_s2) {
                        let acc_seen = (v - pv[a][j]).abs() / dt;
                        assert!(acc_seen <= acc * 1.01, "acceleration {acc_seen} > {acc}");
                    }
                }
            }
            prev_v = Some(s.qdot.clone());
        }
        let end = tr.sample(tr.duration_s());
        assert_eq!(end.q, bent);
    }
}
