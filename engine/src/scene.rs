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
    /// The robot description could not be loaded.
    #[error("scene file {path}: field `robot.urdf`: {source}")]
    Robot {
        /// The file.
        path: String,
        /// Why.
        source: crate::robot::ModelError,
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
    /// How to choose the drawing camera.
    pub select: CameraSelect,
    /// Samples of W for information loss.
    pub samples: usize,
    /// Seed for those samples.
    pub seed: u64,
}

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
    fn pose(&self, field: &str, p: &PoseSpec) -> Result<Pose, SceneError> {
        self.finite(&format!("{field}.xyz"), &p.xyz)?;
        self.finite(&format!("{field}.rpy"), &p.rpy)?;
        Ok(pose_from_xyz_rpy(p.xyz, p.rpy))
    }
}

impl Scene {
    /// Loads and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io { path: shown.clone(), source })?;
        Self::from_str_at(&text, path)
    }

    /// Parses scene text as if it were the file at `path` (relative paths resolve from its
    /// folder).
    pub fn from_str_at(text: &str, path: &Path) -> Result<Self, SceneError> {
        let shown = path.display().to_string();
        let spec: SceneSpec =
            toml::from_str(text).map_err(|e| SceneError::Parse { path: shown.clone(), message: e.to_string() })?;
        let ck = Checker { path: &shown };

        // Robot.
        let model = if spec.robot.urdf == "builtin:ur10" {
            RobotModel::from_urdf_str(crate::robot::model::UR10_URDF, &spec.robot.tip_link, "builtin:ur10")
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
            ck.positive(field, v)?;
        }
        for (i, v) in g.palm_size_m.iter().enumerate() {
            ck.positive(&format!("gripper.palm_size_m[{i}]"), *v)?;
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
        ck.finite("table.center", &spec.table.center)?;
        ck.finite("table.rpy", &spec.table.rpy)?;
        for (i, v) in spec.table.size.iter().enumerate() {
            ck.positive(&format!("table.size[{i}]"), *v)?;
        }
        let table_pose = world_to_base * pose_from_xyz_rpy(spec.table.center, spec.table.rpy);
        let table_size = Vector3::from(spec.table.size);
        let table_top_z = (table_pose * Point3::new(0.0, 0.0, table_size.z / 2.0)).z;

        // Working region.
        ck.finite("workspace.min", &spec.workspace.min)?;
        ck.finite("workspace.max", &spec.workspace.max)?;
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
        ck.positive("camera.fx", c.fx)?;
        ck.positive("camera.fy", c.fy)?;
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
        let mut candidates = Vec::new();
        for (i, cand) in c.candidates.iter().enumerate() {
            let field = format!("camera.candidates[{i}]");
            ck.finite(&format!("{field}.eye"), &cand.eye)?;
            ck.finite(&format!("{field}.target"), &cand.target)?;
            ck.finite(&format!("{field}.up"), &cand.up)?;
            if cand.name.trim().is_empty() {
                return Err(ck.err(&format!("{field}.name"), "a non-empty name", "\"\""));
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
            ck.positive("camera.sphere.radius_m", s.radius_m)?;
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
                    candidates.push((format!("sphere-az{az:03.0}-el{el:02.0}"), cam));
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
            samples: c.samples,
            seed: c.seed,
        })
    }

    /// The example workcell shipped with the engine (`examples/scenes/ur10-table.toml`, with
    /// the built-in UR10), used when a command is given no `--scene`.
    pub fn builtin_default() -> Self {
        let text = include_str!("../../examples/scenes/ur10-table.toml")
            .replace("urdf = \"../../engine/assets/ur10.urdf\"", "urdf = \"builtin:ur10\"");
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
        Err(SceneError::Invalid {
            path: self.path.display().to_string(),
            field: "--camera".into(),
            expected: format!("a candidate name, an index below {}, or pca-optimal", self.candidates.len()),
            found: key.into(),
        })
    }
}
