//! PNG charts for people: the font every chart uses and small helpers around plotters.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded DejaVu Sans font as plotters' "sans-serif" (once per process), so
/// charts need no system fonts.
pub fn init_fonts() {
    REGISTER.call_once(|| {
        // The bundled font is known to be valid; a failure would only lose text labels.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| ());
    });
}

/// A chart could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing failed.
    #[error("drawing chart {path}: {message}")]
    Draw {
        /// Output file.
        path: String,
        /// What plotters said.
        message: String,
    },
    /// Writing failed.
    #[error("writing chart {path}: {source}")]
    Io {
        /// Output file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// The charts' colours, one a method (a report keeps each known method in its own slot; see
/// `report::colour_slot`), then they repeat.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(230, 97, 1),
    RGBColor(94, 60, 153),
    RGBColor(253, 184, 99),
    RGBColor(178, 171, 210),
    RGBColor(27, 158, 119),
    RGBColor(102, 102, 102),
    RGBColor(231, 41, 138),
    RGBColor(102, 166, 30),
    RGBColor(31, 120, 180),
    RGBColor(166, 118, 29),
];

/// Draws into an RGB canvas of `width` x `height` with `draw`, then writes it as PNG.
pub fn render_png<F>(path: &Path, width: u32, height: u32, draw: F) -> Result<(), PlotError>
where
    F: FnOnce(DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), Box<dyn std::error::Error + '_>>,
{
    init_fonts();
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        draw(root).map_err(|e| PlotError::Draw { path: path.display().to_string(), message: e.to_string() })?;
    }
    l2d2_core::files::write_png_rgb(path, width, height, &buf)
        .map_err(|source| PlotError::Io { path: path.display().to_string(), source })
}
