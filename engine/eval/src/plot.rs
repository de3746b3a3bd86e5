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
