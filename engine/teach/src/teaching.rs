//! Teaching data on disk: the folder where people and simulated teachers put what they made
//! for one task, and where training reads it.
//!
//! ```text
//! DIR/session.json          task, scene, drawing camera, engine version (format l2d2-teaching-session)
//! DIR/images/NAME.png       an image drawn on
//! DIR/images/NAME.json      its metadata: the scene seed, the objects' pixels as perception
//!                           found them, the object states of an image the engine rendered
//! DIR/drawings/NAME.json    a drawing (the l2d2-drawing format) on images/NAME.png, with the
//!                           time it took
//! DIR/physical/NAME.json    a recorded physical demonstration (format l2d2-physical-demo)
//! ```
//!
//! Every file is written atomically (a temporary file, then a rename) and none is replaced
//! without `force`. A file of another format version is refused with its path and both
//! versions. Numbers are kept exactly (f64 through JSON round-trips bit for bit), so training
//! from a folder gives the numbers training from memory gives.

use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::method::{DrawnScene, Intent, TeachingData};
use crate::teacher::{PhysicalDemo, Recorded};
use l2d2_core::camera::Pixel;
use l2d2_core::sketch::Drawing;
use l2d2_core::spatial::Pose;
use l2d2_core::world::ObjectState;

/// Format names and the versions this engine writes and reads.
pub const SESSION_FORMAT: &str = "l2d2-teaching-session";
/// See [`SESSION_FORMAT`].
pub const IMAGE_FORMAT: &str = "l2d2-image";
/// See [`SESSION_FORMAT`].
pub const PHYSICAL_FORMAT: &str = "l2d2-physical-demo";
/// The version of all three formats.
pub const VERSION: u32 = 1;

/// A teaching folder could not be used.
#[derive(Debug, thiserror::Error)]
pub enum TeachingError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A file does not have the expected content.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The folder was made for another task, scene or camera.
    #[error(
        "{path}: this folder teaches {field} '{found}', the command asked for '{expected}' (use another --data folder)"
    )]
    Mismatch {
        /// session.json.
        path: PathBuf,
        /// task, scene or camera.
        field: &'static str,
        /// What the folder holds.
        found: String,
        /// What the command asked for.
        expected: String,
    },
    /// A file is there already.
    #[error("{path} exists already (use --force to replace it)")]
    Exists {
        /// The file.
        path: PathBuf,
    },
}

fn io(path: &Path, e: impl std::fmt::Display) -> TeachingError {
    TeachingError::Io { path: path.to_path_buf(), message: e.to_string() }
}

fn invalid(path: &Path, message: impl Into<String>) -> TeachingError {
    TeachingError::Invalid { path: path.to_path_buf(), message: message.into() }
}

/// What a teaching folder is for (`session.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Session {
    /// Always [`SESSION_FORMAT`].
    pub format: String,
    /// Always [`VERSION`] when written by this engine.
    pub version: u32,
    /// The task plugin's name.
    pub task: String,
    /// The scene file, or `builtin` for the built-in workcell.
    pub scene: String,
    /// The drawing camera's name.
    pub camera: String,
    /// The engine that made the folder.
    pub engine_version: String,
}

