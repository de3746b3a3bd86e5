//! Segmenter plugins: find prompted objects in an image.

use crate::Result;
use crate::types::{Detection, Image};

pub use crate::segmenter_bindings::exports::l2d2::plugin::segmenter_api::SegmenterInfo;

/// A segmentation backend. One instance per loaded plugin (made with [`Default`]); it may
/// keep state (a loaded model) in `self`.
pub trait Segmenter: Default + 'static {
    /// Its name (equal to the manifest's) and what it does.
    fn info() -> SegmenterInfo;

    /// Detections for each prompt found in `image`: zero or more per prompt, each with the
    /// index of the prompt it answers, a score, a mask, a box and a centroid.
    ///
    /// Report each object once and each distinct object as a detection of its own: per prompt
    /// the engine takes the highest score, and two detections scoring 0.5 or more whose masks
    /// overlap less than half make the prompt ambiguous (`l2d2 segment` says so, `l2d2 synth`
    /// refuses it; a rollout takes the best). `l2d2 segment-eval --segmenter NAME` measures a
    /// backend against the renderer's ground-truth masks.
    fn segment(&mut self, image: &Image, prompts: &[String]) -> Result<Vec<Detection>>;
}

/// Exports a type implementing [`Segmenter`](crate::Segmenter) as the plugin's segmenter.
#[macro_export]
macro_rules! export_segmenter {
    ($t:ty) => {
        const _: () = {
            use $crate::segmenter_bindings::exports::l2d2::plugin::segmenter_api as api;
            use $crate::types as t;

            ::std::thread_local! {
                static INSTANCE: ::core::cell::RefCell<::core::option::Option<$t>> =
                    const { ::core::cell::RefCell::new(::core::option::Option::None) };
            }

            struct Export;

            impl api::Guest for Export {
                fn info() -> api::SegmenterInfo {
                    <$t as $crate::Segmenter>::info()
                }
                fn segment(
                    image: t::Image,
                    prompts: ::std::vec::Vec<::std::string::String>,
                ) -> ::core::result::Result<::std::vec::Vec<t::Detection>, ::std::string::String> {
                    $crate::__private::with_instance(&INSTANCE, |s| $crate::Segmenter::segment(s, &image, &prompts))
                        .map_err(::std::string::String::from)
                }
            }

    $crate::segmenter_bindings::export!(Export with_types_in $crate::segmenter_bindings);
        };
    };
}

/// The 4-connected blobs of a row-major `width` x `height` mask, each as its pixel indices
/// (row-major, `y * width + x`), in the order their first pixel is met.
pub fn blobs(mask: &[bool], width: usize, height: usize) -> Vec<Vec<usize>> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len().min(width * height) {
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
        out.push(blob);
    }
    out
}

/// The blobs of a mask that are objects rather than noise or fragments: at least `min_area`
/// pixels and at least `min_share` of the largest blob's area, largest first.
pub fn object_blobs(mask: &[bool], width: usize, height: usize, min_area: usize, min_share: f64) -> Vec<Vec<usize>> {
    let mut found: Vec<Vec<usize>> = blobs(mask, width, height).into_iter().filter(|b| b.len() >= min_area).collect();
    found.sort_by_key(|b| std::cmp::Reverse(b.len()));
    let largest = found.first().map_or(0, Vec::len);
    found.retain(|b| b.len() as f64 >= largest as f64 * min_share);
    found
}

/// The detection of one blob (pixel indices as [`blobs`] gives them) answering prompt
/// `prompt_index`: its mask over the whole `width` x `height` image, its box (pixel edges) and
/// its centroid (pixel centres).
pub fn blob_detection(
    blob: &[usize],
    prompt_index: usize,
    prompt: &str,
    score: f64,
    width: u32,
    height: u32,
) -> Detection {
    use crate::types::{Bbox, Mask, Pixel};
    let w = width as usize;
    let mut data = vec![0u8; w * height as usize];
    let (mut su, mut sv) = (0.0f64, 0.0f64);
    let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0usize, 0usize);
    for &i in blob {
        data[i] = 1;
        let (x, y) = (i % w, i / w);
        su += x as f64 + 0.5;
        sv += y as f64 + 0.5;
        u0 = u0.min(x);
        v0 = v0.min(y);
        u1 = u1.max(x + 1);
        v1 = v1.max(y + 1);
    }
    let n = (blob.len() as f64).max(1.0);
    Detection {
        prompt_index: prompt_index as u32,
        label: prompt.to_string(),
        score,
        mask: Mask { width, height, data },
        centroid: Pixel::new(su / n, sv / n),
        bbox: Bbox { min: Pixel::new(u0.min(u1) as f64, v0.min(v1) as f64), max: Pixel::new(u1 as f64, v1 as f64) },
    }
}
