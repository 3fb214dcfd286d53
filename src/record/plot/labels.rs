//! What the plot marks and says in words: the required clearance, the sampled and certified
//! minima, contacts and the first failure, taken from the replay's report, and how the minima
//! are drawn and labelled in each panel. Owns the annotation texts and their placement.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::sim::{FirstFailure, VerifyReport};

use super::{Chart, DARK_RED_RGB, Frame, LABELLED_CONTACTS, Panel, PlotError, font};

/// `value_mm` with three decimals and its unit, as the text summary prints clearances.
pub(super) fn mm(value_mm: f64) -> String {
    format!("{value_mm:.3} mm")
}

fn seconds(time_s: f64) -> String {
    format!("{time_s:.4} s")
}

fn pair(a: &str, b: &str) -> String {
    format!("{a} ↔ {b}")
}

/// A labelled point of the plot.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Mark {
    /// Where it is drawn (s).
    pub time_s: f64,
    /// Where it is drawn (mm).
    pub value_mm: f64,
    /// Its label.
    pub text: String,
}

/// A labelled instant (a contact).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Event {
    /// When (s).
    pub time_s: f64,
    /// Its label.
    pub text: String,
}

/// The first failure: a vertical line at `time_s`, a point when it has a clearance value.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Failure {
    /// When (s).
    pub time_s: f64,
    /// The failing clearance or certified bound (mm), if the failure has one.
    pub value_mm: Option<f64>,
    /// Its label.
    pub text: String,
}

/// Everything the plot marks besides the series, in mm and s.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Marks {
    /// The required clearance (mm).
    pub required_mm: f64,
    /// The smallest sampled clearance over all series.
    pub minimum: Option<Mark>,
    /// The smallest certified bound, when it says something the minimum does not (another
    /// value at the printed precision, or another pair); drawn at its piece's middle.
    pub certified: Option<Mark>,
    /// Every contact event, in time order.
    pub contacts: Vec<Event>,
    /// The failure that decided the verdict.
    pub failure: Option<Failure>,
}

impl Marks {
    /// The marks of `report`; non-finite values are left out.
    pub fn new(report: &VerifyReport) -> Marks {
        let s = &report.summary;
        let minimum = s.min_clearance.as_ref().and_then(|m| {
            let value_mm = m.clearance.distance_m * 1e3;
            value_mm.is_finite().then(|| Mark {
                time_s: m.time_s,
                value_mm,
                text: format!(
                    "min {} at {}: {}",
                    mm(value_mm),
                    seconds(m.time_s),
                    pair(&m.clearance.a, &m.clearance.b)
                ),
            })
        });
        let certified = s.certified_min.as_ref().and_then(|c| {
            let value_mm = c.lower_bound_m * 1e3;
            let same = s.min_clearance.as_ref().is_some_and(|m| {
                mm(m.clearance.distance_m * 1e3) == mm(value_mm)
                    && (m.clearance.a.as_ref(), m.clearance.b.as_ref())
                        == (c.a.as_ref(), c.b.as_ref())
            });
            (value_mm.is_finite() && !same).then(|| Mark {
                time_s: 0.5 * (c.from_s + c.to_s),
                value_mm,
                text: format!(
                    "certified ≥ {} over {}–{}: {}",
                    mm(value_mm),
                    seconds(c.from_s),
                    seconds(c.to_s),
                    pair(&c.a, &c.b)
                ),
            })
        });
        let contacts = s
            .contacts
            .iter()
            .map(|c| Event {
                time_s: c.time_s,
                text: format!(
                    "contact at {}: {}, {} deep",
                    seconds(c.time_s),
                    pair(&c.a, &c.b),
                    mm(c.depth_m * 1e3)
                ),
            })
            .collect();
        Marks {
            required_mm: report.required_clearance_m * 1e3,
            minimum,
            certified,
            contacts,
            failure: s.first_failure.as_ref().map(failure),
        }
    }

    /// The marked clearances (mm), so that the axes include them.
    pub fn values_mm(&self) -> impl Iterator<Item = f64> + '_ {
        self.minimum
            .iter()
            .chain(&self.certified)
            .map(|m| m.value_mm)
            .chain(self.failure.iter().filter_map(|f| f.value_mm))
            .chain(std::iter::once(self.required_mm))
    }
}

