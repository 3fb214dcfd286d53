//! `--plot FILE`: a replay's clearance histories drawn with `plotters` as one SVG that shows
//! what decided the verdict: a linear panel of the whole run above a panel zoomed on 0 to ~3×
//! the required clearance, both with the required line, the global (and certified) minimum
//! marked and labelled, contacts and the first failure marked, and a legend. Same replay, same
//! bytes. Owns the picture; the numbers come from the replay's report and histories.

pub mod diagram;
mod fonts;
mod histories;
mod labels;
mod scale;
mod style;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub use histories::{ClearanceHistories, Series};
use labels::{Marks, verdict_lines};
use scale::{Axis, clip_to_band, decimate};
use style::{Dash, SeriesStyle, series_style};

use crate::sim::VerifyReport;

/// Why the plot could not be drawn (the SVG backend writes into memory, so this is a drawing
/// library failure, not an I/O one).
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// `plotters` refused an element.
    #[error("cannot draw the clearance plot: {reason}")]
    Draw {
        /// The library's message.
        reason: String,
    },
    /// The embedded font did not parse (a broken build, never the user's input).
    #[error("the embedded font {name} is not a font the plot can use")]
    Font {
        /// Which face.
        name: &'static str,
    },
    /// The PNG encoder refused the image.
    #[error("cannot encode the clearance plot as PNG: {reason}")]
    Png {
        /// The encoder's message.
        reason: String,
    },
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw {
            reason: e.to_string(),
        }
    }
}

/// Image width (px).
pub const WIDTH: u32 = 1280;
/// Image height (px).
pub const HEIGHT: u32 = 900;
/// Title and verdict lines above the panels.
const HEADER_PX: u32 = 84;
/// The legend column right of the panels.
const LEGEND_PX: u32 = 300;
/// Each panel's height: half of what is below the header.
const PANEL_PX: u32 = (HEIGHT - HEADER_PX) / 2;
/// A panel's margins around its axes (the top one holds the panel's caption) and its label
/// areas, left of and below the plotting area.
const MARGIN_TOP: u32 = 30;
const MARGIN_RIGHT: u32 = 16;
const MARGIN_LEFT: u32 = 8;
const MARGIN_BOTTOM: u32 = 6;
const Y_LABEL_PX: u32 = 72;
const X_LABEL_PX: u32 = 46;
/// Width of a panel's plotting area (px): one decimation column per pixel.
const PLOT_WIDTH_PX: u32 = WIDTH - LEGEND_PX - MARGIN_LEFT - Y_LABEL_PX - MARGIN_RIGHT;

/// Contacts and failures.
const RED_RGB: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const DARK_RED_RGB: RGBColor = RGBColor(0x8b, 0x00, 0x00);
/// Most contact events labelled with their pair; all of them get a line.
const LABELLED_CONTACTS: usize = 4;

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Ticked, Ticked>>;

/// An [`Axis`] as a `plotters` coordinate: linear, with exactly the axis' round ticks as the
/// mesh's key points. (`plotters`' own `with_key_points` cannot label `f64` axes: its wrapper
/// loses the `f64` value formatter.)
#[derive(Debug, Clone)]
struct Ticked {
    axis: Axis,
    ticks: Vec<f64>,
}

impl Ticked {
    fn new(axis: Axis) -> Self {
        Ticked {
            axis,
            ticks: axis.ticks(),
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    /// `value` to pixels between `limit.0` (at `lo`) and `limit.1` (at `hi`), as `plotters`
    /// maps its own linear axes.
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let fraction = (value - self.axis.lo) / (self.axis.hi - self.axis.lo);
        let span = f64::from(limit.1 - limit.0);
        let offset = (span * fraction + 1e-3).floor();
        if offset.is_finite() {
            limit.0 + offset.clamp(-1e6, 1e6) as i32
        } else {
            limit.0
        }
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.axis.lo..self.axis.hi
    }
}

/// Which of the two stacked panels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Panel {
    /// The whole run on a linear axis.
    Whole,
    /// 0 to ~3× the required clearance: the band that decides pass or fail.
    Zoom,
}

/// The plot's axes: one time axis for both panels, a clearance axis (mm) per panel.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame {
    /// The required clearance (mm).
    required_mm: f64,
    time_s: Axis,
    whole_mm: Axis,
    zoom_mm: Axis,
}

