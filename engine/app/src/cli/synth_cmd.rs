//! `l2d2 synth`: synthetic variations of one image of the workspace (paper Section 4.1), the
//! prompted objects moved to new places on the table.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use serde::Serialize;

use super::args::check_within;
use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json, progress};
use l2d2_core::scene::Scene;
use l2d2_plugin::PluginKind;
use l2d2_workcell::render::raster::INSTANCE_ROBOT;
use l2d2_workcell::render::{Pose3d, Renderer};
use l2d2_workcell::segmentation::{Choice, Mask, choose};
use l2d2_workcell::synth::{Placement, SourceObject, Synthesizer, table_corners, table_region};

/// Arguments of `l2d2 synth`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  \
l2d2 render --task pick-place --seed 2 -o first.png\n  \
l2d2 synth --task pick-place --image first.png -n 20 --out synth/ --seed 1\n\n\
The image is the drawing camera's view (its size, with the arm at the scene's home pose). Each\n\
prompted object is segmented, its pixels moved to a random free place on the table inside the\n\
working region (apart from the other objects and the arm), and the pixels it uncovered filled:\n\
from --background (the same view without the objects) when given, otherwise from the\n\
surroundings. The task's fixed objects (pick-place's bin) stay unless --prompts names them.\n\
DIR gets NNN.png, NNN.json (= {\"image\", \"source\", \"seed\", \"objects\": [{\"prompt\",\n\
\"centroid\", \"box\", \"offset\"}], \"fixed\", \"masks\"}) and NNN.masks.png (0: no object,\n\
k + 1: moved object k). Nothing is written unless every image can be made.")]
pub struct SynthArgs {
    /// Task whose scene and objects the image shows.
    #[arg(long)]
    task: String,
    /// The image of the workspace (PNG or JPEG).
    #[arg(long, value_name = "IMAGE")]
    image: PathBuf,
    /// What to move, comma-separated (default: the task's movable tracked objects; its
    /// fixed ones stay where they are and are kept clear of, as the arm is).
    #[arg(long, value_delimiter = ',')]
    prompts: Option<Vec<String>>,
    /// How many images.
    #[arg(short = 'n', long, default_value_t = 20)]
    count: usize,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The same view without the objects, to fill the uncovered pixels from.
    #[arg(long, value_name = "EMPTY")]
    background: Option<PathBuf>,
    /// Seed of the placements.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Segmenter plugin.
    #[arg(long, default_value = "color")]
    segmenter: String,
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Replace an output folder that has files in it.
    #[arg(long)]
    force: bool,
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Sidecar<'a> {
    image: String,
    source: String,
    seed: u64,
    objects: &'a [Placement],
    /// The task's fixed objects, where they were.
    fixed: &'a [Placement],
    masks: String,
}

#[derive(Serialize)]
struct SynthOut {
    out: PathBuf,
    images: Vec<String>,
    /// Mean time to make one image (not counting PNG encoding), ms.
    ms_per_image: f64,
}

/// The seed of image `i` of a run with `seed`.
fn image_seed(seed: u64, i: usize) -> u64 {
    l2d2_core::rng::Rng::derive(seed, &format!("synth-image-{i}")).next_u64()
}

