//! The forward pass of the engine's dense convolutional model (`learn::conv`, head `dense`) on
//! a whole image, from a checkpoint `l2d2 segment-train` writes: `fcn.json` (the header
//! below) and `fcn.bin` (the weights, little-endian f32, in the header's tensor order).
//!
//! The network: per-channel standardised RGB (0..1) in; an encoder of 3 x 3 convolutions of
//! stride 2 (padding 1, ReLU); a decoder of 2 x 2 transposed convolutions of stride 2 (ReLU),
//! each added to the encoder's map of the same size; a 1 x 1 convolution to class scores. It is
//! fully convolutional, so it runs on any image whose sides are multiples of 2^layers: the image
//! is padded to that by repeating its edge pixels.
//!
//! Feature maps are held pixel-major (each pixel's channels together) and each layer's weights
//! rearranged so every output value is one contiguous dot product.

use serde::Deserialize;

/// The format name `fcn.json` carries.
pub const FORMAT: &str = "l2d2-fcn/1";

/// `fcn.json`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Must be [`FORMAT`].
    pub format: String,
    /// The segmenter's name (the plugin reports it).
    pub name: String,
    /// What it was trained on, for `plugins list`.
    pub description: String,
    /// Class names; class 0 is the background, the others are the prompts it answers.
    pub classes: Vec<String>,
    /// The image is shrunk by this factor (1 to 8; each output pixel the mean of a square of
    /// input pixels) before the network and its class probabilities are brought back to the
    /// image's size by bilinear interpolation.
    pub scale: usize,
    /// Channels after each encoder layer.
    pub filters: Vec<usize>,
    /// Per-channel mean of the training pixels (RGB, 0..1).
    pub mean: [f32; 3],
    /// Per-channel standard deviation of the training pixels.
    pub sd: [f32; 3],
    /// Name and shape of every tensor in `fcn.bin`, in order.
    pub tensors: Vec<(String, Vec<usize>)>,
    /// How it was trained (kept for people; not read here).
    #[serde(default)]
    #[allow(dead_code)]
    pub trained: serde_json::Value,
}

/// One convolution: weights rearranged to `[position][out][in]` (position = ky * k + kx) and
/// biases.
struct Layer {
    weight: Vec<f32>,
    bias: Vec<f32>,
    cin: usize,
    cout: usize,
}

impl Layer {
    /// The weights of position `pos` for output channel `o`: `cin` values.
    fn row(&self, pos: usize, o: usize) -> &[f32] {
        let at = (pos * self.cout + o) * self.cin;
        &self.weight[at..at + self.cin]
    }
}

/// A feature map, pixel-major: `data[(y * w + x) * c + channel]`.
struct Map {
    data: Vec<f32>,
    h: usize,
    w: usize,
    c: usize,
}