impl Frame {
    fn new(series: &[Series], report: &VerifyReport, marks: &Marks) -> Frame {
        let t_end = series
            .iter()
            .filter_map(|s| s.points.last().map(|p| p.0))
            .fold(report.duration_s, f64::max);
        let values_mm = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1 * 1e3))
            .chain(marks.values_mm())
            .filter(|v| v.is_finite());
        let (lo, hi) = values_mm.fold((0.0_f64, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let required_mm = marks.required_mm;
        let zoom_hi = if required_mm > 0.0 {
            3.0 * required_mm
        } else if marks.minimum.as_ref().is_some_and(|m| m.value_mm > 0.0) {
            3.0 * marks.minimum.as_ref().map_or(1.0, |m| m.value_mm)
        } else {
            1.0
        };
        Frame {
            required_mm,
            time_s: Axis::covering(0.0, t_end, 10),
            whole_mm: Axis::covering(lo, hi.max(required_mm * 1.2).max(lo + 1.0), 8),
            // Overlaps deeper than the band is high are cut off: the whole panel shows them.
            zoom_mm: Axis::covering(lo.max(-zoom_hi).min(0.0), zoom_hi, 8),
        }
    }

    fn y(&self, panel: Panel) -> Axis {
        match panel {
            Panel::Whole => self.whole_mm,
            Panel::Zoom => self.zoom_mm,
        }
    }
}

/// The file format of the plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlotFormat {
    /// Scalable vector graphics: text stays text, the default.
    Svg,
    /// A bitmap of [`WIDTH`] × [`HEIGHT`] pixels.
    Png,
}

impl PlotFormat {
    /// PNG for a file name ending in `.png` (any case), SVG for every other name.
    pub fn for_path(path: &std::path::Path) -> PlotFormat {
        match path.extension() {
            Some(ext) if ext.eq_ignore_ascii_case("png") => PlotFormat::Png,
            _ => PlotFormat::Svg,
        }
    }
}

/// The plot in `format`: [`clearance_svg`]'s text as bytes or [`clearance_png`].
pub fn render_plot(
    format: PlotFormat,
    title: &str,
    series: &[Series],
    report: &VerifyReport,
) -> Result<Vec<u8>, PlotError> {
    match format {
        PlotFormat::Svg => clearance_svg(title, series, report).map(String::into_bytes),
        PlotFormat::Png => clearance_png(title, series, report),
    }
}

/// The SVG plot of `series` (the replay's histories, distances in m) against the replay's
/// `report`; `title` names the scene and plan.
pub fn clearance_svg(
    title: &str,
    series: &[Series],
    report: &VerifyReport,
) -> Result<String, PlotError> {
    fonts::register()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        draw_plot(&root, title, series, report)?;
        root.present()?;
    }
    Ok(svg)
}

/// [`clearance_svg`]'s picture as a PNG (RGB, 8 bits, same size in pixels), its text drawn
/// with the embedded `DejaVu Sans`.
pub fn clearance_png(
    title: &str,
    series: &[Series],
    report: &VerifyReport,
) -> Result<Vec<u8>, PlotError> {
    fonts::register()?;
    let mut rgb = vec![0u8; 3 * WIDTH as usize * HEIGHT as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        draw_plot(&root, title, series, report)?;
        root.present()?;
    }
    fonts::encode_png(&rgb, WIDTH, HEIGHT)
}

/// The whole picture on `root`, whatever the backend.
fn draw_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[Series],
    report: &VerifyReport,
) -> Result<(), PlotError> {
    let marks = Marks::new(report);
    let frame = Frame::new(series, report, &marks);
    let styles: Vec<SeriesStyle> = (0..series.len()).map(series_style).collect();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(HEADER_PX);
    draw_header(&header, title, &verdict_lines(report))?;
    let (panels, legend) = body.split_horizontally(WIDTH - LEGEND_PX);
    let (whole, zoom) = panels.split_vertically(PANEL_PX);
    for (area, panel) in [(&whole, Panel::Whole), (&zoom, Panel::Zoom)] {
        let mut chart = build_chart(area, &frame, panel, &marks)?;
        draw_required(&mut chart, &frame, panel, &marks)?;
        draw_series(&mut chart, &frame, panel, series, &styles)?;
        draw_events(&mut chart, &frame, panel, &marks)?;
        labels::draw_minima(&mut chart, &frame, panel, &marks)?;
    }
    draw_legend(&legend, series, &styles, &marks)
}

