//! Synthetic scene variation (paper Section 4.1): the prompted objects of one image of the
//! workspace moved to new places on the table, so that every drawing shows a new scene and
//! nobody resets the table. The uncovered pixels come from a photo of the empty scene when
//! there is one, otherwise they are filled from their surroundings; the objects keep their
//! appearance; the arm and the rest of the scene are untouched.
//!
//! What it costs: an object moved in the image keeps the size and perspective it had where it
//! was, and its shadow stays behind (filled over only where the mask covered it).

use nalgebra::Point3;
use serde::Serialize;

use crate::segmentation::Mask;
use l2d2_core::camera::{Camera, Pixel};
use l2d2_core::rng::Rng;

/// Why a synthetic image cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    /// An image or mask has another size than the source image.
    #[error("{what} is {found_w} x {found_h}, the source image {w} x {h}")]
    Size {
        /// What was measured.
        what: String,
        /// Its size.
        found_w: u32,
        /// Its size.
        found_h: u32,
        /// The source's size.
        w: u32,
        /// The source's size.
        h: u32,
    },
    /// The object's mask touches the image border: part of it may be cut off, and a moved copy
    /// would show the cut.
    #[error("the mask of \"{prompt}\" touches the image border; the object may be cut off")]
    TouchesBorder {
        /// The object's prompt.
        prompt: String,
    },
    /// The object's mask is empty.
    #[error("the mask of \"{prompt}\" is empty")]
    EmptyMask {
        /// The object's prompt.
        prompt: String,
    },
    /// No place on the table fits the object beside the others and the arm.
    #[error(
        "no free place on the table for \"{prompt}\" ({area_px} px) after {tries} tries: the table region has {free_px} free pixels"
    )]
    NoFreePlace {
        /// The object's prompt.
        prompt: String,
        /// Its mask area.
        area_px: usize,
        /// Positions tried.
        tries: usize,
        /// Pixels of the table region left for it.
        free_px: usize,
    },
    /// The table region in the image is empty (the camera does not see the table top).
    #[error("the camera sees none of the table region the objects may be moved to")]
    NoTable,
}

/// One object of the source image: its prompt and the pixels segmentation gave it.
#[derive(Debug, Clone)]
pub struct SourceObject {
    /// The prompt that found it.
    pub prompt: String,
    /// Its pixels.
    pub mask: Mask,
}

/// Where an object went in a synthetic image.
#[derive(Debug, Clone, Serialize)]
pub struct Placement {
    /// Its prompt.
    pub prompt: String,
    /// Its mask centroid, pixels.
    pub centroid: [f64; 2],
    /// Its box `[u0, v0, u1, v1]` (u1, v1 exclusive).
    #[serde(rename = "box")]
    pub bbox: [f64; 4],
    /// How far its pixels moved, `[du, dv]`.
    pub offset: [i64; 2],
}

/// A synthetic image and where its objects are.
#[derive(Debug, Clone)]
pub struct SynthImage {
    /// The image.
    pub image: image::RgbaImage,
    /// The objects, in the source's order.
    pub objects: Vec<Placement>,
    /// A label map: 0 for no object, k + 1 for object k.
    pub labels: Vec<u8>,
}

/// Positions tried per object before giving up.
pub const MAX_TRIES: usize = 400;
/// Pixels kept free between moved objects, and between an object and the arm.
pub const GAP_PX: usize = 6;

/// Makes synthetic variations of one source image.
#[derive(Debug)]
pub struct Synthesizer {
    source: image::RgbaImage,
    objects: Vec<SourceObject>,
    /// Where an object's pixels may go.
    region: Mask,
    /// The source with every object removed.
    background: image::RgbaImage,
    /// Per object: its pixels from its box corner, and the box corner.
    sprites: Vec<Sprite>,
}

/// An object's pixels as (du, dv) from its box's corner, and that corner (u, v).
type Sprite = (Vec<(i64, i64)>, (i64, i64));