fn failure(f: &FirstFailure) -> Failure {
    let (value_mm, what) = match f {
        FirstFailure::Contact(c) => (
            None,
            format!("contact {}, {} deep", pair(&c.a, &c.b), mm(c.depth_m * 1e3)),
        ),
        FirstFailure::Clearance { at, required_m } => (
            Some(at.clearance.distance_m * 1e3),
            format!(
                "clearance {} < required {}: {}",
                mm(at.clearance.distance_m * 1e3),
                mm(required_m * 1e3),
                pair(&at.clearance.a, &at.clearance.b)
            ),
        ),
        FirstFailure::Uncertified { bound, required_m } => (
            Some(bound.lower_bound_m * 1e3),
            format!(
                "uncertified, bound {} < required {} over {}–{}: {}",
                mm(bound.lower_bound_m * 1e3),
                mm(required_m * 1e3),
                seconds(bound.from_s),
                seconds(bound.to_s),
                pair(&bound.a, &bound.b)
            ),
        ),
        FirstFailure::ModelMismatch { residual_m, .. } => {
            (None, format!("model mismatch, residual {residual_m:.3e} m"))
        }
        FirstFailure::Tracking {
            arm,
            joint_error_rad,
            tool_error_m,
            ..
        } => (
            None,
            format!(
                "{arm} lost track: joint error {:.3}°, tool {}",
                joint_error_rad.to_degrees(),
                mm(tool_error_m * 1e3)
            ),
        ),
    };
    Failure {
        time_s: f.time_s(),
        value_mm: value_mm.filter(|v| v.is_finite()),
        text: format!("first failure at {}: {what}", seconds(f.time_s())),
    }
}

/// The two lines under the title: the verdict (with the first failure), then the numbers
/// behind it.
pub(super) fn verdict_lines(report: &VerifyReport) -> [String; 2] {
    let s = &report.summary;
    let certified = s
        .certified_min
        .as_ref()
        .map_or("none".to_string(), |c| mm(c.lower_bound_m * 1e3));
    let sampled = s
        .min_clearance
        .as_ref()
        .map_or("none".to_string(), |m| mm(m.clearance.distance_m * 1e3));
    let verdict = match &s.first_failure {
        None => "PASS".to_string(),
        Some(f) => format!("FAIL: {}", failure(f).text),
    };
    let numbers = format!(
        "certified min {certified}, sampled min {sampled}, required {}; {} contact(s); {} replay, {} samples",
        mm(report.required_clearance_m * 1e3),
        s.contacts.len(),
        report.mode.as_str(),
        s.samples
    );
    [verdict, numbers]
}

/// Width (px) a label of `text` is given for its background: 6.3 px per character, the
/// average advance of a sans-serif face at the labels' 11.3 px.
pub(super) fn text_width_px(text: &str) -> i32 {
    let chars = i32::try_from(text.chars().count()).unwrap_or(i32::MAX / 8);
    chars.saturating_mul(63) / 10
}

/// Pixel row (centre) of label `k` in the zoom panel: inside the shaded band below the
/// required line, which a passing run leaves empty, or at the top when the band is too thin.
fn label_row_px<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    frame: &Frame,
    rows: usize,
    k: usize,
) -> i32 {
    let (t, y) = (frame.time_s, frame.zoom_mm);
    let px = |v: f64| chart.backend_coord(&(t.lo, v)).1;
    let (top, bottom) = (px(y.hi), px(y.lo));
    let required = px(frame.required_mm.clamp(y.lo, y.hi));
    let rows_i = i32::try_from(rows).unwrap_or(0);
    let k = i32::try_from(k).unwrap_or(0);
    if bottom - required >= 18 * rows_i + 12 {
        required + 16 + 18 * k
    } else {
        top + 14 + 16 * i32::try_from(LABELLED_CONTACTS).unwrap_or(0) + 18 * k
    }
}

