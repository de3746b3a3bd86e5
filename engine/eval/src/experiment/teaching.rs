//! A job's teaching data: the simulated teachers' drawings on images of sampled scenes and
//! their tele-operated physical demonstrations ([`teach`], [`teach_into`]).

use super::*;
use l2d2_core::rng::Rng;
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{Method, MethodId, TeachingData};
use l2d2_teach::scenes::{SceneSource, record_drawing};
use l2d2_teach::teacher::teleoperate;
use l2d2_teach::teaching::TeachingFolder;
use l2d2_workcell::workbench::Workbench;

/// Produces the teachers' data for one task and training seed: drawings on images of freshly
/// sampled scenes, and tele-operated physical demonstrations.
pub fn teach(
    bench: &Workbench,
    task: &str,
    cfg: &ExperimentConfig,
    train_seed: u64,
) -> Result<TeachingData, EngineError> {
    teach_into(bench, task, cfg, train_seed, None)
}

/// As [`teach`], also writing every image, drawing and physical demonstration into `folder`
/// as `l2d2 draw` and `l2d2 teleop` write them, so the folder holds the reproduction's data.
pub fn teach_into(
    bench: &Workbench,
    task: &str,
    cfg: &ExperimentConfig,
    train_seed: u64,
    folder: Option<&TeachingFolder>,
) -> Result<TeachingData, EngineError> {
    let (_, camera) = bench.drawing_camera()?;
    let camera = &camera;
    let mut env = bench.env(task)?;
    let specs = env.info().objects.clone();
    let mut source = SceneSource::new(bench, *camera, cfg.images, scene_seed(train_seed, 3, 0));
    let mut segmenter = bench.segmenter(&cfg.segmenter)?;
    let teaching = EngineError::Folder;
    // Drawer and operator draw from streams of their own, so a run without the drawing
    // methods gets the same physical demonstrations as one with them.
    let mut rng = Rng::derive(cfg.seed ^ train_seed, &format!("teach-{task}"));
    // The sketch baselines get drawings of the same scenes by the same person.
    let l2d2_draws = if cfg.methods.iter().any(MethodId::uses_drawings) { cfg.drawings } else { 0 };
    let sketch_draws =
        if cfg.methods.iter().any(|m| matches!(m, MethodId::Baseline(_))) { cfg.physical_all } else { 0 };
    let draws = l2d2_draws.max(sketch_draws);
    let mut drawings = Vec::with_capacity(draws);
    for i in 0..draws {
        let seed = scene_seed(train_seed, 1, i);
        let sd = source.draw(&mut env, segmenter.as_mut(), &cfg.drawer, task, seed, &mut rng)?;
        if let Some(f) = folder {
            record_drawing(f, &specs, seed, &sd, &cfg.time).map_err(teaching)?;
        }
        drawings.push(sd.drawn);
    }
    let mut rng = Rng::derive(cfg.seed ^ train_seed, &format!("teleoperate-{task}"));
    let mut physical = Vec::with_capacity(cfg.physical_all);
    // The first `few` are the same whatever else runs.
    let count = if cfg.methods.contains(&Method::Teleop.into()) {
        cfg.physical_all.max(cfg.physical_few)
    } else {
        cfg.physical_few
    };
    for i in 0..count {
        let seed = scene_seed(train_seed, 2, i);
        let demo = teleoperate(&mut env, seed, &cfg.operator, &mut rng)?;
        if let Some(f) = folder {
            // Named so that the folder's sorted order is the order they were made in.
            f.save_physical(&format!("teleop-{task}-{i:05}"), &demo, Some(seed)).map_err(teaching)?;
        }
        physical.push(demo);
    }
    let sketches = drawings[..sketch_draws].to_vec();
    drawings.truncate(l2d2_draws);
    Ok(TeachingData { drawings, physical, few: cfg.physical_few, sketches, sketch_people: Vec::new() })
}
