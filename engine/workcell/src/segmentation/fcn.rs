//! The learned segmenter's training: crops of labelled images (a render and its ground-truth
//! instance masks, or a photo with masks a person drew) train the engine's dense
//! convolutional model ([`l2d2_learn::conv`]), and its weights are written as the checkpoint
//! the `learned` segmenter plugin runs (`fcn.json` + `fcn.bin`), or as a whole folder plugin.

use std::path::Path;

use image::RgbaImage;
use serde::Serialize;

use super::Mask;
use l2d2_core::rng::Rng;
use l2d2_learn::conv::DenseWeights;
use l2d2_learn::{ConvConfig, ConvHead, ConvModel, LearnError, TrainOptions, TrainReport};

/// The format name of `fcn.json` (the plugin refuses any other).
pub const FORMAT: &str = "l2d2-fcn/1";

/// The class every pixel of no prompted object belongs to.
pub const BACKGROUND: &str = "background";

/// One training image: RGBA pixels and, per prompt, the mask of its object.
#[derive(Debug, Clone)]
pub struct LabelledImage {
    /// The image.
    pub image: RgbaImage,
    /// What each mask shows ("red cube").
    pub prompts: Vec<String>,
    /// The pixels of each prompt's object, the image's size.
    pub truths: Vec<Mask>,
}

/// How the segmenter is trained.
#[derive(Debug, Clone, PartialEq)]
pub struct FcnTrainConfig {
    /// The images are shrunk by this factor (each pixel the mean of a square) before the
    /// network, which sees objects at that size; the plugin does the same and brings the class
    /// probabilities back to full size.
    pub scale: usize,
    /// Channels after each encoder layer (the receptive field doubles with each layer).
    pub filters: Vec<usize>,
    /// Side of the square training crops, pixels of the shrunk image (a multiple of 2^layers).
    pub crop: usize,
    /// Crops per visible object, each holding the object's centre at a random place.
    pub crops_per_object: usize,
    /// Crops anywhere in each image (the arm, the table, the edges).
    pub background_crops: usize,
    /// Gradient steps.
    pub steps: usize,
    /// Crops a step.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// Seed of the weights, the crops and the minibatches.
    pub seed: u64,
}

impl Default for FcnTrainConfig {
    fn default() -> Self {
        Self {
            scale: 2,
            filters: vec![8, 16, 16, 16],
            crop: 64,
            crops_per_object: 2,
            background_crops: 2,
            steps: 3000,
            batch_size: 16,
            learning_rate: 3e-3,
            seed: 0,
        }
    }
}

impl FcnTrainConfig {
    /// The network this trains for `classes` classes.
    pub fn conv_config(&self, classes: usize) -> ConvConfig {
        ConvConfig {
            views: 1,
            channels: 3,
            height: self.crop,
            width: self.crop,
            filters: self.filters.clone(),
            shared_encoder: true,
            head: ConvHead::Dense { classes },
        }
    }

    /// Checks the settings before any image is made: the network's shape, the scale, the
    /// steps and the learning rate.
    pub fn validate(&self, classes: usize) -> Result<(), LearnError> {
        if !(1..=8).contains(&self.scale) {
            return Err(LearnError::Config(format!("scale must be 1..=8, found {}", self.scale)));
        }
        if self.steps == 0 || self.batch_size == 0 || !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(LearnError::Config("steps, batch size and learning rate must be positive".into()));
        }
        self.conv_config(classes).validate()
    }
}

