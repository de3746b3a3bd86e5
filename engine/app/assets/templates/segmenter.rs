//! A complete l2d2 segmenter in one file: every prompt that starts with "red" is answered with
//! the largest set of strongly red pixels, the others with nothing. Replace `segment` with your
//! own model (see the SDK's docs for `host::LearnedModel` and the `read:DIR` capability to load
//! weights from the plugin's folder).

use l2d2_sdk::prelude::*;

#[derive(Default)]
struct Reddest;

impl Segmenter for Reddest {
    fn info() -> SegmenterInfo {
        SegmenterInfo { name: "__NAME__".into(), description: "Finds the red pixels for prompts starting with 'red'.".into() }
    }

    fn segment(&mut self, image: &Image, prompts: &[String]) -> Result<Vec<Detection>> {
        let (w, h) = (image.width as usize, image.height as usize);
        ensure!(image.rgba.len() == w * h * 4, "image is {w} x {h} but holds {} bytes", image.rgba.len());
        let red: Vec<u8> = image
            .rgba
            .chunks_exact(4)
            .map(|p| u8::from(p[0] > 150 && u16::from(p[1]) + u16::from(p[2]) < 160))
            .collect();
        let area = red.iter().filter(|v| **v == 1).count();
        let mut out = Vec::new();
        for (k, prompt) in prompts.iter().enumerate() {
            if !prompt.to_lowercase().starts_with("red") || area == 0 {
                continue;
            }
            let (mut su, mut sv, mut u0, mut v0, mut u1, mut v1) = (0.0, 0.0, w, h, 0, 0);
            for (i, _) in red.iter().enumerate().filter(|(_, v)| **v == 1) {
                let (x, y) = (i % w, i / w);
                su += x as f64 + 0.5;
                sv += y as f64 + 0.5;
                (u0, v0, u1, v1) = (u0.min(x), v0.min(y), u1.max(x + 1), v1.max(y + 1));
            }
            let n = area as f64;
            out.push(Detection {
                prompt_index: k as u32,
                label: prompt.clone(),
                score: 1.0 - (-n / 100.0).exp(),
                mask: Mask { width: image.width, height: image.height, data: red.clone() },
                centroid: Pixel::new(su / n, sv / n),
                bbox: Bbox { min: Pixel::new(u0 as f64, v0 as f64), max: Pixel::new(u1 as f64, v1 as f64) },
            });
        }
        Ok(out)
    }
}

l2d2_sdk::export_segmenter!(Reddest);
