//! `--plot FILE`: the clearance histories of a replay as an SVG image, one polyline per pair
//! class and arm, with the required clearance drawn. Pure text, fixed decimals, so the same
//! replay gives the same bytes. The histories are gathered from the replay's samples.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::scene::Scene;
use crate::sim::{PairClass, ReplayObserver, SampleView};

/// One named series of `(time_s, distance_m)` samples.
pub struct Series {
    /// The legend text.
    pub name: String,
    /// `(time_s, distance_m)`, in time order.
    pub points: Vec<(f64, f64)>,
}

/// The `--plot` histories of a replay, gathered as a [`ReplayObserver`]: per pair class and
/// arm (`arm-arm`, `<arm> to obstacles`, `<arm> self`), the smallest distance of each sample.
pub struct ClearanceHistories<'a> {
    scene: &'a Scene,
    /// A `BTreeMap` keeps the series in a fixed (name) order.
    series: BTreeMap<String, Vec<(f64, f64)>>,
}

impl<'a> ClearanceHistories<'a> {
    /// No samples yet.
    pub fn new(scene: &'a Scene) -> Self {
        ClearanceHistories {
            scene,
            series: BTreeMap::new(),
        }
    }

    /// The series, sorted by name.
    pub fn into_series(self) -> Vec<Series> {
        self.series
            .into_iter()
            .map(|(name, points)| Series { name, points })
            .collect()
    }
}

impl ReplayObserver for ClearanceHistories<'_> {
    fn sample(&mut self, view: &SampleView<'_>) {
        let mut mins: BTreeMap<String, f64> = BTreeMap::new();
        for c in &view.clearances.channels {
            let key = match c.class {
                PairClass::ArmArm => "arm-arm".to_string(),
                PairClass::ArmObstacle => format!("{} to obstacles", self.scene.arms[c.arm_a].name),
                PairClass::ArmSelf => format!("{} self", self.scene.arms[c.arm_a].name),
            };
            let e = mins.entry(key).or_insert(f64::INFINITY);
            *e = e.min(c.distance_m);
        }
        for (k, d) in mins {
            self.series.entry(k).or_default().push((view.time_s, d));
        }
    }
}

const COLOURS: [&str; 6] = [
    "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf",
];

/// An SVG plot of `series` (distances in mm on the y axis, time in s on the x axis) with a
/// dashed line at `required_m`.
pub fn clearance_svg(title: &str, series: &[Series], required_m: f64) -> String {
    let (w, h) = (960.0, 480.0);
    let (left, right, top, bottom) = (70.0, 220.0, 40.0, 50.0);
    let t_max = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(0.0_f64, f64::max)
        .max(1e-9);
    let finite = |d: f64| d.is_finite().then_some(d * 1e3);
    let d_values: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().filter_map(|p| finite(p.1)))
        .collect();
    let d_max = d_values.iter().copied().fold(required_m * 1e3, f64::max) * 1.05;
    let d_min = d_values.iter().copied().fold(0.0_f64, f64::min);
    let x = |t: f64| left + (t / t_max) * (w - left - right);
    let y =
        |d_mm: f64| top + (1.0 - (d_mm - d_min) / (d_max - d_min).max(1e-9)) * (h - top - bottom);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{left}" y="24" font-size="15">{}</text>"#,
        escape(title)
    );
    // Axes and ticks.
    let (x0, x1, y0, y1) = (left, w - right, top, h - bottom);
    let _ = writeln!(
        out,
        r#"<path d="M{x0:.1},{y0:.1} L{x0:.1},{y1:.1} L{x1:.1},{y1:.1}" stroke="black" fill="none"/>"#
    );
    for k in 0..=5 {
        let t = t_max * f64::from(k) / 5.0;
        let d = d_min + (d_max - d_min) * f64::from(k) / 5.0;
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{t:.2}</text>"#,
            x(t),
            y1 + 18.0
        );
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{d:.0}</text>"#,
            x0 - 6.0,
            y(d) + 4.0
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">time (s)</text>"#,
        (x0 + x1) / 2.0,
        h - 12.0
    );
    let _ = writeln!(
        out,
        r#"<text x="18" y="{:.1}" transform="rotate(-90 18 {:.1})" text-anchor="middle">clearance (mm)</text>"#,
        (y0 + y1) / 2.0,
        (y0 + y1) / 2.0
    );
    // The required clearance.
    let yr = y(required_m * 1e3);
    let _ = writeln!(
        out,
        r##"<path d="M{x0:.1},{yr:.1} L{x1:.1},{yr:.1}" stroke="#d62728" stroke-dasharray="6,4" fill="none"/>"##
    );
    let _ = writeln!(
        out,
        r##"<text x="{:.1}" y="{:.1}" fill="#d62728">required {:.1} mm</text>"##,
        x1 + 8.0,
        yr + 4.0,
        required_m * 1e3
    );
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let mut d = String::new();
        for (t, dist) in &s.points {
            if let Some(mm) = finite(*dist) {
                let _ = write!(
                    d,
                    "{}{:.1},{:.1}",
                    if d.is_empty() { "M" } else { " L" },
                    x(*t),
                    y(mm)
                );
            }
        }
        let _ = writeln!(
            out,
            r#"<path d="{d}" stroke="{colour}" stroke-width="1.5" fill="none"><title>{}</title></path>"#,
            escape(&s.name)
        );
        let ly = top + 20.0 * i as f64 + 10.0;
        let _ = writeln!(
            out,
            r#"<path d="M{:.1},{ly:.1} L{:.1},{ly:.1}" stroke="{colour}" stroke-width="3"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            x1 + 8.0,
            x1 + 28.0,
            x1 + 34.0,
            ly + 4.0,
            escape(&s.name)
        );
    }
    out.push_str("</svg>\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_polyline_per_series_and_the_required_line() {
        let series = vec![
            Series {
                name: "arm-arm".into(),
                points: vec![(0.0, 0.5), (1.0, 0.03), (2.0, 0.4)],
            },
            Series {
                name: "R1 obstacles".into(),
                points: vec![(0.0, 0.2), (2.0, f64::INFINITY)],
            },
        ];
        let svg = clearance_svg("t", &series, 0.02);
        assert!(svg.starts_with("<svg"));
        assert_eq!(svg.matches("<title>").count(), 2);
        assert!(svg.contains("required 20.0 mm"));
        assert!(svg.contains("stroke-dasharray"));
        assert_eq!(svg, clearance_svg("t", &series, 0.02));
    }
}
