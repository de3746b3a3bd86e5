//! `l2d2 drawing check`: validates drawing files (the format people and the web app produce).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::Serialize;

use super::{CliError, CliResult, print_json};
use l2d2_core::sketch::Drawing;

#[derive(Debug, Subcommand)]
pub enum DrawingCommand {
    /// Validate drawing files and summarise them; exit 1 on the first bad one.
    #[command(after_help = "Example:\n  l2d2 drawing check my-drawings/*.json --json")]
    Check(CheckArgs),
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Drawing JSON files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Summary {
    file: String,
    image: String,
    width: u32,
    height: u32,
    points: usize,
    rotation_keyframes: usize,
    gripper_events: usize,
    length_px: f64,
}

pub fn run(cmd: DrawingCommand) -> CliResult {
    let DrawingCommand::Check(a) = cmd;
    let mut out = Vec::new();
    for f in &a.files {
        let d = Drawing::load(f).map_err(CliError::domain)?;
        out.push(Summary {
            file: f.display().to_string(),
            image: d.image.id.clone(),
            width: d.image.width,
            height: d.image.height,
            points: d.stroke.len(),
            rotation_keyframes: d.rotations.len(),
            gripper_events: d.gripper.len(),
            // fold from +0.0: an empty f64 sum is -0.0, printed as "-0".
            length_px: d.stroke.windows(2).map(|w| w[0].distance(&w[1])).fold(0.0, |a, b| a + b),
        });
    }
    if a.json {
        return print_json(&out);
    }
    for s in &out {
        println!(
            "{}: ok ({} points, {:.0} px long on {} [{} x {}], {} rotation keyframe(s), {} gripper event(s))",
            s.file, s.points, s.length_px, s.image, s.width, s.height, s.rotation_keyframes, s.gripper_events
        );
    }
    Ok(())
}
