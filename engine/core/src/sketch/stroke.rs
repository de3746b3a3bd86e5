//! Resampling and smoothing of strokes: a drawn stroke becomes a fixed number of points evenly
//! spaced along its length (the paper's code used about 100), smoothed with a Savitzky-Golay
//! filter; rotations and gripper events move with the points they were set on.

use serde::{Deserialize, Serialize};

use super::drawing::Drawing;
use crate::camera::Pixel;

/// How strokes are resampled and smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Smoothing {
    /// Savitzky-Golay window, points (odd; 1 disables smoothing).
    pub window: usize,
    /// Polynomial order of the filter.
    pub order: usize,
}

impl Default for Smoothing {
    fn default() -> Self {
        Self { window: 9, order: 2 }
    }
}

/// A stroke resampled to evenly spaced points, with the slider rotation and the gripper state
/// at each point.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    /// Points, pixels.
    pub points: Vec<Pixel>,
    /// Slider angles (rot_x, rot_y, rot_z) at each point.
    pub rotations: Vec<[f64; 3]>,
    /// Gripper commanded closed at each point.
    pub closed: Vec<bool>,
}

/// Cumulative length along a polyline, normalised to 0..1 (all zero for a single point).
fn arc_fraction(points: &[Pixel]) -> Vec<f64> {
    let mut s = vec![0.0; points.len()];
    for i in 1..points.len() {
        s[i] = s[i - 1] + points[i].distance(&points[i - 1]);
    }
    let total = *s.last().unwrap_or(&0.0);
    if total > 0.0 {
        s.iter_mut().for_each(|v| *v /= total);
    } else {
        // A dot: spread the points evenly in index.
        let n = points.len().max(2) as f64 - 1.0;
        s.iter_mut().enumerate().for_each(|(i, v)| *v = i as f64 / n);
    }
    s
}

/// The fractional position along the stroke of original point `i`.
fn fraction_of_index(s: &[f64], i: usize) -> f64 {
    s.get(i).copied().unwrap_or(1.0)
}

/// Resamples a drawing to `n` points evenly spaced along the stroke and smooths them. An empty
/// stroke (only possible for a drawing built without [`Drawing::new`]) gives no points.
pub fn resample(d: &Drawing, n: usize, smoothing: &Smoothing) -> Resampled {
    let Some(&last) = d.stroke.last() else {
        return Resampled { points: Vec::new(), rotations: Vec::new(), closed: Vec::new() };
    };
    let n = n.max(2);
    let s = arc_fraction(&d.stroke);
    let mut points = Vec::with_capacity(n);
    let mut source_index = Vec::with_capacity(n); // fractional index in the original stroke
    let mut j = 0usize;
    for k in 0..n {
        let t = k as f64 / (n - 1) as f64;
        while j + 1 < s.len() && s[j + 1] < t {
            j += 1;
        }
        if j + 1 >= d.stroke.len() {
            points.push(last);
            source_index.push((d.stroke.len() - 1) as f64);
            continue;
        }
        let span = s[j + 1] - s[j];
        let f = if span > 0.0 { ((t - s[j]) / span).clamp(0.0, 1.0) } else { 0.0 };
        let (a, b) = (d.stroke[j], d.stroke[j + 1]);
        points.push(Pixel::new(a.u + (b.u - a.u) * f, a.v + (b.v - a.v) * f));
        source_index.push(j as f64 + f);
    }
    let us = savitzky_golay(&points.iter().map(|p| p.u).collect::<Vec<_>>(), smoothing);
    let vs = savitzky_golay(&points.iter().map(|p| p.v).collect::<Vec<_>>(), smoothing);
    let points: Vec<Pixel> = us.iter().zip(&vs).map(|(u, v)| Pixel::new(*u, *v)).collect();
    // Rotations: interpolate the keyframes by where they sit along the stroke.
    let keys: Vec<(f64, [f64; 3])> = d.rotations.iter().map(|r| (r.index as f64, r.rpy_rad)).collect();
    let rotations: Vec<[f64; 3]> = source_index
        .iter()
        .map(|&x| match keys.as_slice() {
            [] => [0.0; 3],
            [only] => only.1,
            _ => {
                if x <= keys[0].0 {
                    return keys[0].1;
                }
                for w in keys.windows(2) {
                    if x <= w[1].0 {
                        let t = if w[1].0 > w[0].0 { (x - w[0].0) / (w[1].0 - w[0].0) } else { 1.0 };
                        return std::array::from_fn(|k| w[0].1[k] + t * (w[1].1[k] - w[0].1[k]));
                    }
                }
                keys[keys.len() - 1].1
            }
        })
        .collect();
    // Gripper events keep their place along the stroke: each event lands on the resampled
    // point nearest its arc-length position.
    let mut closed = vec![false; n];
    let mut events: Vec<(usize, bool)> = d
        .gripper
        .iter()
        .map(|g| {
            let f = fraction_of_index(&s, g.index);
            (((f * (n - 1) as f64).round() as usize).min(n - 1), g.action == crate::world::GripperAction::Close)
        })
        .collect();
    events.sort_by_key(|e| e.0);
    let mut state = false;
    let mut e = 0;
    for (k, c) in closed.iter_mut().enumerate() {
        while e < events.len() && events[e].0 <= k {
            state = events[e].1;
            e += 1;
        }
        *c = state;
    }
    Resampled { points, rotations, closed }
}