/// What went wrong training or writing a segmenter.
#[derive(Debug, thiserror::Error)]
pub enum FcnError {
    /// Nothing to learn from, or an image that does not fit the crops.
    #[error("training data: {0}")]
    Data(String),
    /// The model could not be built or trained.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// A file could not be written.
    #[error("writing {path}: {source}")]
    Write {
        /// The file or folder.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// How a checkpoint was trained, kept in its header for people.
#[derive(Debug, Clone, Serialize)]
pub struct TrainedOn {
    /// What the images were (tasks and styles).
    pub source: String,
    /// Images.
    pub images: usize,
    /// Crops cut from them.
    pub crops: usize,
    /// Gradient steps.
    pub steps: usize,
    /// Mean loss over the last 5% of the steps (per-pixel cross-entropy).
    pub final_loss: f64,
    /// The seed.
    pub seed: u64,
}

/// A trained segmenter: its classes and weights.
#[derive(Debug, Clone)]
pub struct FcnCheckpoint {
    /// The name the plugin reports.
    pub name: String,
    /// What it segments.
    pub description: String,
    /// Class 0 is the background; the others are the prompts it answers.
    pub classes: Vec<String>,
    /// How much the image is shrunk before the network.
    pub scale: usize,
    /// Channels after each encoder layer.
    pub filters: Vec<usize>,
    /// The weights.
    pub weights: DenseWeights,
    /// How it was trained.
    pub trained: TrainedOn,
}

#[derive(Serialize)]
struct Header<'a> {
    format: &'static str,
    name: &'a str,
    description: &'a str,
    classes: &'a [String],
    scale: usize,
    filters: &'a [usize],
    mean: &'a [f32],
    sd: &'a [f32],
    tensors: Vec<(&'a str, &'a [usize])>,
    trained: &'a TrainedOn,
}

/// The background and every prompt of the images, in the order first met.
pub fn classes_of(images: &[LabelledImage]) -> Vec<String> {
    let mut classes = vec![BACKGROUND.to_string()];
    for p in images.iter().flat_map(|i| &i.prompts) {
        if !classes.iter().any(|c| c.eq_ignore_ascii_case(p)) {
            classes.push(p.clone());
        }
    }
    classes
}

/// An image shrunk by `s`: per pixel the mean colour (RGB / 255) and the share of each class
/// among the pixels it covers.
struct Shrunk {
    w: usize,
    h: usize,
    rgb: Vec<f32>,
    classes: Vec<f32>,
}

fn shrink(li: &LabelledImage, n: usize, classes: &[String], s: usize) -> Result<Shrunk, FcnError> {
    let (w, h) = (li.image.width() as usize, li.image.height() as usize);
    // Per full-size pixel, the class of the object it shows (later prompts over earlier ones).
    let mut label = vec![0u8; w * h];
    for (p, m) in li.prompts.iter().zip(&li.truths) {
        if m.width as usize != w || m.height as usize != h {
            return Err(FcnError::Data(format!(
                "image {n}: the mask of \"{p}\" is {} x {}, the image {w} x {h}",
                m.width, m.height
            )));
        }
        let c = classes
            .iter()
            .position(|c| c.eq_ignore_ascii_case(p))
            .ok_or_else(|| FcnError::Data(format!("image {n}: \"{p}\" is not one of the classes")))?;
        for (l, &v) in label.iter_mut().zip(&m.data) {
            if v != 0 {
                *l = c as u8;
            }
        }
    }
    let (sw, sh, nc) = (w.div_ceil(s), h.div_ceil(s), classes.len());
    let mut rgb = vec![0f32; sw * sh * 3];
    let mut shares = vec![0f32; sw * sh * nc];
    for y in 0..sh {
        for x in 0..sw {
            let mut count = 0f32;
            for py in y * s..((y + 1) * s).min(h) {
                for px in x * s..((x + 1) * s).min(w) {
                    let p = li.image.get_pixel(px as u32, py as u32).0;
                    for ch in 0..3 {
                        rgb[(y * sw + x) * 3 + ch] += f32::from(p[ch]) / 255.0;
                    }
                    shares[(y * sw + x) * nc + label[py * w + px] as usize] += 1.0;
                    count += 1.0;
                }
            }
            rgb[(y * sw + x) * 3..(y * sw + x + 1) * 3].iter_mut().for_each(|v| *v /= count);
            shares[(y * sw + x) * nc..(y * sw + x + 1) * nc].iter_mut().for_each(|v| *v /= count);
        }
    }
    Ok(Shrunk { w: sw, h: sh, rgb, classes: shares })
}

/// Crops of the shrunk training images, gathered image by image (so the images themselves
/// need not be kept): inputs (RGB / 255, channel-major) and per-pixel class shares as targets
/// (class-major; one-hot where a pixel covers one class).
#[derive(Debug)]
pub struct TrainingSet {
    classes: Vec<String>,
    cfg: FcnTrainConfig,
    rng: Rng,
    xs: Vec<f32>,
    ys: Vec<f32>,
    rows: usize,
    images: usize,
}

impl TrainingSet {
    /// An empty set for `classes` (the background first, then the prompts it answers).
    pub fn new(classes: Vec<String>, cfg: FcnTrainConfig) -> Result<Self, FcnError> {
        if classes.first().map(String::as_str) != Some(BACKGROUND) || classes.len() < 2 || classes.len() > 255 {
            return Err(FcnError::Data(format!(
                "classes must start with \"{BACKGROUND}\" and name 1 to 254 objects, found {classes:?}"
            )));
        }
        cfg.validate(classes.len())?;
        let rng = Rng::derive(cfg.seed, "fcn-crops");
        Ok(Self { classes, cfg, rng, xs: Vec::new(), ys: Vec::new(), rows: 0, images: 0 })
    }

