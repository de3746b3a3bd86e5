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

/// Writes `text` into an RGB buffer of `width` x `height` at (`x`, `y`) (its top left), in
/// black on a white box, `size` pixels high: labels on pictures that are not charts (a film
/// strip's time stamps).
pub fn label_rgb(rgb: &mut [u8], width: u32, height: u32, x: i32, y: i32, size: u32, text: &str) {
    init_fonts();
    let root = BitMapBackend::with_buffer(rgb, (width, height)).into_drawing_area();
    let style = ("sans-serif", size as f64).into_font().color(&BLACK);
    let (w, h) = root.estimate_text_size(text, &style).unwrap_or((size * text.len() as u32 / 2, size));
    let pad = (size / 4).max(2) as i32;
    // Drawing into a buffer of the right size cannot fail; a failure would only lose the label.
    let _ = root.draw(&Rectangle::new(
        [(x, y), (x + w as i32 + 2 * pad, y + h as i32 + 2 * pad)],
        RGBColor(255, 255, 255).mix(0.85).filled(),
    ));
    let _ = root.draw_text(text, &style, (x + pad, y + pad));
    let _ = root.present();
}
