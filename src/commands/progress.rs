//! Progress bars on stderr: the only place they are drawn. Library code reports progress
//! through an observer (the C-space builder's `progress::Progress`, the replay's
//! `sim::ReplayObserver`); a bar draws only when asked to
//! (a terminal, no `--quiet`), only after the work has run for a second, and never fails the
//! command (stderr errors are ignored, as by `print_err`).

use std::time::{Duration, Instant};

use crate::progress::Progress;
use crate::sim::{ReplayObserver, SampleView};

use super::print_err;

/// Characters between the brackets.
const WIDTH: usize = 30;

/// Wall-clock time before a bar first appears: short work never draws one.
const DELAY: Duration = Duration::from_secs(1);

/// `\r<label> [#####     ] <percent>%  <detail>`, `filled` of [`WIDTH`] cells filled.
fn bar_line(label: &str, filled: usize, percent: &str, detail: &str) -> String {
    let filled = filled.min(WIDTH);
    format!(
        "\r{label} [{}{}] {percent}%  {detail}",
        "#".repeat(filled),
        " ".repeat(WIDTH - filled)
    )
}

/// The C-space builder's bar: `done` of `total` lattice nodes checked (no nodes counts as
/// done).
pub fn render_cspace_bar(done: u64, total: u64) -> String {
    let width = WIDTH as u64;
    let filled = (done * width)
        .checked_div(total)
        .unwrap_or(width)
        .min(width);
    let percent = (done * 100).checked_div(total).unwrap_or(100);
    bar_line(
        "C-space",
        filled as usize,
        &format!("{percent:>3}"),
        &format!("{done}/{total} nodes"),
    )
}

/// One C-space build's progress, redrawn whenever the builder reports it (every 100 ms).
pub struct CSpaceBar {
    enabled: bool,
    started: Instant,
    total: u64,
    drawn: bool,
}

impl CSpaceBar {
    /// A bar for a build that starts now; draws nothing unless `enabled`.
    pub fn new(enabled: bool) -> Self {
        CSpaceBar {
            enabled,
            started: Instant::now(),
            total: 0,
            drawn: false,
        }
    }

    /// Shows the bar full and ends its line, if one was drawn.
    pub fn finish(&mut self) {
        if self.drawn {
            print_err(&render_cspace_bar(self.total, self.total));
            print_err("\n");
        }
    }
}

impl Progress for CSpaceBar {
    fn advance(&mut self, done: u64, total: u64) {
        self.total = total;
        if !self.enabled || self.started.elapsed() < DELAY {
            return;
        }
        print_err(&render_cspace_bar(done, total));
        self.drawn = true;
    }
}

/// The replay's bar at replay time `time_s` of `total_s`.
pub fn render_replay_bar(time_s: f64, total_s: f64) -> String {
    let fraction = (time_s / total_s.max(1e-9)).clamp(0.0, 1.0);
    bar_line(
        "replay",
        (fraction * WIDTH as f64) as usize,
        &format!("{:>3.0}", fraction * 100.0),
        &format!("{time_s:.2}/{total_s:.2} s"),
    )
}

/// The replay's progress, redrawn at most every 100 ms, from the samples it observes.
pub struct ReplayBar {
    enabled: bool,
    total_s: f64,
    started: Instant,
    last_drawn: Duration,
    drawn: bool,
}

impl ReplayBar {
    /// A bar for a replay of `total_s` seconds that starts now; draws nothing unless `enabled`.
    pub fn new(enabled: bool, total_s: f64) -> Self {
        ReplayBar {
            enabled,
            total_s,
            started: Instant::now(),
            last_drawn: Duration::ZERO,
            drawn: false,
        }
    }

    /// Ends the bar's line, if one was drawn.
    pub fn finish(&mut self) {
        if self.drawn {
            print_err("\n");
        }
    }
}

impl ReplayObserver for ReplayBar {
    fn sample(&mut self, view: &SampleView<'_>) {
        let wall = self.started.elapsed();
        if self.enabled && wall > DELAY && wall - self.last_drawn > Duration::from_millis(100) {
            print_err(&render_replay_bar(view.time_s, self.total_s));
            self.last_drawn = wall;
            self.drawn = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cspace_bar_counts_nodes_in_whole_percent() {
        // 1/3 of 30 cells is 10; 33.3 % shows as 33 (integer division, never rounded up).
        assert_eq!(
            render_cspace_bar(100, 300),
            format!(
                "\rC-space [{}{}]  33%  100/300 nodes",
                "#".repeat(10),
                " ".repeat(20)
            )
        );
        assert_eq!(
            render_cspace_bar(299, 300),
            format!("\rC-space [{}{}]  99%  299/300 nodes", "#".repeat(29), " ")
        );
        assert_eq!(
            render_cspace_bar(0, 0),
            format!("\rC-space [{}] 100%  0/0 nodes", "#".repeat(30))
        );
    }

    #[test]
    fn the_replay_bar_fills_by_replay_time() {
        assert_eq!(
            render_replay_bar(1.0, 4.0),
            format!(
                "\rreplay [{}{}]  25%  1.00/4.00 s",
                "#".repeat(7),
                " ".repeat(23)
            )
        );
        assert_eq!(
            render_replay_bar(4.0, 4.0),
            format!("\rreplay [{}] 100%  4.00/4.00 s", "#".repeat(30))
        );
        // A replay of no duration: its one sample at 0 s reads 0 %, no division by zero.
        assert_eq!(
            render_replay_bar(0.0, 0.0),
            format!("\rreplay [{}]   0%  0.00/0.00 s", " ".repeat(30))
        );
    }
}
