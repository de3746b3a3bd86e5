//! `l2d2 draw` and `l2d2 teleop`: the simulated teachers writing into a teaching folder, in
//! the formats a person's session writes.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use serde::Serialize;

use super::args::{check_seed_span, check_within};
use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use l2d2_core::rng::Rng;
use l2d2_core::scene::Scene;
use l2d2_plugin::PluginKind;
use l2d2_teach::scenes::{SceneSource, record_drawing};
use l2d2_teach::teacher::{DrawerProfile, OperatorProfile, TimeModel, teleoperate};
use l2d2_teach::teaching::{Session, TeachingError, TeachingFolder};
use l2d2_workcell::workbench::Workbench;

impl From<TeachingError> for CliError {
    fn from(e: TeachingError) -> Self {
        CliError::domain(e)
    }
}

/// How skilled the simulated teacher is.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Profile {
    /// Steady hand, little error (the paper's expert users).
    Expert,
    /// A first-time user: more noise, more retries.
    Novice,
}

/// What the simulated teachers share on the command line.
#[derive(Debug, Args)]
pub struct TeachingArgs {
    /// Task to teach.
    #[arg(long)]
    task: String,
    /// Teaching folder (created when missing; it keeps one task, scene and camera).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// How many to make.
    #[arg(short = 'n', long = "count", value_name = "N")]
    count: usize,
    /// The simulated teacher's skill.
    #[arg(long, value_enum, default_value_t = Profile::Expert)]
    profile: Profile,
    /// First scene seed: the k-th item shows the task's scene of seed SEED + k.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Replace files that are there already.
    #[arg(long)]
    force: bool,
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `l2d2 draw`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 draw --task lift --data teach/lift -n 50 --profile novice\n\n\
Each drawing is made on an image of a freshly sampled scene, rendered from the drawing camera;\n\
the segmenter finds the task's objects in it. DIR gets images/NAME.png and .json, and\n\
drawings/NAME.json (the drawing format, checked by `l2d2 drawing check`).")]
pub struct DrawArgs {
    #[command(flatten)]
    common: TeachingArgs,
    /// Segmenter plugin that finds the objects in each image.
    #[arg(long, default_value = "color")]
    segmenter: String,
    /// The images drawn on: a freshly rendered scene each, or synthetic variations of the
    /// first one (its objects moved in the image, as `l2d2 synth` moves them).
    #[arg(long, value_enum, default_value = "rendered")]
    images: ImagesArg,
}

/// Where the images drawn on come from (`l2d2 draw`, `l2d2 teach`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImagesArg {
    /// A freshly sampled scene rendered for each image.
    Rendered,
    /// The first scene rendered, then its objects moved in the image for each image.
    Synthetic,
}

impl ImagesArg {
    /// The engine's name for it.
    pub fn source(self) -> l2d2_teach::scenes::ImageSource {
        match self {
            Self::Rendered => l2d2_teach::scenes::ImageSource::Rendered,
            Self::Synthetic => l2d2_teach::scenes::ImageSource::Synthetic,
        }
    }
}

/// Arguments of `l2d2 teleop`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 teleop --task lift --data teach/lift -n 10 --simulated\n\n\
Each demonstration tele-operates the simulated arm on the scene of one seed until the task\n\
succeeds or the attempts run out, and is written to DIR/physical/NAME.json.")]
pub struct TeleopArgs {
    #[command(flatten)]
    common: TeachingArgs,
    /// Use the simulated tele-operator (a person's demonstrations come from the web app).
    #[arg(long)]
    simulated: bool,
}

#[derive(Serialize)]
struct Written {
    data: PathBuf,
    task: String,
    written: Vec<String>,
    drawings: usize,
    physical: usize,
    /// Recorded demonstrations that fail the task (teleop only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    failed: Vec<FailedDemo>,
}

/// A physical demonstration recorded although its last attempt failed the task.
#[derive(Serialize)]
struct FailedDemo {
    name: String,
    success: f64,
    attempts: usize,
}

/// The workbench and the teaching folder for `task` on `scene` (default: built in), checked
/// before any work: the task exists and the drawing camera sees the workspace.
pub(super) fn open_folder(
    task: &str,
    data: &Path,
    scene: Option<&Path>,
    force: bool,
    pa: &PluginArgs,
) -> Result<(Workbench, TeachingFolder), CliError> {
    let loaded = Scene::load_or_default(scene).map_err(CliError::domain)?;
    loaded.check_for_tasks()?;
    let bench = pa.workbench(loaded)?;
    PluginArgs::require(bench.plugins(), PluginKind::Task, task, "--task")?;
    let (camera_name, camera) = bench.drawing_camera()?;
    bench.scene().check_sees_workspace(camera_name, &camera)?;
    let scene_label = scene.map_or("builtin".to_string(), |p| p.display().to_string());
    let session = Session::new(task, &scene_label, camera_name);
    let folder = TeachingFolder::open_or_create(data, session, force)?;
    Ok((bench, folder))
}