fn font(size: f64, colour: RGBColor) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&colour)
}

fn bold(size: f64) -> TextStyle<'static> {
    ("sans-serif", size, FontStyle::Bold)
        .into_font()
        .color(&BLACK)
}

fn plotters_rgb(style: SeriesStyle) -> RGBColor {
    RGBColor(style.rgb.0, style.rgb.1, style.rgb.2)
}

fn draw_header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    verdict: &[String; 2],
) -> Result<(), PlotError> {
    area.draw(&Text::new(title.to_string(), (16, 8), bold(22.0)))?;
    for (row, line) in (0..).zip(verdict) {
        area.draw(&Text::new(
            line.clone(),
            (16, 36 + 20 * row),
            font(16.0, BLACK),
        ))?;
    }
    Ok(())
}

/// The panel's axes, ticks (round values from [`Axis::ticks`]), axis labels and caption.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    frame: &Frame,
    panel: Panel,
    marks: &Marks,
) -> Result<Chart<'a, DB>, PlotError> {
    let (t, y) = (frame.time_s, frame.y(panel));
    let mut chart = ChartBuilder::on(area)
        .margin_top(MARGIN_TOP)
        .margin_right(MARGIN_RIGHT)
        .margin_left(MARGIN_LEFT)
        .margin_bottom(MARGIN_BOTTOM)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(Ticked::new(t), Ticked::new(y))?;
    let x_label = |v: &f64| t.label(*v);
    let y_label = |v: &f64| y.label(*v);
    chart
        .configure_mesh()
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd))
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .x_desc("time (s)")
        .y_desc("clearance (mm)")
        .label_style(font(14.0, BLACK))
        .axis_desc_style(font(15.0, BLACK))
        .draw()?;
    let caption = match panel {
        Panel::Whole => "whole run, linear".to_string(),
        Panel::Zoom => format!(
            "decisive band: {} to {} mm (about 3 × the required {})",
            y.label(y.lo),
            y.label(y.hi),
            labels::mm(marks.required_mm)
        ),
    };
    area.draw(&Text::new(
        caption,
        (to_i32(MARGIN_LEFT + Y_LABEL_PX), 8),
        bold(16.0),
    ))?;
    Ok(chart)
}

fn to_i32(px: u32) -> i32 {
    i32::try_from(px).unwrap_or(i32::MAX)
}

/// The failing region below the required clearance (lightly shaded) and the labelled
/// required line.
fn draw_required<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    frame: &Frame,
    panel: Panel,
    marks: &Marks,
) -> Result<(), PlotError> {
    let (t, y) = (frame.time_s, frame.y(panel));
    let required = marks.required_mm.clamp(y.lo, y.hi);
    if required > y.lo {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(t.lo, y.lo), (t.hi, required)],
            RED_RGB.mix(0.06).filled(),
        )))?;
    }
    chart.draw_series(std::iter::once(DashedPathElement::new(
        vec![(t.lo, required), (t.hi, required)],
        10,
        5,
        BLACK.stroke_width(2),
    )))?;
    chart.draw_series(std::iter::once(
        EmptyElement::at((t.hi, required))
            + Text::new(
                format!("required {}", labels::mm(marks.required_mm)),
                (-6, -4),
                font(14.0, BLACK).pos(Pos::new(HPos::Right, VPos::Bottom)),
            ),
    ))?;
    Ok(())
}