    /// Cuts the crops of one image: around each visible object and anywhere.
    pub fn add(&mut self, li: &LabelledImage) -> Result<(), FcnError> {
        let (c, s) = (self.cfg.crop, self.cfg.scale.max(1));
        let (plane, nc, n) = (c * c, self.classes.len(), self.images);
        let (w, h) = (li.image.width() as usize, li.image.height() as usize);
        if w.div_ceil(s) < c || h.div_ceil(s) < c {
            return Err(FcnError::Data(format!(
                "image {n} is {w} x {h}, smaller than the {c} x {c} crops (at scale 1/{s})"
            )));
        }
        let small = shrink(li, n, &self.classes, s)?;
        let mut corners = Vec::new();
        for m in &li.truths {
            let Some(centre) = m.centroid() else { continue };
            for _ in 0..self.cfg.crops_per_object {
                // The object's centre anywhere in the crop's middle three quarters.
                let (du, dv) =
                    ((0.125 + 0.75 * self.rng.uniform()) * c as f64, (0.125 + 0.75 * self.rng.uniform()) * c as f64);
                let x0 = (centre.u / s as f64 - du).round().clamp(0.0, (small.w - c) as f64) as usize;
                let y0 = (centre.v / s as f64 - dv).round().clamp(0.0, (small.h - c) as f64) as usize;
                corners.push((x0, y0));
            }
        }
        for _ in 0..self.cfg.background_crops {
            corners.push((self.rng.below(small.w - c + 1), self.rng.below(small.h - c + 1)));
        }
        for (x0, y0) in corners {
            let base = self.xs.len();
            self.xs.resize(base + 3 * plane, 0.0);
            let tbase = self.ys.len();
            self.ys.resize(tbase + nc * plane, 0.0);
            for y in 0..c {
                for x in 0..c {
                    let at = (y0 + y) * small.w + x0 + x;
                    for ch in 0..3 {
                        self.xs[base + ch * plane + y * c + x] = small.rgb[at * 3 + ch];
                    }
                    for k in 0..nc {
                        self.ys[tbase + k * plane + y * c + x] = small.classes[at * nc + k];
                    }
                }
            }
            self.rows += 1;
        }
        self.images += 1;
        Ok(())
    }

    /// Crops so far.
    pub fn crops(&self) -> usize {
        self.rows
    }

