//! The drawing format: what a person puts on an image. Versioned JSON:
//!
//! ```json
//! {
//!   "format": "l2d2-drawing",
//!   "version": 1,
//!   "image": { "id": "lift-seed-3", "width": 1080, "height": 810 },
//!   "stroke": [[512.0, 300.5], [515.2, 310.0]],
//!   "rotations": [{ "index": 0, "rpy_rad": [3.1416, 0.0, 0.0] }],
//!   "gripper": [{ "index": 1, "action": "close" }],
//!   "time_s": 12.5
//! }
//! ```
//!
//! `stroke` is the drawn path in pixels of the named image; `rotations` are slider settings at
//! stroke points (linearly interpolated between them; held before the first and after the
//! last); `gripper` events open or close the gripper from a stroke point on; `time_s`
//! (optional) is how long the person took. A drawing carries
//! nothing a person could not put on an image: no depth, no 3D path.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::camera::Pixel;
use crate::world::GripperAction;

/// The format name written in every drawing file.
pub const FORMAT: &str = "l2d2-drawing";
/// The version this engine writes and reads.
pub const VERSION: u32 = 1;

/// The largest rotation-slider angle a drawing may give, rad (a full turn either way).
pub const MAX_ANGLE_RAD: f64 = 2.0 * std::f64::consts::PI + 1e-9;

/// The image a drawing was made on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageRef {
    /// Identifier of the image (e.g. the synthetic image's name).
    pub id: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

/// Slider settings at a stroke point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationKeyframe {
    /// Index into the stroke.
    pub index: usize,
    /// rot_x, rot_y, rot_z: roll, pitch, yaw about the robot base axes, radians.
    pub rpy_rad: [f64; 3],
}

/// A gripper button pressed at a stroke point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperEvent {
    /// Index into the stroke.
    pub index: usize,
    /// Open or close.
    pub action: GripperAction,
}

/// A validated drawing.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawing {
    /// The image it was drawn on.
    pub image: ImageRef,
    /// The stroke, pixels.
    pub stroke: Vec<Pixel>,
    /// Rotation keyframes, sorted by index.
    pub rotations: Vec<RotationKeyframe>,
    /// Gripper events, sorted by index.
    pub gripper: Vec<GripperEvent>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DrawingFile {
    format: String,
    version: u32,
    image: ImageRef,
    // Read as lists of any length so a point with three numbers is reported by index.
    stroke: Vec<Vec<f64>>,
    #[serde(default)]
    rotations: Vec<RotationKeyframe>,
    #[serde(default)]
    gripper: Vec<GripperEvent>,
    /// Seconds the person took to draw it (optional; a teaching folder records it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    time_s: Option<f64>,
}

