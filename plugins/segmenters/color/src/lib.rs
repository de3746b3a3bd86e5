//! `color`: segments objects by the colour word of each prompt ("red cube", "blue bowl",
//! "green bin", ...): pixels of that hue with enough saturation, the largest connected blob.

use l2d2_sdk::prelude::*;

#[derive(Default)]
struct Color;

/// A colour a prompt may name: hue in degrees, or a grey level when `hue` is `None`.
struct Named {
    word: &'static str,
    hue: Option<f32>,
    /// For greys: the value range.
    value: (f32, f32),
}

const COLOURS: &[Named] = &[
    Named { word: "red", hue: Some(0.0), value: (0.0, 1.0) },
    Named { word: "orange", hue: Some(28.0), value: (0.0, 1.0) },
    Named { word: "yellow", hue: Some(50.0), value: (0.0, 1.0) },
    Named { word: "green", hue: Some(130.0), value: (0.0, 1.0) },
    Named { word: "cyan", hue: Some(185.0), value: (0.0, 1.0) },
    Named { word: "blue", hue: Some(224.0), value: (0.0, 1.0) },
    Named { word: "purple", hue: Some(280.0), value: (0.0, 1.0) },
    Named { word: "pink", hue: Some(330.0), value: (0.0, 1.0) },
    Named { word: "white", hue: None, value: (0.85, 1.01) },
    Named { word: "silver", hue: None, value: (0.62, 0.84) },
    Named { word: "grey", hue: None, value: (0.35, 0.62) },
    Named { word: "gray", hue: None, value: (0.35, 0.62) },
    Named { word: "black", hue: None, value: (0.0, 0.2) },
];

/// Half-width of the hue window, degrees.
const HUE_TOLERANCE: f32 = 18.0;
/// Saturation a coloured pixel needs.
const MIN_SATURATION: f32 = 0.4;
/// Greys must be at most this saturated.
const MAX_GREY_SATURATION: f32 = 0.12;
/// Blobs smaller than this are noise.
const MIN_AREA: usize = 12;

fn hsv(r: u8, g: u8, b: u8) -> (f32, f32, f32) {
    let (r, g, b) = (f32::from(r) / 255.0, f32::from(g) / 255.0, f32::from(b) / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d <= 1e-6 {
        0.0
    } else if max == r {
        60.0 * (((g - b) / d).rem_euclid(6.0))
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    let s = if max <= 1e-6 { 0.0 } else { d / max };
    (h, s, max)
}

fn matches(c: &Named, (h, s, v): (f32, f32, f32)) -> bool {
    match c.hue {
        Some(target) => {
            let dh = (h - target).abs();
            s >= MIN_SATURATION && v > 0.12 && dh.min(360.0 - dh) <= HUE_TOLERANCE
        }
        None => s <= MAX_GREY_SATURATION && v >= c.value.0 && v < c.value.1,
    }
}

/// The largest 4-connected blob of `mask`, as its pixel indices.
fn largest_blob(mask: &[bool], width: usize, height: usize) -> Vec<usize> {
    let mut seen = vec![false; mask.len()];
    let mut best: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let mut blob = Vec::new();
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            blob.push(i);
            let (x, y) = (i % width, i / width);
            let mut visit = |j: usize| {
                if mask[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < width {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - width);
            }
            if y + 1 < height {
                visit(i + width);
            }
        }
        if blob.len() > best.len() {
            best = blob;
        }
    }
    best
}

impl Segmenter for Color {
    fn info() -> SegmenterInfo {
        SegmenterInfo {
            name: "color".into(),
            description:
                "Segments objects by the colour word of each prompt (red, blue, green, yellow, ...) in RGB images."
                    .into(),
        }
    }

    fn segment(&mut self, image: &Image, prompts: &[String]) -> Result<Vec<Detection>> {
        let (w, h) = (image.width as usize, image.height as usize);
        if image.rgba.len() != w * h * 4 {
            l2d2_sdk::bail!("image is {w} x {h} but holds {} bytes, not {}", image.rgba.len(), w * h * 4);
        }
        let pixels: Vec<(f32, f32, f32)> = image.rgba.chunks_exact(4).map(|p| hsv(p[0], p[1], p[2])).collect();
        let mut out = Vec::new();
        for (k, prompt) in prompts.iter().enumerate() {
            let lower = prompt.to_lowercase();
            let Some(colour) =
                lower.split(|c: char| !c.is_alphabetic()).find_map(|word| COLOURS.iter().find(|c| c.word == word))
            else {
                host::warn(&format!("prompt \"{prompt}\" names no colour this segmenter knows; skipped"));
                continue;
            };
            let mask: Vec<bool> = pixels.iter().map(|p| matches(colour, *p)).collect();
            let blob = largest_blob(&mask, w, h);
            if blob.len() < MIN_AREA {
                continue;
            }
            let mut data = vec![0u8; w * h];
            let (mut su, mut sv) = (0.0f64, 0.0f64);
            let (mut u0, mut v0, mut u1, mut v1) = (w, h, 0usize, 0usize);
            for &i in &blob {
                data[i] = 1;
                let (x, y) = (i % w, i / w);
                su += x as f64 + 0.5;
                sv += y as f64 + 0.5;
                u0 = u0.min(x);
                v0 = v0.min(y);
                u1 = u1.max(x + 1);
                v1 = v1.max(y + 1);
            }
            let n = blob.len() as f64;
            out.push(Detection {
                prompt_index: k as u32,
                label: prompt.clone(),
                score: 1.0 - (-n / 150.0).exp(),
                mask: Mask { width: image.width, height: image.height, data },
                centroid: Pixel::new(su / n, sv / n),
                bbox: Bbox { min: Pixel::new(u0 as f64, v0 as f64), max: Pixel::new(u1 as f64, v1 as f64) },
            });
        }
        Ok(out)
    }
}

l2d2_sdk::export_segmenter!(Color);
