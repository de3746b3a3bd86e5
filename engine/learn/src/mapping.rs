//! The 2D-to-3D mapping net f_phi (paper Section 4.2, Algorithm 1): an ensemble of MLPs from a
//! pixel to the end-effector position, trained on D_map (positions sampled uniformly from W and
//! projected through the placed camera, Eq. 2-3) or on recorded (pixel, position) pairs, and
//! fine-tuned on the positions of physical demonstrations (Eq. 10).

use super::error::LearnError;
use std::path::Path;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::{Activation, Dataset, LossSpec, MlpConfig, MlpWeights, Scratch, Standardizer, TrainOptions, train};
use l2d2_core::camera::{Camera, Pixel, Projection};
use l2d2_core::rng::Rng;
use l2d2_core::spatial::Aabb;

/// Shape and training of f_phi.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MappingConfig {
    /// Hidden widths (the paper's code: 32, 32).
    pub hidden: Vec<usize>,
    /// Ensemble members (the paper's code: 5).
    pub ensemble: usize,
    /// Size of the synthetic D_map.
    pub samples: usize,
    /// Gradient steps.
    pub steps: usize,
    /// Minibatch per member (the paper's code: N/10).
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Steps when fine-tuning on physical demonstrations.
    pub fine_tune_steps: usize,
    /// Learning rate when fine-tuning.
    pub fine_tune_learning_rate: f64,
}

impl Default for MappingConfig {
    fn default() -> Self {
        Self {
            hidden: vec![32, 32],
            ensemble: 5,
            samples: 6000,
            steps: 3000,
            batch_size: 600,
            learning_rate: 3e-3,
            fine_tune_steps: 400,
            fine_tune_learning_rate: 1e-3,
        }
    }
}

/// (pixel, position) pairs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PixelPairs {
    /// Pixels.
    pub pixels: Vec<Pixel>,
    /// Robot-frame positions.
    pub positions: Vec<Point3<f64>>,
}

impl PixelPairs {
    /// D_map: `n` positions drawn uniformly from W and projected through `camera`; samples
    /// that fall outside the image are drawn again.
    pub fn synthetic(camera: &Camera, region: &Aabb, n: usize, seed: u64) -> Self {
        let mut rng = Rng::derive(seed, "d-map");
        let mut out = Self::default();
        let mut tries = 0usize;
        while out.pixels.len() < n && tries < n * 20 {
            tries += 1;
            let p = Point3::new(
                rng.range(region.min.x, region.max.x),
                rng.range(region.min.y, region.max.y),
                rng.range(region.min.z, region.max.z),
            );
            if let Projection::InFront { pixel, .. } = camera.project(&p)
                && camera.in_image(&pixel)
            {
                out.pixels.push(pixel);
                out.positions.push(p);
            }
        }
        out
    }

    /// Recorded pairs from a CSV file with rows `u,v,x,y,z` (pixels, metres; a header line
    /// and `#` comments are skipped).
    pub fn load_csv(path: &Path) -> Result<Self, LearnError> {
        let input = |line: Option<usize>, message: String| LearnError::Input {
            path: path.display().to_string(),
            line,
            message,
        };
        let text = l2d2_core::files::read_input(path).map_err(|e| input(None, format!("cannot read it: {e}")))?;
        let mut out = Self::default();
        // Any line ending: \n, \r\n or a lone \r (old Mac exports).
        let text = text.replace("\r\n", "\n").replace('\r', "\n");
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            let shown: String = if line.chars().count() > 80 {
                format!("{}...", line.chars().take(80).collect::<String>())
            } else {
                line.to_string()
            };
            if line.is_empty() || line.starts_with('#') || line.starts_with('u') {
                continue;
            }
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| input(Some(i + 1), format!("expected five numbers u,v,x,y,z, found '{shown}'")))?;
            if v.len() != 5 || v.iter().any(|x| !x.is_finite()) {
                return Err(input(Some(i + 1), format!("expected five finite numbers u,v,x,y,z, found '{shown}'")));
            }
            out.pixels.push(Pixel::new(v[0], v[1]));
            out.positions.push(Point3::new(v[2], v[3], v[4]));
        }
        if out.pixels.is_empty() {
            return Err(input(None, "no (pixel, position) rows".into()));
        }
        Ok(out)
    }

    /// Why these pairs cannot teach a mapping, if they cannot: every pixel the same, or every
    /// position the same (a tracker that lost its marker), so a net fit on them learns a
    /// constant.
    pub fn degeneracy(&self) -> Option<String> {
        let n = self.len();
        if n < 2 {
            return Some(format!("only {n} pair"));
        }
        let pixels_same = self.pixels.iter().all(|p| p.distance(&self.pixels[0]) < 1e-9);
        let positions_same = self.positions.iter().all(|p| (p - self.positions[0]).norm() < 1e-9);
        match (pixels_same, positions_same) {
            (true, true) => Some(format!("all {n} rows are identical")),
            (true, false) => Some(format!("all {n} rows have the identical pixel")),
            (false, true) => Some(format!("all {n} rows have the identical position")),
            (false, false) => None,
        }
    }

    /// Splits off every `k`-th pair (k >= 2) as a held-out set: (the rest, held out).
    pub fn hold_out_every(&self, k: usize) -> (Self, Self) {
        let (mut rest, mut held) = (Self::default(), Self::default());
        for (i, (px, p)) in self.pixels.iter().zip(&self.positions).enumerate() {
            let to = if k >= 2 && i % k == k - 1 { &mut held } else { &mut rest };
            to.pixels.push(*px);
            to.positions.push(*p);
        }
        (rest, held)
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    fn rows(&self) -> (Vec<f32>, Vec<f32>) {
        let x = self.pixels.iter().flat_map(|p| [p.u as f32, p.v as f32]).collect();
        let y = self.positions.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        (x, y)
    }
}

