//! `learned`: a small fully-convolutional segmenter (a U-Net) that the engine trains with burn
//! on rendered images and their ground-truth masks (`l2d2 segment-train`), run here, inside
//! the sandbox, on the whole image at full size.
//!
//! The model it runs: `model/fcn.json` and `model/fcn.bin` in the plugin's folder when it is
//! installed as a folder plugin with the capability `read:model` (what `l2d2 segment-train
//! --out` writes), otherwise the model compiled into it (trained on the built-in tasks'
//! objects). Each prompt must be one of the model's classes (any case). Every pixel takes the
//! most probable of the background and the prompted classes, so a class the image is not asked
//! about cannot claim pixels; each connected blob of a prompt's pixels of at least 12 pixels and
//! a quarter of the prompt's largest blob is a detection, scored by its mean probability
//! (discounted for blobs of a few hundred pixels or fewer). Two
//! objects of one class give two detections, which the engine calls ambiguous.

mod net;

use std::sync::OnceLock;

use l2d2_sdk::prelude::*;

use net::Net;

/// The model compiled in.
const BUILTIN_JSON: &[u8] = include_bytes!("../model/fcn.json");
const BUILTIN_BIN: &[u8] = include_bytes!("../model/fcn.bin");
/// The granted folder a retrained model is read from.
const MODEL_DIR: &str = "model";

/// Blobs smaller than this are noise.
const MIN_AREA: usize = 12;
/// A blob of this many pixels keeps 63% of its mean probability as its score, one of five
/// times that 99%.
const SIZE_SCALE: f64 = 100.0;
/// Blobs smaller than this share of the prompt's largest are fragments, not another object.
const MIN_SHARE_OF_LARGEST: f64 = 0.25;

/// The model, loaded once per instance: from the granted folder when there is one.
fn model() -> &'static Result<Net, String> {
    static NET: OnceLock<Result<Net, String>> = OnceLock::new();
    NET.get_or_init(|| {
        if std::fs::metadata(MODEL_DIR).is_ok() {
            let read = |f: &str| {
                std::fs::read(format!("{MODEL_DIR}/{f}")).map_err(|e| format!("cannot read {MODEL_DIR}/{f}: {e}"))
            };
            Net::parse(&read("fcn.json")?, &read("fcn.bin")?).map_err(|e| format!("{MODEL_DIR}/{e}"))
        } else {
            Net::parse(BUILTIN_JSON, BUILTIN_BIN).map_err(|e| format!("the built-in model: {e}"))
        }
    })
}

#[derive(Default)]
struct Learned;

impl Segmenter for Learned {
    fn info() -> SegmenterInfo {
        match model() {
            Ok(net) => SegmenterInfo { name: net.header.name.clone(), description: net.header.description.clone() },
            // The engine refuses a name that is not the manifest's and shows this one: the
            // reason travels in it.
            Err(e) => SegmenterInfo { name: format!("learned (model not loaded: {e})"), description: e.clone() },
        }
    }

    fn segment(&mut self, image: &Image, prompts: &[String]) -> Result<Vec<Detection>> {
        let net = model().as_ref().map_err(|e| Error::msg(e.clone()))?;
        let (w, h) = (image.width as usize, image.height as usize);
        if w == 0 || h == 0 || image.rgba.len() != w * h * 4 {
            l2d2_sdk::bail!("image is {w} x {h} but holds {} bytes, not {}", image.rgba.len(), w * h * 4);
        }
        if prompts.len() > 254 {
            l2d2_sdk::bail!("{} prompts; at most 254 a call", prompts.len());
        }
        let classes = &net.header.classes;
        let mut asked = Vec::with_capacity(prompts.len());
        for prompt in prompts {
            let want = prompt.trim().to_lowercase();
            match classes.iter().skip(1).position(|c| c.to_lowercase() == want) {
                Some(c) => asked.push(c),
                None => l2d2_sdk::bail!(
                    "prompt \"{prompt}\" is not a class of the model '{}'; it knows: {} (retrain it for other objects with `l2d2 segment-train`)",
                    net.header.name,
                    classes[1..].join(", ")
                ),
            }
        }
        let labels = net.label(&image.rgba, w, h, &asked);
        let mut out = Vec::new();
        for (k, prompt) in prompts.iter().enumerate() {
            // A prompt given twice answers with the first one's pixels.
            let first = asked.iter().position(|&c| c == asked[k]).unwrap_or(k);
            let mine = (first + 1) as u8;
            let mask: Vec<bool> = labels.label.iter().map(|&l| l == mine).collect();
            for blob in &l2d2_sdk::object_blobs(&mask, w, h, MIN_AREA, MIN_SHARE_OF_LARGEST) {
                // Mean probability, discounted for small blobs (specks beside the object).
                let mean = blob.iter().map(|&i| f64::from(labels.prob[i])).sum::<f64>() / blob.len() as f64;
                let score = mean * (1.0 - (-(blob.len() as f64) / SIZE_SCALE).exp());
                out.push(l2d2_sdk::blob_detection(blob, k, prompt, score, image.width, image.height));
            }
        }
        Ok(out)
    }
}

l2d2_sdk::export_segmenter!(Learned);