impl Session {
    /// A session of this engine's version.
    pub fn new(task: &str, scene: &str, camera: &str) -> Self {
        Self {
            format: SESSION_FORMAT.into(),
            version: VERSION,
            task: task.into(),
            scene: scene.into(),
            camera: camera.into(),
            engine_version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// An object's pixel as perception found it in an image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectPixel {
    /// Index of the object in the task's object list.
    pub object: usize,
    /// The prompt it was found by.
    pub prompt: String,
    /// Its centroid, pixels.
    pub pixel: [f64; 2],
}

/// A pose as stored: position, m, and unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRecord {
    /// Position in the robot base frame, m.
    pub xyz: [f64; 3],
    /// Orientation, `[x, y, z, w]`.
    pub quat_xyzw: [f64; 4],
}

impl From<&Pose> for PoseRecord {
    fn from(p: &Pose) -> Self {
        let q = p.rotation.quaternion();
        Self { xyz: p.translation.vector.into(), quat_xyzw: [q.i, q.j, q.k, q.w] }
    }
}

impl PoseRecord {
    fn to_pose(self, path: &Path, field: &str) -> Result<Pose, TeachingError> {
        let [x, y, z, w] = self.quat_xyzw;
        let norm = (x * x + y * y + z * z + w * w).sqrt();
        if !self.xyz.iter().chain(&self.quat_xyzw).all(|v| v.is_finite()) || (norm - 1.0).abs() > 1e-6 {
            return Err(invalid(path, format!("{field}: expected a finite position and a unit quaternion")));
        }
        if self.xyz.iter().any(|v| v.abs() > MAX_COORDINATE_M) {
            return Err(invalid(
                path,
                format!(
                    "{field}.xyz: {:?} is more than {MAX_COORDINATE_M} m from the robot's base; expected a pose in the workcell",
                    self.xyz
                ),
            ));
        }
        // Kept as written (no renormalisation), so a stored pose comes back bit for bit.
        let rotation = UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z));
        Ok(Pose::from_parts(Translation3::from(self.xyz), rotation))
    }
}

/// The farthest a stored position may be from the robot's base along any axis, m (a workcell
/// is a few metres across; a larger number is an edited or broken file).
pub const MAX_COORDINATE_M: f64 = 100.0;

/// What a folder's data must fit to be used in a workcell: the robot's joints and the task's
/// objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataShape {
    /// Joints of the robot.
    pub joints: usize,
    /// Objects of the task.
    pub objects: usize,
}

/// An object's state as stored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectRecord {
    /// Pose in the robot base frame.
    pub pose: PoseRecord,
    /// Held by the gripper.
    pub held: bool,
    /// Pose in the TCP frame while held.
    pub grasp: PoseRecord,
    /// Contents, 0 to 1.
    pub fill: f64,
}

impl From<&ObjectState> for ObjectRecord {
    fn from(o: &ObjectState) -> Self {
        Self { pose: (&o.pose).into(), held: o.held, grasp: (&o.grasp).into(), fill: o.fill }
    }
}

impl ObjectRecord {
    fn to_state(self, path: &Path, field: &str) -> Result<ObjectState, TeachingError> {
        if !(0.0..=1.0).contains(&self.fill) {
            return Err(invalid(path, format!("{field}.fill: expected 0..=1, found {}", self.fill)));
        }
        Ok(ObjectState {
            pose: self.pose.to_pose(path, &format!("{field}.pose"))?,
            held: self.held,
            grasp: self.grasp.to_pose(path, &format!("{field}.grasp"))?,
            fill: self.fill,
        })
    }
}

/// What is known of an image drawn on (`images/NAME.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageMeta {
    /// Always [`IMAGE_FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The task's scene seed it shows, for images the engine rendered.
    pub scene_seed: Option<u64>,
    /// The tracked objects where perception found them.
    pub object_pixels: Vec<ObjectPixel>,
    /// Every object's state, for images the engine rendered (a photo has none).
    pub objects: Vec<ObjectRecord>,
    /// Objects not tracked in the image (a spoon in the gripper): their indices.
    pub untracked: Vec<usize>,
}

impl ImageMeta {
    /// The metadata of an image the engine rendered of the scene of `seed`: `pixels` are
    /// where perception found the `tracked` objects; the others are untracked.
    pub fn rendered(
        (width, height): (u32, u32),
        seed: u64,
        specs: &[l2d2_core::world::ObjectSpec],
        tracked: &[usize],
        pixels: &[Pixel],
        objects: &[ObjectState],
    ) -> Self {
        Self {
            format: IMAGE_FORMAT.into(),
            version: VERSION,
            width,
            height,
            scene_seed: Some(seed),
            object_pixels: tracked
                .iter()
                .zip(pixels)
                .map(|(&j, p)| ObjectPixel { object: j, prompt: specs[j].prompt.clone(), pixel: [p.u, p.v] })
                .collect(),
            objects: objects.iter().map(ObjectRecord::from).collect(),
            untracked: (0..objects.len()).filter(|j| !tracked.contains(j)).collect(),
        }
    }
}

