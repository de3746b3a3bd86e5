//! The scene file (`examples/scenes/*.toml`): the robot, its gripper, the table, the working
//! region W and the camera candidates. Loading validates every field and names the field and
//! the expected form in its errors.
//!
//! Frames: the table and the cameras are given in the workcell ("world") frame; the working
//! region W in the robot base frame (`base_link`), as the paper defines it. The loader moves
//! everything into the robot base frame using `robot.base_pose`, so the rest of the engine
//! works in one frame.

pub use crate::world::GripperGeometry;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use serde::Deserialize;

use crate::camera::{Camera, Intrinsics};
use crate::robot::{Robot, RobotModel};
use crate::spatial::{Aabb, Pose, pose_from_xyz_rpy};

/// A scene file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The TOML does not have the expected shape.
    #[error("scene file {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (names the key and the line).
        message: String,
    },
    /// A field has a value that is out of range or inconsistent.
    #[error("scene file {path}: field `{field}`: expected {expected}, found {found}")]
    Invalid {
        /// The file.
        path: String,
        /// Dotted field name, e.g. `workspace.min`.
        field: String,
        /// What was expected.
        expected: String,
        /// What was found.
        found: String,
    },
    /// A camera asked for by name (on the command line) is not in the scene.
    #[error("--camera: no camera '{found}' in scene {path} (expected {expected})")]
    UnknownCamera {
        /// The scene file.
        path: String,
        /// The name given.
        found: String,
        /// What would have been accepted.
        expected: String,
    },
    /// The robot description could not be loaded.
    #[error("scene file {path}: field `robot.urdf`: {source}")]
    Robot {
        /// The file.
        path: String,
        /// Why.
        source: crate::robot::RobotModelError,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseSpec {
    #[serde(default)]
    xyz: [f64; 3],
    #[serde(default)]
    rpy: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSpec {
    urdf: String,
    #[serde(default = "default_tip")]
    tip_link: String,
    #[serde(default)]
    base_pose: Option<PoseSpec>,
    tcp: PoseSpec,
    home: Vec<f64>,
}

fn default_tip() -> String {
    "tool0".into()
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GripperSpec {
    max_opening_m: f64,
    speed_m_per_s: f64,
    finger_length_m: f64,
    finger_width_m: f64,
    finger_thickness_m: f64,
    palm_size_m: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSpec {
    center: [f64; 3],
    size: [f64; 3],
    #[serde(default)]
    rpy: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WorkspaceSpec {
    min: [f64; 3],
    max: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CandidateSpec {
    name: String,
    eye: [f64; 3],
    target: [f64; 3],
    #[serde(default = "default_up")]
    up: [f64; 3],
}

fn default_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereSpec {
    radius_m: f64,
    azimuths_deg: Vec<f64>,
    elevations_deg: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraSpec {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    #[serde(default = "default_select")]
    select: String,
    #[serde(default = "default_samples")]
    samples: usize,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    candidates: Vec<CandidateSpec>,
    #[serde(default)]
    sphere: Option<SphereSpec>,
    /// A candidate that methods drawing in two views (S2S) use as the second one.
    #[serde(default)]
    second_view: Option<String>,
}

fn default_select() -> String {
    "best".into()
}

/// The most samples of W the camera analysis may draw.
pub const MAX_SAMPLES: usize = 10_000_000;

fn default_samples() -> usize {
    20_000
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneSpec {
    name: String,
    robot: RobotSpec,
    gripper: GripperSpec,
    table: TableSpec,
    workspace: WorkspaceSpec,
    camera: CameraSpec,
}

/// How the engine chooses the camera people draw on.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSelect {
    /// The candidate with the least information loss that sees all of W.
    Best,
    /// The PCA-optimal camera.
    PcaOptimal,
    /// A candidate by name.
    Named(String),
}

/// A validated scene, everything in the robot base frame.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene's name.
    pub name: String,
    /// The file it came from.
    pub path: PathBuf,
    /// The robot with its TCP.
    pub robot: Robot,
    /// Joint configuration at the start of every episode.
    pub home: Vec<f64>,
    /// Pose of the robot base in the workcell frame.
    pub base_pose: Pose,
    /// The gripper.
    pub gripper: GripperGeometry,
    /// Pose of the table's centre (robot base frame).
    pub table_pose: Pose,
    /// Table edge lengths, m.
    pub table_size: Vector3<f64>,
    /// Height of the table top in the robot base frame.
    pub table_top_z: f64,
    /// The working region W (robot base frame).
    pub workspace: Aabb,
    /// Camera intrinsics for the drawing images.
    pub intrinsics: Intrinsics,
    /// Candidate cameras, named, in file order (explicit candidates, then the sphere).
    pub candidates: Vec<(String, Camera)>,
    /// How to choose the drawing camera (see [`Scene::select`], [`Scene::set_select`]).
    select: CameraSelect,
    /// The candidate named as the second view (`camera.second_view`), offered to plugins as
    /// camera "second".
    pub second_view: Option<String>,
    /// Samples of W for information loss.
    pub samples: usize,
    /// Seed for those samples.
    pub seed: u64,
    /// The drawing camera, chosen once (Algorithm 1 costs a placement over every candidate)
    /// and kept until the selection changes.
    drawing: std::sync::OnceLock<(String, Camera)>,
}

/// The largest distance (m) a scene may name: a workcell larger than this is a typo (or a
/// value in millimetres), and the camera analysis of such sizes loses all precision.
pub const MAX_EXTENT_M: f64 = 100.0;

/// The largest focal length (pixels) a scene may give: beyond it the field of view is a
/// fraction of a degree and the projections lose precision.
pub const MAX_FOCAL_PX: f64 = 1e6;

/// The most camera candidates a scene may list or generate (each one costs `samples`
/// projections in the camera analysis).
pub const MAX_CANDIDATES: usize = 10_000;

/// Names the camera selection reserves for itself.
const RESERVED_CAMERA_NAMES: [&str; 2] = ["best", "pca-optimal"];

struct Checker<'a> {
    path: &'a str,
}

impl Checker<'_> {
    fn err(&self, field: &str, expected: &str, found: impl std::fmt::Display) -> SceneError {
        SceneError::Invalid {
            path: self.path.into(),
            field: field.into(),
            expected: expected.into(),
            found: found.to_string(),
        }
    }
    fn finite(&self, field: &str, v: &[f64]) -> Result<(), SceneError> {
        if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(self.err(field, "finite numbers", format!("{v:?}"))) }
    }
    fn positive(&self, field: &str, v: f64) -> Result<(), SceneError> {
        if v.is_finite() && v > 0.0 { Ok(()) } else { Err(self.err(field, "a positive number", v)) }
    }
    /// Coordinates in metres: finite and within [`MAX_EXTENT_M`] of the origin.
    fn metres(&self, field: &str, v: &[f64]) -> Result<(), SceneError> {
        self.finite(field, v)?;
        if v.iter().any(|x| x.abs() > MAX_EXTENT_M) {
            return Err(self.err(field, &format!("metres within {MAX_EXTENT_M} m of the origin"), format!("{v:?}")));
        }
        Ok(())
    }
    /// A size in metres: positive and at most [`MAX_EXTENT_M`].
    fn size(&self, field: &str, v: f64) -> Result<(), SceneError> {
        self.positive(field, v)?;
        self.metres(field, &[v])
    }
    fn pose(&self, field: &str, p: &PoseSpec) -> Result<Pose, SceneError> {
        self.metres(&format!("{field}.xyz"), &p.xyz)?;
        self.finite(&format!("{field}.rpy"), &p.rpy)?;
        Ok(pose_from_xyz_rpy(p.xyz, p.rpy))
    }
}

impl Scene {
    /// Loads and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let shown = path.display().to_string();
        let text = crate::files::read_input(path).map_err(|source| SceneError::Io { path: shown.clone(), source })?;
        Self::from_str_at(&text, path)
    }

    /// Parses scene text as if it were the file at `path` (relative paths resolve from its
    /// folder).
    pub fn from_str_at(text: &str, path: &Path) -> Result<Self, SceneError> {
        let shown = path.display().to_string();
        let spec: SceneSpec = toml::from_str(text)
            .map_err(|e| SceneError::Parse { path: shown.clone(), message: crate::files::toml_error(text, &e) })?;
        let ck = Checker { path: &shown };

        // Robot.
        let model = if spec.robot.urdf == "builtin:ur10" {
            RobotModel::from_urdf_str(crate::robot::model::UR10_URDF, &spec.robot.tip_link, "builtin:ur10")
        } else if spec.robot.urdf.starts_with("builtin:") {
            return Err(ck.err(
                "robot.urdf",
                "a URDF file or the built-in \"builtin:ur10\"",
                format!("\"{}\"", spec.robot.urdf),
            ));
        } else {
            let base = path.parent().unwrap_or(Path::new("."));
            RobotModel::from_urdf_file(&base.join(&spec.robot.urdf), &spec.robot.tip_link)
        }
        .map_err(|source| SceneError::Robot { path: shown.clone(), source })?;
        let tcp = ck.pose("robot.tcp", &spec.robot.tcp)?;
        let base_pose = match &spec.robot.base_pose {
            Some(p) => ck.pose("robot.base_pose", p)?,
            None => Pose::identity(),
        };
        let robot = Robot::new(model, tcp);
        if spec.robot.home.len() != robot.model.dof() {
            return Err(ck.err(
                "robot.home",
                &format!("{} joint angles (one per joint of the chain)", robot.model.dof()),
                format!("{} values", spec.robot.home.len()),
            ));
        }
        ck.finite("robot.home", &spec.robot.home)?;
        for (i, (q, j)) in spec.robot.home.iter().zip(&robot.model.joints).enumerate() {
            if !j.limits.contains(*q) {
                return Err(ck.err(
                    &format!("robot.home[{i}]"),
                    &format!("a value within the limits of {} [{}, {}]", j.name, j.limits.lower, j.limits.upper),
                    q,
                ));
            }
        }

        // Gripper.
        let g = &spec.gripper;
        for (field, v) in [
            ("gripper.max_opening_m", g.max_opening_m),
            ("gripper.speed_m_per_s", g.speed_m_per_s),
            ("gripper.finger_length_m", g.finger_length_m),
            ("gripper.finger_width_m", g.finger_width_m),
            ("gripper.finger_thickness_m", g.finger_thickness_m),
        ] {
            ck.size(field, v)?;
        }
        for (i, v) in g.palm_size_m.iter().enumerate() {
            ck.size(&format!("gripper.palm_size_m[{i}]"), *v)?;
        }
        let gripper = GripperGeometry {
            max_opening_m: g.max_opening_m,
            speed_m_per_s: g.speed_m_per_s,
            finger_length_m: g.finger_length_m,
            finger_width_m: g.finger_width_m,
            finger_thickness_m: g.finger_thickness_m,
            palm_size_m: g.palm_size_m,
        };

        // Table, in world, moved to the base frame.
        let world_to_base = base_pose.inverse();
        ck.metres("table.center", &spec.table.center)?;
        ck.finite("table.rpy", &spec.table.rpy)?;
        for (i, v) in spec.table.size.iter().enumerate() {
            ck.size(&format!("table.size[{i}]"), *v)?;
        }
        let table_pose = world_to_base * pose_from_xyz_rpy(spec.table.center, spec.table.rpy);
        let table_size = Vector3::from(spec.table.size);
        let table_top_z = (table_pose * Point3::new(0.0, 0.0, table_size.z / 2.0)).z;

        // Working region.
        ck.metres("workspace.min", &spec.workspace.min)?;
        ck.metres("workspace.max", &spec.workspace.max)?;
        for i in 0..3 {
            if spec.workspace.min[i] >= spec.workspace.max[i] {
                return Err(ck.err(
                    "workspace",
                    "min < max on every axis",
                    format!("min {:?}, max {:?}", spec.workspace.min, spec.workspace.max),
                ));
            }
        }
        let workspace = Aabb::new(Point3::from(spec.workspace.min), Point3::from(spec.workspace.max));
        if workspace.min.z < table_top_z - 1e-9 {
            return Err(ck.err(
                "workspace.min[2]",
                &format!("a height at or above the table top (z = {table_top_z:.3} in the robot base frame)"),
                workspace.min.z,
            ));
        }

        // Camera.
        let c = &spec.camera;
        if !(1..=crate::camera::MAX_IMAGE_SIDE).contains(&c.width)
            || !(1..=crate::camera::MAX_IMAGE_SIDE).contains(&c.height)
        {
            return Err(ck.err(
                "camera.width/height",
                &format!("an image size of 1 to {} pixels a side", crate::camera::MAX_IMAGE_SIDE),
                format!("{} x {}", c.width, c.height),
            ));
        }
        for (field, f) in [("camera.fx", c.fx), ("camera.fy", c.fy)] {
            ck.positive(field, f)?;
            if f > MAX_FOCAL_PX {
                return Err(ck.err(field, &format!("a focal length of at most {MAX_FOCAL_PX:e} pixels"), f));
            }
        }
        ck.finite("camera.cx", &[c.cx])?;
        ck.finite("camera.cy", &[c.cy])?;
        // Strictly inside: the PCA-optimal placement measures the field of view on both sides
        // of the principal point.
        let inside = |p: f64, side: u32| p > 0.0 && p < f64::from(side);
        if !inside(c.cx, c.width) || !inside(c.cy, c.height) {
            return Err(ck.err(
                "camera.cx/cy",
                "a principal point strictly inside the image",
                format!("({}, {})", c.cx, c.cy),
            ));
        }
        if !(100..=MAX_SAMPLES).contains(&c.samples) {
            return Err(ck.err("camera.samples", &format!("100 to {MAX_SAMPLES} samples of W"), c.samples));
        }
        let intrinsics = Intrinsics { fx: c.fx, fy: c.fy, cx: c.cx, cy: c.cy, width: c.width, height: c.height };
        let generated = c.sphere.as_ref().map_or(0, |s| s.azimuths_deg.len().saturating_mul(s.elevations_deg.len()));
        let count = c.candidates.len().saturating_add(generated);
        if count > MAX_CANDIDATES {
            return Err(ck.err(
                "camera.candidates/camera.sphere",
                &format!("at most {MAX_CANDIDATES} candidate cameras in all"),
                format!("{} listed + {generated} generated", c.candidates.len()),
            ));
        }
        let mut candidates = Vec::new();
        for (i, cand) in c.candidates.iter().enumerate() {
            let field = format!("camera.candidates[{i}]");
            ck.metres(&format!("{field}.eye"), &cand.eye)?;
            ck.metres(&format!("{field}.target"), &cand.target)?;
            ck.finite(&format!("{field}.up"), &cand.up)?;
            if cand.name.trim().is_empty() {
                return Err(ck.err(&format!("{field}.name"), "a non-empty name", "\"\""));
            }
            if RESERVED_CAMERA_NAMES.contains(&cand.name.as_str()) {
                return Err(ck.err(
                    &format!("{field}.name"),
                    "a name other than \"best\" and \"pca-optimal\" (camera.select uses those)",
                    &cand.name,
                ));
            }
            if candidates.iter().any(|(n, _): &(String, Camera)| n == &cand.name) {
                return Err(ck.err(&format!("{field}.name"), "a name no other candidate has", &cand.name));
            }
            let eye = world_to_base * Point3::from(cand.eye);
            let target = world_to_base * Point3::from(cand.target);
            let up = world_to_base * Vector3::from(cand.up);
            let cam = Camera::look_at(intrinsics, eye, target, up).ok_or_else(|| {
                ck.err(
                    &field,
                    "an eye distinct from the target and an up vector not parallel to the view",
                    format!("eye {:?}, target {:?}, up {:?}", cand.eye, cand.target, cand.up),
                )
            })?;
            candidates.push((cand.name.clone(), cam));
        }
        if let Some(s) = &c.sphere {
            ck.size("camera.sphere.radius_m", s.radius_m)?;
            ck.finite("camera.sphere.azimuths_deg", &s.azimuths_deg)?;
            ck.finite("camera.sphere.elevations_deg", &s.elevations_deg)?;
            if s.azimuths_deg.is_empty() || s.elevations_deg.is_empty() {
                return Err(ck.err("camera.sphere", "non-empty azimuths_deg and elevations_deg", "an empty list"));
            }
            let centre = workspace.center();
            for &el in &s.elevations_deg {
                if !(-89.0..=89.0).contains(&el) {
                    return Err(ck.err("camera.sphere.elevations_deg", "elevations between -89 and 89 degrees", el));
                }
                for &az in &s.azimuths_deg {
                    let dir = -crate::camera::placement::view_from_azimuth_elevation(az, el);
                    let eye = centre + dir * s.radius_m;
                    let cam = Camera::look_at(intrinsics, eye, centre, Vector3::z()).ok_or_else(|| {
                        ck.err(
                            "camera.sphere",
                            "views not parallel to the up axis",
                            format!("azimuth {az}, elevation {el}"),
                        )
                    })?;
                    let name = format!("sphere-az{az:03.0}-el{el:02.0}");
                    // Names round to whole degrees: two angles that round alike would make
                    // candidates no one can tell apart by name.
                    if candidates.iter().any(|(n, _)| n == &name) {
                        return Err(ck.err(
                            "camera.sphere",
                            "azimuths and elevations that differ by whole degrees (candidate names round to degrees)",
                            format!("a second candidate named {name} (azimuth {az}, elevation {el})"),
                        ));
                    }
                    candidates.push((name, cam));
                }
            }
        }
        if candidates.is_empty() {
            return Err(ck.err(
                "camera",
                "at least one entry in camera.candidates or a camera.sphere generator",
                "none",
            ));
        }
        let select = match c.select.as_str() {
            "best" => CameraSelect::Best,
            "pca-optimal" => CameraSelect::PcaOptimal,
            name if candidates.iter().any(|(n, _)| n == name) => CameraSelect::Named(name.to_string()),
            other => {
                return Err(ck.err(
                    "camera.select",
                    "\"best\", \"pca-optimal\" or the name of a candidate",
                    format!("\"{other}\""),
                ));
            }
        };
        if let Some(name) = &c.second_view
            && !candidates.iter().any(|(n, _)| n == name)
        {
            let known: Vec<&str> = candidates.iter().map(|(n, _)| n.as_str()).collect();
            return Err(ck.err(
                "camera.second_view",
                &format!("the name of a candidate ({})", known.join(", ")),
                format!("\"{name}\""),
            ));
        }
        Ok(Scene {
            name: spec.name,
            path: path.to_path_buf(),
            robot,
            home: spec.robot.home,
            base_pose,
            gripper,
            table_pose,
            table_size,
            table_top_z,
            workspace,
            intrinsics,
            candidates,
            select,
            second_view: c.second_view.clone(),
            samples: c.samples,
            seed: c.seed,
            drawing: std::sync::OnceLock::new(),
        })
    }

    /// The example workcell shipped with the engine (`examples/scenes/ur10-table.toml`, with
    /// the built-in UR10), used when a command is given no `--scene`.
    pub fn builtin_default() -> Self {
        let text = include_str!("../../../examples/scenes/ur10-table.toml")
            .replace("urdf = \"../../engine/core/assets/ur10.urdf\"", "urdf = \"builtin:ur10\"");
        Self::from_str_at(&text, Path::new("builtin:ur10-table.toml")).expect("the built-in scene is valid")
    }

    /// A scene file, or the built-in default when `path` is `None`.
    pub fn load_or_default(path: Option<&Path>) -> Result<Self, SceneError> {
        match path {
            Some(p) => Self::load(p),
            None => Ok(Self::builtin_default()),
        }
    }

    /// The workcell plugins see: table, working region W, gripper.
    pub fn workcell(&self) -> crate::world::Workcell {
        let h = self.table_size * 0.5;
        let c = self.table_pose.translation.vector;
        crate::world::Workcell {
            table_top_z: self.table_top_z,
            table_min: nalgebra::Point3::new(c.x - h.x, c.y - h.y, self.table_top_z),
            table_max: nalgebra::Point3::new(c.x + h.x, c.y + h.y, self.table_top_z),
            workspace: self.workspace,
            gripper: self.gripper,
        }
    }

    /// Scores the candidates and places the camera (Algorithm 1, line 2).
    pub fn placement(&self) -> crate::camera::Placement {
        crate::camera::place(self.intrinsics, &self.candidates, &self.workspace, self.samples, self.seed)
    }

    /// The camera people draw on, chosen as `camera.select` says. Fails when `best` is asked
    /// and no candidate sees all of W.
    pub fn drawing_camera(&self) -> Result<(String, Camera), SceneError> {
        if let Some(chosen) = self.drawing.get() {
            return Ok(chosen.clone());
        }
        let chosen = self.choose_drawing_camera()?;
        Ok(self.drawing.get_or_init(|| chosen).clone())
    }

    /// How the drawing camera is chosen.
    pub fn select(&self) -> &CameraSelect {
        &self.select
    }

    /// Makes the camera named `key` (a candidate's name or index, or `pca-optimal`, as every
    /// command's `--camera` takes it) the drawing camera.
    pub fn select_camera(&mut self, key: &str) -> Result<(), SceneError> {
        let (name, _) = self.camera_by_name_or_index(Some(key))?;
        self.set_select(if name == "pca-optimal" { CameraSelect::PcaOptimal } else { CameraSelect::Named(name) });
        Ok(())
    }

    /// Chooses the drawing camera another way (e.g. `--camera`); the next
    /// [`Scene::drawing_camera`] chooses anew.
    pub fn set_select(&mut self, select: CameraSelect) {
        self.select = select;
        self.drawing = std::sync::OnceLock::new();
    }

    fn choose_drawing_camera(&self) -> Result<(String, Camera), SceneError> {
        match &self.select {
            CameraSelect::PcaOptimal => Ok(("pca-optimal".into(), self.placement().optimal)),
            CameraSelect::Named(n) => Ok(self.candidate(n).map(|c| (n.clone(), c)).expect("validated at load")),
            CameraSelect::Best => {
                let p = self.placement();
                let i = p.best.ok_or_else(|| SceneError::Invalid {
                    path: self.path.display().to_string(),
                    field: "camera.candidates".into(),
                    expected: "at least one candidate that keeps all of the working region in view".into(),
                    found: "none does".into(),
                })?;
                Ok(self.candidates[i].clone())
            }
        }
    }

    /// Checks what every task needs from the scene before minutes are spent on it: an arm
    /// that can set the gripper's position and orientation (6 or more joints), and a working
    /// region W whose corners and centre it reaches with the gripper held as at home.
    pub fn check_for_tasks(&self) -> Result<(), SceneError> {
        let invalid = |field: &str, expected: &str, found: String| SceneError::Invalid {
            path: self.path.display().to_string(),
            field: field.into(),
            expected: expected.into(),
            found,
        };
        let dof = self.robot.model.dof();
        if dof < 6 {
            return Err(invalid(
                "robot.urdf",
                "an arm with at least 6 movable joints (tasks set the gripper's position and orientation)",
                format!("{dof} movable joint(s) from {} to {}", self.robot.model.root, self.robot.model.tip),
            ));
        }
        let home = self.robot.fk_tcp(&self.home);
        let w = &self.workspace;
        let mut points = vec![w.center()];
        for i in 0..8 {
            let pick = |bit: usize, lo: f64, hi: f64| if i & bit == 0 { lo } else { hi };
            points.push(Point3::new(pick(1, w.min.x, w.max.x), pick(2, w.min.y, w.max.y), pick(4, w.min.z, w.max.z)));
        }
        for p in points {
            let target = Pose::from_parts(nalgebra::Translation3::from(p.coords), home.rotation);
            if let Err(e) = self.robot.ik_tcp(&target, &self.home) {
                return Err(invalid(
                    "workspace",
                    "a working region the robot reaches everywhere with the gripper held as at home",
                    format!("the point ({:.3}, {:.3}, {:.3}) m is out of reach: {e}", p.x, p.y, p.z),
                ));
            }
        }
        Ok(())
    }

    /// The fraction of W (2,000 samples) that `camera` sees in its image.
    pub fn coverage(&self, camera: &Camera) -> f64 {
        let points = crate::camera::placement::sample_box(&self.workspace, 2000, self.seed);
        let seen = points.iter().filter(|p| camera.project(p).pixel().is_some_and(|px| camera.in_image(&px))).count();
        seen as f64 / points.len() as f64
    }

    /// Refuses a camera people would draw on that sees less than half of W: drawings on it
    /// could not reach the rest, and its mapping would have no pairs to learn from there.
    pub fn check_sees_workspace(&self, name: &str, camera: &Camera) -> Result<(), SceneError> {
        let seen = self.coverage(camera);
        if seen < 0.5 {
            return Err(SceneError::Invalid {
                path: self.path.display().to_string(),
                field: "camera".into(),
                expected: "a drawing camera that sees at least half of the working region W".into(),
                found: format!("camera {name} sees {:.0}% of W", seen * 100.0),
            });
        }
        Ok(())
    }

    /// A candidate camera by name.
    pub fn candidate(&self, name: &str) -> Option<Camera> {
        self.candidates.iter().find(|(n, _)| n == name).map(|(_, c)| *c)
    }

    /// A camera by name or index into the candidates; `None` picks the drawing camera.
    pub fn camera_by_name_or_index(&self, key: Option<&str>) -> Result<(String, Camera), SceneError> {
        let Some(key) = key else { return self.drawing_camera() };
        if key == "pca-optimal" {
            return Ok((key.into(), self.placement().optimal));
        }
        if let Some(c) = self.candidate(key) {
            return Ok((key.into(), c));
        }
        if let Ok(i) = key.parse::<usize>()
            && let Some(c) = self.candidates.get(i)
        {
            return Ok(c.clone());
        }
        let names: Vec<&str> = self.candidates.iter().take(12).map(|(n, _)| n.as_str()).collect();
        let more = if self.candidates.len() > names.len() { ", ..." } else { "" };
        Err(SceneError::UnknownCamera {
            path: self.path.display().to_string(),
            found: key.into(),
            expected: format!(
                "a candidate name ({}{more}), an index below {}, or pca-optimal",
                names.join(", "),
                self.candidates.len()
            ),
        })
    }
}
