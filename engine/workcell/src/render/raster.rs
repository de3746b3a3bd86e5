//! A small software rasteriser: flat-shaded triangles with a depth buffer, near-plane
//! clipping, drop shadows on receiving surfaces, and 2D drawing for overlays.

use nalgebra::Vector3;

/// Surface classes in the per-pixel surface buffer.
pub const SURFACE_NONE: u8 = 0;
/// Surfaces that receive drop shadows (table top, floor).
pub const SURFACE_RECEIVER: u8 = 1;
/// Everything else.
pub const SURFACE_SOLID: u8 = 2;

/// Pinhole parameters for rasterising camera-frame triangles.
#[derive(Debug, Clone, Copy)]
pub struct Lens {
    /// Focal lengths and principal point, pixels.
    pub fx: f32,
    /// See `fx`.
    pub fy: f32,
    /// See `fx`.
    pub cx: f32,
    /// See `fx`.
    pub cy: f32,
    /// Near clipping distance, m.
    pub near: f32,
}

/// An RGB image with depth and surface buffers.
#[derive(Debug, Clone)]
pub struct Canvas {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major RGB.
    pub color: Vec<[u8; 3]>,
    /// 1 / depth (0: nothing drawn).
    pub inv_depth: Vec<f32>,
    /// Surface class per pixel.
    pub surface: Vec<u8>,
    /// What each pixel shows: [`INSTANCE_NONE`], [`INSTANCE_ROBOT`] or object `k` as `k + 1`
    /// (the renderer's ground-truth instance masks).
    pub instance: Vec<u8>,
    shadow: Vec<bool>,
}

/// Instance id of pixels that show no object and not the robot (table, floor, background).
pub const INSTANCE_NONE: u8 = 0;
/// Instance id of the arm's and the gripper's pixels.
pub const INSTANCE_ROBOT: u8 = 255;
/// The most objects the instance buffer tells apart (ids 1..=254).
pub const MAX_INSTANCES: usize = 254;

/// The instance id of object `k` (objects past [`MAX_INSTANCES`] share the last id).
pub fn object_instance(k: usize) -> u8 {
    (k.min(MAX_INSTANCES - 1) + 1) as u8
}

#[derive(Clone, Copy)]
struct Screen {
    x: f32,
    y: f32,
    iz: f32,
}

impl Canvas {
    /// A canvas filled with a vertical gradient from `top` to `bottom`.
    pub fn new(width: u32, height: u32, top: [u8; 3], bottom: [u8; 3]) -> Self {
        let n = width as usize * height as usize;
        let mut color = vec![[0u8; 3]; n];
        for y in 0..height as usize {
            let t = y as f32 / height.max(1) as f32;
            let c: [u8; 3] = std::array::from_fn(|k| (f32::from(top[k]) * (1.0 - t) + f32::from(bottom[k]) * t) as u8);
            color[y * width as usize..(y + 1) * width as usize].fill(c);
        }
        Self {
            width,
            height,
            color,
            inv_depth: vec![0.0; n],
            surface: vec![SURFACE_NONE; n],
            instance: vec![INSTANCE_NONE; n],
            shadow: vec![false; n],
        }
    }

    /// Clips a camera-frame polygon against the near plane and rasterises it with `color`;
    /// the pixels it covers show `instance`.
    pub fn triangle(&mut self, lens: &Lens, v: [Vector3<f32>; 3], color: [u8; 3], surface: u8, instance: u8) {
        self.clipped(lens, v, |c, s| c.fill(s, color, surface, instance));
    }

    /// A canvas showing `image` (a photo or a synthetic image): its colours, no depth, no
    /// instances.
    pub fn from_rgba(image: &image::RgbaImage) -> Self {
        let (width, height) = image.dimensions();
        let mut c = Self::new(width, height, [0; 3], [0; 3]);
        for (d, p) in c.color.iter_mut().zip(image.pixels()) {
            *d = [p.0[0], p.0[1], p.0[2]];
        }
        c
    }

    /// The pixels that show `instance`, row-major, one byte each (0 or 1).
    pub fn instance_pixels(&self, instance: u8) -> Vec<u8> {
        self.instance.iter().map(|&i| u8::from(i == instance)).collect()
    }

    /// Marks shadow on receiving surfaces under a camera-frame triangle lying on them.
    pub fn shadow_triangle(&mut self, lens: &Lens, v: [Vector3<f32>; 3]) {
        self.clipped(lens, v, |c, s| c.fill_shadow(s));
    }

