//! `l2d2 camera place` and `l2d2 camera project`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::Serialize;

use super::{CliError, CliResult, parse_points, print_json};
use crate::cli::heatmap::{Marker, write_heatmap};
use l2d2_core::camera::placement::{covariance, sample_box};
use l2d2_core::scene::Scene;
use l2d2_core::spatial::pose_to_rows;

#[derive(Debug, Subcommand)]
pub enum CameraCommand {
    /// Score every candidate camera by information loss over the working region W and pick
    /// the best one that keeps W in view; also report the PCA-optimal camera.
    #[command(
        after_help = "Example:\n  l2d2 camera place --scene examples/scenes/ur10-table.toml --heatmap heatmap.png"
    )]
    Place(PlaceArgs),
    /// Project robot-frame points (metres) into a camera's image.
    #[command(
        after_help = "Example:\n  l2d2 camera project --scene examples/scenes/ur10-table.toml --points \"0,0.7,0;0.2,0.6,0.1\" --json"
    )]
    Project(ProjectArgs),
}

#[derive(Debug, Args)]
pub struct PlaceArgs {
    /// Scene file (TOML).
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Also write a heat map (PNG) of I_loss over camera azimuth and elevation.
    #[arg(long, value_name = "PNG")]
    heatmap: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ProjectArgs {
    /// Scene file (TOML).
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// Camera: a candidate name, its index, or pca-optimal (default: the scene's drawing camera).
    #[arg(long, value_name = "NAME_OR_INDEX")]
    camera: Option<String>,
    /// Points in the robot base frame, metres: "x,y,z;x,y,z".
    #[arg(long, value_name = "x,y,z;...", allow_hyphen_values = true)]
    points: String,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct PcaOut {
    eigenvalues: [f64; 3],
    axes: [[f64; 3]; 3],
    i_loss_optimal: f64,
}

#[derive(Serialize)]
struct CandidateOut {
    name: String,
    index: usize,
    extrinsic: [[f64; 4]; 4],
    i_loss: f64,
    sees_workspace: bool,
}

#[derive(Serialize)]
struct OptimalOut {
    extrinsic: [[f64; 4]; 4],
    i_loss: f64,
}

#[derive(Serialize)]
struct PlaceOut {
    pca: PcaOut,
    candidates: Vec<CandidateOut>,
    best: Option<usize>,
    optimal_camera: OptimalOut,
    /// The camera people draw on, as `camera.select` chooses it (what `render` and
    /// `reproduce` use); null when that choice fails.
    chosen: Option<String>,
}

pub fn run(cmd: CameraCommand) -> CliResult {
    match cmd {
        CameraCommand::Place(a) => place(a),
        CameraCommand::Project(a) => project(a),
    }
}

fn place(a: PlaceArgs) -> CliResult {
    let scene = Scene::load(&a.scene).map_err(CliError::domain)?;
    let p = scene.placement();
    let out = PlaceOut {
        pca: PcaOut {
            eigenvalues: p.pca.eigenvalues,
            axes: p.pca.axes.map(|v| [v.x, v.y, v.z]),
            i_loss_optimal: p.pca.i_loss_optimal(),
        },
        candidates: p
            .scores
            .iter()
            .enumerate()
            .map(|(i, s)| CandidateOut {
                name: s.name.clone(),
                index: i,
                extrinsic: pose_to_rows(&scene.candidates[i].1.t_cr),
                i_loss: s.i_loss,
                sees_workspace: s.sees_workspace,
            })
            .collect(),
        best: p.best,
        optimal_camera: OptimalOut { extrinsic: pose_to_rows(&p.optimal.t_cr), i_loss: p.optimal_i_loss },
        chosen: None,
    };
    let mut out = out;
    // The camera the other commands draw on: camera.select decides, and it must see W.
    let chosen = scene.drawing_camera().and_then(|(name, cam)| scene.check_sees_workspace(&name, &cam).map(|()| name));
    out.chosen = chosen.as_ref().ok().cloned();
    if let Some(path) = &a.heatmap {
        let points = sample_box(&scene.workspace, scene.samples, scene.seed);
        let markers: Vec<Marker> = scene
            .candidates
            .iter()
            .zip(&p.scores)
            .map(|((name, cam), s)| Marker { name: name.clone(), camera: *cam, sees_workspace: s.sees_workspace })
            .collect();
        write_heatmap(path, &covariance(&points), &scene.workspace.center(), &markers, p.best, &p.optimal)
            .map_err(CliError::domain)?;
    }
    if a.json {
        print_json(&out)?;
        return chosen.map(|_| ()).map_err(CliError::from);
    }
    println!(
        "scene {} - working region W {:?} .. {:?} (m, robot base frame)",
        scene.name,
        scene.workspace.min.coords.as_slice(),
        scene.workspace.max.coords.as_slice()
    );
    println!(
        "PCA of W: eigenvalues {:.4} {:.4} {:.4} m^2; least possible I_loss = lambda3/sum = {:.4}",
        out.pca.eigenvalues[0], out.pca.eigenvalues[1], out.pca.eigenvalues[2], out.pca.i_loss_optimal
    );
    println!();
    println!("{:>3}  {:<22} {:>8}  sees all of W", "#", "candidate", "I_loss");
    for c in &out.candidates {
        let mark = if Some(c.index) == out.best { "  <- best" } else { "" };
        println!(
            "{:>3}  {:<22} {:>8.4}  {}{}",
            c.index,
            c.name,
            c.i_loss,
            if c.sees_workspace { "yes" } else { "no" },
            mark
        );
    }
    println!();
    if out.best.is_none() {
        println!("no candidate keeps all of W in view");
    }
    if let Some(name) = &out.chosen {
        let how = match scene.select() {
            l2d2_core::scene::CameraSelect::Best => "the best candidate".to_string(),
            l2d2_core::scene::CameraSelect::PcaOptimal => "camera.select = \"pca-optimal\"".to_string(),
            l2d2_core::scene::CameraSelect::Named(n) => format!("camera.select = \"{n}\""),
        };
        match out.candidates.iter().find(|c| &c.name == name) {
            Some(c) => println!("chosen camera: {name} ({how}, I_loss {:.4})", c.i_loss),
            None => println!("chosen camera: {name} ({how}, I_loss {:.4})", out.optimal_camera.i_loss),
        }
    }
    let eye = p.optimal.eye();
    println!(
        "PCA-optimal camera: eye ({:.3}, {:.3}, {:.3}) m looking along the last principal axis, I_loss {:.4}",
        eye.x, eye.y, eye.z, out.optimal_camera.i_loss
    );
    if let Some(path) = &a.heatmap {
        println!("heat map written to {}", path.display());
    }
    chosen.map(|_| ()).map_err(CliError::from)
}

#[derive(Serialize)]
struct ProjectOut {
    camera: String,
    pixels: Vec<Option<[f64; 2]>>,
    depths: Vec<f64>,
    in_image: Vec<bool>,
}

fn project(a: ProjectArgs) -> CliResult {
    let points = parse_points("--points", &a.points)?;
    let scene = Scene::load(&a.scene).map_err(CliError::domain)?;
    let (name, cam) = scene.camera_by_name_or_index(a.camera.as_deref())?;
    let mut out = ProjectOut { camera: name, pixels: vec![], depths: vec![], in_image: vec![] };
    for p in &points {
        match cam.project(p) {
            l2d2_core::camera::Projection::InFront { pixel, depth } => {
                out.pixels.push(Some([pixel.u, pixel.v]));
                out.depths.push(depth);
                out.in_image.push(cam.in_image(&pixel));
            }
            l2d2_core::camera::Projection::Behind { depth } => {
                out.pixels.push(None);
                out.depths.push(depth);
                out.in_image.push(false);
            }
        }
    }
    if a.json {
        return print_json(&out);
    }
    println!("camera {}", out.camera);
    for (i, p) in points.iter().enumerate() {
        match out.pixels[i] {
            Some([u, v]) => println!(
                "  ({:+.3}, {:+.3}, {:+.3}) -> u {:8.2}  v {:8.2}  depth {:.4} m{}",
                p.x,
                p.y,
                p.z,
                u,
                v,
                out.depths[i],
                if out.in_image[i] { "" } else { "  (outside the image)" }
            ),
            None => println!(
                "  ({:+.3}, {:+.3}, {:+.3}) -> behind the camera (depth {:.4} m)",
                p.x, p.y, p.z, out.depths[i]
            ),
        }
    }
    Ok(())
}
