//! The image queue: the task's scenes rendered from the drawing camera, each saved once into
//! the teaching folder with what the segmenter found in it, and reused when the server starts
//! again.

use serde::Serialize;

use super::{AppConfig, AppError};
use l2d2_core::camera::Pixel;
use l2d2_core::spatial::slider_angles;
use l2d2_teach::error::EngineError;
use l2d2_teach::scenes::{RenderedScene, SceneSource};
use l2d2_teach::teaching::{ImageMeta, TeachingFolder};
use l2d2_workcell::workbench::Workbench;

/// One image to draw on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QueueItem {
    /// Its name (`TASK-SEED`): the drawing's `image.id` and the file names in the folder.
    pub id: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The scene seed it shows.
    pub scene_seed: u64,
}

pub(super) struct Prepared {
    pub items: Vec<QueueItem>,
    pub gripper_pixel: Pixel,
    pub home_rpy: [f64; 3],
    pub screen: ScreenFacts,
}

/// What the page needs to know of the workcell as the image shows it.
#[derive(Debug, Clone, Copy)]
pub(super) struct ScreenFacts {
    /// Where 0.1 m along base x moves the TCP in the image at the home pose, pixels.
    pub x_axis: [f64; 2],
    /// The same for base y.
    pub y_axis: [f64; 2],
    /// The table top's height, m.
    pub table_top_z: f64,
    /// The TCP heights of W, m.
    pub z_range: [f64; 2],
    /// Whether the task's expert closes the gripper (a drawing without a close mark is then
    /// worth a warning).
    pub needs_grasp: bool,
}

pub(super) fn prepare(
    bench: &Workbench,
    folder: &TeachingFolder,
    cfg: &AppConfig,
    progress: &mut dyn FnMut(usize),
) -> Result<Prepared, AppError> {
    let task = folder.session().task.clone();
    let (_, camera) = bench.drawing_camera().map_err(EngineError::from)?;
    let mut env = bench.env(&task).map_err(EngineError::from)?;
    let specs = env.info().objects.clone();
    // Synthetic images move the objects of the first seed's scene.
    let mut source = SceneSource::new(bench, camera, cfg.images_from, cfg.first_seed);
    let mut segmenter = bench.segmenter(&cfg.segmenter).map_err(EngineError::from)?;
    let mut items = Vec::with_capacity(cfg.images);
    let mut start = None;
    // A restart reuses the images on disk: the synthetic source is made only when one is missing.
    for k in 0..cfg.images {
        let seed = cfg.first_seed.saturating_add(k as u64);
        let id = format!("{task}-{seed}");
        let (width, height) = (camera.intrinsics.width, camera.intrinsics.height);
        let there = folder.image_meta(&id).ok().filter(|m| (m.width, m.height) == (width, height));
        if there.is_none() || !folder.dir().join("images").join(format!("{id}.png")).is_file() {
            let shown = source.show(&mut env, segmenter.as_mut(), seed)?;
            let RenderedScene { canvas, obs, tracked, object_pixels } = shown;
            let meta = ImageMeta::rendered((width, height), seed, &specs, &tracked, &object_pixels, &obs.objects);
            folder.save_image_replacing(&id, &canvas.rgb_bytes(), &meta)?;
        }
        if start.is_none() {
            let obs = env.reset(seed).map_err(EngineError::from)?;
            start = Some(obs.robot.tcp);
        }
        items.push(QueueItem { id, width, height, scene_seed: seed });
        progress(k + 1);
    }
    // Every scene starts from the robot's home pose, so the gripper is at one pixel in all.
    let tcp = match start {
        Some(tcp) => tcp,
        None => env.reset(cfg.first_seed).map_err(EngineError::from)?.robot.tcp,
    };
    let at = |p: nalgebra::Vector3<f64>| {
        camera
            .project(&nalgebra::Point3::from(p))
            .pixel()
            .unwrap_or(Pixel::new(camera.intrinsics.cx, camera.intrinsics.cy))
    };
    let home = tcp.translation.vector;
    let gripper_pixel = at(home);
    let axis = |d: nalgebra::Vector3<f64>| {
        let q = at(home + d * 0.1);
        [q.u - gripper_pixel.u, q.v - gripper_pixel.v]
    };
    let cell = bench.scene().workcell();
    let obs = env.reset(cfg.first_seed).map_err(EngineError::from)?;
    // Only for a warning on the page: a plan that fails here leaves it out, it does not stop
    // the app.
    let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects).unwrap_or_else(|e| {
        l2d2_core::log::write(l2d2_core::log::Level::Warn, "teach", &format!("no Close-mark warning: {e}"));
        Vec::new()
    });
    let screen = ScreenFacts {
        x_axis: axis(nalgebra::Vector3::x()),
        y_axis: axis(nalgebra::Vector3::y()),
        table_top_z: cell.table_top_z,
        z_range: [cell.workspace.min.z, cell.workspace.max.z],
        needs_grasp: plan.iter().any(|k| k.gripper == l2d2_core::world::GripperAction::Close),
    };
    Ok(Prepared { items, gripper_pixel, home_rpy: slider_angles(&tcp.rotation), screen })
}
