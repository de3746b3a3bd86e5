//! The input/output convention an ONNX segmentation model follows, and the checks that name
//! what a model that does not follow it got wrong.

use tract_onnx::pb;
use tract_onnx::prelude::*;

/// The convention in one line, appended to messages about a model that breaks it.
pub const CONVENTION: &str = "expected one input float32 [1, 3, H, W] (RGB in 0..1) and outputs masks float32 [N, h, w], scores float32 [N], class_ids int64 or int32 [N]";

/// ONNX's element type code of float32.
const ONNX_FLOAT: i32 = 1;

/// Most labels a label file may hold.
const MAX_LABELS: usize = 65_536;

/// `labels.txt`: line k (0-based) names class k. Trailing blank lines are ignored; a blank
/// line before the last label, or a label given twice, is refused.
pub fn parse_labels(text: &str) -> Result<Vec<String>, String> {
    let lines: Vec<&str> = text.trim_end().lines().map(str::trim).collect();
    if lines.is_empty() || lines == [""] {
        return Err("no labels: expected one class name a line, line k naming class id k".into());
    }
    if lines.len() > MAX_LABELS {
        return Err(format!("{} labels; at most {MAX_LABELS}", lines.len()));
    }
    for (k, l) in lines.iter().enumerate() {
        if l.is_empty() {
            return Err(format!(
                "line {} is empty: every line up to the last names the class of its 0-based index",
                k + 1
            ));
        }
        if let Some(j) = lines[..k].iter().position(|o| o.to_lowercase() == l.to_lowercase()) {
            return Err(format!("\"{l}\" is on lines {} and {}: a label names one class", j + 1, k + 1));
        }
    }
    Ok(lines.into_iter().map(String::from).collect())
}

/// The input size a model takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputSize {
    /// Named (dynamic) height and width: the image is fed at its own size.
    Any,
    /// A fixed width and height the image is resized to.
    Fixed(usize, usize),
}

impl InputSize {
    /// The width and height a `w` x `h` image is fed at.
    pub fn for_image(self, w: usize, h: usize) -> (usize, usize) {
        match self {
            Self::Any => (w, h),
            Self::Fixed(fw, fh) => (fw, fh),
        }
    }
}

/// Reads the one input's declared type and shape from the graph.
pub fn input_size(graph: &pb::GraphProto) -> Result<InputSize, String> {
    let constants: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<&pb::ValueInfoProto> =
        graph.input.iter().filter(|i| !constants.contains(&i.name.as_str())).collect();
    let [input] = inputs.as_slice() else {
        let names: Vec<&str> = inputs.iter().map(|i| i.name.as_str()).collect();
        return Err(format!("the model has {} inputs ({}); {CONVENTION}", inputs.len(), names.join(", ")));
    };
    let name = &input.name;
    let Some(pb::type_proto::Value::TensorType(t)) = input.r#type.as_ref().and_then(|t| t.value.as_ref()) else {
        return Err(format!("input `{name}` is not a tensor; {CONVENTION}"));
    };
    if t.elem_type != ONNX_FLOAT {
        return Err(format!("input `{name}` has ONNX element type {}, not float32 (1); {CONVENTION}", t.elem_type));
    }
    // A missing shape, or a named dimension, is dynamic.
    let dims: Vec<Option<i64>> = match &t.shape {
        None => return Ok(InputSize::Any),
        Some(s) => s
            .dim
            .iter()
            .map(|d| match d.value {
                Some(pb::tensor_shape_proto::dimension::Value::DimValue(v)) => Some(v),
                _ => None,
            })
            .collect(),
    };
    let shown: Vec<String> = dims.iter().map(|d| d.map_or("?".into(), |v| v.to_string())).collect();
    let shown = format!("[{}]", shown.join(", "));
    if dims.len() != 4 || dims[0].is_some_and(|b| b != 1) || dims[1].is_some_and(|c| c != 3) {
        return Err(format!("input `{name}` has shape {shown}; {CONVENTION}"));
    }
    match (dims[2], dims[3]) {
        (Some(h), Some(w)) if (1..=8192).contains(&h) && (1..=8192).contains(&w) => {
            Ok(InputSize::Fixed(w as usize, h as usize))
        }
        (Some(_), Some(_)) => Err(format!("input `{name}` has shape {shown}: H and W must be 1 to 8192")),
        (None, None) => Ok(InputSize::Any),
        _ => Err(format!("input `{name}` has shape {shown}: H and W must both be fixed or both named")),
    }
}

/// The image as the input tensor `[1, 3, ih, iw]`, RGB in 0..1, resized (bilinear, pixel
/// centres aligned) when the model's size is not the image's.
pub fn image_tensor(rgba: &[u8], w: usize, h: usize, iw: usize, ih: usize) -> Tensor {
    let plane = iw * ih;
    let mut data = vec![0f32; 3 * plane];
    if (iw, ih) == (w, h) {
        for (i, px) in rgba.chunks_exact(4).enumerate() {
            for c in 0..3 {
                data[c * plane + i] = f32::from(px[c]) / 255.0;
            }
        }
    } else {
        for y in 0..ih {
            let (y0, y1, ty) = source(y, ih, h);
            for x in 0..iw {
                let (x0, x1, tx) = source(x, iw, w);
                for c in 0..3 {
                    let at = |yy: usize, xx: usize| f32::from(rgba[(yy * w + xx) * 4 + c]);
                    let v = (1.0 - ty) * ((1.0 - tx) * at(y0, x0) + tx * at(y0, x1))
                        + ty * ((1.0 - tx) * at(y1, x0) + tx * at(y1, x1));
                    data[c * plane + y * iw + x] = v / 255.0;
                }
            }
        }
    }
    // The shape matches the data by construction.
    Tensor::from_shape(&[1, 3, ih, iw], &data).expect("3 planes of ih x iw values")
}

