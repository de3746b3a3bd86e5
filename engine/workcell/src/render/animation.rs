//! Animated GIFs of simulated episodes: every k-th offered state rendered at a reduced size,
//! so a rollout can be watched in a browser or an image viewer.

use std::path::Path;

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};

use super::{Pose3d, Renderer};
use l2d2_core::camera::Camera;

/// Frames of one episode, collected as it runs.
pub struct Animation {
    renderer: Renderer,
    every: usize,
    offered: usize,
    delay_ms: u32,
    frames: Vec<RgbaImage>,
}

impl Animation {
    /// Renders with `renderer`'s scene through `camera` scaled to `width` pixels wide, keeping
    /// one of every `every` offered states; each frame lasts `delay_ms` in the GIF.
    pub fn new(renderer: &Renderer, camera: &Camera, width: u32, every: usize, delay_ms: u32) -> Self {
        let k = camera.intrinsics;
        let width = width.clamp(16, k.width);
        let height = ((f64::from(k.height) * f64::from(width) / f64::from(k.width)).round() as u32).max(1);
        let small = Camera::new(k.scaled(width, height), camera.t_cr);
        Self { renderer: renderer.with_camera(small), every: every.max(1), offered: 0, delay_ms, frames: Vec::new() }
    }

    /// Offers the state after one step; every `every`-th (the first included) is rendered.
    pub fn offer(&mut self, pose: &Pose3d) {
        if self.offered.is_multiple_of(self.every) {
            self.frames.push(self.renderer.render(pose).to_rgba());
        }
        self.offered += 1;
    }

    /// Frames kept so far.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame was kept yet.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The episode as a looping GIF.
    pub fn to_gif(&self) -> Result<Vec<u8>, image::ImageError> {
        let mut out = Vec::new();
        {
            // Speed 20 of 30: colour quantisation a few times faster than the default, with
            // no visible loss on these flat-shaded renders.
            let mut enc = GifEncoder::new_with_speed(&mut out, 20);
            enc.set_repeat(Repeat::Infinite)?;
            let delay = Delay::from_numer_denom_ms(self.delay_ms, 1);
            for f in &self.frames {
                enc.encode_frame(Frame::from_parts(f.clone(), 0, 0, delay))?;
            }
        }
        Ok(out)
    }

    /// Writes the GIF atomically.
    pub fn write_gif(&self, path: &Path) -> std::io::Result<()> {
        let bytes = self.to_gif().map_err(std::io::Error::other)?;
        l2d2_core::files::write_atomic(path, &bytes)
    }
}
