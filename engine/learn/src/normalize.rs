//! Per-column standardisation of inputs and outputs: networks see zero-mean, unit-variance
//! values whatever the units (pixels, metres, radians).

use serde::{Deserialize, Serialize};

/// Mean and standard deviation per column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Standardizer {
    /// Column means.
    pub mean: Vec<f32>,
    /// Column standard deviations (at least `1e-6`).
    pub std: Vec<f32>,
}

impl Standardizer {
    /// Fits to row-major `data` with `cols` columns. Columns listed in `keep` are passed
    /// through unchanged (e.g. binary targets).
    pub fn fit(data: &[f32], cols: usize, keep: &[usize]) -> Self {
        let rows = data.len().checked_div(cols).unwrap_or(0);
        let mut mean = vec![0.0f64; cols];
        let mut var = vec![0.0f64; cols];
        for r in 0..rows {
            for c in 0..cols {
                mean[c] += f64::from(data[r * cols + c]);
            }
        }
        for m in &mut mean {
            *m /= rows.max(1) as f64;
        }
        for r in 0..rows {
            for c in 0..cols {
                let d = f64::from(data[r * cols + c]) - mean[c];
                var[c] += d * d;
            }
        }
        let mut out = Self {
            mean: mean.iter().map(|m| *m as f32).collect(),
            std: var.iter().map(|v| ((v / rows.max(1) as f64).sqrt() as f32).max(1e-6)).collect(),
        };
        for &k in keep {
            if k < cols {
                out.mean[k] = 0.0;
                out.std[k] = 1.0;
            }
        }
        out
    }

    /// Raises every standard deviation to at least `floor`: a column that barely varies in the
    /// data fitted to is then scaled by `floor`, so a small change of it later (noise in a
    /// column the data held constant) stays a small input instead of a huge one.
    pub fn with_floor(mut self, floor: f32) -> Self {
        for s in &mut self.std {
            *s = s.max(floor);
        }
        self
    }

    /// The identity transform for `cols` columns.
    pub fn identity(cols: usize) -> Self {
        Self { mean: vec![0.0; cols], std: vec![1.0; cols] }
    }

    /// Checks a loaded standardizer: `cols` means and standard deviations, finite, the
    /// deviations positive. `what` names it in the error.
    pub fn check(&self, cols: usize, what: &str) -> Result<(), String> {
        if self.mean.len() != cols || self.std.len() != cols {
            return Err(format!(
                "{what}: expected {cols} means and standard deviations, found {} and {}",
                self.mean.len(),
                self.std.len()
            ));
        }
        if self.mean.iter().any(|m| !m.is_finite()) || self.std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(format!("{what}: means must be finite and standard deviations finite and positive"));
        }
        Ok(())
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.mean.len()
    }

    /// Standardises rows in place.
    pub fn apply(&self, data: &mut [f32]) {
        let c = self.cols();
        for row in data.chunks_exact_mut(c) {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (*v - self.mean[j]) / self.std[j];
            }
        }
    }

    /// Undoes [`Standardizer::apply`] in place.
    pub fn invert(&self, data: &mut [f32]) {
        let c = self.cols();
        for row in data.chunks_exact_mut(c) {
            for (j, v) in row.iter_mut().enumerate() {
                *v = *v * self.std[j] + self.mean[j];
            }
        }
    }
}