/// For pixel `i` of a side of `n` pixels sampled from one of `m`: the two source pixels
/// around its centre and the weight of the second.
fn source(i: usize, n: usize, m: usize) -> (usize, usize, f32) {
    let f = ((i as f32 + 0.5) * m as f32 / n as f32 - 0.5).clamp(0.0, (m - 1) as f32);
    let i0 = f.floor() as usize;
    (i0, (i0 + 1).min(m - 1), f - f.floor())
}

/// Where the three outputs are among the model's outputs.
#[derive(Debug, Clone, Copy)]
pub struct Outputs {
    masks: usize,
    scores: usize,
    class_ids: usize,
}

/// What one run of a model found, checked against the convention.
pub struct Found {
    masks: Vec<f32>,
    mask_h: usize,
    mask_w: usize,
    /// Per detection, the model's score.
    pub scores: Vec<f32>,
    /// Per detection, its label's index.
    pub class_ids: Vec<usize>,
}

impl Outputs {
    /// Finds the outputs by name.
    pub fn find(model: &InferenceModel) -> Result<Self, String> {
        let outlets = model.output_outlets().map_err(|e| format!("{e:#}"))?;
        let names: Vec<String> = outlets.iter().map(|o| model.outlet_label(*o).unwrap_or("").to_string()).collect();
        let find = |want: &str| {
            names.iter().position(|n| n == want).ok_or_else(|| {
                format!("the model has no output named `{want}` (its outputs: {}); {CONVENTION}", names.join(", "))
            })
        };
        Ok(Self { masks: find("masks")?, scores: find("scores")?, class_ids: find("class_ids")? })
    }

    /// Reads and checks one run's outputs; `labels` is the number of lines of `labels.txt`.
    pub fn read(&self, values: &[TValue], labels: usize) -> Result<Found, String> {
        let masks = &values[self.masks];
        let scores = &values[self.scores];
        let class_ids = &values[self.class_ids];
        let shape = |t: &TValue| format!("{:?} {:?}", t.datum_type(), t.shape());
        let [n, mask_h, mask_w] = *masks.shape() else {
            return Err(format!("output `masks` is {}, expected float32 [N, h, w]", shape(masks)));
        };
        let masks_f = values_of::<f32>(masks)
            .ok_or_else(|| format!("output `masks` is {}, expected float32 [N, h, w]", shape(masks)))?;
        if n > 0 && (mask_h == 0 || mask_w == 0) {
            return Err(format!("output `masks` is {}: an empty mask", shape(masks)));
        }
        // A little slack for rounding; logits (a missing sigmoid) are far outside.
        if let Some(i) = masks_f.iter().position(|v| !(-1e-3..=1.001).contains(v)) {
            return Err(format!(
                "output `masks` holds {} at index {i}: expected probabilities in 0..1 (end the model with a sigmoid or softmax)",
                masks_f[i]
            ));
        }
        let scores_f = match (scores.shape(), values_of::<f32>(scores)) {
            ([len], Some(s)) if *len == n => s,
            _ => return Err(format!("output `scores` is {}, expected float32 [{n}] (one per mask)", shape(scores))),
        };
        if let Some(i) = scores_f.iter().position(|v| !v.is_finite()) {
            return Err(format!("output `scores` holds {} at index {i}", scores_f[i]));
        }
        let ids: Option<Vec<i64>> = match (class_ids.shape(), class_ids.datum_type()) {
            ([len], DatumType::I64) if *len == n => values_of::<i64>(class_ids),
            ([len], DatumType::I32) if *len == n => {
                values_of::<i32>(class_ids).map(|s| s.into_iter().map(i64::from).collect())
            }
            _ => None,
        };
        let ids = ids.ok_or_else(|| {
            format!("output `class_ids` is {}, expected int64 [{n}] (one per mask)", shape(class_ids))
        })?;
        let mut class_ids = Vec::with_capacity(n);
        for (i, &id) in ids.iter().enumerate() {
            match usize::try_from(id) {
                Ok(c) if c < labels => class_ids.push(c),
                _ => {
                    return Err(format!(
                        "output `class_ids`[{i}] is {id}, but labels.txt has {labels} lines (ids 0 to {})",
                        labels - 1
                    ));
                }
            }
        }
        Ok(Found { masks: masks_f, mask_h, mask_w, scores: scores_f, class_ids })
    }
}

/// A tensor's values in order, when it holds `D`s.
fn values_of<D: Datum + Copy>(t: &TValue) -> Option<Vec<D>> {
    if t.datum_type() != D::datum_type() {
        return None;
    }
    t.to_plain_array_view::<D>().ok().map(|a| a.iter().copied().collect())
}

impl Found {
    /// The masks' width and height.
    pub fn mask_size(&self) -> (usize, usize) {
        (self.mask_w, self.mask_h)
    }

    /// Mask `n`, row-major.
    pub fn mask(&self, n: usize) -> &[f32] {
        let len = self.mask_w * self.mask_h;
        &self.masks[n * len..(n + 1) * len]
    }
}
