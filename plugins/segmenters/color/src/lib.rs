//! `color`: segments objects by the colour word of each prompt ("red cube", "blue bowl",
//! "green bin", ...): pixels of that hue with enough saturation, closed over small gaps (sensor
//! noise, JPEG blocks) with their holes filled (a bowl's contents, also where an occluder
//! breaks the rim), one detection per connected blob of at least a quarter of the largest one's
//! area. Two objects of one colour give two detections, which the engine calls ambiguous.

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
/// Gaps up to twice this many pixels wide are closed.
const CLOSE_RADIUS: usize = 2;
/// Holes count as enclosed when gaps up to twice this wide would enclose them.
const SEAL_RADIUS: usize = 12;
/// Blobs smaller than this share of the largest are parts of it or noise, not another object.
const MIN_SHARE_OF_LARGEST: f64 = 0.25;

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

/// One pass of a (2r+1)-wide square max (`dilate`) or min filter along rows or columns;
/// outside the image counts as unset for a max and as set for a min, so closing keeps objects
/// that touch the border.
fn filter_pass(mask: &[bool], width: usize, height: usize, r: usize, dilate: bool, along_rows: bool) -> Vec<bool> {
    let (lines, len) = if along_rows { (height, width) } else { (width, height) };
    let at = |line: usize, k: usize| if along_rows { line * width + k } else { k * width + line };
    let mut out = vec![false; mask.len()];
    for line in 0..lines {
        // Running count of set pixels in the window.
        let mut count = 0usize;
        for k in 0..r.min(len) {
            count += usize::from(mask[at(line, k)]);
        }
        for k in 0..len {
            if k + r < len {
                count += usize::from(mask[at(line, k + r)]);
            }
            if k > r {
                count -= usize::from(mask[at(line, k - r - 1)]);
            }
            let lo = k.saturating_sub(r);
            let hi = (k + r).min(len - 1);
            let inside = hi - lo + 1;
            out[at(line, k)] = if dilate { count > 0 } else { count == inside };
        }
    }
    out
}

/// Morphological closing with a square of side 2r+1.
fn close(mask: &[bool], width: usize, height: usize, r: usize) -> Vec<bool> {
    let d = filter_pass(&filter_pass(mask, width, height, r, true, true), width, height, r, true, false);
    filter_pass(&filter_pass(&d, width, height, r, false, true), width, height, r, false, false)
}

/// A blob's box: (x0, y0, x1, y1), inclusive.
fn bounds(blob: &[usize], width: usize) -> (usize, usize, usize, usize) {
    blob.iter().fold((usize::MAX, usize::MAX, 0, 0), |(x0, y0, x1, y1), &i| {
        let (x, y) = (i % width, i / width);
        (x0.min(x), y0.min(y), x1.max(x), y1.max(y))
    })
}

/// Blobs whose boxes overlap (within the closing gap) are parts of one object an occluder
/// split, merged into one.
fn merge_overlapping(mut blobs: Vec<Vec<usize>>, width: usize) -> Vec<Vec<usize>> {
    blobs.retain(|b| b.len() >= MIN_AREA);
    let g = 2 * CLOSE_RADIUS;
    loop {
        let boxes: Vec<_> = blobs.iter().map(|b| bounds(b, width)).collect();
        let pair = (0..blobs.len()).find_map(|a| {
            (a + 1..blobs.len())
                .find(|&b| {
                    let (p, q) = (boxes[a], boxes[b]);
                    p.0 <= q.2 + g && q.0 <= p.2 + g && p.1 <= q.3 + g && q.1 <= p.3 + g
                })
                .map(|b| (a, b))
        });
        let Some((a, b)) = pair else { return blobs };
        let other = blobs.swap_remove(b);
        blobs[a].extend(other);
    }
}

/// Saturation a pixel enclosed by an object's outline needs to count as its contents.
const MIN_CONTENTS_SATURATION: f32 = 0.3;