impl Synthesizer {
    /// Prepares variations of `source`. `objects` are the segmented objects; `region` the
    /// pixels of the table an object may be moved onto; `keep_out` pixels no moved object may
    /// cover (the arm), kept at [`GAP_PX`]; `background` a photo of the same view without the
    /// objects (otherwise their pixels are filled from the surroundings).
    pub fn new(
        source: &image::RgbaImage,
        objects: Vec<SourceObject>,
        region: &Mask,
        keep_out: &Mask,
        background: Option<&image::RgbaImage>,
    ) -> Result<Self, SynthError> {
        let (w, h) = source.dimensions();
        let check = |what: &str, fw: u32, fh: u32| {
            if (fw, fh) != (w, h) {
                return Err(SynthError::Size { what: what.into(), found_w: fw, found_h: fh, w, h });
            }
            Ok(())
        };
        check("the table region", region.width, region.height)?;
        check("the keep-out mask", keep_out.width, keep_out.height)?;
        if let Some(b) = background {
            check("the background image", b.width(), b.height())?;
        }
        for o in &objects {
            check(&format!("the mask of \"{}\"", o.prompt), o.mask.width, o.mask.height)?;
            if o.mask.area() == 0 {
                return Err(SynthError::EmptyMask { prompt: o.prompt.clone() });
            }
            if o.mask.touches_border() {
                return Err(SynthError::TouchesBorder { prompt: o.prompt.clone() });
            }
        }
        let blocked = dilate(keep_out, GAP_PX);
        let mut region = region.clone();
        for (r, b) in region.data.iter_mut().zip(&blocked.data) {
            *r &= u8::from(*b == 0);
        }
        if region.area() == 0 {
            return Err(SynthError::NoTable);
        }
        let background = match background {
            Some(b) => b.clone(),
            None => {
                // Two pixels beyond each mask: the blurred edge belongs to the object too.
                let mut hole = Mask::empty(w, h);
                for o in &objects {
                    for (d, s) in hole.data.iter_mut().zip(&dilate(&o.mask, 2).data) {
                        *d |= *s;
                    }
                }
                inpaint(source, &hole)
            }
        };
        let sprites = objects
            .iter()
            .map(|o| {
                let (min, _) = o.mask.bbox().expect("masks are not empty");
                let corner = (min.u as i64, min.v as i64);
                let pixels = (0..o.mask.data.len())
                    .filter(|&i| o.mask.data[i] != 0)
                    .map(|i| ((i % w as usize) as i64 - corner.0, (i / w as usize) as i64 - corner.1))
                    .collect();
                (pixels, corner)
            })
            .collect();
        Ok(Self { source: source.clone(), objects, region, background, sprites })
    }

    /// The source image with the objects removed (the given background, or the filled one).
    pub fn background(&self) -> &image::RgbaImage {
        &self.background
    }

