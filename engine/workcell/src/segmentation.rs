//! What the engine makes of a segmenter's detections: binary masks and their geometry, the
//! choice of one detection per prompt (found, not found, ambiguous), the overlay that shows
//! them, and scores against the renderer's ground-truth instance masks.

use serde::Serialize;

use l2d2_plugin::Detection;
pub use l2d2_plugin::Mask;

/// A detection counts as confident at this score or above.
pub const CONFIDENT_SCORE: f64 = 0.5;
/// Two confident detections of one prompt are the same object when their masks overlap by
/// this intersection over union or more (a backend that reports an object twice).
pub const SAME_OBJECT_IOU: f64 = 0.5;

/// What a segmenter's detections say about one prompt.
#[derive(Debug, Clone, Copy)]
pub enum Choice<'a> {
    /// The detection the engine takes: the highest score.
    Found(&'a Detection),
    /// No detection answers the prompt.
    NotFound,
    /// Two confident detections of different objects answer it: the image shows two things
    /// the prompt could mean. `first` has the higher score.
    Ambiguous {
        /// The highest-scoring detection.
        first: &'a Detection,
        /// The next confident detection of another object.
        second: &'a Detection,
    },
}

impl<'a> Choice<'a> {
    /// The detection to use where one must be used (a rollout goes on): the highest score,
    /// ambiguous or not.
    pub fn best(&self) -> Option<&'a Detection> {
        match self {
            Self::Found(d) | Self::Ambiguous { first: d, .. } => Some(d),
            Self::NotFound => None,
        }
    }

    /// The outcome's name in messages and JSON: `found`, `not-found` or `ambiguous`.
    pub fn label(&self) -> &'static str {
        match self {
            Self::Found(_) => "found",
            Self::NotFound => "not-found",
            Self::Ambiguous { .. } => "ambiguous",
        }
    }
}

/// The engine's choice among `detections` for prompt `prompt_index`.
pub fn choose(detections: &[Detection], prompt_index: usize) -> Choice<'_> {
    let mut mine: Vec<&Detection> = detections.iter().filter(|d| d.prompt_index == prompt_index).collect();
    mine.sort_by(|a, b| b.score.total_cmp(&a.score));
    let Some(first) = mine.first().copied() else { return Choice::NotFound };
    if first.score >= CONFIDENT_SCORE
        && let Some(second) =
            mine[1..].iter().find(|d| d.score >= CONFIDENT_SCORE && d.mask.iou(&first.mask) < SAME_OBJECT_IOU)
    {
        return Choice::Ambiguous { first, second };
    }
    Choice::Found(first)
}

/// One detection as `l2d2 segment --json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct DetectionRow {
    /// The prompt it answers.
    pub prompt: String,
    /// Confidence, 0 to 1.
    pub score: f64,
    /// `[u0, v0, u1, v1]`, pixels (u1, v1 exclusive).
    #[serde(rename = "box")]
    pub bbox: [f64; 4],
    /// `[u, v]`, pixels.
    pub centroid: [f64; 2],
    /// Mask pixels.
    pub area_px: usize,
}

impl DetectionRow {
    /// The row of `d`, which answers `prompt`.
    pub fn of(d: &Detection, prompt: &str) -> Self {
        Self {
            prompt: prompt.to_string(),
            score: d.score,
            bbox: [d.bbox.0.u, d.bbox.0.v, d.bbox.1.u, d.bbox.1.v],
            centroid: [d.centroid.u, d.centroid.v],
            area_px: d.mask.area(),
        }
    }
}

/// Distinct colours for overlays, one per prompt (cycled).
pub const OVERLAY_COLOURS: [[u8; 3]; 6] =
    [[255, 64, 160], [0, 200, 255], [255, 200, 0], [120, 255, 80], [190, 120, 255], [255, 120, 40]];

/// `image` with each detection's mask tinted in its prompt's colour, its box outlined and its
/// centroid crossed.
pub fn overlay(image: &image::RgbaImage, detections: &[Detection]) -> image::RgbaImage {
    let mut out = image.clone();
    let (w, h) = (image.width(), image.height());
    for d in detections {
        let c = OVERLAY_COLOURS[d.prompt_index % OVERLAY_COLOURS.len()];
        if d.mask.width == w && d.mask.height == h {
            for (i, v) in d.mask.data.iter().enumerate() {
                if *v != 0 {
                    let p = out.get_pixel_mut(i as u32 % w, i as u32 / w);
                    for (v, tint) in p.0.iter_mut().zip(c) {
                        *v = ((u16::from(*v) + u16::from(tint)) / 2) as u8;
                    }
                }
            }
        }
        let mut put = |x: i64, y: i64| {
            if x >= 0 && y >= 0 && x < i64::from(w) && y < i64::from(h) {
                out.put_pixel(x as u32, y as u32, image::Rgba([c[0], c[1], c[2], 255]));
            }
        };
        let (u0, v0) = (d.bbox.0.u.floor() as i64, d.bbox.0.v.floor() as i64);
        let (u1, v1) = (d.bbox.1.u.ceil() as i64 - 1, d.bbox.1.v.ceil() as i64 - 1);
        for t in 0..2 {
            for x in u0..=u1 {
                put(x, v0 - t);
                put(x, v1 + t);
            }
            for y in v0..=v1 {
                put(u0 - t, y);
                put(u1 + t, y);
            }
        }
        let (cu, cv) = (d.centroid.u.floor() as i64, d.centroid.v.floor() as i64);
        for r in -6..=6 {
            put(cu + r, cv);
            put(cu, cv + r);
        }
    }
    out
}

/// How well one detection matches one object's ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MaskScore {
    /// Intersection over union of the masks (0 when the object was not found).
    pub iou: f64,
    /// Distance between the detection's centroid and the ground truth's, pixels (None when
    /// not found).
    pub centroid_error_px: Option<f64>,
}

impl MaskScore {
    /// The score of `choice` against the ground-truth mask `truth`.
    pub fn of(choice: &Choice, truth: &Mask) -> Self {
        match choice.best() {
            None => Self { iou: 0.0, centroid_error_px: None },
            Some(d) => {
                Self { iou: d.mask.iou(truth), centroid_error_px: truth.centroid().map(|c| d.centroid.distance(&c)) }
            }
        }
    }
}

pub mod evaluation;
pub mod fcn;

#[cfg(test)]
mod tests;