/// A loaded network.
pub struct Net {
    /// The checkpoint's header.
    pub header: Header,
    inv_sd: [f32; 3],
    encoder: Vec<Layer>,
    /// Deepest first.
    decoder: Vec<Layer>,
    classifier: Layer,
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Net {
    /// Parses a checkpoint, checking every tensor's shape against the architecture.
    pub fn parse(json: &[u8], bin: &[u8]) -> Result<Self, String> {
        let header: Header = serde_json::from_slice(json).map_err(|e| format!("fcn.json: {e}"))?;
        if header.format != FORMAT {
            return Err(format!("fcn.json: format is \"{}\", expected \"{FORMAT}\"", header.format));
        }
        let layers = header.filters.len();
        if !(1..=8).contains(&layers) || header.filters.iter().any(|f| !(1..=512).contains(f)) {
            return Err(format!("fcn.json: filters {:?}: expected 1 to 8 layers of 1 to 512 channels", header.filters));
        }
        if !(1..=8).contains(&header.scale) {
            return Err(format!("fcn.json: scale {}: expected 1 to 8", header.scale));
        }
        if !(2..=255).contains(&header.classes.len()) {
            return Err(format!(
                "fcn.json: {} classes; expected 2 to 255 (the background first)",
                header.classes.len()
            ));
        }
        if header.sd.iter().any(|s| !(s.is_finite() && *s > 0.0)) || header.mean.iter().any(|m| !m.is_finite()) {
            return Err("fcn.json: mean and sd must be finite and sd positive".into());
        }
        if !bin.len().is_multiple_of(4) {
            return Err(format!("fcn.bin: {} bytes is not a whole number of f32", bin.len()));
        }
        let values: Vec<f32> = bin.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err("fcn.bin: holds a NaN or infinite weight".into());
        }
        // The tensors the architecture needs, in order: (name, shape, cin, cout, k, transposed).
        let f = &header.filters;
        let mut expected: Vec<(String, Vec<usize>)> = Vec::new();
        let mut shapes: Vec<(usize, usize, usize, bool)> = Vec::new();
        let mut cin = 3;
        for (i, &c) in f.iter().enumerate() {
            expected.push((format!("encoder.{i}.weight"), vec![c, cin, 3, 3]));
            expected.push((format!("encoder.{i}.bias"), vec![c]));
            shapes.push((cin, c, 3, false));
            cin = c;
        }
        for (j, k) in (1..=layers).rev().enumerate() {
            let (i, o) = (f[k - 1], if k >= 2 { f[k - 2] } else { f[0] });
            expected.push((format!("decoder.{j}.weight"), vec![i, o, 2, 2]));
            expected.push((format!("decoder.{j}.bias"), vec![o]));
            shapes.push((i, o, 2, true));
        }
        let classes = header.classes.len();
        expected.push(("classifier.weight".into(), vec![classes, f[0], 1, 1]));
        expected.push(("classifier.bias".into(), vec![classes]));
        shapes.push((f[0], classes, 1, false));
        if header.tensors != expected {
            let found: Vec<String> = header.tensors.iter().map(|(n, s)| format!("{n} {s:?}")).collect();
            let want: Vec<String> = expected.iter().map(|(n, s)| format!("{n} {s:?}")).collect();
            return Err(format!(
                "fcn.json: tensors [{}] do not match the architecture of filters {:?} with {classes} classes: expected [{}]",
                found.join(", "),
                header.filters,
                want.join(", ")
            ));
        }
        let total: usize = expected.iter().map(|(_, s)| s.iter().product::<usize>()).sum();
        if values.len() != total {
            return Err(format!("fcn.bin: {} values, the header's tensors need {total}", values.len()));
        }
        let mut at = 0usize;
        let mut layers_out: Vec<Layer> = shapes
            .iter()
            .map(|&(cin, cout, k, transposed)| {
                let raw = &values[at..at + cin * cout * k * k];
                at += cin * cout * k * k;
                let bias = values[at..at + cout].to_vec();
                at += cout;
                // burn's layouts: a convolution [out, in, ky, kx], a transposed one [in, out, ky, kx].
                let mut weight = vec![0f32; raw.len()];
                for o in 0..cout {
                    for i in 0..cin {
                        for pos in 0..k * k {
                            let src =
                                if transposed { (i * cout + o) * k * k + pos } else { (o * cin + i) * k * k + pos };
                            weight[(pos * cout + o) * cin + i] = raw[src];
                        }
                    }
                }
                Layer { weight, bias, cin, cout }
            })
            .collect();
        let classifier = layers_out.pop().expect("the classifier was pushed last");
        let decoder = layers_out.split_off(layers);
        let inv_sd = [1.0 / header.sd[0], 1.0 / header.sd[1], 1.0 / header.sd[2]];
        Ok(Self { header, inv_sd, encoder: layers_out, decoder, classifier })
    }

    /// Labels every pixel of a `width` x `height` RGBA image with the most probable of the
    /// background and `classes` (indices into the header's classes, background excluded):
    /// label 0 is the background, label j + 1 is `classes[j]`.
    pub fn label(&self, rgba: &[u8], width: usize, height: usize, classes: &[usize]) -> l2d2_sdk::PixelClasses {
        let s = self.header.scale;
        let (sh, sw) = (height.div_ceil(s), width.div_ceil(s));
        let unit = 1usize << self.encoder.len();
        let (hp, wp) = (sh.div_ceil(unit) * unit, sw.div_ceil(unit) * unit);
        // The shrunk, standardised input, padded by repeating the last row and column.
        let mut x = Map { data: vec![0f32; hp * wp * 3], h: hp, w: wp, c: 3 };
        let mut small_rgb = vec![0f32; hp * wp * 3];
        for y in 0..sh {
            for xx in 0..sw {
                let mut sum = [0f32; 3];
                let mut n = 0f32;
                for py in y * s..((y + 1) * s).min(height) {
                    for px in xx * s..((xx + 1) * s).min(width) {
                        let p = &rgba[(py * width + px) * 4..(py * width + px) * 4 + 3];
                        for c in 0..3 {
                            sum[c] += f32::from(p[c]);
                        }
                        n += 1.0;
                    }
                }
                let at = (y * wp + xx) * 3;
                for c in 0..3 {
                    small_rgb[at + c] = sum[c] / (255.0 * n);
                    x.data[at + c] = (small_rgb[at + c] - self.header.mean[c]) * self.inv_sd[c];
                }
            }
        }
        for y in 0..hp {
            for xx in 0..wp {
                if y < sh && xx < sw {
                    continue;
                }
                let from = (y.min(sh - 1) * wp + xx.min(sw - 1)) * 3;
                let to = (y * wp + xx) * 3;
                x.data.copy_within(from..from + 3, to);
                small_rgb.copy_within(from..from + 3, to);
            }
        }
        let mut maps: Vec<Map> = Vec::with_capacity(self.encoder.len());
        for l in &self.encoder {
            let next = conv3x3_s2_relu(maps.last().unwrap_or(&x), l);
            maps.push(next);
        }
        drop(x);
        // Every decoder layer but the last, each plus the encoder map of its size.
        let depth = maps.len();
        let mut g = maps.pop().expect("at least one layer");
        for l in self.decoder.iter().take(depth - 1) {
            let mut up = transposed2x2_relu(&g, l);
            let skip = maps.pop().expect("one encoder map per decoder layer");
            for (u, v) in up.data.iter_mut().zip(&skip.data) {
                *u += v;
            }
            g = up;
        }
        let probs = self.last_and_classify(&g, classes);
        // The map is padded beyond the shrunk image, so its scale is the shrink factor.
        let ratio = (1.0 / s as f32, 1.0 / s as f32);
        l2d2_sdk::upsample_classes(&probs, classes.len() + 1, wp, hp, ratio, &small_rgb, rgba, width, height)
    }