    /// One synthetic image: each object in turn, largest first, moved to a random place of the
    /// table region where it covers no other moved object (kept [`GAP_PX`] apart) and not the
    /// arm. The same seed gives the same image.
    pub fn sample(&self, seed: u64) -> Result<SynthImage, SynthError> {
        let (w, h) = self.source.dimensions();
        let mut rng = Rng::derive(seed, "synth");
        let mut image = self.background.clone();
        let mut labels = vec![0u8; w as usize * h as usize];
        // Pixels taken by moved objects, grown by the gap.
        let mut taken = Mask::empty(w, h);
        let mut placements: Vec<Option<Placement>> = vec![None; self.objects.len()];
        let (rmin, rmax) = self.region.bbox().ok_or(SynthError::NoTable)?;
        let mut order: Vec<usize> = (0..self.objects.len()).collect();
        order.sort_by_key(|&k| std::cmp::Reverse(self.sprites[k].0.len()));
        for k in order {
            let (pixels, corner) = &self.sprites[k];
            let (_, max) = self.objects[k].mask.bbox().expect("masks are not empty");
            let (bw, bh) = (max.u as i64 - corner.0, max.v as i64 - corner.1);
            let fits = |u0: i64, v0: i64| {
                pixels.iter().all(|(du, dv)| {
                    let (x, y) = (u0 + du, v0 + dv);
                    self.region.contains(x, y) && !taken.contains(x, y)
                })
            };
            let span_u = (rmax.u as i64 - bw - rmin.u as i64).max(0);
            let span_v = (rmax.v as i64 - bh - rmin.v as i64).max(0);
            let mut at = None;
            for _ in 0..MAX_TRIES {
                let u0 = rmin.u as i64 + rng.below(span_u as usize + 1) as i64;
                let v0 = rmin.v as i64 + rng.below(span_v as usize + 1) as i64;
                if fits(u0, v0) {
                    at = Some((u0, v0));
                    break;
                }
            }
            let Some((u0, v0)) = at else {
                let free = self.region.data.iter().zip(&taken.data).filter(|(r, t)| **r != 0 && **t == 0).count();
                return Err(SynthError::NoFreePlace {
                    prompt: self.objects[k].prompt.clone(),
                    area_px: pixels.len(),
                    tries: MAX_TRIES,
                    free_px: free,
                });
            };
            // The object's box grown by the gap, as a local mask, dilated and added to `taken`.
            let g = GAP_PX as i64;
            let (lw, lh) = (bw + 2 * g, bh + 2 * g);
            let mut local = Mask::empty(lw as u32, lh as u32);
            let (mut su, mut sv) = (0.0f64, 0.0f64);
            for (du, dv) in pixels {
                let (sx, sy) = ((corner.0 + du) as u32, (corner.1 + dv) as u32);
                let (x, y) = ((u0 + du) as u32, (v0 + dv) as u32);
                image.put_pixel(x, y, *self.source.get_pixel(sx, sy));
                labels[y as usize * w as usize + x as usize] = (k + 1).min(255) as u8;
                local.data[((dv + g) * lw + du + g) as usize] = 1;
                su += f64::from(x) + 0.5;
                sv += f64::from(y) + 0.5;
            }
            for (i, v) in dilate(&local, GAP_PX).data.iter().enumerate() {
                let (x, y) = (u0 - g + i as i64 % lw, v0 - g + i as i64 / lw);
                if *v != 0 && x >= 0 && y >= 0 && x < i64::from(w) && y < i64::from(h) {
                    taken.data[y as usize * w as usize + x as usize] = 1;
                }
            }
            let n = pixels.len() as f64;
            let c = Pixel::new(su / n, sv / n);
            let (bmin, bmax) = (Pixel::new(u0 as f64, v0 as f64), Pixel::new((u0 + bw) as f64, (v0 + bh) as f64));
            placements[k] = Some(Placement {
                prompt: self.objects[k].prompt.clone(),
                centroid: [c.u, c.v],
                bbox: [bmin.u, bmin.v, bmax.u, bmax.v],
                offset: [u0 - corner.0, v0 - corner.1],
            });
        }
        Ok(SynthImage { image, objects: placements.into_iter().flatten().collect(), labels })
    }
}

/// The table top's four corners and the working region's footprint at the table's height
/// (robot frame, each in order around), for [`table_region`].
pub fn table_corners(scene: &l2d2_core::scene::Scene) -> ([Point3<f64>; 4], [Point3<f64>; 4]) {
    let h = scene.table_size * 0.5;
    let around = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let table = around.map(|(sx, sy)| scene.table_pose * Point3::new(sx * h.x, sy * h.y, h.z));
    let (lo, hi) = (scene.workspace.min, scene.workspace.max);
    let footprint = around.map(|(sx, sy)| {
        Point3::new(if sx < 0.0 { lo.x } else { hi.x }, if sy < 0.0 { lo.y } else { hi.y }, scene.table_top_z)
    });
    (table, footprint)
}