/// Every series as a line in its style: decimated to the panel's pixel columns (extremes
/// kept), split at non-finite values, and clipped to the panel's clearance range.
fn draw_series<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    frame: &Frame,
    panel: Panel,
    series: &[Series],
    styles: &[SeriesStyle],
) -> Result<(), PlotError> {
    let (t, y) = (frame.time_s, frame.y(panel));
    for (s, style) in series.iter().zip(styles) {
        let colour = plotters_rgb(*style).stroke_width(2);
        for finite_run in s.points.split(|p| !p.1.is_finite()) {
            let mm: Vec<(f64, f64)> = finite_run.iter().map(|p| (p.0, p.1 * 1e3)).collect();
            let thinned = decimate(&mm, t.lo, t.hi, PLOT_WIDTH_PX);
            for run in clip_to_band(&thinned, y.lo, y.hi) {
                match style.dash.pattern_px() {
                    None => chart.draw_series(std::iter::once(PathElement::new(run, colour)))?,
                    Some((on, off)) => chart.draw_series(std::iter::once(
                        DashedPathElement::new(run, on, off, colour),
                    ))?,
                };
            }
        }
    }
    Ok(())
}

/// A red line at every contact (one per pixel column), the first few labelled with their
/// pair, and a dark red dashed line at the first failure.
fn draw_events<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    frame: &Frame,
    panel: Panel,
    marks: &Marks,
) -> Result<(), PlotError> {
    let (t, y) = (frame.time_s, frame.y(panel));
    let column = |time_s: f64| ((time_s - t.lo) / (t.hi - t.lo) * f64::from(PLOT_WIDTH_PX)).floor();
    let mut last_column = None;
    for (i, c) in marks.contacts.iter().enumerate() {
        let col = column(c.time_s);
        if last_column != Some(col) {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(c.time_s, y.lo), (c.time_s, y.hi)],
                RED_RGB.stroke_width(2),
            )))?;
            last_column = Some(col);
        }
        if i < LABELLED_CONTACTS {
            // Right of the line, or left of it when the label would leave the panel.
            let row = i32::try_from(i).unwrap_or(0);
            let x = chart.backend_coord(&(c.time_s, y.hi)).0;
            let right = chart.backend_coord(&(t.hi, y.hi)).0;
            let (dx, h) = if x + 4 + labels::text_width_px(&c.text) <= right {
                (4, HPos::Left)
            } else {
                (-4, HPos::Right)
            };
            chart.draw_series(std::iter::once(
                EmptyElement::at((c.time_s, y.hi))
                    + Text::new(
                        c.text.clone(),
                        (dx, 4 + 16 * row),
                        font(13.0, RED_RGB).pos(Pos::new(h, VPos::Top)),
                    ),
            ))?;
        }
    }
    if let Some(f) = &marks.failure {
        chart.draw_series(std::iter::once(DashedPathElement::new(
            vec![(f.time_s, y.lo), (f.time_s, y.hi)],
            6,
            4,
            DARK_RED_RGB.stroke_width(2),
        )))?;
    }
    Ok(())
}