/// Savitzky-Golay smoothing (least-squares polynomial of `order` over a sliding `window`),
/// with the window shrunk near the ends so the first and last points stay put.
pub fn savitzky_golay(x: &[f64], smoothing: &Smoothing) -> Vec<f64> {
    let n = x.len();
    let mut w = smoothing.window.max(1) | 1;
    if w > n {
        w = if n % 2 == 1 { n } else { n.saturating_sub(1) };
    }
    let order = smoothing.order.min(w.saturating_sub(1));
    if w < 3 || n < 3 {
        return x.to_vec();
    }
    let half = w / 2;
    let coeffs = sg_coefficients(half, order);
    (0..n)
        .map(|i| {
            if i < half || i + half >= n {
                // Near the ends: a smaller centred window, down to the point itself.
                let h = i.min(n - 1 - i);
                if h == 0 {
                    return x[i];
                }
                let c = sg_coefficients(h, order.min(2 * h));
                return (0..=2 * h).map(|k| c[k] * x[i + k - h]).sum();
            }
            (0..w).map(|k| coeffs[k] * x[i + k - half]).sum()
        })
        .collect()
}

/// Weights of the centre value of a least-squares polynomial fit over 2*half+1 points.
fn sg_coefficients(half: usize, order: usize) -> Vec<f64> {
    let m = 2 * half + 1;
    let cols = order + 1;
    // A^T A, with A[k][j] = t_k^j, t_k = k - half.
    let mut ata = nalgebra::DMatrix::<f64>::zeros(cols, cols);
    for k in 0..m {
        let t = k as f64 - half as f64;
        for a in 0..cols {
            for b in 0..cols {
                ata[(a, b)] += t.powi((a + b) as i32);
            }
        }
    }
    let inv = ata.try_inverse().unwrap_or_else(|| nalgebra::DMatrix::identity(cols, cols));
    // The fitted value at t = 0 is the first row of (A^T A)^-1 A^T.
    (0..m)
        .map(|k| {
            let t = k as f64 - half as f64;
            (0..cols).map(|j| inv[(0, j)] * t.powi(j as i32)).sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sketch::{GripperEvent, ImageRef, RotationKeyframe};
    use crate::world::GripperAction;

    #[test]
    fn savitzky_golay_keeps_quadratics_and_removes_noise() {
        let q: Vec<f64> = (0..50).map(|i| 0.3 * (i as f64).powi(2) - 2.0 * i as f64 + 5.0).collect();
        let s = savitzky_golay(&q, &Smoothing { window: 11, order: 2 });
        for (a, b) in q.iter().zip(&s) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        let noisy: Vec<f64> = (0..200).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let sm = savitzky_golay(&noisy, &Smoothing { window: 11, order: 2 });
        assert!(sm[20..180].iter().all(|v| v.abs() < 0.2));
    }

    #[test]
    fn resampling_spaces_points_evenly_and_keeps_events_in_place() {
        // An L: 100 px right then 100 px down, drawn with uneven spacing.
        let mut stroke = vec![];
        for u in [0.0, 5.0, 7.0, 30.0, 90.0, 100.0] {
            stroke.push(Pixel::new(10.0 + u, 10.0));
        }
        for v in [20.0, 60.0, 100.0] {
            stroke.push(Pixel::new(110.0, 10.0 + v));
        }
        let d = Drawing::new(
            ImageRef { id: "l".into(), width: 200, height: 200 },
            stroke,
            vec![
                RotationKeyframe { index: 5, rpy_rad: [0.0; 3] },
                RotationKeyframe { index: 8, rpy_rad: [0.0, 0.6, 0.0] },
            ],
            vec![GripperEvent { index: 5, action: GripperAction::Close }],
        )
        .unwrap();
        let r = resample(&d, 21, &Smoothing { window: 1, order: 0 });
        assert_eq!(r.points.len(), 21);
        for w in r.points.windows(2) {
            assert!((w[0].distance(&w[1]) - 10.0).abs() < 1e-9);
        }
        // The corner (original point 5) is halfway: point 10.
        assert!(!r.closed[9] && r.closed[10] && r.closed[20]);
        assert_eq!(r.rotations[5], [0.0; 3]);
        // Point 15 lies at original index 6.75 (50 px down the second leg); the sliders are
        // interpolated by stroke index between the keyframes at 5 and 8: 0.6 * 1.75 / 3.
        assert!((r.rotations[15][1] - 0.35).abs() < 1e-9, "{:?}", r.rotations[15]);
        assert!((r.rotations[20][1] - 0.6).abs() < 1e-9);
    }
}