/// The pixels of the table top inside the working region's footprint, as `camera` sees them:
/// where a moved object may go. `table` corners are the table top's four corners (robot
/// frame), `footprint` W's four corners at the table height.
pub fn table_region(camera: &Camera, table: &[Point3<f64>; 4], footprint: &[Point3<f64>; 4]) -> Mask {
    let k = camera.intrinsics;
    let project =
        |ps: &[Point3<f64>; 4]| -> Option<Vec<Pixel>> { ps.iter().map(|p| camera.project(p).pixel()).collect() };
    let mut mask = Mask::empty(k.width, k.height);
    let (Some(t), Some(f)) = (project(table), project(footprint)) else { return mask };
    for y in 0..k.height {
        for x in 0..k.width {
            let p = Pixel::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
            if inside_convex(&t, &p) && inside_convex(&f, &p) {
                mask.data[(y * k.width + x) as usize] = 1;
            }
        }
    }
    mask
}

/// Whether `p` lies inside the convex polygon `poly` (either winding).
fn inside_convex(poly: &[Pixel], p: &Pixel) -> bool {
    let mut sign = 0.0f64;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let cross = (b.u - a.u) * (p.v - a.v) - (b.v - a.v) * (p.u - a.u);
        if cross.abs() < 1e-12 {
            continue;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return false;
        }
    }
    true
}

/// `mask` grown by `r` pixels (a square structuring element).
pub fn dilate(mask: &Mask, r: usize) -> Mask {
    let (w, h) = (mask.width as usize, mask.height as usize);
    let pass = |src: &[u8], along_rows: bool| -> Vec<u8> {
        let (lines, len) = if along_rows { (h, w) } else { (w, h) };
        let at = |line: usize, k: usize| if along_rows { line * w + k } else { k * w + line };
        let mut out = vec![0u8; src.len()];
        for line in 0..lines {
            let mut count = 0usize;
            for k in 0..r.min(len) {
                count += usize::from(src[at(line, k)] != 0);
            }
            for k in 0..len {
                if k + r < len {
                    count += usize::from(src[at(line, k + r)] != 0);
                }
                if k > r {
                    count -= usize::from(src[at(line, k - r - 1)] != 0);
                }
                out[at(line, k)] = u8::from(count > 0);
            }
        }
        out
    };
    let rows = pass(&mask.data, true);
    Mask { width: mask.width, height: mask.height, data: pass(&rows, false) }
}

/// `image` with the `hole` pixels filled from their surroundings, from the hole's edge inwards:
/// each pixel the mean of its already-known 8-neighbours (onion-peel filling).
pub fn inpaint(image: &image::RgbaImage, hole: &Mask) -> image::RgbaImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut out = image.clone();
    let mut known: Vec<bool> = hole.data.iter().map(|v| *v == 0).collect();
    let neighbours = |i: usize| {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        (-1i64..=1)
            .flat_map(move |dy| (-1i64..=1).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| (nx, ny) != (x, y) && nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64)
    };
    // The first ring: hole pixels beside a known one; then ring after ring.
    let mut ring: Vec<usize> =
        (0..w * h).filter(|&i| !known[i] && neighbours(i).any(|(x, y)| known[y as usize * w + x as usize])).collect();
    let mut queued: Vec<bool> = vec![false; w * h];
    for &i in &ring {
        queued[i] = true;
    }
    while !ring.is_empty() {
        let mut fills = Vec::with_capacity(ring.len());
        for &i in &ring {
            let (mut acc, mut n) = ([0u32; 3], 0u32);
            for (x, y) in neighbours(i) {
                let j = y as usize * w + x as usize;
                if known[j] {
                    let p = out.get_pixel(x as u32, y as u32).0;
                    for c in 0..3 {
                        acc[c] += u32::from(p[c]);
                    }
                    n += 1;
                }
            }
            fills.push(acc.map(|a| (a / n.max(1)) as u8));
        }
        let mut next = Vec::new();
        for (&i, c) in ring.iter().zip(&fills) {
            out.put_pixel((i % w) as u32, (i / w) as u32, image::Rgba([c[0], c[1], c[2], 255]));
            known[i] = true;
        }
        for &i in &ring {
            for (x, y) in neighbours(i) {
                let j = y as usize * w + x as usize;
                if !known[j] && !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            }
        }
        ring = next;
    }
    out
}

#[cfg(test)]
mod tests;
