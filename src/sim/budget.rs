//! The work and memory a replay will take, estimated from the time-scaled plan before the
//! Rapier world is built: physics steps against `--max-steps`, and what is held in memory per
//! sample (the MCAP trace, the `--plot` histories) against `--max-trace-mb`. Floating point
//! throughout, so `--dt 1e-300` is a large number and not an overflow. It does not step.

use crate::scene::Scene;

use super::SimError;

/// Default of `--max-steps`. At the measured 22 µs (kinematic) and 58 µs (servo) per step on
/// this 2-core machine, about 11 s and 30 s of replay; the paper plan needs 1087 steps at the
/// default 240 Hz (460 times fewer).
pub const DEFAULT_MAX_STEPS: u64 = 500_000;

/// Default of `--max-trace-mb`: the MCAP trace and plot histories held in memory (MB).
pub const DEFAULT_MAX_TRACE_MB: u64 = 1024;

/// Upper estimate of the trace's memory per sample for each link frame (`/tf`) and each
/// monitor channel: the trace holds every sample's encoded messages (link frames, the nearest
/// marker, joints, one clearance row per class) until the replay ends, then the compressed file.
/// Measured as the peak RSS over a replay without a trace for the paper plan at `--dt 1e-4`
/// (42 314 samples of 14 link frames and 9 channels): 3.6 kB per sample with `--tf-hz 0`, 157
/// bytes per item (1.8 kB per sample at the default 30 Hz); the estimate is 1.6 times that.
pub const TRACE_BYTES_PER_ITEM: u64 = 256;

/// Upper estimate of the plot histories' bytes per sample and series: a `(time, distance)`
/// pair (16 bytes), twice for a vector's growth.
pub const PLOT_BYTES_PER_POINT: u64 = 32;

/// What a replay of `duration_s` at `dt_s` will take, before it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayEstimate {
    /// Plan duration (s).
    pub duration_s: f64,
    /// Physics time step (s).
    pub dt_s: f64,
    /// Physics steps without subdivision: `ceil(duration / dt) + 1` (the final sample at rest).
    pub steps: f64,
    /// Bytes of the in-memory MCAP trace.
    pub trace_bytes: f64,
    /// Bytes of the `--plot` clearance histories.
    pub plot_bytes: f64,
}

impl ReplayEstimate {
    /// The estimate for replaying `scene` for `duration_s` at `dt_s`.
    pub fn new(scene: &Scene, duration_s: f64, dt_s: f64) -> ReplayEstimate {
        let n = scene.arms.len() as f64;
        let links: f64 = scene.arms.iter().map(|a| (a.robot.dof() + 1) as f64).sum();
        // Monitor channels: every pair of arms, every arm with every obstacle, every arm itself.
        let channels = n * (n - 1.0) / 2.0 + n * scene.obstacles.len() as f64 + n;
        // Plot series: arm–arm, and per arm its obstacles and itself.
        let series = 1.0 + 2.0 * n;
        let steps = (duration_s / dt_s).ceil() + 1.0;
        ReplayEstimate {
            duration_s,
            dt_s,
            steps,
            trace_bytes: steps * (links + channels) * TRACE_BYTES_PER_ITEM as f64,
            plot_bytes: steps * series * PLOT_BYTES_PER_POINT as f64,
        }
    }

    /// The most samples whose records (the trace if `trace`, the histories if `plot`) fit in
    /// `max_mb` megabytes: the in-loop cap on physics steps, since subdivision adds samples the
    /// estimate does not count.
    pub fn record_step_limit(&self, trace: bool, plot: bool, max_mb: u64) -> Option<u64> {
        let bytes =
            if trace { self.trace_bytes } else { 0.0 } + if plot { self.plot_bytes } else { 0.0 };
        if bytes <= 0.0 || self.steps.is_nan() || self.steps <= 0.0 {
            return None;
        }
        let per_sample = bytes / self.steps;
        Some((max_mb as f64 * 1e6 / per_sample).floor().max(1.0) as u64)
    }

    /// Refuses a replay of more nominal steps than `max_steps`.
    pub fn check_steps(&self, max_steps: u64) -> Result<(), SimError> {
        if self.steps.is_nan() || self.steps > max_steps as f64 {
            return Err(SimError::TooManySteps {
                steps: self.steps,
                duration_s: self.duration_s,
                dt_s: self.dt_s,
                limit: max_steps,
            });
        }
        Ok(())
    }

    /// Refuses a replay whose in-memory records (the trace if `trace`, the histories if `plot`)
    /// would exceed `max_mb` megabytes.
    pub fn check_records(&self, trace: bool, plot: bool, max_mb: u64) -> Result<(), SimError> {
        let bytes =
            if trace { self.trace_bytes } else { 0.0 } + if plot { self.plot_bytes } else { 0.0 };
        if bytes.is_nan() || bytes > max_mb as f64 * 1e6 {
            return Err(SimError::RecordsTooLarge {
                bytes,
                steps: self.steps,
                limit_mb: max_mb,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_scene() -> Scene {
        crate::scene::test_support::paper_scene()
    }

    /// The case: `--dt 1e-7` on the 4.23 s paper plan is 42 M steps, refused with the
    /// estimate, the limit and the flag; the default step passes.
    #[test]
    fn tiny_dt_is_refused_with_the_estimate() {
        let scene = paper_scene();
        let e = ReplayEstimate::new(&scene, 4.23, 1e-7);
        assert!(
            (42_300_001.0..=42_300_002.0).contains(&e.steps),
            "{}",
            e.steps
        );
        let err = e.check_steps(DEFAULT_MAX_STEPS).expect_err("42 M steps");
        let text = err.to_string();
        assert!(text.contains("42 300 00"), "{text}");
        assert!(text.contains("--max-steps"), "{text}");
        assert!(text.contains("500 000"), "{text}");
        let e = ReplayEstimate::new(&scene, 4.23, crate::sim::DEFAULT_DT_S);
        e.check_steps(DEFAULT_MAX_STEPS).expect("1017 steps");
        assert!(e.check_steps(1000).is_err());
        // A subnormal step overflows to infinitely many steps, still refused.
        let e = ReplayEstimate::new(&scene, 4.23, 5e-324);
        assert!(e.steps.is_infinite());
        assert!(e.check_steps(u64::MAX).is_err());
    }

    /// The paper trace measured 3.6 kB of memory per sample with every link frame written
    /// (`--tf-hz 0`, see [`TRACE_BYTES_PER_ITEM`]): the estimate must not be below it, and a
    /// trace within the step limit can still be refused for its memory.
    #[test]
    fn trace_estimate_is_an_upper_bound_and_refused_above_the_limit() {
        let scene = paper_scene();
        let e = ReplayEstimate::new(&scene, 1086.0 / 240.0, 1.0 / 240.0);
        let per_sample = e.trace_bytes / e.steps;
        assert!(per_sample >= 3.6e3, "{per_sample}");
        assert!(per_sample <= 3.0 * 3.6e3, "{per_sample}");
        let long = ReplayEstimate::new(&scene, 1800.0, 1.0 / 240.0);
        long.check_steps(DEFAULT_MAX_STEPS).expect("432 001 steps");
        let err = long
            .check_records(true, false, DEFAULT_MAX_TRACE_MB)
            .expect_err("2.5 GB of trace");
        assert!(err.to_string().contains("--max-trace-mb"), "{err}");
        long.check_records(false, true, DEFAULT_MAX_TRACE_MB)
            .expect("plot histories alone are small");
    }
}