/// The sampled minimum (a black dot), the certified minimum (a triangle) and a clearance
/// failure (a dark red dot): short labels in the whole panel, full labels (time, pair, value)
/// with leader lines in the zoom panel.
pub(super) fn draw_minima<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    frame: &Frame,
    panel: Panel,
    marks: &Marks,
) -> Result<(), PlotError> {
    let y = frame.y(panel);
    let failure_mark = marks.failure.as_ref().and_then(|f| {
        f.value_mm.map(|v| Mark {
            time_s: f.time_s,
            value_mm: v,
            text: f.text.clone(),
        })
    });
    let failure_text = marks
        .failure
        .as_ref()
        .filter(|f| f.value_mm.is_none())
        .map(|f| Mark {
            time_s: f.time_s,
            value_mm: y.lo,
            text: f.text.clone(),
        });
    let items: Vec<(&Mark, Glyph)> = [
        (marks.minimum.as_ref(), Glyph::Dot),
        (marks.certified.as_ref(), Glyph::Triangle),
        (failure_mark.as_ref(), Glyph::Failure),
        (failure_text.as_ref(), Glyph::None),
    ]
    .into_iter()
    .filter_map(|(m, g)| m.map(|m| (m, g)))
    .collect();
    for (k, (mark, glyph)) in items.iter().enumerate() {
        let inside = (y.lo..=y.hi).contains(&mark.value_mm);
        let anchor = (mark.time_s, mark.value_mm.clamp(y.lo, y.hi));
        match panel {
            Panel::Zoom => {
                let row = label_row_px(chart, frame, items.len(), k);
                draw_label(chart, frame, anchor, row, &mark.text)?;
            }
            // The whole panel squashes the band: only the minimum's value, the zoom panel
            // below says the rest.
            Panel::Whole if *glyph == Glyph::Dot => {
                chart.draw_series(std::iter::once(
                    EmptyElement::at(anchor)
                        + Text::new(
                            format!("min {}", mm(mark.value_mm)),
                            (8, -8),
                            font(13.0, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
                        ),
                ))?;
            }
            Panel::Whole => {}
        }
        if inside {
            draw_glyph(chart, anchor, *glyph)?;
        }
    }
    Ok(())
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Glyph {
    Dot,
    Triangle,
    Failure,
    None,
}

fn draw_glyph<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    at: (f64, f64),
    glyph: Glyph,
) -> Result<(), PlotError> {
    match glyph {
        Glyph::Dot => chart.draw_series(std::iter::once(Circle::new(at, 4, BLACK.filled())))?,
        Glyph::Triangle => {
            chart.draw_series(std::iter::once(TriangleMarker::new(at, 6, BLACK.filled())))?
        }
        Glyph::Failure => {
            chart.draw_series(std::iter::once(Circle::new(at, 5, DARK_RED_RGB.filled())))?
        }
        Glyph::None => return Ok(()),
    };
    Ok(())
}

/// `text` on a white box at pixel row `row_px`, beside the anchor (right of it when it fits,
/// else left), with a grey leader line from the anchor to the box.
fn draw_label<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    frame: &Frame,
    anchor: (f64, f64),
    row_px: i32,
    text: &str,
) -> Result<(), PlotError> {
    let t = frame.time_s;
    let (left, right) = (
        chart.backend_coord(&(t.lo, 0.0)).0,
        chart.backend_coord(&(t.hi, 0.0)).0,
    );
    let (ax, ay) = chart.backend_coord(&anchor);
    let width = text_width_px(text);
    let start = if ax + 16 + width <= right - 4 {
        ax + 16
    } else {
        (ax - 16 - width).max(left + 4)
    };
    let (dx, dy) = (start - ax, row_px - ay);
    // The leader ends at the box's nearest point: straight down (or up) when the box is
    // under the anchor, else at its near end.
    let near_x = ax.clamp(start - 3, start + width + 3);
    let near_y = if near_x == ax {
        row_px - 9 * dy.signum()
    } else {
        row_px
    };
    chart.draw_series(std::iter::once(
        EmptyElement::at(anchor)
            + PathElement::new(
                vec![(0, 0), (near_x - ax, near_y - ay)],
                RGBColor(0x88, 0x88, 0x88).stroke_width(1),
            )
            + Rectangle::new(
                [(dx - 3, dy - 9), (dx + width + 3, dy + 9)],
                WHITE.mix(0.88).filled(),
            )
            + Text::new(
                text.to_string(),
                (dx, dy),
                font(14.0, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
            ),
    ))?;
    Ok(())
}
