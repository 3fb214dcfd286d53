//! The coordination-diagram picture (`plan --diagram`): for two arms' paths, arm A's tick index
//! across and arm B's up; blocked cells (the two arms' motions over that pair of steps may come
//! closer than the margin), deadlock cells (the goal cannot be reached from them), cells the
//! scheduler never evaluated, the chosen schedule and the straight "both move at once"
//! diagonal. Owns the drawing only; the diagram itself is the scheduler's (`coordination`).

use plotters::prelude::*;

use super::{PlotError, fonts};

/// Largest number of cells drawn per axis; a larger diagram is binned, a bin drawn blocked
/// (deadlock, unevaluated) when any of its cells is, so the picture never hides a blocked cell.
pub const MAX_BINS: usize = 600;

/// Image size (px).
const SIZE: (u32, u32) = (900, 900);

/// What the picture shows of one diagram. Cells are row-major: cell (i, j), arm A's segment
/// i and arm B's segment j, is at `j * cols + i`.
#[derive(Debug, Clone, Copy)]
pub struct DiagramView<'a> {
    /// The title (scene, arms, strategy).
    pub title: &'a str,
    /// Arm A's name (the horizontal axis).
    pub arm_a: &'a str,
    /// Arm B's name (the vertical axis).
    pub arm_b: &'a str,
    /// Cells across: arm A's path length in ticks.
    pub cols: usize,
    /// Cells up: arm B's path length in ticks.
    pub rows: usize,
    /// Blocked cells.
    pub blocked: &'a [bool],
    /// Deadlock cells (free, but no monotone way to the goal corner).
    pub deadlock: &'a [bool],
    /// Cells the scheduler evaluated (an empty slice: every cell was).
    pub evaluated: &'a [bool],
    /// The schedule: (arm A's index, arm B's index) per global tick, from (0, 0).
    pub schedule: &'a [(usize, usize)],
}

/// Why a diagram cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum DiagramError {
    /// A cell vector does not have `cols × rows` entries.
    #[error("the diagram's {field} has {found} cells, expected {cols} x {rows}")]
    Shape {
        /// Which vector.
        field: &'static str,
        /// Its length.
        found: usize,
        /// Columns.
        cols: usize,
        /// Rows.
        rows: usize,
    },
    /// The drawing library failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// One axis binned: `cells` cells in `bins` bins of `per` cells (the last may hold fewer).
#[derive(Debug, Clone, Copy)]
struct Bins {
    cells: usize,
    per: usize,
}

impl Bins {
    fn new(cells: usize) -> Self {
        Bins {
            cells,
            per: cells.div_ceil(MAX_BINS).max(1),
        }
    }
    fn count(self) -> usize {
        self.cells.div_ceil(self.per)
    }
    /// The cell range (start, end) of bin `b`.
    fn cells_of(self, b: usize) -> (usize, usize) {
        (b * self.per, ((b + 1) * self.per).min(self.cells))
    }
}

/// Per bin: 0 free, 1 unevaluated, 2 deadlock, 3 blocked (the worst cell of the bin wins).
fn binned(view: &DiagramView<'_>, bx: Bins, by: Bins) -> Vec<u8> {
    let mut out = vec![0u8; bx.count() * by.count()];
    for j in 0..view.rows {
        for i in 0..view.cols {
            let k = j * view.cols + i;
            let class = if view.blocked[k] {
                3
            } else if view.deadlock[k] {
                2
            } else if !view.evaluated.is_empty() && !view.evaluated[k] {
                1
            } else {
                0
            };
            let b = (j / by.per) * bx.count() + i / bx.per;
            out[b] = out[b].max(class);
        }
    }
    out
}

/// The straight schedule: both arms move from the first tick, the shorter one then holds.
fn diagonal(cols: usize, rows: usize) -> Vec<(f64, f64)> {
    let m = cols.min(rows).saturating_sub(1);
    let mut pts = vec![(0.0, 0.0), (m as f64, m as f64)];
    pts.push((cols.saturating_sub(1) as f64, rows.saturating_sub(1) as f64));
    pts
}

