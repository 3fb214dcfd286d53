//! How the plot tells its series apart: a fixed qualitative palette (Tableau 10 without its
//! red, which marks contacts and failures), repeated with dashed and then dotted strokes, and
//! beyond that generated golden-angle hues. Owns colours and dash patterns only.

/// Tableau 10 without red (`#d62728` is kept for contacts and failures).
const PALETTE: [(u8, u8, u8); 9] = [
    (0x1f, 0x77, 0xb4),
    (0xff, 0x7f, 0x0e),
    (0x2c, 0xa0, 0x2c),
    (0x94, 0x67, 0xbd),
    (0x8c, 0x56, 0x4b),
    (0xe3, 0x77, 0xc2),
    (0x7f, 0x7f, 0x7f),
    (0xbc, 0xbd, 0x22),
    (0x17, 0xbe, 0xcf),
];

/// How a series' line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Dash {
    /// A continuous line.
    Solid,
    /// Dashes of 8 px, gaps of 4 px.
    Dashed,
    /// Dashes of 2 px, gaps of 3 px.
    Dotted,
}

impl Dash {
    /// Dash and gap length (px), `None` for a solid line.
    pub fn pattern_px(self) -> Option<(u32, u32)> {
        match self {
            Dash::Solid => None,
            Dash::Dashed => Some((8, 4)),
            Dash::Dotted => Some((2, 3)),
        }
    }
}

/// The colour and stroke of one series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SeriesStyle {
    /// sRGB colour.
    pub rgb: (u8, u8, u8),
    /// Stroke pattern.
    pub dash: Dash,
}

/// The style of series `index` (0-based, in legend order): the palette solid, then dashed,
/// then dotted (27 styles), then solid lines in hues spaced by the golden angle, which do not
/// repeat in 8-bit colour for any count a scene can have.
pub fn series_style(index: usize) -> SeriesStyle {
    let n = PALETTE.len();
    let dash = match index / n {
        0 => Some(Dash::Solid),
        1 => Some(Dash::Dashed),
        2 => Some(Dash::Dotted),
        _ => None,
    };
    match dash {
        Some(dash) => SeriesStyle {
            rgb: PALETTE[index % n],
            dash,
        },
        None => SeriesStyle {
            rgb: golden_angle_rgb(index - 3 * n),
            dash: Dash::Solid,
        },
    }
}

/// Hue `k · 137.508°` at fixed saturation and value, with the value stepped every 8 hues
/// so that nearby hues of later rounds differ in lightness too.
fn golden_angle_rgb(k: usize) -> (u8, u8, u8) {
    let hue = (k as f64 * 137.507_764_050_037_85).rem_euclid(360.0);
    let value = [0.80, 0.60, 0.95][(k / 8) % 3];
    hsv_to_rgb(hue, 0.75, value)
}

fn hsv_to_rgb(hue_deg: f64, s: f64, v: f64) -> (u8, u8, u8) {
    let c = v * s;
    let h = hue_deg / 60.0;
    let x = c * (1.0 - (h.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let byte = |f: f64| ((f + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    (byte(r), byte(g), byte(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// A scene at the 8-arm limit has 17 series (arm-arm, and per arm obstacles and self):
    /// no two may look alike. Checked far past that too.
    #[test]
    fn no_two_series_share_a_style() {
        for count in [17, 27, 200] {
            let styles: BTreeSet<SeriesStyle> = (0..count).map(series_style).collect();
            assert_eq!(styles.len(), count, "{count} series");
        }
        // The contact red is never a series colour.
        assert!((0..200).all(|i| series_style(i).rgb != (0xd6, 0x27, 0x28)));
        assert_eq!(series_style(0).dash, Dash::Solid);
        assert_eq!(series_style(9).dash, Dash::Dashed);
        assert_eq!(series_style(9).rgb, series_style(0).rgb);
    }

    #[test]
    fn hsv_corners() {
        assert_eq!(hsv_to_rgb(0.0, 1.0, 1.0), (255, 0, 0));
        assert_eq!(hsv_to_rgb(120.0, 1.0, 1.0), (0, 255, 0));
        assert_eq!(hsv_to_rgb(240.0, 1.0, 1.0), (0, 0, 255));
        assert_eq!(hsv_to_rgb(0.0, 0.0, 0.5), (128, 128, 128));
    }
}