    /// The classes.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// Trains a segmenter on the crops.
    pub fn train(self, name: &str, source: &str) -> Result<(FcnCheckpoint, TrainReport), FcnError> {
        if self.rows == 0 {
            return Err(FcnError::Data("no images to train on".into()));
        }
        let cfg = &self.cfg;
        let mut model = ConvModel::new(cfg.conv_config(self.classes.len()), cfg.seed)?;
        let opts = TrainOptions {
            steps: cfg.steps,
            batch_size: cfg.batch_size,
            learning_rate: cfg.learning_rate,
            seed: cfg.seed,
            deadline: None,
        };
        let report = model.fit(&self.xs, &self.ys, self.rows, &opts)?;
        let checkpoint = FcnCheckpoint {
            name: name.to_string(),
            description: format!(
                "A small fully-convolutional segmenter (U-Net, filters {:?}) trained on {source}; it answers: {}.",
                cfg.filters,
                self.classes[1..].join(", ")
            ),
            scale: cfg.scale,
            filters: cfg.filters.clone(),
            weights: model.dense_weights()?,
            trained: TrainedOn {
                source: source.to_string(),
                images: self.images,
                crops: self.rows,
                steps: report.steps,
                final_loss: report.final_loss,
                seed: cfg.seed,
            },
            classes: self.classes,
        };
        Ok((checkpoint, report))
    }
}

/// Trains a segmenter on crops of `images` for `classes` ([`classes_of`] them, or a list of
/// your own with the background first).
pub fn train(
    images: &[LabelledImage],
    classes: &[String],
    cfg: &FcnTrainConfig,
    name: &str,
    source: &str,
) -> Result<(FcnCheckpoint, TrainReport), FcnError> {
    let mut set = TrainingSet::new(classes.to_vec(), cfg.clone())?;
    for li in images {
        set.add(li)?;
    }
    set.train(name, source)
}

impl FcnCheckpoint {
    /// `fcn.json` and `fcn.bin`.
    pub fn encode(&self) -> Result<(Vec<u8>, Vec<u8>), FcnError> {
        let header = Header {
            format: FORMAT,
            name: &self.name,
            description: &self.description,
            classes: &self.classes,
            scale: self.scale,
            filters: &self.filters,
            mean: &self.weights.mean,
            sd: &self.weights.sd,
            tensors: self.weights.tensors.iter().map(|(n, s, _)| (n.as_str(), s.as_slice())).collect(),
            trained: &self.trained,
        };
        let json = serde_json::to_vec_pretty(&header)
            .map_err(|e| FcnError::Write { path: "fcn.json".into(), source: std::io::Error::other(e) })?;
        let bin: Vec<u8> =
            self.weights.tensors.iter().flat_map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes())).collect();
        Ok((json, bin))
    }

    /// Writes `dir/fcn.json` and `dir/fcn.bin` (each written to a temporary file, then renamed).
    pub fn write(&self, dir: &Path) -> Result<(), FcnError> {
        let (json, bin) = self.encode()?;
        let fail = |p: &Path| {
            let path = p.display().to_string();
            move |source| FcnError::Write { path, source }
        };
        l2d2_core::files::create_folder(dir).map_err(fail(dir))?;
        l2d2_core::files::write_atomic(&dir.join("fcn.bin"), &bin).map_err(fail(&dir.join("fcn.bin")))?;
        l2d2_core::files::write_atomic(&dir.join("fcn.json"), &json).map_err(fail(&dir.join("fcn.json")))
    }

    /// Writes a folder plugin at `dir`: `plugin.toml` (a segmenter named after the checkpoint,
    /// granted `read:model`), the `learned` plugin's component as `NAME.wasm` and the checkpoint
    /// in `model/`. The folder is staged and swapped in whole.
    pub fn write_plugin(&self, dir: &Path, component: &[u8]) -> Result<(), FcnError> {
        let fail = |p: &Path| {
            let path = p.display().to_string();
            move |source| FcnError::Write { path, source }
        };
        let out = l2d2_plugin::folder::stage_model_segmenter(dir, &self.name, &self.description, component)
            .map_err(fail(dir))?;
        self.write(&out.path().join("model"))?;
        out.commit().map_err(fail(dir))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grey image with a red square and its mask.
    fn square(w: u32, h: u32, at: (u32, u32), side: u32) -> LabelledImage {
        let mut image = RgbaImage::from_pixel(w, h, image::Rgba([120, 120, 120, 255]));
        let mut mask = Mask::empty(w, h);
        for y in at.1..at.1 + side {
            for x in at.0..at.0 + side {
                image.put_pixel(x, y, image::Rgba([200, 30, 30, 255]));
                mask.data[(y * w + x) as usize] = 1;
            }
        }
        LabelledImage { image, prompts: vec!["red cube".into()], truths: vec![mask] }
    }

    #[test]
    fn crops_hold_the_object_and_one_hot_targets() {
        let images = vec![square(80, 72, (30, 20), 10)];
        let classes = classes_of(&images);
        assert_eq!(classes, vec!["background".to_string(), "red cube".into()]);
        let cfg = FcnTrainConfig { scale: 1, crop: 32, crops_per_object: 3, background_crops: 1, ..Default::default() };
        let mut set = TrainingSet::new(classes.clone(), cfg).expect("classes");
        set.add(&images[0]).expect("crops");
        let (xs, ys, rows) = (set.xs, set.ys, set.rows);
        assert_eq!(rows, 4);
        assert_eq!(xs.len(), rows * 3 * 32 * 32);
        assert_eq!(ys.len(), rows * 2 * 32 * 32);
        let plane = 32 * 32;
        for r in 0..rows {
            let t = &ys[r * 2 * plane..(r + 1) * 2 * plane];
            // Every pixel is exactly one class, and red pixels are the object's.
            for p in 0..plane {
                assert_eq!(t[p] + t[plane + p], 1.0);
                let red = xs[r * 3 * plane + p] > 0.7;
                assert_eq!(red, t[plane + p] == 1.0, "row {r} pixel {p}");
            }
            // The object crops hold all 100 of its pixels.
            if r < 3 {
                assert_eq!(t[plane..].iter().sum::<f32>(), 100.0, "row {r}");
            }
        }
    }

    #[test]
    fn bad_training_data_is_named() {
        let small = vec![square(20, 20, (2, 2), 5)];
        let cfg = FcnTrainConfig { crop: 16, ..Default::default() };
        let e = train(&small, &classes_of(&small), &cfg, "t", "test").expect_err("too small");
        assert!(e.to_string().contains("image 0 is 20 x 20, smaller than the 16 x 16 crops (at scale 1/2)"), "{e}");
        let e = train(&small, &["red cube".into()], &cfg, "t", "test").expect_err("no background");
        assert!(e.to_string().contains("must start with \"background\""), "{e}");
        let e = train(&[], &["background".into(), "x".into()], &cfg, "t", "test").expect_err("empty");
        assert!(e.to_string().contains("no images"), "{e}");
    }

    #[test]
    fn checkpoint_lists_every_tensor_in_forward_order() {
        let images = vec![square(64, 64, (20, 20), 12)];
        let classes = classes_of(&images);
        let cfg =
            FcnTrainConfig { scale: 1, crop: 32, filters: vec![4, 8], steps: 2, batch_size: 2, ..Default::default() };
        let (ck, _) = train(&images, &classes, &cfg, "tiny", "a test square").expect("train");
        let names: Vec<(&str, Vec<usize>)> = ck
            .weights
            .tensors
            .iter()
            .map(|(n, s, v)| {
                (n.as_str(), {
                    assert_eq!(v.len(), s.iter().product::<usize>());
                    s.clone()
                })
            })
            .collect();
        assert_eq!(
            names,
            vec![
                ("encoder.0.weight", vec![4, 3, 3, 3]),
                ("encoder.0.bias", vec![4]),
                ("encoder.1.weight", vec![8, 4, 3, 3]),
                ("encoder.1.bias", vec![8]),
                ("decoder.0.weight", vec![8, 4, 2, 2]),
                ("decoder.0.bias", vec![4]),
                ("decoder.1.weight", vec![4, 4, 2, 2]),
                ("decoder.1.bias", vec![4]),
                ("classifier.weight", vec![2, 4, 1, 1]),
                ("classifier.bias", vec![2]),
            ]
        );
        let (json, bin) = ck.encode().expect("encode");
        let total: usize = ck.weights.tensors.iter().map(|(_, _, v)| v.len()).sum();
        assert_eq!(bin.len(), 4 * total);
        let header: serde_json::Value = serde_json::from_slice(&json).expect("json");
        assert_eq!(header["format"], FORMAT);
        assert_eq!(header["classes"][1], "red cube");
        assert_eq!(header["trained"]["crops"], 2 + 2);
    }
}

#[cfg(test)]
mod shrink_tests {
    use super::*;

    #[test]
    fn shrinking_averages_colours_and_class_shares() {
        // A 4 x 2 image: the left 2 x 2 block half red (the object), the right one grey.
        let mut image = RgbaImage::from_pixel(4, 2, image::Rgba([100, 100, 100, 255]));
        let mut mask = Mask::empty(4, 2);
        for (x, y) in [(0, 0), (1, 0)] {
            image.put_pixel(x, y, image::Rgba([200, 0, 0, 255]));
            mask.data[(y * 4 + x) as usize] = 1;
        }
        let li = LabelledImage { image, prompts: vec!["red cube".into()], truths: vec![mask] };
        let classes = classes_of(std::slice::from_ref(&li));
        let small = shrink(&li, 0, &classes, 2).expect("shrink");
        assert_eq!((small.w, small.h), (2, 1));
        assert!((small.rgb[0] - 150.0 / 255.0).abs() < 1e-6);
        assert_eq!(&small.classes[..], &[0.5, 0.5, 1.0, 0.0]);
    }
}