/// Why a drawing was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DrawingError {
    /// Not JSON of the drawing shape.
    #[error("{origin}: not a drawing: {message}")]
    Parse {
        /// File or "<input>".
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A field is wrong.
    #[error("{origin}: `{field}`: {message}")]
    Invalid {
        /// File or "<input>".
        origin: String,
        /// The field, e.g. `stroke[12]`.
        field: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

impl Drawing {
    /// Builds and validates a drawing.
    pub fn new(
        image: ImageRef,
        stroke: Vec<Pixel>,
        mut rotations: Vec<RotationKeyframe>,
        mut gripper: Vec<GripperEvent>,
    ) -> Result<Self, DrawingError> {
        rotations.sort_by_key(|r| r.index);
        gripper.sort_by_key(|g| g.index);
        let d = Self { image, stroke, rotations, gripper };
        d.validate("<input>")?;
        Ok(d)
    }

    /// Checks every field; `origin` names the source in errors: the image's size (at most
    /// [`crate::files::MAX_IMAGE_SIDE`] a side), every point inside it, every index within
    /// the stroke, every angle finite and within a full turn either way.
    pub fn validate(&self, origin: &str) -> Result<(), DrawingError> {
        let bad = |field: String, message: String| DrawingError::Invalid { origin: origin.into(), field, message };
        let side = crate::files::MAX_IMAGE_SIDE;
        if self.image.width == 0 || self.image.height == 0 || self.image.width > side || self.image.height > side {
            return Err(bad(
                "image".into(),
                format!(
                    "expected a size of 1 to {side} pixels a side, found {} x {}",
                    self.image.width, self.image.height
                ),
            ));
        }
        if self.stroke.is_empty() {
            return Err(bad("stroke".into(), "the stroke is empty: draw at least one point".into()));
        }
        let (w, h) = (f64::from(self.image.width), f64::from(self.image.height));
        for (i, p) in self.stroke.iter().enumerate() {
            if !p.is_finite() {
                return Err(bad(
                    format!("stroke[{i}]"),
                    format!("expected finite pixel coordinates, found ({}, {})", p.u, p.v),
                ));
            }
            if p.u < 0.0 || p.v < 0.0 || p.u > w || p.v > h {
                return Err(bad(
                    format!("stroke[{i}]"),
                    format!("point ({:.1}, {:.1}) is outside the {w} x {h} image", p.u, p.v),
                ));
            }
        }
        let n = self.stroke.len();
        for (i, r) in self.rotations.iter().enumerate() {
            if r.index >= n {
                return Err(bad(
                    format!("rotations[{i}].index"),
                    format!("{} is out of range: the stroke has {n} points", r.index),
                ));
            }
            // The sliders turn through at most a full turn either way.
            if r.rpy_rad.iter().any(|v| !(v.is_finite() && v.abs() <= MAX_ANGLE_RAD)) {
                return Err(bad(
                    format!("rotations[{i}].rpy_rad"),
                    format!("expected finite angles within +-2 pi, found {:?}", r.rpy_rad),
                ));
            }
        }
        for (i, g) in self.gripper.iter().enumerate() {
            if g.index >= n {
                return Err(bad(
                    format!("gripper[{i}].index"),
                    format!("{} is out of range: the stroke has {n} points", g.index),
                ));
            }
        }
        Ok(())
    }

    /// Parses and validates drawing JSON.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, DrawingError> {
        Self::from_json_timed(text, origin).map(|(d, _)| d)
    }

    /// Parses and validates drawing JSON, with the time it took when the file says.
    pub fn from_json_timed(text: &str, origin: &str) -> Result<(Self, Option<f64>), DrawingError> {
        let f: DrawingFile = serde_json::from_str(text)
            .map_err(|e| DrawingError::Parse { origin: origin.into(), message: crate::files::json_error(text, &e) })?;
        if f.format != FORMAT {
            return Err(DrawingError::Invalid {
                origin: origin.into(),
                field: "format".into(),
                message: format!("expected \"{FORMAT}\", found \"{}\"", f.format),
            });
        }
        if f.version != VERSION {
            return Err(DrawingError::Invalid {
                origin: origin.into(),
                field: "version".into(),
                message: format!("this engine reads version {VERSION}, found {}", f.version),
            });
        }
        if let Some((i, p)) = f.stroke.iter().enumerate().find(|(_, p)| p.len() != 2) {
            return Err(DrawingError::Invalid {
                origin: origin.into(),
                field: format!("stroke[{i}]"),
                message: format!("expected a point [u, v] of 2 numbers, found {} numbers {p:?}", p.len()),
            });
        }
        let mut d = Self {
            image: f.image,
            stroke: f.stroke.iter().map(|p| Pixel::new(p[0], p[1])).collect(),
            rotations: f.rotations,
            gripper: f.gripper,
        };
        d.rotations.sort_by_key(|r| r.index);
        d.gripper.sort_by_key(|g| g.index);
        d.validate(origin)?;
        if let Some(t) = f.time_s.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(DrawingError::Invalid {
                origin: origin.into(),
                field: "time_s".into(),
                message: format!("expected a finite number of seconds >= 0, found {t}"),
            });
        }
        Ok((d, f.time_s))
    }

    /// Reads a drawing file.
    pub fn load(path: &Path) -> Result<Self, DrawingError> {
        Self::load_timed(path).map(|(d, _)| d)
    }

    /// Reads a drawing file, with the time it took when the file says.
    pub fn load_timed(path: &Path) -> Result<(Self, Option<f64>), DrawingError> {
        let origin = path.display().to_string();
        let text = crate::files::read_input(path)
            .map_err(|e| DrawingError::Parse { origin: origin.clone(), message: e.to_string() })?;
        Self::from_json_timed(&text, &origin)
    }

    /// The drawing as JSON.
    pub fn to_json(&self) -> String {
        self.to_json_timed(None)
    }

    /// The drawing as JSON, with the time it took.
    pub fn to_json_timed(&self, time_s: Option<f64>) -> String {
        let f = DrawingFile {
            format: FORMAT.into(),
            version: VERSION,
            image: self.image.clone(),
            stroke: self.stroke.iter().map(|p| vec![p.u, p.v]).collect(),
            rotations: self.rotations.clone(),
            gripper: self.gripper.clone(),
            time_s,
        };
        serde_json::to_string_pretty(&f).expect("a drawing always serialises")
    }

    /// The rotation (roll, pitch, yaw) at stroke point `i`: linear between keyframes, held
    /// outside them; `None` without keyframes.
    pub fn rotation_at(&self, i: usize) -> Option<[f64; 3]> {
        let k = &self.rotations;
        let first = k.first()?;
        if i <= first.index {
            return Some(first.rpy_rad);
        }
        for w in k.windows(2) {
            let (a, b) = (w[0], w[1]);
            if i <= b.index {
                let t = if b.index > a.index { (i - a.index) as f64 / (b.index - a.index) as f64 } else { 1.0 };
                return Some(std::array::from_fn(|j| a.rpy_rad[j] + t * (b.rpy_rad[j] - a.rpy_rad[j])));
            }
        }
        k.last().map(|l| l.rpy_rad)
    }

    /// Whether the gripper is commanded closed at stroke point `i` (open before any event).
    pub fn gripper_closed_at(&self, i: usize) -> bool {
        self.gripper.iter().take_while(|g| g.index <= i).last().is_some_and(|g| g.action == GripperAction::Close)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Drawing {
        Drawing::new(
            ImageRef { id: "t".into(), width: 100, height: 80 },
            (0..11).map(|i| Pixel::new(i as f64 * 5.0, 40.0)).collect(),
            vec![
                RotationKeyframe { index: 2, rpy_rad: [0.0, 0.0, 0.0] },
                RotationKeyframe { index: 6, rpy_rad: [0.4, 0.0, -0.8] },
            ],
            vec![
                GripperEvent { index: 5, action: GripperAction::Close },
                GripperEvent { index: 9, action: GripperAction::Open },
            ],
        )
        .unwrap()
    }

    #[test]
    fn rotations_interpolate_and_gripper_events_hold() {
        let d = sample();
        assert_eq!(d.rotation_at(0), Some([0.0, 0.0, 0.0]));
        let mid = d.rotation_at(4).unwrap();
        assert!((mid[0] - 0.2).abs() < 1e-12 && (mid[2] + 0.4).abs() < 1e-12);
        assert_eq!(d.rotation_at(10), Some([0.4, 0.0, -0.8]));
        assert!(!d.gripper_closed_at(4));
        assert!(d.gripper_closed_at(5) && d.gripper_closed_at(8));
        assert!(!d.gripper_closed_at(9));
        let back = Drawing::from_json(&d.to_json(), "roundtrip").unwrap();
        assert_eq!(back, d);
    }

    #[test]
    fn bad_drawings_are_rejected_with_the_field() {
        let img = ImageRef { id: "t".into(), width: 100, height: 80 };
        let e = Drawing::new(img.clone(), vec![], vec![], vec![]).unwrap_err();
        assert!(e.to_string().contains("`stroke`: the stroke is empty"), "{e}");
        let e = Drawing::new(img.clone(), vec![Pixel::new(10.0, 90.0)], vec![], vec![]).unwrap_err();
        assert!(e.to_string().contains("stroke[0]") && e.to_string().contains("outside the 100 x 80 image"), "{e}");
        let e = Drawing::new(img.clone(), vec![Pixel::new(f64::NAN, 1.0)], vec![], vec![]).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
        let e = Drawing::new(
            img.clone(),
            vec![Pixel::new(1.0, 1.0)],
            vec![RotationKeyframe { index: 3, rpy_rad: [0.0; 3] }],
            vec![],
        )
        .unwrap_err();
        assert!(e.to_string().contains("rotations[0].index") && e.to_string().contains("out of range"), "{e}");
        let e = Drawing::new(
            img,
            vec![Pixel::new(1.0, 1.0)],
            vec![],
            vec![GripperEvent { index: 1, action: GripperAction::Open }],
        )
        .unwrap_err();
        assert!(e.to_string().contains("gripper[0].index"), "{e}");
        let e = Drawing::from_json(
            r#"{"format":"l2d2-drawing","version":7,"image":{"id":"a","width":1,"height":1},"stroke":[[0,0]]}"#,
            "f.json",
        )
        .unwrap_err();
        assert!(e.to_string().contains("f.json") && e.to_string().contains("version"), "{e}");
        let e = Drawing::from_json("{", "f.json").unwrap_err();
        assert!(matches!(e, DrawingError::Parse { .. }));
    }
}