/// A drawing with what the folder adds to it.
#[derive(Debug, Clone, PartialEq)]
pub struct SavedDrawing {
    /// The file's name without `.json`.
    pub name: String,
    /// The drawing.
    pub drawing: Drawing,
    /// Seconds the person took (from the page, or the simulated teacher's time model).
    pub time_s: Option<f64>,
}

/// One recorded moment as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameRecord {
    time: f64,
    q: Vec<f64>,
    tcp: PoseRecord,
    gripper_opening: f64,
    closed: bool,
    objects: Vec<ObjectRecord>,
}

/// A physical demonstration as stored (`physical/NAME.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PhysicalFile {
    format: String,
    version: u32,
    task: String,
    scene_seed: Option<u64>,
    attempts: usize,
    robot_time_s: f64,
    success: f64,
    frames: Vec<FrameRecord>,
}

/// A teaching folder.
#[derive(Debug, Clone)]
pub struct TeachingFolder {
    dir: PathBuf,
    session: Session,
    force: bool,
}

impl TeachingFolder {
    /// Opens `dir` for `session`'s task, scene and camera, creating it (and `session.json`)
    /// when it has no session yet. `force`: files already there may be replaced.
    pub fn open_or_create(dir: &Path, session: Session, force: bool) -> Result<Self, TeachingError> {
        let path = dir.join("session.json");
        if path.exists() {
            let found = read_session(&path)?;
            for (field, have, want) in [
                ("task", &found.task, &session.task),
                ("scene", &found.scene, &session.scene),
                ("camera", &found.camera, &session.camera),
            ] {
                if have != want {
                    return Err(TeachingError::Mismatch { path, field, found: have.clone(), expected: want.clone() });
                }
            }
            return Ok(Self { dir: dir.to_path_buf(), session: found, force });
        }
        l2d2_core::files::create_folder(dir).map_err(|e| io(dir, e))?;
        let json = serde_json::to_vec_pretty(&session).map_err(|e| io(&path, e))?;
        l2d2_core::files::write_owned(&path, &json).map_err(|e| io(&path, e))?;
        Ok(Self { dir: dir.to_path_buf(), session, force })
    }

    /// Opens an existing folder as it is.
    pub fn open(dir: &Path) -> Result<Self, TeachingError> {
        let path = dir.join("session.json");
        if !path.is_file() {
            return Err(invalid(
                &path,
                "no session.json: not a teaching folder (make one with `l2d2 draw` or `l2d2 teleop`)",
            ));
        }
        Ok(Self { dir: dir.to_path_buf(), session: read_session(&path)?, force: false })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What it is for.
    pub fn session(&self) -> &Session {
        &self.session
    }

    fn target(&self, sub: &str, name: &str, ext: &str) -> Result<PathBuf, TeachingError> {
        self.target_with(sub, name, ext, self.force)
    }

    fn target_with(&self, sub: &str, name: &str, ext: &str, replace: bool) -> Result<PathBuf, TeachingError> {
        check_name(name).map_err(|m| invalid(&self.dir.join(sub), m))?;
        let folder = self.dir.join(sub);
        if std::fs::symlink_metadata(&folder).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(invalid(
                &folder,
                "is a symbolic link: a teaching folder's own files are never written through links (make it a folder)",
            ));
        }
        l2d2_core::files::create_folder(&folder).map_err(|e| io(&folder, e))?;
        let path = folder.join(format!("{name}.{ext}"));
        if path.exists() && !replace {
            return Err(TeachingError::Exists { path });
        }
        Ok(path)
    }

    fn write(&self, path: &Path, bytes: &[u8]) -> Result<(), TeachingError> {
        l2d2_core::files::write_owned(path, bytes).map_err(|e| io(path, e))
    }

    /// Saves an image drawn on (`rgb`: row-major RGB) with its metadata.
    pub fn save_image(&self, name: &str, rgb: &[u8], meta: &ImageMeta) -> Result<(), TeachingError> {
        self.write_image(name, rgb, meta, self.force)
    }

    /// As [`TeachingFolder::save_image`], replacing what is there: for an image the engine
    /// renders again from its seed (the same pixels) when an interrupted run left half of it.
    pub fn save_image_replacing(&self, name: &str, rgb: &[u8], meta: &ImageMeta) -> Result<(), TeachingError> {
        self.write_image(name, rgb, meta, true)
    }

