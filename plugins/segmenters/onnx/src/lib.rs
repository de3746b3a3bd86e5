//! `onnx`: bring your own model. Runs an ONNX segmentation model with tract (pure Rust)
//! inside the sandbox.
//!
//! The model: `model/model.onnx`, `model/labels.txt` and `model/name.txt` (the manifest's
//! name) in the plugin's folder when it is
//! installed as a folder plugin with the capability `read:model` (what `l2d2 segment-onnx`
//! writes), otherwise the model compiled in (the `learned` segmenter's U-Net written as ONNX by
//! `model/make_model.py`). The convention a model follows ([`convention`]):
//!
//! - one input, float32 `[1, 3, H, W]`, RGB in 0..1. `H` and `W` may be named (the image is
//!   fed at its own size) or fixed (the image is resized to them);
//! - outputs named `masks` (float32 `[N, h, w]`, each pixel's probability of belonging to the
//!   detection, at any size: it is scaled to the image), `scores` (float32 `[N]`) and
//!   `class_ids` (int64 or int32 `[N]`, a 0-based line of `labels.txt`).
//!
//! Each prompt must be a line of `labels.txt` (any case). The masks of the prompts' classes
//! scored 0.05 or more are brought to the image's size (edges guided by the image's colours,
//! [`l2d2_sdk::upsample_classes`]) and each pixel goes to the most probable of them when that
//! is above 0.5; each mask's pixels are split into connected blobs, and blobs of at least 12
//! pixels and a quarter of the mask's largest are detections, scored by the model's score times
//! the blob's mean probability. So a semantic model (one mask per class) and an instance model (one mask per
//! object) both work, and two objects of one class give two detections, which the engine calls
//! ambiguous.

mod convention;

use std::sync::{Arc, OnceLock};

use l2d2_sdk::prelude::*;
use tract_onnx::prelude::*;

use convention::{InputSize, Outputs};

/// The model compiled in.
const BUILTIN_ONNX: &[u8] = include_bytes!("../model/model.onnx");
const BUILTIN_LABELS: &str = include_str!("../model/labels.txt");
/// The granted folder a user's model is read from.
const MODEL_DIR: &str = "model";

/// Blobs smaller than this are noise.
const MIN_AREA: usize = 12;
/// Blobs smaller than this share of the mask's largest are fragments, not another object.
const MIN_SHARE_OF_LARGEST: f64 = 0.25;
/// Masks the model scores lower than this are not considered (an instance model's empty slots).
const MIN_SCORE: f32 = 0.05;
/// Most masks considered in one call (the labels of pixels are bytes).
const MAX_MASKS: usize = 255;

/// A model as loaded, before its input size is fixed.
struct Loaded {
    /// Where it came from, for messages.
    origin: String,
    model: InferenceModel,
    labels: Vec<String>,
    input: InputSize,
    outputs: Outputs,
    description: String,
}

fn read(file: &str) -> std::result::Result<Vec<u8>, String> {
    std::fs::read(format!("{MODEL_DIR}/{file}")).map_err(|e| format!("cannot read {MODEL_DIR}/{file}: {e}"))
}

fn read_text(file: &str) -> std::result::Result<String, String> {
    String::from_utf8(read(file)?).map_err(|_| format!("{MODEL_DIR}/{file} is not UTF-8 text"))
}

/// The segmenter's name: `model/name.txt` (the manifest's name) in a folder plugin. Read apart
/// from the model, so a model that does not load still loads as a plugin and `segment` reports
/// the whole reason.
fn name() -> String {
    if std::fs::metadata(MODEL_DIR).is_ok() {
        read_text("name.txt").map(|n| n.trim().to_string()).unwrap_or_else(|e| format!("onnx ({e})"))
    } else {
        "onnx".into()
    }
}

fn load() -> std::result::Result<Loaded, String> {
    let (origin, bytes, labels) = if std::fs::metadata(MODEL_DIR).is_ok() {
        let labels = read_text("labels.txt")?;
        let labels = convention::parse_labels(&labels).map_err(|e| format!("{MODEL_DIR}/labels.txt: {e}"))?;
        (format!("{MODEL_DIR}/model.onnx"), read("model.onnx")?, labels)
    } else {
        let labels = convention::parse_labels(BUILTIN_LABELS).map_err(|e| format!("the built-in labels.txt: {e}"))?;
        ("the built-in model.onnx".to_string(), BUILTIN_ONNX.to_vec(), labels)
    };
    let onnx = tract_onnx::onnx();
    let proto = onnx
        .proto_model_for_read(&mut bytes.as_slice())
        .map_err(|e| format!("{origin}: not a readable ONNX model: {e:#}"))?;
    let description = proto.doc_string.clone();
    let graph = proto.graph.as_ref().ok_or_else(|| format!("{origin}: the model has no graph"))?;
    let input = convention::input_size(graph).map_err(|e| format!("{origin}: {e}"))?;
    let model = onnx.model_for_proto_model(&proto).map_err(|e| format!("{origin}: tract cannot load it: {e:#}"))?;
    let outputs = Outputs::find(&model).map_err(|e| format!("{origin}: {e}"))?;
    Ok(Loaded { origin, model, labels, input, outputs, description })
}

/// The model, loaded once per instance.
fn loaded() -> &'static std::result::Result<Loaded, String> {
    static MODEL: OnceLock<std::result::Result<Loaded, String>> = OnceLock::new();
    MODEL.get_or_init(load)
}

type Plan = Arc<TypedRunnableModel>;

