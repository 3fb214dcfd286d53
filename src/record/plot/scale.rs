//! The numbers behind the plot's axes: round tick steps (1, 2 or 5 × 10^k), axis ranges that
//! start and end on a tick, and the per-pixel-column decimation that bounds the drawn points
//! without losing a series' minimum or maximum. Pure arithmetic, no drawing.

/// A linear axis whose ends are multiples of its tick step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// Lower end (a multiple of `step`).
    pub lo: f64,
    /// Upper end (a multiple of `step`), greater than `lo`.
    pub hi: f64,
    /// Distance between ticks: 1, 2 or 5 × 10^k.
    pub step: f64,
}

/// The round step (1, 2 or 5 × 10^k) that cuts `span` into at most `max_ticks` intervals,
/// the smallest such; 1 for an empty or non-finite span.
pub fn round_step(span: f64, max_ticks: u32) -> f64 {
    if !(span.is_finite() && span > 0.0) || max_ticks == 0 {
        return 1.0;
    }
    let raw = span / f64::from(max_ticks);
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|step| span / step <= f64::from(max_ticks) + 1e-9)
        .unwrap_or(10.0 * decade)
}

impl Axis {
    /// The axis from `lo` to `hi` (widened to the nearest ticks) with at most `max_ticks`
    /// intervals; a degenerate or non-finite range becomes `[0, 1]`.
    pub fn covering(lo: f64, hi: f64, max_ticks: u32) -> Axis {
        let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo {
            (lo, hi)
        } else if lo.is_finite() {
            (lo, lo + 1.0)
        } else {
            (0.0, 1.0)
        };
        // Widening to whole steps can add up to two intervals; retry with a coarser step then.
        let mut step = round_step(hi - lo, max_ticks);
        loop {
            let (a, b) = ((lo / step).floor() * step, (hi / step).ceil() * step);
            if (b - a) / step <= f64::from(max_ticks) + 1e-9 || !step.is_finite() {
                return Axis { lo: a, hi: b, step };
            }
            step = round_step(step * 1.5 * f64::from(max_ticks), max_ticks);
        }
    }

    /// The tick values from `lo` to `hi`, each an exact integer multiple of `step` (no
    /// accumulated rounding: `0.1 + 0.2` never appears as `0.30000000000000004`).
    pub fn ticks(&self) -> Vec<f64> {
        let first = (self.lo / self.step).round() as i64;
        let last = (self.hi / self.step).round() as i64;
        (first..=last).map(|k| k as f64 * self.step).collect()
    }

    /// Decimals that print every tick exactly: 0 for steps ≥ 1, 1 for 0.5 or 0.2, ...
    pub fn decimals(&self) -> usize {
        let d = -self.step.log10().floor();
        if d.is_finite() && d > 0.0 {
            d as usize
        } else {
            0
        }
    }

    /// `value` as a tick label with [`Axis::decimals`] decimals (`-0` printed as `0`).
    pub fn label(&self, value: f64) -> String {
        let text = format!("{:.*}", self.decimals(), value);
        if text
            .trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            text.trim_start_matches('-').to_string()
        } else {
            text
        }
    }
}

/// `points` (time order, finite values) thinned to at most four per pixel column of a
/// `columns`-wide plot of `[t0, t1]`: each column keeps its first, lowest, highest and last
/// point, in time order, so the drawn line has the same extremes as the data.
pub fn decimate(points: &[(f64, f64)], t0: f64, t1: f64, columns: u32) -> Vec<(f64, f64)> {
    let span = t1 - t0;
    if columns == 0 || !(span.is_finite() && span > 0.0) {
        return points.to_vec();
    }
    let column = |t: f64| (((t - t0) / span) * f64::from(columns)).floor() as i64;
    let mut out = Vec::new();
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let mut end = start + 1;
        while end < points.len() && column(points[end].0) == c {
            end += 1;
        }
        let run = &points[start..end];
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in run.iter().enumerate() {
            if p.1 < run[lo].1 {
                lo = i;
            }
            if p.1 > run[hi].1 {
                hi = i;
            }
        }
        let mut keep = [0, lo, hi, run.len() - 1];
        keep.sort_unstable();
        let mut last = None;
        for i in keep {
            if last != Some(i) {
                out.push(run[i]);
                last = Some(i);
            }
        }
        start = end;
    }
    out
}