/// `blob` with the coloured pixels inside its convex outline added: a container's contents
/// (cereal in a bowl) belong to it, also where an occluder breaks the rim; grey occluders
/// (the gripper, a spoon) and the table inside the outline do not.
fn with_contents(mut blob: Vec<usize>, pixels: &[(f32, f32, f32)], width: usize) -> Vec<usize> {
    let hull = convex_hull(&blob, width);
    if hull.len() < 3 {
        return blob;
    }
    let (x0, y0, x1, y1) = bounds(&blob, width);
    let mut member = std::collections::HashSet::with_capacity(blob.len());
    member.extend(blob.iter().copied());
    for y in y0..=y1 {
        for x in x0..=x1 {
            let i = y * width + x;
            if member.contains(&i) || pixels[i].1 < MIN_CONTENTS_SATURATION {
                continue;
            }
            if inside(&hull, (x as f64 + 0.5, y as f64 + 0.5)) {
                blob.push(i);
            }
        }
    }
    blob
}

/// The convex hull of the blob's pixel centres, counter-clockwise in image coordinates
/// (Andrew's monotone chain over each row's end pixels).
fn convex_hull(blob: &[usize], width: usize) -> Vec<(f64, f64)> {
    let mut ends: std::collections::BTreeMap<usize, (usize, usize)> = std::collections::BTreeMap::new();
    for &i in blob {
        let (x, y) = (i % width, i / width);
        let e = ends.entry(y).or_insert((x, x));
        e.0 = e.0.min(x);
        e.1 = e.1.max(x);
    }
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(ends.len() * 2);
    for (y, (a, b)) in &ends {
        pts.push((*a as f64 + 0.5, *y as f64 + 0.5));
        pts.push((*b as f64 + 0.5, *y as f64 + 0.5));
    }
    pts.sort_by(|p, q| p.partial_cmp(q).unwrap_or(std::cmp::Ordering::Equal));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Whether `p` lies inside (or on) the convex polygon `hull` (counter-clockwise).
fn inside(hull: &[(f64, f64)], p: (f64, f64)) -> bool {
    (0..hull.len()).all(|i| {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) >= -1e-9
    })
}

/// The unset pixels of `mask` that no path of unset pixels joins to the image border.
fn holes(mask: &[bool], width: usize, height: usize) -> Vec<bool> {
    let mut outside = vec![false; mask.len()];
    let mut stack: Vec<usize> = Vec::new();
    for x in 0..width {
        stack.push(x);
        stack.push((height - 1) * width + x);
    }
    for y in 0..height {
        stack.push(y * width);
        stack.push(y * width + width - 1);
    }
    while let Some(i) = stack.pop() {
        if mask[i] || outside[i] {
            continue;
        }
        outside[i] = true;
        let (x, y) = (i % width, i / width);
        if x > 0 {
            stack.push(i - 1);
        }
        if x + 1 < width {
            stack.push(i + 1);
        }
        if y > 0 {
            stack.push(i - width);
        }
        if y + 1 < height {
            stack.push(i + width);
        }
    }
    mask.iter().zip(&outside).map(|(m, o)| !m && !o).collect()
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
            // Holes are found in a mask closed over wider gaps, so a rim broken by an occluder
            // still encloses its contents; only the enclosed pixels are added, not the gap.
            let sealed = holes(&close(&mask, w, h, SEAL_RADIUS), w, h);
            let filled: Vec<bool> =
                close(&mask, w, h, CLOSE_RADIUS).iter().zip(&sealed).map(|(m, hole)| *m || *hole).collect();
            let mut found: Vec<Vec<usize>> = merge_overlapping(l2d2_sdk::blobs(&filled, w, h), w)
                .into_iter()
                .filter(|b| b.len() >= MIN_AREA)
                .map(|b| with_contents(b, &pixels, w))
                .collect();
            found.sort_by_key(|b| std::cmp::Reverse(b.len()));
            let Some(largest) = found.first().map(Vec::len) else { continue };
            for blob in found.iter().filter(|b| b.len() as f64 >= largest as f64 * MIN_SHARE_OF_LARGEST) {
                let score = 1.0 - (-(blob.len() as f64) / 150.0).exp();
                out.push(l2d2_sdk::blob_detection(blob, k, prompt, score, image.width, image.height));
            }
        }
        Ok(out)
    }
}

l2d2_sdk::export_segmenter!(Color);