    /// The last decoder layer and the classifier, fused pixel by pixel so the biggest feature
    /// map is never held: per pixel of the network's output, the softmax over the background
    /// and the classes asked for.
    fn last_and_classify(&self, g: &Map, classes: &[usize]) -> Vec<f32> {
        let last = &self.decoder[self.decoder.len() - 1];
        let cls = &self.classifier;
        let chosen: Vec<usize> = std::iter::once(0).chain(classes.iter().map(|c| c + 1)).collect();
        let k = chosen.len();
        let (oh, ow) = (2 * g.h, 2 * g.w);
        let mut out = vec![0f32; oh * ow * k];
        let mut feat = vec![0f32; last.cout];
        let mut scores = vec![0f32; k];
        for y in 0..g.h {
            for x in 0..g.w {
                let v = &g.data[(y * g.w + x) * g.c..(y * g.w + x + 1) * g.c];
                for pos in 0..4 {
                    let (ky, kx) = (pos / 2, pos % 2);
                    for (o, f) in feat.iter_mut().enumerate() {
                        *f = (last.bias[o] + dot(last.row(pos, o), v)).max(0.0);
                    }
                    let mut top = f32::NEG_INFINITY;
                    for (j, &c) in chosen.iter().enumerate() {
                        scores[j] = cls.bias[c] + dot(cls.row(0, c), &feat);
                        top = top.max(scores[j]);
                    }
                    let mut z = 0f32;
                    for sc in scores.iter_mut() {
                        *sc = (*sc - top).exp();
                        z += *sc;
                    }
                    let at = ((2 * y + ky) * ow + 2 * x + kx) * k;
                    for (o, sc) in out[at..at + k].iter_mut().zip(&scores) {
                        *o = sc / z;
                    }
                }
            }
        }
        out
    }
}

/// A 3 x 3 convolution of stride 2 and padding 1, then ReLU (output `ceil(h/2)` x `ceil(w/2)`).
fn conv3x3_s2_relu(x: &Map, l: &Layer) -> Map {
    let (ho, wo, cin) = (x.h.div_ceil(2), x.w.div_ceil(2), x.c);
    let mut out = Map { data: vec![0f32; ho * wo * l.cout], h: ho, w: wo, c: l.cout };
    let zeros = vec![0f32; cin];
    for y in 0..ho {
        for xx in 0..wo {
            let o_at = (y * wo + xx) * l.cout;
            out.data[o_at..o_at + l.cout].copy_from_slice(&l.bias);
            for ky in 0..3 {
                let sy = (2 * y + ky) as isize - 1;
                for kx in 0..3 {
                    let sx = (2 * xx + kx) as isize - 1;
                    let v = if sy < 0 || sx < 0 || sy as usize >= x.h || sx as usize >= x.w {
                        &zeros[..]
                    } else {
                        let at = (sy as usize * x.w + sx as usize) * cin;
                        &x.data[at..at + cin]
                    };
                    let pos = ky * 3 + kx;
                    for (o, acc) in out.data[o_at..o_at + l.cout].iter_mut().enumerate() {
                        *acc += dot(l.row(pos, o), v);
                    }
                }
            }
            for v in &mut out.data[o_at..o_at + l.cout] {
                *v = v.max(0.0);
            }
        }
    }
    out
}

/// A 2 x 2 transposed convolution of stride 2, then ReLU (output `2h` x `2w`).
fn transposed2x2_relu(x: &Map, l: &Layer) -> Map {
    let (ho, wo) = (2 * x.h, 2 * x.w);
    let mut out = Map { data: vec![0f32; ho * wo * l.cout], h: ho, w: wo, c: l.cout };
    for y in 0..x.h {
        for xx in 0..x.w {
            let v = &x.data[(y * x.w + xx) * x.c..(y * x.w + xx + 1) * x.c];
            for pos in 0..4 {
                let (ky, kx) = (pos / 2, pos % 2);
                let o_at = ((2 * y + ky) * wo + 2 * xx + kx) * l.cout;
                for (o, acc) in out.data[o_at..o_at + l.cout].iter_mut().enumerate() {
                    *acc = (l.bias[o] + dot(l.row(pos, o), v)).max(0.0);
                }
            }
        }
    }
    out
}
