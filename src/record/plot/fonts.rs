//! The plot's font and PNG encoding: `DejaVu Sans` (from the `dejavu` crate, embedded in the
//! binary) registered once as `plotters`' "sans-serif", so text is laid out and rasterised
//! the same on every machine, and the bitmap backend's RGB buffer encoded as a PNG.

use std::sync::OnceLock;

use plotters::style::{FontStyle, register_font};

use super::PlotError;

/// Registers the embedded faces once per process; later calls return the first outcome.
pub(super) fn register() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), &'static str>> = OnceLock::new();
    let outcome = REGISTERED.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| "DejaVuSans.ttf")?;
        register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
            .map_err(|_| "DejaVuSans-Bold.ttf")
    });
    outcome.map_err(|name| PlotError::Font { name })
}

/// `rgb` (`width × height` pixels, 3 bytes each, row by row) as PNG bytes. No time or text
/// chunks, so the same pixels always give the same file.
pub(super) fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    let png_err = |e: png::EncodingError| PlotError::Png {
        reason: e.to_string(),
    };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(png_err)?;
    writer.write_image_data(rgb).map_err(png_err)?;
    writer.finish().map_err(png_err)?;
    Ok(out)
}