/// Runs `l2d2 synth`.
pub fn synth(a: SynthArgs, pa: &PluginArgs) -> CliResult {
    check_within("-n", a.count, 1..=10_000)?;
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    scene.check_for_tasks()?;
    let bench = pa.workbench(scene)?;
    PluginArgs::require(bench.plugins(), PluginKind::Task, &a.task, "--task")?;
    PluginArgs::require(bench.plugins(), PluginKind::Segmenter, &a.segmenter, "--segmenter")?;
    check_out(&a.out, a.force)?;
    let mut env = bench.env(&a.task).map_err(CliError::domain)?;
    // (prompt, moved): given prompts are all moved; the task's fixed objects stay.
    let targets: Vec<(String, bool)> = match &a.prompts {
        Some(p) => super::segment_cmd::check_prompts(p)?.into_iter().map(|p| (p, true)).collect(),
        None => {
            let specs = env.info().objects.clone();
            let obs = env.reset(0).map_err(CliError::domain)?;
            l2d2_workcell::perception::tracked_objects(&obs.objects)
                .into_iter()
                .map(|j| (specs[j].prompt.clone(), specs[j].movable))
                .collect()
        }
    };
    let prompts: Vec<String> = targets.iter().map(|(p, _)| p.clone()).collect();
    if !targets.iter().any(|(_, moved)| *moved) {
        return Err(CliError::usage("--prompts: nothing to move; give at least one prompt"));
    }
    let name = |p: &Path| p.display().to_string();
    let img =
        l2d2_core::files::read_image(&a.image).map_err(|e| CliError::domain(format!("{}: {e}", name(&a.image))))?;
    let (_, camera) = bench.drawing_camera()?;
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    if img.dimensions() != (w, h) {
        return Err(CliError::domain(format!(
            "{}: the image is {} x {}; the drawing camera of this scene takes {w} x {h}",
            name(&a.image),
            img.width(),
            img.height()
        )));
    }
    let background = match &a.background {
        Some(p) => Some(l2d2_core::files::read_image(p).map_err(|e| CliError::domain(format!("{}: {e}", name(p))))?),
        None => None,
    };
    let mut seg = bench.segmenter(&a.segmenter).map_err(CliError::domain)?;
    let dets = seg.segment(&img, &prompts).map_err(CliError::domain)?;
    let mut objects = Vec::new();
    let mut fixed = Vec::new();
    for (k, prompt) in prompts.iter().enumerate() {
        match choose(&dets, k) {
            Choice::Found(d) if targets[k].1 => {
                objects.push(SourceObject { prompt: prompt.clone(), mask: d.mask.clone() })
            }
            Choice::Found(d) => fixed.push((prompt.clone(), d.mask.clone())),
            Choice::NotFound => {
                return Err(CliError::domain(format!(
                    "{}: {} found no \"{prompt}\"; `l2d2 segment --image {} --prompts \"{prompt}\"` shows what it sees",
                    name(&a.image),
                    a.segmenter,
                    name(&a.image)
                )));
            }
            Choice::Ambiguous { first, second } => {
                return Err(CliError::domain(format!(
                    "{}: \"{prompt}\" is ambiguous: {} found two objects, at ({:.0}, {:.0}) and ({:.0}, {:.0}); use a prompt that names one",
                    name(&a.image),
                    a.segmenter,
                    first.centroid.u,
                    first.centroid.v,
                    second.centroid.u,
                    second.centroid.v
                )));
            }
        }
    }
    // Where the arm is: the scene's home pose rendered from the same camera.
    let renderer = Renderer::new(bench.scene(), camera);
    let home = bench.scene().home.clone();
    let arm = renderer.render(&Pose3d { q: &home, gripper_opening: 0.0, specs: &[], objects: &[] });
    let mut keep_out = Mask { width: w, height: h, data: arm.instance_pixels(INSTANCE_ROBOT) };
    for (_, m) in &fixed {
        for (o, v) in keep_out.data.iter_mut().zip(&m.data) {
            *o |= *v;
        }
    }
    let fixed: Vec<Placement> = fixed
        .iter()
        .map(|(prompt, m)| match (m.centroid(), m.bbox()) {
            (Some(c), Some((lo, hi))) => Ok(Placement {
                prompt: prompt.clone(),
                centroid: [c.u, c.v],
                bbox: [lo.u, lo.v, hi.u, hi.v],
                offset: [0, 0],
            }),
            _ => Err(CliError::domain(format!(
                "{}: {} found \"{prompt}\" with an empty mask",
                name(&a.image),
                a.segmenter
            ))),
        })
        .collect::<Result<_, _>>()?;
    let (table, footprint) = table_corners(bench.scene());
    let region = table_region(&camera, &table, &footprint);
    let synth = Synthesizer::new(&img, objects, &region, &keep_out, background.as_ref())
        .map_err(|e| CliError::domain(format!("{}: {e}", name(&a.image))))?;

    // One output rule for every writer: staged, swapped in whole, a link stays a link, and the
    // user's own files (anything but NNN.png, NNN.json, NNN.masks.png) are kept.
    let set = l2d2_core::files::OutputFolder::begin_owning(&a.out, is_synth_entry)
        .map_err(|e| CliError::domain(format!("--out: {e}")))?;
    let staging = set.path().to_path_buf();
    let result = (|| -> Result<(Vec<String>, f64), CliError> {
        let bar = progress(a.count as u64, "synthesising", a.json);
        let mut names = Vec::new();
        let mut seconds = 0.0;
        for i in 0..a.count {
            let seed = image_seed(a.seed, i);
            let t = Instant::now();
            let out = synth.sample(seed).map_err(|e| CliError::domain(format!("{} image {i}: {e}", name(&a.image))))?;
            seconds += t.elapsed().as_secs_f64();
            let stem = format!("{i:03}");
            let write = |file: String, bytes: &[u8]| {
                l2d2_core::files::write_atomic(&staging.join(&file), bytes)
                    .map_err(|e| CliError::domain(format!("writing {}: {e}", a.out.join(&file).display())))
            };
            let rgb: Vec<u8> = out.image.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect();
            write(format!("{stem}.png"), &l2d2_core::files::encode_png_rgb(w, h, &rgb).map_err(CliError::domain)?)?;
            write(format!("{stem}.masks.png"), &encode_png_gray(w, h, &out.labels).map_err(CliError::domain)?)?;
            let sidecar = Sidecar {
                image: format!("{stem}.png"),
                source: name(&a.image),
                seed,
                objects: &out.objects,
                fixed: &fixed,
                masks: format!("{stem}.masks.png"),
            };
            let json = serde_json::to_vec_pretty(&sidecar).map_err(CliError::domain)?;
            write(format!("{stem}.json"), &json)?;
            names.push(format!("{stem}.png"));
            bar.inc(1);
        }
        bar.finish_and_clear();
        Ok((names, seconds))
    })();
    // A failed run drops the staging folder with `set` and leaves --out as it was.
    let (names, seconds) = result?;
    set.commit().map_err(|e| CliError::domain(format!("--out: {e}")))?;
    let ms_per_image = seconds * 1000.0 / a.count as f64;
    if a.json {
        return print_json(&SynthOut { out: a.out, images: names, ms_per_image });
    }
    println!(
        "wrote {} synthetic images of {} to {} ({ms_per_image:.1} ms each)",
        names.len(),
        name(&a.image),
        a.out.display()
    );
    Ok(())
}

/// An output folder that has files is replaced only with `--force`; a file is refused.
fn check_out(out: &Path, force: bool) -> Result<(), CliError> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() && !force {
                return Err(CliError::domain(format!(
                    "--out: {} has files in it; pass --force to replace them",
                    out.display()
                )));
            }
            Ok(())
        }
        Err(_) if out.exists() => Err(CliError::domain(format!("--out: {} is a file, not a folder", out.display()))),
        Err(_) => Ok(()),
    }
}

/// Whether a name in `--out` is one `synth` writes: NNN.png, NNN.json or NNN.masks.png.
fn is_synth_entry(name: &str) -> bool {
    let stem = name
        .strip_suffix(".masks.png")
        .or_else(|| name.strip_suffix(".png"))
        .or_else(|| name.strip_suffix(".json"))
        .unwrap_or("");
    stem.len() >= 3 && stem.bytes().all(|b| b.is_ascii_digit())
}

/// Encodes a one-byte-a-pixel buffer as a greyscale PNG.
fn encode_png_gray(width: u32, height: u32, data: &[u8]) -> Result<Vec<u8>, image::ImageError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out).write_image(data, width, height, image::ExtendedColorType::L8)?;
    Ok(out)
}
