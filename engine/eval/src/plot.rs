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

/// One path of a [`path_views`] chart: TCP positions (m) drawn as a line.
pub struct PathLine<'a> {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub colour: RGBColor,
    /// Line width, px.
    pub width: u32,
    /// The positions, in order.
    pub points: &'a [[f64; 3]],
}

impl<'a> PathLine<'a> {
    /// A line of `points` in `colour`, `width` px wide, labelled `label`.
    pub fn new(label: impl Into<String>, colour: RGBColor, width: u32, points: &'a [[f64; 3]]) -> Self {
        Self { label: label.into(), colour, width, points }
    }
}

/// One row of a [`path_views`] chart: a title (the scene) and its paths.
pub struct PathRow<'a> {
    /// Title, before ": from above" / ": from the side".
    pub title: String,
    /// Paths, drawn in order (the last on top).
    pub lines: Vec<PathLine<'a>>,
}

/// Paths in 3D seen from above (x, y) and from the side (y, z), one row of two panels a
/// [`PathRow`], both axes of a panel fitted to that row's paths.
pub fn path_views(path: &Path, rows: &[PathRow<'_>]) -> Result<(), PlotError> {
    let count = rows.len().max(1);
    render_png(path, 960, 320 * count as u32, |root| {
        root.fill(&WHITE)?;
        let panels = root.split_evenly((count, 2));
        for (k, row) in rows.iter().enumerate() {
            let range = |i: usize| {
                let values = row.lines.iter().flat_map(|l| l.points.iter().map(move |p| p[i]));
                let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
                // An empty row still gets an axis.
                let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
                let pad = ((hi - lo) * 0.1).max(0.02);
                (lo - pad)..(hi + pad)
            };
            for (view, (a, b, names)) in
                [(0, 1, ("x (m)", "y (m)")), (1, 2, ("y (m)", "z (m)"))].into_iter().enumerate()
            {
                let title = format!("{}: {}", row.title, if view == 0 { "from above" } else { "from the side" });
                let mut chart = ChartBuilder::on(&panels[k * 2 + view])
                    .caption(title, ("sans-serif", 16))
                    .margin(10)
                    .x_label_area_size(32)
                    .y_label_area_size(48)
                    .build_cartesian_2d(range(a), range(b))?;
                chart.configure_mesh().x_desc(names.0).y_desc(names.1).draw()?;
                for line in &row.lines {
                    let style = line.colour.stroke_width(line.width);
                    // Segment by segment: a wide polyline's mitre joins draw long spikes where
                    // a path turns back on itself (a grasp's down and up).
                    let segments = line
                        .points
                        .windows(2)
                        .map(|w| PathElement::new(vec![(w[0][a], w[0][b]), (w[1][a], w[1][b])], style));
                    chart
                        .draw_series(segments)?
                        .label(line.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
                }
                chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
            }
        }
        Ok(())
    })
}