/// The workbench, the folder and the checks both commands make before any work.
fn open(a: &TeachingArgs, pa: &PluginArgs) -> Result<(Workbench, TeachingFolder), CliError> {
    check_within("-n", a.count, 1..=100_000)?;
    check_seed_span("--seed", a.seed, "-n", a.count as u64)?;
    open_folder(&a.task, &a.data, a.scene.as_deref(), a.force, pa)
}

fn report(
    a: &TeachingArgs,
    folder: &TeachingFolder,
    written: Vec<String>,
    failed: Vec<FailedDemo>,
    what: &str,
) -> CliResult {
    let out = Written {
        data: a.data.clone(),
        task: a.task.clone(),
        written,
        drawings: folder.drawings()?.len(),
        physical: folder.physical()?.len(),
        failed,
    };
    // On stderr, so a script reading --json sees the warning too.
    for f in &out.failed {
        eprintln!(
            "warning: {} fails the task (success {:.2} after {} attempt(s)); it teaches the policy as it is: delete {} or record another",
            f.name,
            f.success,
            f.attempts,
            a.data.join("physical").join(format!("{}.json", f.name)).display()
        );
    }
    if a.json {
        return print_json(&out);
    }
    println!(
        "wrote {} {what} into {} (the folder now holds {} drawing(s) and {} physical demonstration(s))",
        out.written.len(),
        a.data.display(),
        out.drawings,
        out.physical
    );
    Ok(())
}

/// `l2d2 draw`.
pub fn draw(a: DrawArgs, pa: &PluginArgs) -> CliResult {
    let c = &a.common;
    let (bench, folder) = open(c, pa)?;
    let (_, camera) = bench.drawing_camera()?;
    let mut env = bench.env(&c.task).map_err(CliError::domain)?;
    let specs = env.info().objects.clone();
    let mut source = SceneSource::new(&bench, camera, a.images.source(), c.seed);
    let mut segmenter = bench.segmenter(&a.segmenter).map_err(CliError::domain)?;
    let profile = match c.profile {
        Profile::Expert => DrawerProfile::expert(),
        Profile::Novice => DrawerProfile::novice(),
    };
    let time = TimeModel::default();
    let mut rng = Rng::derive(c.seed, &format!("draw-{}", c.task));
    let bar = super::progress(c.count as u64, &format!("draw {}", c.task), c.json);
    let mut written = Vec::with_capacity(c.count);
    for k in 0..c.count as u64 {
        let seed = c.seed + k;
        let sd =
            source.draw(&mut env, segmenter.as_mut(), &profile, &c.task, seed, &mut rng).map_err(CliError::domain)?;
        let name = record_drawing(&folder, &specs, seed, &sd, &time)?;
        written.push(name);
        bar.inc(1);
    }
    bar.finish_and_clear();
    report(c, &folder, written, Vec::new(), "drawing(s)")
}

/// `l2d2 teleop`.
pub fn teleop(a: TeleopArgs, pa: &PluginArgs) -> CliResult {
    let c = &a.common;
    if !a.simulated {
        return Err(CliError::usage(
            "l2d2 teleop records the simulated tele-operator: add --simulated (a person tele-operates through the web app)",
        ));
    }
    let (bench, folder) = open(c, pa)?;
    let mut env = bench.env(&c.task).map_err(CliError::domain)?;
    let profile = match c.profile {
        Profile::Expert => OperatorProfile::expert(),
        Profile::Novice => OperatorProfile::novice(),
    };
    let mut rng = Rng::derive(c.seed, &format!("teleop-{}", c.task));
    let bar = super::progress(c.count as u64, &format!("teleop {}", c.task), c.json);
    let (mut written, mut failed) = (Vec::with_capacity(c.count), Vec::new());
    for k in 0..c.count as u64 {
        let seed = c.seed + k;
        let demo = teleoperate(&mut env, seed, &profile, &mut rng).map_err(CliError::domain)?;
        let name = format!("teleop-{}-{seed}", c.task);
        folder.save_physical(&name, &demo, Some(seed))?;
        if demo.success < 1.0 - 1e-6 {
            failed.push(FailedDemo { name: name.clone(), success: demo.success, attempts: demo.attempts });
        }
        written.push(name);
        bar.inc(1);
    }
    bar.finish_and_clear();
    report(c, &folder, written, failed, "physical demonstration(s)")
}
