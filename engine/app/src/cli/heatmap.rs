//! A heat map of information loss over camera azimuth and elevation around W, with the
//! candidates and the chosen camera marked: where to put the camera, at a glance.

use std::path::Path;

use nalgebra::{Matrix3, Point3};
use plotters::prelude::*;

use l2d2_core::camera::model::Camera;
use l2d2_core::camera::placement::{azimuth_elevation, information_loss_of_direction, view_from_azimuth_elevation};
use l2d2_eval::plot::{PlotError, render_png};

/// A candidate to mark on the map.
#[derive(Debug, Clone)]
pub struct Marker {
    /// Label drawn next to the marker.
    pub name: String,
    /// The camera.
    pub camera: Camera,
    /// Whether it keeps W in view (hollow marker when not).
    pub sees_workspace: bool,
}

fn colour(t: f64) -> RGBColor {
    // A perceptually ordered ramp: dark blue (low loss, good) to yellow (high loss).
    let stops = [
        (0.0, (13, 8, 135)),
        (0.25, (126, 3, 168)),
        (0.5, (204, 71, 120)),
        (0.75, (248, 149, 64)),
        (1.0, (240, 249, 33)),
    ];
    let t = t.clamp(0.0, 1.0);
    for w in stops.windows(2) {
        let (t0, c0) = w[0];
        let (t1, c1) = w[1];
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
            return RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2));
        }
    }
    RGBColor(240, 249, 33)
}

/// Writes the heat map as PNG. `cov` is the covariance of W, `center` W's centre, `chosen` the
/// index of the chosen candidate, `optimal` the PCA-optimal camera.
pub fn write_heatmap(
    path: &Path,
    cov: &Matrix3<f64>,
    center: &Point3<f64>,
    markers: &[Marker],
    chosen: Option<usize>,
    optimal: &Camera,
) -> Result<(), PlotError> {
    let (az_n, el_n) = (144usize, 50usize);
    let (el_lo, el_hi) = (-10.0, 90.0);
    let mut grid = vec![0.0; az_n * el_n];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..az_n {
        for j in 0..el_n {
            let az = (i as f64 + 0.5) * 360.0 / az_n as f64;
            let el = el_lo + (j as f64 + 0.5) * (el_hi - el_lo) / el_n as f64;
            let v = information_loss_of_direction(cov, &view_from_azimuth_elevation(az, el));
            grid[i * el_n + j] = v;
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    render_png(path, 1100, 620, |root| {
        root.fill(&WHITE)?;
        let (main, legend) = root.split_horizontally(980);
        let mut chart = ChartBuilder::on(&main)
            .caption("Information loss I_loss by camera direction around W (lower is better)", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..360.0, el_lo..el_hi)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("camera azimuth around W (degrees, from +x towards +y, robot base frame)")
            .y_desc("camera elevation (degrees)")
            .x_labels(13)
            .y_labels(11)
            .draw()?;
        let dx = 360.0 / az_n as f64;
        let dy = (el_hi - el_lo) / el_n as f64;
        chart.draw_series((0..az_n).flat_map(|i| (0..el_n).map(move |j| (i, j))).map(|(i, j)| {
            let v = grid[i * el_n + j];
            let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
            let x0 = i as f64 * dx;
            let y0 = el_lo + j as f64 * dy;
            Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], colour(t).filled())
        }))?;
        for (k, m) in markers.iter().enumerate() {
            let (az, el) = azimuth_elevation(&m.camera, center);
            let style = if m.sees_workspace { WHITE.filled() } else { WHITE.stroke_width(2) };
            chart.draw_series(std::iter::once(Circle::new((az, el), 5, style)))?;
            if Some(k) == chosen {
                chart.draw_series(std::iter::once(Circle::new((az, el), 11, RGBColor(0, 230, 118).stroke_width(3))))?;
                chart.draw_series(std::iter::once(Text::new(
                    format!("chosen: {}", m.name),
                    (az + 2.0, el + 2.5),
                    ("sans-serif", 15).into_font().color(&WHITE),
                )))?;
            }
        }
        let (oaz, oel) = azimuth_elevation(optimal, center);
        chart.draw_series(std::iter::once(Cross::new(
            (oaz, oel.min(89.0)),
            9,
            RGBColor(255, 255, 255).stroke_width(3),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            "PCA optimum",
            (oaz + 2.0, oel.min(89.0) - 5.0),
            ("sans-serif", 15).into_font().color(&WHITE),
        )))?;
        // Colour bar.
        let mut bar = ChartBuilder::on(&legend)
            .margin_top(45)
            .margin_bottom(52)
            .margin_right(10)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(8)
            .y_label_formatter(&|v| format!("{v:.3}"))
            .draw()?;
        let steps = 100;
        bar.draw_series((0..steps).map(|s| {
            let a = lo + (hi - lo) * s as f64 / steps as f64;
            let b = lo + (hi - lo) * (s + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, a), (1.0, b)], colour(s as f64 / steps as f64).filled())
        }))?;
        Ok(())
    })
}