/// The model optimised for the last input size it ran at (every image of a run is usually
/// the same size; optimising takes longer than running).
#[derive(Default)]
struct Onnx {
    plan: Option<((usize, usize), Plan)>,
}

impl Onnx {
    fn plan(&mut self, m: &Loaded, w: usize, h: usize) -> std::result::Result<Plan, String> {
        if let Some((size, plan)) = &self.plan
            && *size == (w, h)
        {
            return Ok(plan.clone());
        }
        let plan = m
            .model
            .clone()
            .with_input_fact(0, f32::fact([1, 3, h, w]).into())
            .and_then(|model| model.into_optimized())
            .and_then(|model| model.into_runnable())
            .map_err(|e| format!("{}: cannot run it on a {w} x {h} input: {e:#}", m.origin))?;
        self.plan = Some(((w, h), plan.clone()));
        Ok(plan)
    }
}

impl Segmenter for Onnx {
    fn info() -> SegmenterInfo {
        match loaded() {
            Ok(m) => SegmenterInfo {
                name: name(),
                description: if m.description.is_empty() {
                    format!("an ONNX model answering: {}", m.labels.join(", "))
                } else {
                    m.description.clone()
                },
            },
            Err(e) => SegmenterInfo { name: name(), description: format!("model not loaded: {e}") },
        }
    }

    fn segment(&mut self, image: &Image, prompts: &[String]) -> Result<Vec<Detection>> {
        let m = loaded().as_ref().map_err(|e| Error::msg(e.clone()))?;
        let (w, h) = (image.width as usize, image.height as usize);
        if w == 0 || h == 0 || image.rgba.len() != w * h * 4 {
            l2d2_sdk::bail!("image is {w} x {h} but holds {} bytes, not {}", image.rgba.len(), w * h * 4);
        }
        let mut asked = Vec::with_capacity(prompts.len());
        for prompt in prompts {
            let want = prompt.trim().to_lowercase();
            match m.labels.iter().position(|c| c.to_lowercase() == want) {
                Some(c) => asked.push(c),
                None => l2d2_sdk::bail!(
                    "prompt \"{prompt}\" is not a label of {} ({}); it knows: {}",
                    m.origin,
                    if m.origin.starts_with("the built-in") { "the built-in labels.txt" } else { "model/labels.txt" },
                    m.labels.join(", ")
                ),
            }
        }
        let (iw, ih) = m.input.for_image(w, h);
        let input = convention::image_tensor(&image.rgba, w, h, iw, ih);
        let plan = self.plan(m, iw, ih).map_err(Error::msg)?;
        let values =
            plan.run(tvec!(input.into())).map_err(|e| Error::msg(format!("{}: running it failed: {e:#}", m.origin)))?;
        let result = m.outputs.read(&values, m.labels.len()).map_err(|e| Error::msg(format!("{}: {e}", m.origin)))?;
        drop(values);
        // One channel per mask of an asked class after a background channel (one minus the
        // most probable mask), so each pixel goes to the most probable mask above 0.5.
        let mut channels: Vec<usize> = (0..result.scores.len())
            .filter(|&n| asked.contains(&result.class_ids[n]) && result.scores[n] >= MIN_SCORE)
            .collect();
        channels.sort_by(|&a, &b| result.scores[b].total_cmp(&result.scores[a]));
        channels.truncate(MAX_MASKS);
        let k = channels.len() + 1;
        let (mw, mh) = result.mask_size();
        let mut probs = vec![0f32; mw * mh * k];
        for (j, &n) in channels.iter().enumerate() {
            for (i, &v) in result.mask(n).iter().enumerate() {
                probs[i * k + j + 1] = v.clamp(0.0, 1.0);
            }
        }
        for p in probs.chunks_exact_mut(k) {
            p[0] = 1.0 - p[1..].iter().fold(0f32, |a, &b| a.max(b));
        }
        let pixels = if (mw, mh) == (w, h) {
            let mut label = Vec::with_capacity(w * h);
            let mut prob = Vec::with_capacity(w * h);
            for p in probs.chunks_exact(k) {
                let (j, v) =
                    p.iter().enumerate().fold((0, f32::NEG_INFINITY), |m, (j, &v)| if v > m.1 { (j, v) } else { m });
                label.push(j as u8);
                prob.push(v);
            }
            l2d2_sdk::PixelClasses { label, prob }
        } else {
            let guide = l2d2_sdk::shrink_rgb(&image.rgba, w, h, mw, mh);
            let ratio = (mw as f32 / w as f32, mh as f32 / h as f32);
            l2d2_sdk::upsample_classes(&probs, k, mw, mh, ratio, &guide, &image.rgba, w, h)
        };
        drop(probs);
        let mut out = Vec::new();
        for (p, prompt) in prompts.iter().enumerate() {
            for (j, &n) in channels.iter().enumerate().filter(|(_, n)| result.class_ids[**n] == asked[p]) {
                let mine = (j + 1) as u8;
                let mask: Vec<bool> = pixels.label.iter().map(|&l| l == mine).collect();
                for blob in &l2d2_sdk::object_blobs(&mask, w, h, MIN_AREA, MIN_SHARE_OF_LARGEST) {
                    let mean = blob.iter().map(|&i| f64::from(pixels.prob[i])).sum::<f64>() / blob.len() as f64;
                    let score = (f64::from(result.scores[n]) * mean).clamp(0.0, 1.0);
                    out.push(l2d2_sdk::blob_detection(blob, p, prompt, score, image.width, image.height));
                }
            }
        }
        Ok(out)
    }
}

l2d2_sdk::export_segmenter!(Onnx);