    fn clipped(&mut self, lens: &Lens, v: [Vector3<f32>; 3], mut f: impl FnMut(&mut Self, [Screen; 3])) {
        let near = lens.near;
        let inside = [v[0].z > near, v[1].z > near, v[2].z > near];
        let project = |p: &Vector3<f32>| {
            let iz = 1.0 / p.z;
            Screen { x: lens.fx * p.x * iz + lens.cx, y: lens.fy * p.y * iz + lens.cy, iz }
        };
        if inside.iter().all(|b| *b) {
            f(self, [project(&v[0]), project(&v[1]), project(&v[2])]);
            return;
        }
        if !inside.iter().any(|b| *b) {
            return;
        }
        // Sutherland-Hodgman against z = near: at most four vertices.
        let mut poly: Vec<Vector3<f32>> = Vec::with_capacity(4);
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let (ia, ib) = (a.z > near, b.z > near);
            if ia {
                poly.push(a);
            }
            if ia != ib {
                let t = (near - a.z) / (b.z - a.z);
                poly.push(a + (b - a) * t);
            }
        }
        let s: Vec<Screen> = poly.iter().map(project).collect();
        for k in 1..s.len().saturating_sub(1) {
            f(self, [s[0], s[k], s[k + 1]]);
        }
    }

    /// Visits the pixels covered by a screen triangle with their interpolated 1/depth.
    #[inline]
    fn scan(&mut self, s: [Screen; 3], mut pixel: impl FnMut(&mut Self, usize, f32)) {
        let area = (s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[2].x - s[0].x) * (s[1].y - s[0].y);
        if !area.is_finite() || area.abs() < 1e-8 {
            return;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let minx = s.iter().map(|p| p.x).fold(f32::INFINITY, f32::min).floor().max(0.0);
        let maxx = s.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max).ceil().min(w);
        let miny = s.iter().map(|p| p.y).fold(f32::INFINITY, f32::min).floor().max(0.0);
        let maxy = s.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max).ceil().min(h);
        if minx >= maxx || miny >= maxy {
            return;
        }
        let inv_area = 1.0 / area;
        // Edge functions e_i(x, y) = a_i x + b_i y + c_i, positive inside for either winding.
        let edge = |p: Screen, q: Screen| {
            let a = (p.y - q.y) * inv_area;
            let b = (q.x - p.x) * inv_area;
            let c = (p.x * q.y - p.y * q.x) * inv_area;
            (a, b, c)
        };
        let e0 = edge(s[1], s[2]);
        let e1 = edge(s[2], s[0]);
        let e2 = edge(s[0], s[1]);
        let width = self.width as usize;
        let (x0, x1) = (minx as usize, maxx as usize);
        for y in miny as usize..maxy as usize {
            let py = y as f32 + 0.5;
            let px0 = x0 as f32 + 0.5;
            let mut w0 = e0.0 * px0 + e0.1 * py + e0.2;
            let mut w1 = e1.0 * px0 + e1.1 * py + e1.2;
            let mut w2 = e2.0 * px0 + e2.1 * py + e2.2;
            let row = y * width;
            for x in x0..x1 {
                if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                    let iz = w0 * s[0].iz + w1 * s[1].iz + w2 * s[2].iz;
                    pixel(self, row + x, iz);
                }
                w0 += e0.0;
                w1 += e1.0;
                w2 += e2.0;
            }
        }
    }

    fn fill(&mut self, s: [Screen; 3], color: [u8; 3], surface: u8, instance: u8) {
        self.scan(s, |c, i, iz| {
            if iz > c.inv_depth[i] {
                c.inv_depth[i] = iz;
                c.color[i] = color;
                c.surface[i] = surface;
                c.instance[i] = instance;
            }
        });
    }

    fn fill_shadow(&mut self, s: [Screen; 3]) {
        self.scan(s, |c, i, iz| {
            // On the receiver itself (within 0.2% of its depth), not on something in front.
            if c.surface[i] == SURFACE_RECEIVER && (iz - c.inv_depth[i]).abs() <= c.inv_depth[i] * 0.002 {
                c.shadow[i] = true;
            }
        });
    }

    /// Darkens the shadowed pixels.
    pub fn apply_shadows(&mut self, strength: f32) {
        let k = 1.0 - strength;
        for (c, s) in self.color.iter_mut().zip(&self.shadow) {
            if *s {
                *c = c.map(|v| (f32::from(v) * k) as u8);
            }
        }
    }

    /// Blends a colour into a pixel (2D overlays).
    #[inline]
    pub fn blend(&mut self, x: i64, y: i64, color: [u8; 3], alpha: f32) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = y as usize * self.width as usize + x as usize;
        let c = &mut self.color[i];
        for k in 0..3 {
            c[k] = (f32::from(c[k]) * (1.0 - alpha) + f32::from(color[k]) * alpha) as u8;
        }
    }

    /// A filled disc (2D).
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, color: [u8; 3], alpha: f32) {
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                if d <= r {
                    // Soft edge over the last pixel.
                    let a = alpha * ((r - d).min(1.0) as f32);
                    self.blend(x, y, color, a);
                }
            }
        }
    }

    /// A thick line (2D), `dash` > 0 draws dashes of that many pixels.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, color: [u8; 3], alpha: f32, dash: f64) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (len / (width * 0.35).max(0.5)).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            if dash > 0.0 && ((t * len / dash) as usize) % 2 == 1 {
                continue;
            }
            self.disc(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t, width * 0.5, color, alpha);
        }
    }

    /// The image as RGB bytes.
    pub fn rgb_bytes(&self) -> Vec<u8> {
        self.color.iter().flatten().copied().collect()
    }

    /// The image as an RGBA image.
    pub fn to_rgba(&self) -> image::RgbaImage {
        let mut data = Vec::with_capacity(self.color.len() * 4);
        for c in &self.color {
            data.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
        image::RgbaImage::from_raw(self.width, self.height, data).expect("buffer matches the size")
    }
}