/// The series' styles with their names, then what the other marks mean.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[Series],
    styles: &[SeriesStyle],
    marks: &Marks,
) -> Result<(), PlotError> {
    let rows = series.len() + 5;
    let top = to_i32(MARGIN_TOP) + 24;
    let room = to_i32(HEIGHT - HEADER_PX) - top - 10;
    let step = (room / i32::try_from(rows).unwrap_or(i32::MAX).max(1)).clamp(8, 22);
    let text = |label: String, row: i32| {
        Text::new(
            label,
            (54, top + step * row),
            font(14.0, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        )
    };
    area.draw(&Text::new("legend".to_string(), (8, top - 30), bold(16.0)))?;
    let mut row = 0;
    let sample = |row: i32| vec![(8, top + step * row), (46, top + step * row)];
    for (s, style) in series.iter().zip(styles) {
        let colour = plotters_rgb(*style).stroke_width(2);
        match style.dash {
            Dash::Solid => area.draw(&PathElement::new(sample(row), colour))?,
            dash => {
                let (on, off) = dash.pattern_px().unwrap_or((8, 4));
                area.draw(&DashedPathElement::new(sample(row), on, off, colour))?;
            }
        }
        area.draw(&text(s.name.clone(), row))?;
        row += 1;
    }
    row += 1;
    let y = |row: i32| top + step * row;
    area.draw(&DashedPathElement::new(
        sample(row),
        10,
        5,
        BLACK.stroke_width(2),
    ))?;
    area.draw(&text("required clearance".into(), row))?;
    area.draw(&Circle::new((27, y(row + 1)), 4, BLACK.filled()))?;
    area.draw(&text("sampled minimum".into(), row + 1))?;
    area.draw(&TriangleMarker::new((27, y(row + 2)), 6, BLACK.filled()))?;
    area.draw(&text("certified minimum (continuous time)".into(), row + 2))?;
    area.draw(&PathElement::new(sample(row + 3), RED_RGB.stroke_width(2)))?;
    area.draw(&text(
        format!("contact ({})", marks.contacts.len()),
        row + 3,
    ))?;
    area.draw(&DashedPathElement::new(
        sample(row + 4),
        6,
        4,
        DARK_RED_RGB.stroke_width(2),
    ))?;
    area.draw(&text("first failure".into(), row + 4))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::fixtures;
    use rand::{Rng, SeedableRng};

    /// The zoom panel's plotting area in image pixels, from the layout constants alone:
    /// (left, right, top, bottom).
    fn zoom_area() -> (f64, f64, f64, f64) {
        let left = f64::from(MARGIN_LEFT + Y_LABEL_PX);
        let right = f64::from(WIDTH - LEGEND_PX - MARGIN_RIGHT);
        let top = f64::from(HEADER_PX + PANEL_PX + MARGIN_TOP);
        let bottom = f64::from(HEADER_PX + 2 * PANEL_PX - MARGIN_BOTTOM - X_LABEL_PX);
        (left, right, top, bottom)
    }

    /// Where a point lands in the zoom panel: linear maps of time and clearance onto the
    /// plotting area, written out here rather than taken from the chart.
    fn zoom_pixel(time_s: f64, value_mm: f64, t: (f64, f64), y: (f64, f64)) -> (f64, f64) {
        let (left, right, top, bottom) = zoom_area();
        (
            left + (time_s - t.0) / (t.1 - t.0) * (right - left),
            bottom - (value_mm - y.0) / (y.1 - y.0) * (bottom - top),
        )
    }

    fn attr(tag: &str, name: &str) -> Option<String> {
        let start = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        let len = tag[start..].find('"')?;
        Some(tag[start..start + len].to_string())
    }

    /// Every `<circle>`: (cx, cy, r, fill).
    fn circles(svg: &str) -> Vec<(i32, i32, i32, String)> {
        svg.split("<circle")
            .skip(1)
            .map(|tag| {
                let num = |n: &str| attr(tag, n).unwrap().parse::<i32>().unwrap();
                (num("cx"), num("cy"), num("r"), attr(tag, "fill").unwrap())
            })
            .collect()
    }

    /// Every `<polyline>`: (stroke, points).
    fn polylines(svg: &str) -> Vec<(String, Vec<(i32, i32)>)> {
        svg.split("<polyline")
            .skip(1)
            .map(|tag| {
                let points = attr(tag, "points")
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                (attr(tag, "stroke").unwrap(), points)
            })
            .collect()
    }

    /// A V-shaped arm-arm history from 60 mm down to `min_mm` at `min_s` and back, sampled
    /// every 10 ms over 2 s, and a flat 40 mm obstacle history.
    fn v_history(min_s: f64, min_mm: f64) -> Vec<Series> {
        let times: Vec<f64> = (0..=200).map(|i| f64::from(i) * 0.01).collect();
        let v = |t: f64| (min_mm + 40.0 * (t - min_s).abs()) * 1e-3;
        vec![
            Series {
                name: "arm-arm (closest pair)".into(),
                points: times.iter().map(|&t| (t, v(t))).collect(),
            },
            Series {
                name: "R1 to obstacles".into(),
                points: times.iter().map(|&t| (t, 0.04)).collect(),
            },
        ]
    }

    fn report_with_min(min_s: f64, min_mm: f64) -> VerifyReport {
        let mut r = fixtures::pass_report();
        r.summary.min_clearance = Some(fixtures::timed(min_s, min_mm * 1e-3));
        r
    }

    /// The minimum's label names time, pair and value, and its dot sits where the axis
    /// mapping puts (1.25 s, 24.5 mm) in the zoom panel (0..2 s, 0..60 mm).
    #[test]
    fn the_minimum_is_labelled_and_marked_at_its_pixel() {
        let svg = clearance_svg("t", &v_history(1.25, 24.5), &report_with_min(1.25, 24.5)).unwrap();
        assert!(
            svg.contains("min 24.500 mm at 1.2500 s: R1/tool ↔ R2/upper"),
            "the minimum's label"
        );
        let (x, y) = zoom_pixel(1.25, 24.5, (0.0, 2.0), (0.0, 60.0));
        let dots: Vec<_> = circles(&svg)
            .into_iter()
            .filter(|c| c.2 == 4 && c.3 == "#000000" && f64::from(c.1) > zoom_area().2)
            .collect();
        assert_eq!(dots.len(), 1, "one minimum dot in the zoom panel: {dots:?}");
        let (cx, cy) = (f64::from(dots[0].0), f64::from(dots[0].1));
        assert!(
            (cx - x).abs() <= 1.5 && (cy - y).abs() <= 1.5,
            "dot at ({cx}, {cy}), expected ({x:.1}, {y:.1})"
        );
        // The certified bound (25 mm, another value) is labelled too, with its piece.
        assert!(svg.contains("certified ≥ 25.000 mm over 1.0000 s–1.5000 s: R1/tool ↔ R2/upper"));
        assert!(svg.contains("required 20.000 mm"));
    }

    /// Same inputs, same bytes; and the title is the caller's.
    #[test]
    fn rendering_twice_gives_the_same_bytes() {
        let (series, report) = (v_history(0.7, 22.0), report_with_min(0.7, 22.0));
        let a = clearance_svg("scene `s`, plan p.json", &series, &report).unwrap();
        let b = clearance_svg("scene `s`, plan p.json", &series, &report).unwrap();
        assert_eq!(a, b);
        assert!(a.starts_with("<svg") && a.contains("scene `s`, plan p.json"));
    }

    fn tick_labels(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| Some(t.split_once('>')?.1.split('<').next()?.trim().to_string()))
            .collect()
    }

    /// The zoom panel spans 0 to 3× the required clearance with round ticks: 0..60 mm in
    /// 10 mm steps for 20 mm, 0..80 mm for 25 mm (75 rounded up to a tick).
    #[test]
    fn the_zoom_panel_spans_three_times_the_required_clearance() {
        let series = v_history(1.0, 30.0);
        let report = report_with_min(1.0, 30.0);
        let marks = Marks::new(&report);
        let frame = Frame::new(&series, &report, &marks);
        assert_eq!((frame.zoom_mm.lo, frame.zoom_mm.hi), (0.0, 60.0));
        assert_eq!(
            frame.zoom_mm.ticks(),
            [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
        );
        // The whole panel covers the largest value (70 mm at t = 0) on round ticks.
        assert!(frame.whole_mm.lo == 0.0 && frame.whole_mm.hi >= 70.0);
        assert_eq!(frame.whole_mm.hi % frame.whole_mm.step, 0.0);
        assert_eq!(
            (frame.time_s.lo, frame.time_s.hi, frame.time_s.step),
            (0.0, 2.0, 0.2)
        );
        let svg = clearance_svg("t", &series, &report).unwrap();
        let labels = tick_labels(&svg);
        for tick in [
            "0", "10", "20", "30", "40", "50", "60", "0.0", "0.2", "1.8", "2.0",
        ] {
            assert!(labels.iter().any(|l| l == tick), "tick label {tick}");
        }
        assert!(svg.contains("decisive band: 0 to 60 mm"));
        let mut wider = report.clone();
        wider.required_clearance_m = 0.025;
        let frame = Frame::new(&series, &wider, &Marks::new(&wider));
        assert_eq!(
            (frame.zoom_mm.lo, frame.zoom_mm.hi, frame.zoom_mm.step),
            (0.0, 80.0, 10.0)
        );
    }

    /// A contact at 1.5 s: a red vertical line at 1.5 s in both panels, its label, and the
    /// first failure named under the title.
    #[test]
    fn contacts_are_marked_at_their_times() {
        let report = fixtures::contact_report();
        let svg = clearance_svg("t", &v_history(1.0, 30.0), &report).unwrap();
        let (x, _) = zoom_pixel(1.5, 0.0, (0.0, 2.0), (0.0, 60.0));
        let red: Vec<_> = polylines(&svg)
            .into_iter()
            .filter(|(stroke, p)| stroke == "#D62728" && p[0].0 < to_i32(WIDTH - LEGEND_PX))
            .collect();
        assert_eq!(red.len(), 2, "one contact line per panel: {red:?}");
        for (_, points) in &red {
            assert_eq!(points.len(), 2);
            assert_eq!(points[0].0, points[1].0, "vertical");
            assert!(
                (f64::from(points[0].0) - x).abs() <= 1.5,
                "at 1.5 s: {points:?}"
            );
        }
        assert!(svg.contains("contact at 1.5000 s: R1/tool ↔ box, 1.000 mm deep"));
        assert!(svg.contains("FAIL: first failure at 1.5000 s: contact R1/tool ↔ box"));
        assert!(svg.contains("contact (1)"));
    }

    /// An uncertified piece fails the run: named with its bound, and marked as a point.
    #[test]
    fn the_first_failure_is_marked() {
        let report = fixtures::uncertified_report();
        let svg = clearance_svg("t", &v_history(1.0, 30.0), &report).unwrap();
        let text = "first failure at 1.0000 s: uncertified, bound 15.000 mm < required \
                    20.000 mm over 1.0000 s–1.5000 s: R1/tool ↔ R2/upper";
        assert!(svg.replace("&lt;", "<").contains(text), "{text}");
        let (x, y) = zoom_pixel(1.0, 15.0, (0.0, 2.0), (0.0, 60.0));
        assert!(
            circles(&svg).iter().any(|c| c.3 == "#8B0000"
                && (f64::from(c.0) - x).abs() <= 1.5
                && (f64::from(c.1) - y).abs() <= 1.5),
            "a failure dot at ({x:.1}, {y:.1})"
        );
    }

    /// 200 000 seeded samples between 30 and 60 mm with one sample at 21 mm: the file stays
    /// small, the drawn line reaches the true minimum's pixel, and nothing is drawn outside
    /// the zoom panel although the series leaves it.
    #[test]
    fn long_histories_are_decimated_without_losing_the_minimum() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let n = 200_000;
        let mut points: Vec<(f64, f64)> = (0..n)
            .map(|i| (f64::from(i) * 1e-5, rng.random_range(0.030..0.090)))
            .collect();
        points[123_457].1 = 0.021;
        let t_min = points[123_457].0;
        let series = vec![Series {
            name: "arm-arm (closest pair)".into(),
            points,
        }];
        let svg = clearance_svg("t", &series, &report_with_min(t_min, 21.0)).unwrap();
        assert!(svg.len() < 200_000, "{} bytes", svg.len());
        let (_, right, top, bottom) = zoom_area();
        let colour = "#1F77B4";
        let zoom_points: Vec<(i32, i32)> = polylines(&svg)
            .into_iter()
            .filter(|(stroke, _)| stroke == colour)
            .flat_map(|(_, p)| p)
            .filter(|p| f64::from(p.1) > top - 2.0 && f64::from(p.0) <= right)
            .collect();
        assert!(!zoom_points.is_empty());
        assert!(
            zoom_points
                .iter()
                .all(|p| f64::from(p.1) >= top - 1.0 && f64::from(p.1) <= bottom + 1.0),
            "clipped to the zoom panel"
        );
        let lowest = zoom_points.iter().map(|p| p.1).max().unwrap();
        let (_, y) = zoom_pixel(t_min, 21.0, (0.0, 2.0), (0.0, 60.0));
        assert!(
            (f64::from(lowest) - y).abs() <= 1.5,
            "line reaches {lowest}, minimum at {y:.1}"
        );
    }

    /// The 8-arm limit gives 17 series: each legend sample has its own colour and dash.
    #[test]
    fn many_series_are_told_apart_in_the_legend() {
        let series: Vec<Series> = (0..17)
            .map(|i| Series {
                name: format!("series {i}"),
                points: vec![(0.0, 0.03 + 0.001 * f64::from(i)), (2.0, 0.05)],
            })
            .collect();
        let svg = clearance_svg("t", &series, &fixtures::pass_report()).unwrap();
        for i in 0..17 {
            assert!(
                svg.contains(&format!("series {i}\n")),
                "legend names series {i}"
            );
        }
        let styles: std::collections::BTreeSet<SeriesStyle> =
            (0..series.len()).map(series_style).collect();
        assert_eq!(styles.len(), 17);
        // Legend samples start at x = 8 in the legend column; a dashed one is several pieces.
        let legend_x = to_i32(WIDTH - LEGEND_PX) + 8;
        let mut seen = std::collections::BTreeMap::<String, usize>::new();
        for (stroke, points) in polylines(&svg) {
            if points[0].0 == legend_x
                && !["#000000", "#D62728", "#8B0000"].contains(&stroke.as_str())
            {
                *seen.entry(stroke).or_default() += 1;
            }
        }
        assert_eq!(seen.len(), 9, "nine palette colours: {seen:?}");
        assert!(seen.values().any(|&pieces| pieces >= 2), "dashed samples");
    }

    /// Bad numbers never panic: NaN and infinite samples, no samples, a zero margin, an
    /// overlap (negative clearance) far below the band.
    #[test]
    fn odd_inputs_still_draw() {
        let series = vec![
            Series {
                name: "a".into(),
                points: vec![
                    (0.0, f64::NAN),
                    (0.5, f64::INFINITY),
                    (1.0, -0.5),
                    (1.5, 0.01),
                ],
            },
            Series {
                name: "empty".into(),
                points: Vec::new(),
            },
        ];
        let mut report = fixtures::pass_report();
        report.required_clearance_m = 0.0;
        report.summary.min_clearance = Some(fixtures::timed(1.0, -0.5));
        let svg = clearance_svg("t", &series, &report).unwrap();
        assert!(svg.contains("min -500.000 mm at 1.0000 s"));
        let frame = Frame::new(&series, &report, &Marks::new(&report));
        assert!(frame.whole_mm.lo <= -500.0);
        assert!(frame.zoom_mm.lo < 0.0 && frame.zoom_mm.hi > 0.0);
        assert!(clearance_svg("t", &[], &fixtures::pass_report()).is_ok());
    }
    /// Decodes a PNG into (width, height, RGB bytes) with the `png` crate's decoder.
    fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        rgb.truncate(info.buffer_size());
        (info.width, info.height, rgb)
    }

    /// The PNG is the same picture as the SVG: same bytes twice, the minimum's black dot and
    /// the contact's red line at the pixels the axis mapping gives.
    #[test]
    fn the_png_marks_the_minimum_and_the_contact() {
        let series = v_history(1.25, 24.5);
        let mut report = fixtures::contact_report();
        report.summary.min_clearance = Some(fixtures::timed(1.25, 0.0245));
        let png = clearance_png("t", &series, &report).unwrap();
        assert_eq!(png, clearance_png("t", &series, &report).unwrap());
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
        let (w, h, rgb) = decode_png(&png);
        assert_eq!((w, h), (WIDTH, HEIGHT));
        let pixel = |x: f64, y: f64| {
            let i = 3 * (y.round() as usize * w as usize + x.round() as usize);
            (rgb[i], rgb[i + 1], rgb[i + 2])
        };
        let (x, y) = zoom_pixel(1.25, 24.5, (0.0, 2.0), (0.0, 60.0));
        assert_eq!(
            pixel(x, y),
            (0, 0, 0),
            "the minimum's dot at ({x:.1}, {y:.1})"
        );
        // The contact line at 1.5 s, half-way down the zoom panel (no label there).
        let (x, _) = zoom_pixel(1.5, 0.0, (0.0, 2.0), (0.0, 60.0));
        let (_, _, top, bottom) = zoom_area();
        let y = 0.5 * (top + bottom);
        let reds = [x - 1.0, x, x + 1.0]
            .into_iter()
            .filter(|&x| {
                let (r, g, b) = pixel(x, y);
                r > 100 && g < 60 && b < 60
            })
            .count();
        assert!(reds >= 1, "a red line at x = {x:.1}");
    }

    #[test]
    fn the_format_follows_the_file_name() {
        use std::path::Path;
        assert_eq!(
            PlotFormat::for_path(Path::new("a/plot.png")),
            PlotFormat::Png
        );
        assert_eq!(PlotFormat::for_path(Path::new("PLOT.PNG")), PlotFormat::Png);
        assert_eq!(PlotFormat::for_path(Path::new("plot.svg")), PlotFormat::Svg);
        assert_eq!(PlotFormat::for_path(Path::new("plot")), PlotFormat::Svg);
        assert_eq!(PlotFormat::for_path(Path::new("png")), PlotFormat::Svg);
    }
}