/// Held-out reconstruction quality of f_phi.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MappingReport {
    /// Mean position error, mm.
    pub mean_error_mm: f64,
    /// 95th percentile of the position error, mm.
    pub p95_error_mm: f64,
    /// Fraction of W's variance the reconstruction does not explain:
    /// sum E[(x - x_hat)^2] / sum Var(x).
    pub i_loss_nonlinear: f64,
    /// The linear figure for the same camera, I_loss(C) (Eq. 4); for the PCA-optimal camera
    /// this is lambda_3 / sum(lambda).
    pub i_loss_linear: f64,
}

/// Position errors of f_phi on a set of pairs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Pairs measured.
    pub pairs: usize,
    /// Mean position error, mm.
    pub mean_mm: f64,
    /// 95th percentile, mm.
    pub p95_mm: f64,
    /// Mean squared error summed over the axes, m^2.
    pub mean_squared_m2: f64,
}

/// A trained f_phi: the ensemble and its input/output standardisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MappingNet {
    /// The training settings it was made with.
    pub config: MappingConfig,
    /// Pixel standardisation.
    pub x_norm: Standardizer,
    /// Position standardisation.
    pub y_norm: Standardizer,
    /// Weights.
    #[serde(skip)]
    pub weights: Option<MlpWeights>,
    /// Reconstructions are clamped into this box (the working region).
    pub clamp: Option<[[f64; 3]; 2]>,
}

impl MappingNet {
    /// Trains f_phi on `pairs` (Algorithm 1, lines 8-12).
    pub fn train(
        pairs: &PixelPairs,
        config: &MappingConfig,
        clamp: Option<&Aabb>,
        seed: u64,
    ) -> Result<Self, LearnError> {
        if pairs.is_empty() {
            return Err(LearnError::Data("no (pixel, position) pairs to train the mapping on".into()));
        }
        let (mut x, mut y) = pairs.rows();
        let x_norm = Standardizer::fit(&x, 2, &[]);
        let y_norm = Standardizer::fit(&y, 3, &[]);
        x_norm.apply(&mut x);
        y_norm.apply(&mut y);
        let mlp = MlpConfig {
            inputs: 2,
            hidden: config.hidden.clone(),
            outputs: 3,
            activation: Activation::Relu,
            ensemble: config.ensemble,
        };
        mlp.validate()?;
        let init = MlpWeights::init(&mlp, seed);
        let opts = TrainOptions {
            steps: config.steps,
            batch_size: config.batch_size,
            learning_rate: config.learning_rate,
            seed,
            deadline: None,
        };
        let (w, _) = train(
            &init,
            &Dataset { inputs: &x, targets: &y, rows: pairs.len(), bce_weights: None },
            &LossSpec::mse(3),
            &opts,
            |_| {},
        )?;
        Ok(Self {
            config: config.clone(),
            x_norm,
            y_norm,
            weights: Some(w),
            clamp: clamp.map(|b| [[b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]]),
        })
    }

    /// Fine-tunes on task-specific pairs from physical demonstrations (Eq. 10), keeping the
    /// standardisation of D_map.
    pub fn fine_tune(&self, pairs: &PixelPairs, seed: u64) -> Result<Self, LearnError> {
        let Some(w) = &self.weights else { return Err(LearnError::Data("the mapping has no weights".into())) };
        if pairs.is_empty() {
            return Err(LearnError::Data("no physical-demonstration pairs to fine-tune on".into()));
        }
        let (mut x, mut y) = pairs.rows();
        self.x_norm.apply(&mut x);
        self.y_norm.apply(&mut y);
        let opts = TrainOptions {
            steps: self.config.fine_tune_steps,
            batch_size: self.config.batch_size.min(pairs.len()).max(1),
            learning_rate: self.config.fine_tune_learning_rate,
            seed: seed ^ 0xf1e7,
            deadline: None,
        };
        let (w2, _) = train(
            w,
            &Dataset { inputs: &x, targets: &y, rows: pairs.len(), bce_weights: None },
            &LossSpec::mse(3),
            &opts,
            |_| {},
        )?;
        Ok(Self { weights: Some(w2), ..self.clone() })
    }

