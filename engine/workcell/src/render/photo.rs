//! Photo-like images from the renderer's flat ones, so segmenters are tested away from flat
//! colours: exposure and a colour cast, light falling off across the table and towards the
//! corners, lens blur, sensor noise and JPEG artefacts. Every choice comes from a seed.

use l2d2_core::rng::Rng;

/// How a flat render is turned into a photo-like image.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PhotoStyle {
    /// Overall gain (1: unchanged).
    pub exposure: f32,
    /// Per-channel gain of the colour cast (white balance), RGB.
    pub white_balance: [f32; 3],
    /// Darkening at the image corners, 0 to 1.
    pub vignette: f32,
    /// Light falling off linearly across the image along `gradient_angle`, 0 to 1 at the far side.
    pub gradient: f32,
    /// Direction of that falloff, radians in the image plane.
    pub gradient_angle: f32,
    /// Standard deviation of the Gaussian lens blur, pixels (0: none).
    pub blur_px: f32,
    /// Standard deviation of the sensor noise per channel, in 0..255 units.
    pub noise: f32,
    /// JPEG quality the image is compressed at and decoded again, 1 to 100 (100: not compressed).
    pub jpeg_quality: u8,
}

impl PhotoStyle {
    /// A style drawn from the ranges of ordinary lab photos: exposure 0.8 to 1.2, a colour cast
    /// of up to 6% per channel, vignetting up to 0.3, a falloff up to 0.25, blur 0.4 to 1.2 px,
    /// noise 2 to 6, JPEG quality 55 to 85.
    pub fn sample(seed: u64) -> Self {
        let mut rng = Rng::derive(seed, "photo-style");
        let mut r = |lo: f64, hi: f64| rng.range(lo, hi) as f32;
        Self {
            exposure: r(0.8, 1.2),
            white_balance: [r(0.94, 1.06), r(0.94, 1.06), r(0.94, 1.06)],
            vignette: r(0.0, 0.3),
            gradient: r(0.0, 0.25),
            gradient_angle: r(0.0, std::f64::consts::TAU),
            blur_px: r(0.4, 1.2),
            noise: r(2.0, 6.0),
            jpeg_quality: r(55.0, 85.0).round() as u8,
        }
    }

    /// `image` as this style's camera would have taken it; the noise is drawn from `seed`.
    pub fn apply(&self, image: &image::RgbaImage, seed: u64) -> image::RgbaImage {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let mut px: Vec<[f32; 3]> =
            image.pixels().map(|p| [f32::from(p.0[0]), f32::from(p.0[1]), f32::from(p.0[2])]).collect();
        if self.blur_px > 0.05 {
            gaussian_blur(&mut px, w, h, self.blur_px);
        }
        let (dx, dy) = (self.gradient_angle.cos(), self.gradient_angle.sin());
        let half_diag = ((w * w + h * h) as f32).sqrt() * 0.5;
        let mut rng = Rng::derive(seed, "photo-noise");
        let mut out = image::RgbaImage::new(w as u32, h as u32);
        for (i, (c, o)) in px.iter().zip(out.pixels_mut()).enumerate() {
            let (x, y) = ((i % w) as f32 - w as f32 * 0.5, (i / w) as f32 - h as f32 * 0.5);
            let r = (x * x + y * y).sqrt() / half_diag;
            let along = (x * dx + y * dy) / half_diag * 0.5 + 0.5;
            let light = self.exposure * (1.0 - self.vignette * r * r) * (1.0 - self.gradient * along);
            for (k, (channel, gain)) in c.iter().zip(self.white_balance).enumerate() {
                let v = channel * light * gain + rng.normal() as f32 * self.noise;
                o.0[k] = v.round().clamp(0.0, 255.0) as u8;
            }
            o.0[3] = 255;
        }
        if self.jpeg_quality < 100 {
            out = jpeg_round_trip(&out, self.jpeg_quality).unwrap_or(out);
        }
        out
    }
}

/// A separable Gaussian blur in place (edges clamped).
fn gaussian_blur(px: &mut [[f32; 3]], w: usize, h: usize, sigma: f32) {
    let radius = (sigma * 3.0).ceil() as isize;
    let mut kernel: Vec<f32> = (-radius..=radius).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    let mut tmp = vec![[0.0f32; 3]; px.len()];
    let pass = |src: &[[f32; 3]], dst: &mut [[f32; 3]], horizontal: bool| {
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for (j, k) in kernel.iter().enumerate() {
                    let o = j as isize - radius;
                    let (sx, sy) = if horizontal {
                        ((x as isize + o).clamp(0, w as isize - 1) as usize, y)
                    } else {
                        (x, (y as isize + o).clamp(0, h as isize - 1) as usize)
                    };
                    let s = src[sy * w + sx];
                    for c in 0..3 {
                        acc[c] += s[c] * k;
                    }
                }
                dst[y * w + x] = acc;
            }
        }
    };
    pass(px, &mut tmp, true);
    pass(&tmp, px, false);
}

/// The image compressed as JPEG at `quality` and decoded again.
fn jpeg_round_trip(img: &image::RgbaImage, quality: u8) -> Result<image::RgbaImage, image::ImageError> {
    let rgb = image::DynamicImage::ImageRgba8(img.clone()).to_rgb8();
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality.clamp(1, 100)).encode_image(&rgb)?;
    Ok(image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)?.to_rgba8())
}
