//! `l2d2 teach`: serves the web app through which a person draws, tele-operates and trains.

use std::net::{IpAddr, SocketAddr, TcpListener};
use std::path::PathBuf;

use clap::Args;

use super::args::{check_seed_span, check_within};
use super::plugin_args::PluginArgs;
use super::sim_cmd::parse_seeds;
use super::teach_cmd::open_folder;
use super::{CliError, CliResult};
use crate::webapp::{App, AppConfig, AppError};

/// Arguments of `l2d2 teach`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 teach --task lift --data teach/lift\n\n\
Then open the printed address in a browser. The page has three tabs:\n  \
Draw: draw the gripper's path on each image (pen, touch or mouse), set rotations with the\n    \
sliders on stroke points, mark where the gripper closes and opens, save.\n  \
Tele-operate: drive the simulated arm with the keyboard or a gamepad for the physical\n    \
demonstrations that ground the drawings.\n  \
Train & watch: train a method on the folder and watch its rollouts on new scenes.\n\n\
Everything is written into DIR in the formats `l2d2 draw` and `l2d2 teleop` write, so\n\
`l2d2 train --data DIR` works on it too. Stop with Ctrl+C; starting again resumes.")]
pub struct TeachArgs {
    /// Task to teach.
    #[arg(long)]
    task: String,
    /// Teaching folder (created when missing; it keeps one task, scene and camera).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Port to listen on (0: any free port).
    #[arg(long, default_value_t = 8642)]
    port: u16,
    /// Address to listen on. Anything but a loopback address lets other machines on the
    /// network draw into the folder: only use it on a network you trust.
    #[arg(long, default_value = "127.0.0.1")]
    host: IpAddr,
    /// Images to draw on: the task's scenes of seeds SEED..SEED+N.
    #[arg(long, default_value_t = 20, value_name = "N")]
    images: usize,
    /// The first image's scene seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scene seeds the train button rolls the policy out on (new to it by default).
    #[arg(long, default_value = "1000..1005")]
    rollout_seeds: String,
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Segmenter plugin that finds the objects in each image.
    #[arg(long, default_value = "color")]
    segmenter: String,
    /// Largest request body, bytes.
    #[arg(long, default_value_t = 2 * 1024 * 1024)]
    body_limit: usize,
    /// The images to draw on: each scene rendered, or synthetic variations of the first
    /// (its objects moved in the image, as `l2d2 synth` moves them).
    #[arg(long, value_enum, default_value = "rendered")]
    images_from: super::teach_cmd::ImagesArg,
}

impl From<AppError> for CliError {
    fn from(e: AppError) -> Self {
        CliError::domain(e)
    }
}

/// `l2d2 teach`.
pub fn teach(a: TeachArgs, pa: &PluginArgs) -> CliResult {
    check_within("--images", a.images, 1..=10_000)?;
    check_seed_span("--seed", a.seed, "--images", a.images as u64)?;
    if a.body_limit < 1024 {
        return Err(CliError::usage(format!("--body-limit must be at least 1024 bytes, found {}", a.body_limit)));
    }
    let rollout_seeds = parse_seeds(&a.rollout_seeds)?;
    let (bench, folder) = open_folder(&a.task, &a.data, a.scene.as_deref(), false, pa)?;
    let cfg = AppConfig {
        images: a.images,
        first_seed: a.seed,
        segmenter: a.segmenter.clone(),
        body_limit: a.body_limit,
        rollout_seeds,
        images_from: a.images_from.source(),
        ..AppConfig::default()
    };
    // Bind before the images are prepared, so a taken port fails at once.
    let addr = SocketAddr::new(a.host, a.port);
    let listener = TcpListener::bind(addr)
        .map_err(|e| CliError::domain(format!("--host {} --port {}: cannot listen: {e}", a.host, a.port)))?;
    if !a.host.is_loopback() {
        eprintln!(
            "warning: listening on {}: anyone who can reach this address can draw into {}",
            a.host,
            a.data.display()
        );
    }
    let bar = super::progress(a.images as u64, "preparing images", false);
    let app = App::new(bench, folder, cfg, &mut |k| bar.set_position(k as u64))?;
    bar.finish_and_clear();
    app.serve(listener, |local| {
        println!("l2d2 teach: {} images of {} in {}", a.images, a.task, a.data.display());
        println!("open http://{local}/ in a browser (Ctrl+C stops; starting again resumes)");
    })?;
    Ok(())
}