/// The SVG picture of `view`.
pub fn diagram_svg(view: &DiagramView<'_>) -> Result<String, DiagramError> {
    let n = view.cols * view.rows;
    for (field, v, may_be_empty) in [
        ("blocked", view.blocked, false),
        ("deadlock", view.deadlock, false),
        ("evaluated", view.evaluated, true),
    ] {
        if v.len() != n && !(may_be_empty && v.is_empty()) {
            return Err(DiagramError::Shape {
                field,
                found: v.len(),
                cols: view.cols,
                rows: view.rows,
            });
        }
    }
    fonts::register()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(&root, view).map_err(DiagramError::Plot)?;
        root.present().map_err(|e| DiagramError::Plot(e.into()))?;
    }
    Ok(svg)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    view: &DiagramView<'_>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (bx, by) = (Bins::new(view.cols.max(1)), Bins::new(view.rows.max(1)));
    let (w, h) = (view.cols.max(1) as f64, view.rows.max(1) as f64);
    let mut chart = ChartBuilder::on(root)
        .caption(view.title, ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..w, 0.0..h)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(format!("{} tick (its path index)", view.arm_a))
        .y_desc(format!("{} tick (its path index)", view.arm_b))
        .label_style(("sans-serif", 13))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;
    let colours = [
        None,
        Some(RGBColor(0xe8, 0xe8, 0xe8)),
        Some(RGBColor(0xff, 0xbb, 0x55)),
        Some(RGBColor(0xd6, 0x27, 0x28)),
    ];
    let classes = binned(view, bx, by);
    for yb in 0..by.count() {
        let (y0, y1) = by.cells_of(yb);
        // Runs of equal class along the row: one rectangle per run keeps the file small.
        let mut xb = 0;
        while xb < bx.count() {
            let class = classes[yb * bx.count() + xb];
            let start = xb;
            while xb < bx.count() && classes[yb * bx.count() + xb] == class {
                xb += 1;
            }
            if let Some(colour) = colours[usize::from(class)] {
                let (x0, _) = bx.cells_of(start);
                let (_, x1) = bx.cells_of(xb - 1);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0 as f64, y0 as f64), (x1 as f64, y1 as f64)],
                    colour.filled(),
                )))?;
            }
        }
    }
    let blue = RGBColor(0x1f, 0x77, 0xb4);
    chart
        .draw_series(std::iter::once(PathElement::new(
            diagonal(view.cols, view.rows),
            ShapeStyle::from(&RGBColor(0x7f, 0x7f, 0x7f)).stroke_width(1),
        )))?
        .label("both move at once (no waiting)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RGBColor(0x7f, 0x7f, 0x7f)));
    chart
        .draw_series(std::iter::once(PathElement::new(
            view.schedule
                .iter()
                .map(|&(i, j)| (i as f64, j as f64))
                .collect::<Vec<_>>(),
            ShapeStyle::from(&blue).stroke_width(3),
        )))?
        .label("schedule (horizontal: B waits, vertical: A waits)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], blue.stroke_width(3)));
    let lazily = view.evaluated.iter().any(|e| !e);
    for (label, colour, shown) in [
        ("blocked", colours[3], true),
        ("deadlock", colours[2], true),
        ("not evaluated", colours[1], lazily),
    ] {
        let (Some(c), true) = (colour, shown) else {
            continue;
        };
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], c.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view<'a>(
        cols: usize,
        rows: usize,
        blocked: &'a [bool],
        deadlock: &'a [bool],
        schedule: &'a [(usize, usize)],
    ) -> DiagramView<'a> {
        DiagramView {
            title: "diagram",
            arm_a: "R1",
            arm_b: "R2",
            cols,
            rows,
            blocked,
            deadlock,
            evaluated: &[],
            schedule,
        }
    }

    /// A 4 × 3 diagram with one blocked cell and one deadlock cell: one filled rectangle in the
    /// blocked red and one in the deadlock orange (plus their legend swatches), and the
    /// schedule drawn.
    #[test]
    fn blocked_and_deadlock_cells_are_drawn_in_their_colours() {
        let mut blocked = vec![false; 12];
        blocked[4 + 1] = true; // cell (1, 1)
        let mut deadlock = vec![false; 12];
        deadlock[4] = true; // cell (0, 1)
        let schedule = [(0, 0), (1, 0), (2, 0), (3, 1), (3, 2)];
        let svg = diagram_svg(&view(4, 3, &blocked, &deadlock, &schedule)).unwrap();
        // Each colour: the cell and its legend swatch.
        assert_eq!(svg.matches("#D62728").count(), 2, "{svg}");
        assert_eq!(svg.matches("#FFBB55").count(), 2);
        assert!(svg.contains("R1 tick") && svg.contains("R2 tick"));
        assert!(svg.contains("schedule"));
        // Deterministic.
        assert_eq!(
            svg,
            diagram_svg(&view(4, 3, &blocked, &deadlock, &schedule)).unwrap()
        );
    }

    /// A free row run is one rectangle, however many cells it spans; a large diagram is binned
    /// to at most `MAX_BINS` per axis and a single blocked cell survives the binning.
    #[test]
    fn runs_merge_and_binning_keeps_a_lone_blocked_cell() {
        let (cols, rows) = (5000, 3000);
        let mut blocked = vec![false; cols * rows];
        blocked[1234 * cols + 4321] = true;
        let deadlock = vec![false; cols * rows];
        let v = view(cols, rows, &blocked, &deadlock, &[]);
        let (bx, by) = (Bins::new(cols), Bins::new(rows));
        assert!(bx.count() <= MAX_BINS && by.count() <= MAX_BINS);
        let classes = binned(&v, bx, by);
        assert_eq!(classes.iter().filter(|c| **c == 3).count(), 1);
        let svg = diagram_svg(&v).unwrap();
        assert_eq!(svg.matches("#D62728").count(), 2);
        assert!(svg.len() < 200_000, "{} bytes", svg.len());
    }

    #[test]
    fn a_cell_vector_of_the_wrong_length_is_an_error() {
        let schedule = [(0, 0)];
        let err = diagram_svg(&view(2, 2, &[false; 3], &[false; 4], &schedule)).unwrap_err();
        assert!(err.to_string().contains("blocked has 3 cells"), "{err}");
    }

    #[test]
    fn the_diagonal_runs_both_arms_then_the_longer_alone() {
        assert_eq!(diagonal(5, 3), vec![(0.0, 0.0), (2.0, 2.0), (4.0, 2.0)]);
    }
}
