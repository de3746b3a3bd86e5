//! A binary mask: what a segmenter answers for one object, and its geometry.

use l2d2_core::camera::Pixel;

/// A binary mask the size of the image, one byte a pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Row-major 0/1 bytes.
    pub data: Vec<u8>,
}

impl Mask {
    /// An empty mask of this size.
    pub fn empty(width: u32, height: u32) -> Self {
        Self { width, height, data: vec![0; width as usize * height as usize] }
    }

    /// This mask at another size, by nearest neighbour (a segmenter's mask of a shrunk image,
    /// brought back to the original's size).
    pub fn resized(&self, width: u32, height: u32) -> Mask {
        if (width, height) == (self.width, self.height) || self.width == 0 || self.height == 0 {
            return if (width, height) == (self.width, self.height) {
                self.clone()
            } else {
                Mask::empty(width, height)
            };
        }
        let (sw, sh) = (u64::from(self.width), u64::from(self.height));
        let columns: Vec<usize> = (0..u64::from(width)).map(|x| (x * sw / u64::from(width)) as usize).collect();
        let mut data = Vec::with_capacity(width as usize * height as usize);
        for y in 0..u64::from(height) {
            let row = (y * sh / u64::from(height)) as usize * self.width as usize;
            data.extend(columns.iter().map(|&x| self.data[row + x]));
        }
        Mask { width, height, data }
    }

    /// Number of set pixels.
    pub fn area(&self) -> usize {
        self.data.iter().filter(|v| **v != 0).count()
    }

    /// Whether pixel (x, y) is set (false outside the mask).
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && x < i64::from(self.width)
            && y < i64::from(self.height)
            && self.data[y as usize * self.width as usize + x as usize] != 0
    }

    /// The centroid of the set pixels (pixel centres), None for an empty mask.
    pub fn centroid(&self) -> Option<Pixel> {
        let w = self.width as usize;
        let (mut su, mut sv, mut n) = (0.0f64, 0.0f64, 0usize);
        for (i, v) in self.data.iter().enumerate() {
            if *v != 0 {
                su += (i % w) as f64 + 0.5;
                sv += (i / w) as f64 + 0.5;
                n += 1;
            }
        }
        (n > 0).then(|| Pixel::new(su / n as f64, sv / n as f64))
    }

    /// The box of the set pixels: (min, max) with max exclusive, None for an empty mask.
    pub fn bbox(&self) -> Option<(Pixel, Pixel)> {
        let w = self.width as usize;
        let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
        for (i, v) in self.data.iter().enumerate() {
            if *v != 0 {
                let (x, y) = (i % w, i / w);
                u0 = u0.min(x);
                v0 = v0.min(y);
                u1 = u1.max(x + 1);
                v1 = v1.max(y + 1);
            }
        }
        (u0 != usize::MAX).then(|| (Pixel::new(u0 as f64, v0 as f64), Pixel::new(u1 as f64, v1 as f64)))
    }

    /// Intersection over union with a mask of the same size (0 when either is empty or the
    /// sizes differ).
    pub fn iou(&self, other: &Mask) -> f64 {
        if self.width != other.width || self.height != other.height {
            return 0.0;
        }
        let (mut inter, mut union) = (0usize, 0usize);
        for (a, b) in self.data.iter().zip(&other.data) {
            let (a, b) = (*a != 0, *b != 0);
            inter += usize::from(a && b);
            union += usize::from(a || b);
        }
        if union == 0 { 0.0 } else { inter as f64 / union as f64 }
    }

    /// Whether a set pixel lies on the image's border (the object may be cut off).
    pub fn touches_border(&self) -> bool {
        let (w, h) = (self.width as i64, self.height as i64);
        (0..w).any(|x| self.contains(x, 0) || self.contains(x, h - 1))
            || (0..h).any(|y| self.contains(0, y) || self.contains(w - 1, y))
    }
}

#[cfg(test)]
mod resize_tests {
    use super::*;

    #[test]
    fn a_mask_scales_by_nearest_neighbour() {
        let mut m = Mask::empty(4, 2);
        m.data[1] = 1; // (1, 0)
        m.data[6] = 1; // (2, 1)
        let big = m.resized(8, 4);
        assert_eq!(big.area(), 8);
        assert!(big.contains(2, 0) && big.contains(3, 1) && big.contains(4, 2) && big.contains(5, 3));
        assert!(!big.contains(0, 0) && !big.contains(6, 3));
        assert_eq!(m.resized(4, 2), m);
    }
}