    /// f_phi(pixel): the ensemble mean position and the members' spread (m, per axis).
    pub fn map(&self, pixel: &Pixel, scratch: &mut MapScratch) -> (Point3<f64>, [f64; 3]) {
        let Some(w) = &self.weights else { return (Point3::origin(), [f64::INFINITY; 3]) };
        let mut x = [pixel.u as f32, pixel.v as f32];
        self.x_norm.apply(&mut x);
        let mut mean = [0f32; 3];
        let mut spread = [0f32; 3];
        w.predict(&x, &mut mean, Some(&mut spread), &mut scratch.0);
        self.y_norm.invert(&mut mean);
        let mut p = Point3::new(f64::from(mean[0]), f64::from(mean[1]), f64::from(mean[2]));
        if let Some([lo, hi]) = self.clamp {
            for k in 0..3 {
                p[k] = p[k].clamp(lo[k], hi[k]);
            }
        }
        let s: [f64; 3] = std::array::from_fn(|k| f64::from(spread[k] * self.y_norm.std[k]));
        (p, s)
    }

    /// Reconstruction quality on `n` fresh samples of W seen by `camera`, next to the
    /// camera's linear information loss.
    pub fn evaluate(&self, camera: &Camera, region: &Aabb, n: usize, seed: u64) -> MappingReport {
        let test = PixelPairs::synthetic(camera, region, n, seed ^ 0x7e57);
        let errors = self.errors_on(&test);
        let cov = l2d2_core::camera::placement::covariance(&test.positions);
        MappingReport {
            mean_error_mm: errors.mean_mm,
            p95_error_mm: errors.p95_mm,
            i_loss_nonlinear: errors.mean_squared_m2 / cov.trace(),
            i_loss_linear: l2d2_core::camera::information_loss(camera, &test.positions),
        }
    }

    /// Reconstruction errors on given pairs (e.g. recorded pairs held out of training).
    pub fn errors_on(&self, pairs: &PixelPairs) -> ErrorStats {
        let mut scratch = MapScratch::default();
        let mut errors: Vec<f64> = Vec::with_capacity(pairs.len());
        let mut squared = 0.0;
        for (px, p) in pairs.pixels.iter().zip(&pairs.positions) {
            let (q, _) = self.map(px, &mut scratch);
            let d = q - p;
            squared += d.norm_squared();
            errors.push(d.norm() * 1000.0);
        }
        let n = errors.len().max(1) as f64;
        errors.sort_by(f64::total_cmp);
        let p95 = errors
            .get(((errors.len() as f64 * 0.95) as usize).min(errors.len().saturating_sub(1)))
            .copied()
            .unwrap_or(f64::NAN);
        ErrorStats {
            pairs: errors.len(),
            mean_mm: errors.iter().sum::<f64>() / n,
            p95_mm: p95,
            mean_squared_m2: squared / n,
        }
    }

    /// Saves the net (weights through burn's recorder at `path`, the rest beside it as
    /// `path.mapping.json`).
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        let w = self.weights.as_ref().ok_or(LearnError::checkpoint(path, "the mapping has no weights"))?;
        w.save(path)?;
        let json = serde_json::to_vec_pretty(self).map_err(|e| LearnError::checkpoint(path, e))?;
        let meta = path.with_extension("mapping.json");
        l2d2_core::files::write_atomic(&meta, &json).map_err(|e| LearnError::checkpoint(&meta, e))
    }

    /// Loads a net saved by [`MappingNet::save`].
    pub fn load(path: &Path) -> Result<Self, LearnError> {
        let meta = path.with_extension("mapping.json");
        let text = l2d2_core::files::read_input(&meta).map_err(|e| LearnError::checkpoint(&meta, e))?;
        let mut net: MappingNet = serde_json::from_str(&text).map_err(|e| LearnError::checkpoint(&meta, e))?;
        let w = MlpWeights::load(path)?;
        let bad = |e: String| LearnError::checkpoint(&meta, e);
        if (w.config.inputs, w.config.outputs) != (2, 3) {
            return Err(bad(format!(
                "a mapping net takes 2 inputs to 3 outputs, the weights take {} to {}",
                w.config.inputs, w.config.outputs
            )));
        }
        net.x_norm.check(2, "x_norm").map_err(bad)?;
        net.y_norm.check(3, "y_norm").map_err(bad)?;
        if let Some([lo, hi]) = net.clamp
            && (0..3).any(|k| !(lo[k].is_finite() && hi[k].is_finite() && lo[k] <= hi[k]))
        {
            return Err(bad(format!("clamp: expected [min, max] boxes with min <= max, found {lo:?} .. {hi:?}")));
        }
        net.weights = Some(w);
        Ok(net)
    }
}

/// Reusable buffers for [`MappingNet::map`].
#[derive(Debug, Clone, Default)]
pub struct MapScratch(Scratch);