    fn write_image(&self, name: &str, rgb: &[u8], meta: &ImageMeta, replace: bool) -> Result<(), TeachingError> {
        let png = self.target_with("images", name, "png", replace)?;
        let json = self.target_with("images", name, "json", replace)?;
        let encoded = l2d2_core::files::encode_png_rgb(meta.width, meta.height, rgb).map_err(|e| io(&png, e))?;
        self.write(&png, &encoded)?;
        self.write(&json, &serde_json::to_vec_pretty(meta).map_err(|e| io(&json, e))?)
    }

    /// The metadata of image `name`.
    pub fn image_meta(&self, name: &str) -> Result<ImageMeta, TeachingError> {
        check_name(name).map_err(|m| invalid(&self.dir.join("images"), m))?;
        let path = self.dir.join("images").join(format!("{name}.json"));
        let text = l2d2_core::files::read_input(&path).map_err(|e| io(&path, e))?;
        let meta: ImageMeta =
            serde_json::from_str(&text).map_err(|e| invalid(&path, l2d2_core::files::json_error(&text, &e)))?;
        check_version(&path, &meta.format, IMAGE_FORMAT, meta.version)?;
        Ok(meta)
    }

    /// Saves a drawing; `time_s` is how long it took.
    pub fn save_drawing(&self, name: &str, drawing: &Drawing, time_s: Option<f64>) -> Result<(), TeachingError> {
        let path = self.target("drawings", name, "json")?;
        if let Some(t) = time_s.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(invalid(&path, format!("time_s: expected a finite number of seconds >= 0, found {t}")));
        }
        self.write(&path, drawing.to_json_timed(time_s).as_bytes())
    }

    /// Every drawing, sorted by name.
    pub fn drawings(&self) -> Result<Vec<SavedDrawing>, TeachingError> {
        self.files("drawings")?
            .into_iter()
            .map(|(name, path)| {
                let (drawing, time_s) = Drawing::load_timed(&path).map_err(|e| invalid(&path, e.to_string()))?;
                Ok(SavedDrawing { name, drawing, time_s })
            })
            .collect()
    }

    /// Saves a physical demonstration of the scene of `scene_seed`.
    pub fn save_physical(&self, name: &str, demo: &PhysicalDemo, scene_seed: Option<u64>) -> Result<(), TeachingError> {
        let path = self.target("physical", name, "json")?;
        let file = PhysicalFile {
            format: PHYSICAL_FORMAT.into(),
            version: VERSION,
            task: self.session.task.clone(),
            scene_seed,
            attempts: demo.attempts,
            robot_time_s: demo.robot_time_s,
            success: demo.success,
            frames: demo
                .frames
                .iter()
                .map(|f| FrameRecord {
                    time: f.time,
                    q: f.q.clone(),
                    tcp: (&f.tcp).into(),
                    gripper_opening: f.gripper_opening,
                    closed: f.closed,
                    objects: f.objects.iter().map(ObjectRecord::from).collect(),
                })
                .collect(),
        };
        self.write(&path, &serde_json::to_vec(&file).map_err(|e| io(&path, e))?)
    }

    /// Every physical demonstration, sorted by name.
    pub fn physical(&self) -> Result<Vec<(String, PhysicalDemo)>, TeachingError> {
        self.files("physical")?
            .into_iter()
            .map(|(name, path)| {
                let text = l2d2_core::files::read_input(&path).map_err(|e| io(&path, e))?;
                let f: PhysicalFile =
                    serde_json::from_str(&text).map_err(|e| invalid(&path, l2d2_core::files::json_error(&text, &e)))?;
                check_version(&path, &f.format, PHYSICAL_FORMAT, f.version)?;
                if f.frames.is_empty() {
                    return Err(invalid(&path, "frames: expected at least one recorded frame"));
                }
                if f.task != self.session.task {
                    return Err(invalid(
                        &path,
                        format!("task: a demonstration of '{}'; this folder teaches '{}'", f.task, self.session.task),
                    ));
                }
                let plausible = (0.0..=1.0).contains(&f.success) && f.robot_time_s.is_finite() && f.robot_time_s >= 0.0;
                if !plausible {
                    return Err(invalid(
                        &path,
                        format!(
                            "success and robot_time_s: expected 0..=1 and a finite time >= 0, found {} and {}",
                            f.success, f.robot_time_s
                        ),
                    ));
                }
                // Every frame is of one robot and one set of objects (checked against the
                // workcell by `check_shape`).
                let (joints, objects) = (f.frames[0].q.len(), f.frames[0].objects.len());
                let frames = f
                    .frames
                    .into_iter()
                    .enumerate()
                    .map(|(i, r)| {
                        if !r.time.is_finite() || r.q.iter().any(|v| !v.is_finite()) || !r.gripper_opening.is_finite() {
                            return Err(invalid(
                                &path,
                                format!("frames[{i}]: expected finite time, joints and gripper_opening"),
                            ));
                        }
                        if (r.q.len(), r.objects.len()) != (joints, objects) {
                            return Err(invalid(
                                &path,
                                format!(
                                    "frames[{i}]: {} joint angles and {} objects; frames[0] has {joints} and {objects}",
                                    r.q.len(),
                                    r.objects.len()
                                ),
                            ));
                        }
                        Ok(Recorded {
                            time: r.time,
                            q: r.q,
                            tcp: r.tcp.to_pose(&path, &format!("frames[{i}].tcp"))?,
                            gripper_opening: r.gripper_opening,
                            closed: r.closed,
                            objects: r
                                .objects
                                .iter()
                                .enumerate()
                                .map(|(j, o)| o.to_state(&path, &format!("frames[{i}].objects[{j}]")))
                                .collect::<Result<_, _>>()?,
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok((
                    name,
                    PhysicalDemo { frames, attempts: f.attempts, robot_time_s: f.robot_time_s, success: f.success },
                ))
            })
            .collect()
    }

    /// Checks the folder's data against the workcell it is used in, naming the file and the
    /// field: every physical frame has the robot's joint angles and the task's objects, every
    /// drawn image's metadata the task's objects and pixels inside the image. (A folder may
    /// have been edited; a wrong count would otherwise surface deep in kinematics or
    /// perception.)
    pub fn check_shape(&self, shape: DataShape) -> Result<(), TeachingError> {
        for (name, demo) in self.physical()? {
            let path = self.dir.join("physical").join(format!("{name}.json"));
            let first = &demo.frames[0];
            if first.q.len() != shape.joints {
                return Err(invalid(
                    &path,
                    format!("frames[0].q: {} joint angles; the robot has {} joints", first.q.len(), shape.joints),
                ));
            }
            if first.objects.len() != shape.objects {
                return Err(invalid(
                    &path,
                    format!(
                        "frames[0].objects: {} objects; task '{}' has {}",
                        first.objects.len(),
                        self.session.task,
                        shape.objects
                    ),
                ));
            }
        }
        for (name, _) in self.files("images")? {
            let path = self.dir.join("images").join(format!("{name}.json"));
            let meta = self.image_meta(&name)?;
            if meta.objects.len() != shape.objects {
                return Err(invalid(
                    &path,
                    format!(
                        "objects: {} objects; task '{}' has {}",
                        meta.objects.len(),
                        self.session.task,
                        shape.objects
                    ),
                ));
            }
            if meta.object_pixels.len() > shape.objects {
                return Err(invalid(
                    &path,
                    format!("object_pixels: {} pixels for {} objects", meta.object_pixels.len(), shape.objects),
                ));
            }
            let (w, h) = (f64::from(meta.width), f64::from(meta.height));
            for (j, p) in meta.object_pixels.iter().enumerate() {
                if p.object >= shape.objects {
                    return Err(invalid(
                        &path,
                        format!("object_pixels[{j}].object: {} is not an object of {}", p.object, shape.objects),
                    ));
                }
                let [u, v] = p.pixel;
                if !(u.is_finite() && v.is_finite() && (0.0..=w).contains(&u) && (0.0..=h).contains(&v)) {
                    return Err(invalid(
                        &path,
                        format!(
                            "object_pixels[{j}].pixel: ({u}, {v}) is outside the {} x {} image",
                            meta.width, meta.height
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The folder's drawings (each with what perception found in its image) and physical
    /// demonstrations, as the methods take them. Every physical demonstration counts as one of
    /// L2D2's few.
    pub fn teaching_data(&self) -> Result<TeachingData, TeachingError> {
        let drawings = self
            .drawings()?
            .into_iter()
            .map(|d| {
                let image = &d.drawing.image.id;
                let path = self.dir.join("images").join(format!("{image}.json"));
                let meta = self.image_meta(image).map_err(|e| match e {
                    TeachingError::Io { .. } => invalid(
                        &self.dir.join("drawings").join(format!("{}.json", d.name)),
                        format!("image.id: no metadata images/{image}.json for the image it was drawn on"),
                    ),
                    other => other,
                })?;
                if (meta.width, meta.height) != (d.drawing.image.width, d.drawing.image.height) {
                    return Err(invalid(
                        &path,
                        format!(
                            "the image is {} x {}, drawing {} says {} x {}",
                            meta.width, meta.height, d.name, d.drawing.image.width, d.drawing.image.height
                        ),
                    ));
                }
                let objects = meta
                    .objects
                    .iter()
                    .enumerate()
                    .map(|(j, o)| o.to_state(&path, &format!("objects[{j}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                let untracked =
                    meta.untracked
                        .iter()
                        .map(|&j| {
                            objects.get(j).map(|o| (j, *o)).ok_or_else(|| {
                                invalid(&path, format!("untracked: object {j} has no state in `objects`"))
                            })
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                Ok(DrawnScene {
                    drawing: d.drawing,
                    object_pixels: pixels(&meta),
                    untracked,
                    scene: objects,
                    intent: Intent::default(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let physical: Vec<PhysicalDemo> = self.physical()?.into_iter().map(|(_, p)| p).collect();
        let few = physical.len();
        Ok(TeachingData { drawings, physical, few, sketches: Vec::new(), sketch_people: Vec::new() })
    }

    /// `(name, path)` of the `.json` files in `sub`, sorted by name (none when the folder is
    /// not there yet).
    fn files(&self, sub: &str) -> Result<Vec<(String, PathBuf)>, TeachingError> {
        let folder = self.dir.join(sub);
        if !folder.exists() {
            return Ok(Vec::new());
        }
        let mut out = Vec::new();
        for entry in std::fs::read_dir(&folder).map_err(|e| io(&folder, e))? {
            let path = entry.map_err(|e| io(&folder, e))?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            // Temporaries of interrupted writes start with a dot.
            if let Some(stem) = name.strip_suffix(".json").filter(|s| !s.starts_with('.')) {
                out.push((stem.to_string(), path.clone()));
            }
        }
        out.sort();
        Ok(out)
    }
}

/// The object pixels of an image's metadata, in tracked order, as perception gives them.
pub fn pixels(meta: &ImageMeta) -> Vec<Pixel> {
    meta.object_pixels.iter().map(|p| Pixel::new(p.pixel[0], p.pixel[1])).collect()
}

fn read_session(path: &Path) -> Result<Session, TeachingError> {
    let text = l2d2_core::files::read_input(path).map_err(|e| io(path, e))?;
    let s: Session = serde_json::from_str(&text).map_err(|e| invalid(path, l2d2_core::files::json_error(&text, &e)))?;
    check_version(path, &s.format, SESSION_FORMAT, s.version)?;
    Ok(s)
}

fn check_version(path: &Path, format: &str, expected: &str, version: u32) -> Result<(), TeachingError> {
    if format != expected {
        return Err(invalid(path, format!("format: expected \"{expected}\", found \"{format}\"")));
    }
    if version != VERSION {
        return Err(invalid(
            path,
            format!("version: this engine reads version {VERSION} of {expected}, the file is version {version}"),
        ));
    }
    Ok(())
}

/// A name becomes a file name in the folder: letters, digits, `-`, `_` and `.` inside, at
/// most 100 characters, so no name reaches outside the folder.
pub fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "name '{}': expected 1 to 100 letters, digits, '-', '_' or '.', not starting with '.'",
            name.chars().take(100).collect::<String>()
        ))
    }
}

#[cfg(test)]
mod tests;