/// The parts of the polyline `points` inside `lo <= y <= hi`: segments that cross a bound
/// are cut where they cross it (linear interpolation), so nothing is drawn outside a zoomed
/// panel. Each returned run has at least two points.
pub fn clip_to_band(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| (lo..=hi).contains(&y);
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    let flush = |run: &mut Vec<(f64, f64)>, runs: &mut Vec<Vec<(f64, f64)>>| {
        if run.len() >= 2 {
            runs.push(std::mem::take(run));
        } else {
            run.clear();
        }
    };
    if let [only] = points
        && inside(only.1)
    {
        return vec![vec![*only, *only]];
    }
    for pair in points.windows(2) {
        let ((t0, y0), (t1, y1)) = (pair[0], pair[1]);
        // Parameters s in [0, 1] of the segment inside the band (Liang–Barsky in y).
        let (mut s0, mut s1) = (0.0_f64, 1.0_f64);
        let dy = y1 - y0;
        if dy == 0.0 {
            if !inside(y0) {
                flush(&mut run, &mut runs);
                continue;
            }
        } else {
            let (a, b) = ((lo - y0) / dy, (hi - y0) / dy);
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
            if s0 > s1 {
                flush(&mut run, &mut runs);
                continue;
            }
        }
        // The segment's own ends where it is not cut, so that runs join exactly.
        let at = |s: f64| match s {
            0.0 => (t0, y0),
            1.0 => (t1, y1),
            _ => (t0 + s * (t1 - t0), (y0 + s * dy).clamp(lo, hi)),
        };
        let (p, q) = (at(s0), at(s1));
        if s0 > 0.0 || run.last() != Some(&p) {
            flush(&mut run, &mut runs);
            run.push(p);
        }
        run.push(q);
        if s1 < 1.0 {
            flush(&mut run, &mut runs);
        }
    }
    flush(&mut run, &mut runs);
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn round_steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(round_step(60.0, 6), 10.0);
        assert_eq!(round_step(4.23, 8), 1.0);
        assert_eq!(round_step(0.9, 5), 0.2);
        assert_eq!(round_step(250.0, 5), 50.0);
        assert_eq!(round_step(f64::NAN, 5), 1.0);
    }

    #[test]
    fn an_axis_starts_and_ends_on_round_ticks() {
        // The paper run: 4.2312 s of motion on 8 intervals -> 0..5 s in steps of 1 s.
        let t = Axis::covering(0.0, 4.2312, 8);
        assert_eq!((t.lo, t.hi, t.step), (0.0, 5.0, 1.0));
        assert_eq!(t.ticks(), vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        // A 20 mm margin: zoom 0..60 mm in steps of 10 mm.
        let z = Axis::covering(0.0, 60.0, 6);
        assert_eq!(z.ticks(), vec![0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        assert_eq!(z.label(20.0), "20");
        // Small steps print their decimals, exactly.
        let s = Axis::covering(0.0, 0.3, 3);
        assert_eq!(s.step, 0.1);
        assert_eq!(
            s.ticks().iter().map(|v| s.label(*v)).collect::<Vec<_>>(),
            ["0.0", "0.1", "0.2", "0.3"]
        );
        // Overlap below zero and degenerate ranges.
        let n = Axis::covering(-3.2, 60.0, 8);
        assert_eq!((n.lo, n.hi, n.step), (-10.0, 60.0, 10.0));
        assert_eq!(n.label(-0.0), "0");
        assert_eq!(Axis::covering(5.0, 5.0, 4).lo, 5.0);
        assert_eq!(
            Axis::covering(f64::NAN, 1.0, 4),
            Axis::covering(0.0, 1.0, 4)
        );
    }

    /// The plot must never hide the run's minimum: a million seeded samples decimated to 800
    /// columns keep the exact minimum and maximum, at most 4 points per column, in time order.
    #[test]
    fn decimation_keeps_every_columns_extremes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = 1_000_000;
        let points: Vec<(f64, f64)> = (0..n)
            .map(|i| (f64::from(i) * 1e-5, rng.random_range(0.01..0.5)))
            .collect();
        let kept = decimate(&points, 0.0, 10.0, 800);
        assert!(kept.len() <= 4 * 800, "{} points kept", kept.len());
        let min = |p: &[(f64, f64)]| p.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let max = |p: &[(f64, f64)]| p.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(min(&kept), min(&points));
        assert_eq!(max(&kept), max(&points));
        assert!(kept.windows(2).all(|w| w[0].0 < w[1].0));
        // At most one point per column: nothing is dropped.
        let sparse: Vec<(f64, f64)> = (0..100).map(|i| (f64::from(i) * 0.1, 0.1)).collect();
        assert_eq!(decimate(&sparse, 0.0, 10.0, 800), sparse);
    }

    #[test]
    fn clipping_cuts_segments_where_they_leave_the_band() {
        // Up through the top at t = 0.5, back in at t = 2.5, below the bottom at the end.
        let line = [
            (0.0, 50.0),
            (1.0, 70.0),
            (2.0, 70.0),
            (3.0, 50.0),
            (4.0, -10.0),
        ];
        let runs = clip_to_band(&line, 0.0, 60.0);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0], vec![(0.0, 50.0), (0.5, 60.0)]);
        assert_eq!(runs[1][0], (2.5, 60.0));
        let end = *runs[1].last().unwrap();
        assert!((end.0 - (3.0 + 50.0 / 60.0)).abs() < 1e-12 && end.1 == 0.0);
        assert!(clip_to_band(&[(0.0, 80.0), (1.0, 90.0)], 0.0, 60.0).is_empty());
        assert_eq!(clip_to_band(&[(1.0, 5.0)], 0.0, 60.0).len(), 1);
    }
}
