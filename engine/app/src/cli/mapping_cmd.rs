//! `l2d2 mapping train`: trains the 2D-to-3D mapping f_phi for one camera, on D_map sampled
//! from W through the camera model (the paper's Eq. 2-3) or on recorded (pixel, position)
//! pairs (the authors' code tracked a marker on the gripper), reports how well it
//! reconstructs, and saves the checkpoint.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::Serialize;

use super::args::check_within;
use super::{CliError, CliResult, print_json};
use l2d2_core::scene::Scene;
use l2d2_learn::mapping::{ErrorStats, MappingConfig, MappingNet, MappingReport, PixelPairs};

#[derive(Debug, Subcommand)]
pub enum MappingCommand {
    /// Train f_phi, report its held-out error and the information it leaves, save it.
    #[command(after_help = "Examples:\n  \
l2d2 mapping train --out out/f-phi\n  \
l2d2 mapping train --camera front-high --pairs recorded.csv --out out/f-phi --json\n\n\
A pairs file has one pair a line, u,v,x,y,z (pixels in the camera's image; the TCP in the robot\n\
base frame, metres); a header line and # comments are skipped. Every 10th pair is held out to\n\
measure the error on recorded data.")]
    Train(TrainArgs),
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Camera: a candidate name, its index, or pca-optimal (default: the drawing camera).
    #[arg(long, value_name = "NAME_OR_INDEX")]
    camera: Option<String>,
    /// Train on recorded pairs from this CSV instead of sampling W.
    #[arg(long, value_name = "CSV")]
    pairs: Option<PathBuf>,
    /// Gradient steps [default: 3000].
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// Ensemble members [default: 5].
    #[arg(long, value_name = "K")]
    ensemble: Option<usize>,
    /// Seed of the samples, the weights and the minibatches.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Save the checkpoint here as f-phi.bpk (weights), f-phi.json (shape) and
    /// f-phi.mapping.json (settings and standardisation).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Outcome {
    camera: String,
    /// "sampled from W" or the pairs file.
    data: String,
    training_pairs: usize,
    /// On fresh samples of W through the scene's camera model.
    camera_model: MappingReport,
    /// On the held-out tenth of the recorded pairs.
    recorded_held_out: Option<ErrorStats>,
    checkpoint: Option<String>,
}

pub fn run(cmd: MappingCommand) -> CliResult {
    let MappingCommand::Train(a) = cmd;
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    let (name, camera) = scene.camera_by_name_or_index(a.camera.as_deref())?;
    let mut cfg = MappingConfig::default();
    if let Some(n) = a.steps {
        cfg.steps = check_within("--steps", n, 1..=1_000_000)?;
    }
    if let Some(k) = a.ensemble {
        cfg.ensemble = check_within("--ensemble", k, 1..=64)?;
    }
    let (data, train, held_out) = match &a.pairs {
        Some(path) => {
            let all = PixelPairs::load_csv(path).map_err(CliError::domain)?;
            if let Some(why) = all.degeneracy() {
                l2d2_core::log::write(
                    l2d2_core::log::Level::Warn,
                    "mapping",
                    &format!("{}: {why}; f_phi will learn a constant from them", path.display()),
                );
            }
            if let Some(i) = all.pixels.iter().position(|p| !camera.in_image(p)) {
                let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
                return Err(CliError::domain(format!(
                    "{}: pair {} has pixel ({}, {}) outside the {w} x {h} image of camera {name}",
                    path.display(),
                    i + 1,
                    all.pixels[i].u,
                    all.pixels[i].v
                )));
            }
            if all.len() < 20 {
                return Err(CliError::domain(format!(
                    "{}: {} pairs; at least 20 are needed (every 10th is held out)",
                    path.display(),
                    all.len()
                )));
            }
            let (train, held) = all.hold_out_every(10);
            (path.display().to_string(), train, Some(held))
        }
        None => {
            scene.check_sees_workspace(&name, &camera)?;
            ("sampled from W".to_string(), PixelPairs::synthetic(&camera, &scene.workspace, cfg.samples, a.seed), None)
        }
    };
    // The output folder is checked before the training it would hold.
    if let Some(dir) = &a.out {
        l2d2_core::files::create_folder(dir).map_err(|e| CliError::domain(format!("--out: {e}")))?;
    }
    let net = MappingNet::train(&train, &cfg, Some(&scene.workspace), a.seed).map_err(CliError::domain)?;
    let checkpoint = match &a.out {
        Some(dir) => {
            let path = dir.join("f-phi.bpk");
            net.save(&path).map_err(CliError::domain)?;
            Some(path.display().to_string())
        }
        None => None,
    };
    let outcome = Outcome {
        camera: name,
        data,
        training_pairs: train.len(),
        camera_model: net.evaluate(&camera, &scene.workspace, 5000, a.seed),
        recorded_held_out: held_out.as_ref().map(|h| net.errors_on(h)),
        checkpoint,
    };
    if a.json {
        return print_json(&outcome);
    }
    let r = &outcome.camera_model;
    println!("f_phi for camera {} ({} pairs, {})", outcome.camera, outcome.training_pairs, outcome.data);
    println!(
        "on fresh samples of W: mean error {:.1} mm, 95th percentile {:.1} mm; I_loss nonlinear {:.4}, linear {:.4}",
        r.mean_error_mm, r.p95_error_mm, r.i_loss_nonlinear, r.i_loss_linear
    );
    if let Some(h) = &outcome.recorded_held_out {
        println!(
            "on {} held-out recorded pairs: mean error {:.1} mm, 95th percentile {:.1} mm",
            h.pairs, h.mean_mm, h.p95_mm
        );
    }
    if let Some(c) = &outcome.checkpoint {
        println!("saved {c}");
    }
    Ok(())
}
