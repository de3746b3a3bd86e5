//! Bringing a segmenter's low-resolution class probabilities back to the image's size, with
//! edges that follow the image's colours (joint bilateral upsampling, Kopf et al. 2007).
//!
//! Models usually answer at a fraction of the image's size; plain bilinear interpolation then
//! rounds every object's corners by a pixel or two, which costs a small object a tenth of its
//! IoU. Here, where the four nearest outputs agree on the winning class, a pixel takes their
//! bilinear interpolation; where they do not (an object's edge), the outputs of the 4 x 4
//! around it weighted by distance and by how close the guide's colour there is to the pixel's
//! own.

/// Spatial spread of the bilateral weights, in output pixels.
const SIGMA_SPACE: f32 = 1.0;
/// Their colour spread (RGB in 0..1).
const SIGMA_COLOUR: f32 = 0.08;

/// Per pixel of an image: the winning class and its probability.
pub struct PixelClasses {
    /// The index (0..k) of the most probable class.
    pub label: Vec<u8>,
    /// Its probability.
    pub prob: Vec<f32>,
}

/// A `w` x `h` RGBA image shrunk to `mw` x `mh` RGB in 0..1 (pixel-major), each output pixel
/// the mean of the image pixels whose centres fall in it: the guide for [`upsample_classes`].
pub fn shrink_rgb(rgba: &[u8], w: usize, h: usize, mw: usize, mh: usize) -> Vec<f32> {
    let mut sum = vec![0f32; mw * mh * 3];
    let mut count = vec![0f32; mw * mh];
    for y in 0..h {
        let my = (y * mh / h).min(mh - 1);
        for x in 0..w {
            let mx = (x * mw / w).min(mw - 1);
            let at = my * mw + mx;
            for c in 0..3 {
                sum[at * 3 + c] += f32::from(rgba[(y * w + x) * 4 + c]);
            }
            count[at] += 1.0;
        }
    }
    for (i, n) in count.iter().enumerate() {
        if *n > 0.0 {
            for c in 0..3 {
                sum[i * 3 + c] /= 255.0 * n;
            }
        }
    }
    sum
}

/// Brings `k` class probabilities per pixel of an `mw` x `mh` map (pixel-major:
/// `probs[(y * mw + x) * k + class]`, at most 256 classes) to a `width` x `height` RGBA image
/// and takes each pixel's most probable class.
///
/// `ratio` is the map's pixels per image pixel along x and y (`mw / width` for a map that
/// covers the image; a map padded beyond the image passes its own scale). `guide` is the image
/// at the map's size, RGB in 0..1 pixel-major ([`shrink_rgb`]).
#[allow(clippy::too_many_arguments)]
pub fn upsample_classes(
    probs: &[f32],
    k: usize,
    mw: usize,
    mh: usize,
    ratio: (f32, f32),
    guide: &[f32],
    rgba: &[u8],
    width: usize,
    height: usize,
) -> PixelClasses {
    let mut label = vec![0u8; width * height];
    let mut prob = vec![0f32; width * height];
    let argmax =
        |p: &[f32]| p.iter().enumerate().fold((0, f32::NEG_INFINITY), |m, (j, &v)| if v > m.1 { (j, v) } else { m });
    // The winner of each map pixel.
    let winner: Vec<u8> = probs.chunks_exact(k).map(|p| argmax(p).0 as u8).collect();
    let mut p = vec![0f32; k];
    for y in 0..height {
        // The pixel's centre in the map's pixel coordinates (centres at i + 0.5).
        let fy = ((y as f32 + 0.5) * ratio.1 - 0.5).clamp(0.0, (mh - 1) as f32);
        let (y0, ty) = (fy.floor() as usize, fy - fy.floor());
        let y1 = (y0 + 1).min(mh - 1);
        for x in 0..width {
            let fx = ((x as f32 + 0.5) * ratio.0 - 0.5).clamp(0.0, (mw - 1) as f32);
            let (x0, tx) = (fx.floor() as usize, fx - fx.floor());
            let x1 = (x0 + 1).min(mw - 1);
            let (a, b, c, d) = (y0 * mw + x0, y0 * mw + x1, y1 * mw + x0, y1 * mw + x1);
            let agree = winner[a] == winner[b] && winner[a] == winner[c] && winner[a] == winner[d];
            let bilinear = |p: &mut [f32]| {
                for (j, v) in p.iter_mut().enumerate() {
                    *v = (1.0 - ty) * ((1.0 - tx) * probs[a * k + j] + tx * probs[b * k + j])
                        + ty * ((1.0 - tx) * probs[c * k + j] + tx * probs[d * k + j]);
                }
            };
            if agree {
                bilinear(&mut p);
            } else {
                let px = &rgba[(y * width + x) * 4..(y * width + x) * 4 + 3];
                let colour = [f32::from(px[0]) / 255.0, f32::from(px[1]) / 255.0, f32::from(px[2]) / 255.0];
                p.iter_mut().for_each(|v| *v = 0.0);
                let mut total = 0f32;
                for yy in y0.saturating_sub(1)..(y0 + 3).min(mh) {
                    for xx in x0.saturating_sub(1)..(x0 + 3).min(mw) {
                        let at = yy * mw + xx;
                        let (dy, dx) = (yy as f32 - fy, xx as f32 - fx);
                        let q = &guide[at * 3..at * 3 + 3];
                        let dc = (q[0] - colour[0]).powi(2) + (q[1] - colour[1]).powi(2) + (q[2] - colour[2]).powi(2);
                        let wgt = (-(dy * dy + dx * dx) / (2.0 * SIGMA_SPACE * SIGMA_SPACE)
                            - dc / (2.0 * SIGMA_COLOUR * SIGMA_COLOUR))
                            .exp();
                        total += wgt;
                        for j in 0..k {
                            p[j] += wgt * probs[at * k + j];
                        }
                    }
                }
                if total > 1e-20 {
                    p.iter_mut().for_each(|v| *v /= total);
                } else {
                    bilinear(&mut p);
                }
            }
            let (best, top) = argmax(&p);
            label[y * width + x] = best as u8;
            prob[y * width + x] = top;
        }
    }
    PixelClasses { label, prob }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_edge_follows_the_image_not_the_grid() {
        // A 4 x 4 image whose right three columns are red; the map is 2 x 2 and says the right
        // half is the object, so bilinear would put the edge at column 2.
        let (w, h) = (4, 4);
        let mut rgba = vec![0u8; w * h * 4];
        for y in 0..h {
            for x in 0..w {
                let red = x >= 1;
                rgba[(y * w + x) * 4..(y * w + x) * 4 + 4].copy_from_slice(if red {
                    &[220, 20, 20, 255]
                } else {
                    &[90, 90, 90, 255]
                });
            }
        }
        let probs = [0.9, 0.1, 0.1, 0.9, 0.9, 0.1, 0.1, 0.9];
        let guide = shrink_rgb(&rgba, w, h, 2, 2);
        let out = upsample_classes(&probs, 2, 2, 2, (0.5, 0.5), &guide, &rgba, w, h);
        assert_eq!(&out.label[0..4], &[0, 1, 1, 1], "{:?}", out.label);
        assert!(out.prob.iter().all(|p| (0.5..=1.0).contains(p)));
    }
}
