//! `l2d2 segment` and `l2d2 segment-eval`: a segmenter's detections on any image (a render or
//! a photo), and a segmenter measured against the renderer's ground-truth instance masks on
//! flat and photo-like renders.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use clap::{Args, ValueEnum};
use serde::Serialize;

use super::args::{check_seed_span, check_within};
use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json, progress};
use l2d2_core::scene::Scene;
use l2d2_plugin::PluginKind;
use l2d2_workcell::render::Renderer;
use l2d2_workcell::segmentation::evaluation::{EvalRow, ImageStyle, evaluate, labelled_scene};
use l2d2_workcell::segmentation::fcn::{FcnTrainConfig, TrainingSet};
use l2d2_workcell::segmentation::{Choice, DetectionRow, choose, overlay};

/// Arguments of `l2d2 segment`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
l2d2 render --task lift --seed 3 -o lift.png\n  \
l2d2 segment --image lift.png --prompts \"red cube\" -o lift-seen.png\n  \
l2d2 segment --image photo.jpg --prompts \"red cube,blue bowl\" --segmenter my-seg --json\n\n\
Each prompt ends as found (the highest-scoring detection), not-found, or ambiguous (two\n\
confident detections of different objects, score >= 0.5 and masks overlapping less than half).")]
pub struct SegmentArgs {
    /// The image (PNG or JPEG): a render or a photo of the workspace.
    #[arg(long, value_name = "IMAGE")]
    image: PathBuf,
    /// What to find, comma-separated, e.g. "red cube,blue bowl".
    #[arg(long, value_delimiter = ',', required = true)]
    prompts: Vec<String>,
    /// Segmenter plugin (`l2d2 plugins list` shows them).
    #[arg(long, default_value = "color")]
    segmenter: String,
    /// Write the image with each mask tinted, its box and its centroid drawn (PNG).
    #[arg(short, long, value_name = "PNG")]
    output: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// The prompts of `--prompts`, trimmed; empty, repeated or too many are bad usage.
pub(super) fn check_prompts(prompts: &[String]) -> Result<Vec<String>, CliError> {
    let prompts: Vec<String> = prompts.iter().map(|p| p.trim().to_string()).collect();
    if let Some(i) = prompts.iter().position(String::is_empty) {
        return Err(CliError::usage(format!(
            "--prompts: prompt {} is empty; expected e.g. \"red cube,blue bowl\"",
            i + 1
        )));
    }
    for (i, p) in prompts.iter().enumerate() {
        if prompts[..i].contains(p) {
            return Err(CliError::usage(format!("--prompts: \"{p}\" is given twice")));
        }
    }
    if prompts.len() > 64 {
        return Err(CliError::usage(format!("--prompts: {} prompts; at most 64", prompts.len())));
    }
    Ok(prompts)
}

/// What `l2d2 segment --json` prints.
#[derive(Serialize)]
struct SegmentOut {
    segmenter: String,
    image: PathBuf,
    width: u32,
    height: u32,
    detections: Vec<DetectionRow>,
    /// Per prompt: found, not-found or ambiguous, and the detection taken.
    objects: Vec<ObjectOut>,
}

#[derive(Serialize)]
struct ObjectOut {
    prompt: String,
    outcome: &'static str,
    /// Index into `detections` of the detection taken (None when not found).
    detection: Option<usize>,
}

/// Runs `l2d2 segment`.
pub fn segment(a: SegmentArgs, pa: &PluginArgs) -> CliResult {
    let prompts = check_prompts(&a.prompts)?;
    let plugins = pa.plugins()?;
    PluginArgs::require(&plugins, PluginKind::Segmenter, &a.segmenter, "--segmenter")?;
    let img =
        l2d2_core::files::read_image(&a.image).map_err(|e| CliError::domain(format!("{}: {e}", a.image.display())))?;
    let ctx = Arc::new(l2d2_workcell::workbench::host_context(&Scene::builtin_default()));
    let mut seg = plugins.segmenter(&a.segmenter, ctx).map_err(CliError::domain)?;
    let dets = seg.segment(&img, &prompts).map_err(CliError::domain)?;
    let rows: Vec<DetectionRow> = dets.iter().map(|d| DetectionRow::of(d, &prompts[d.prompt_index])).collect();
    let objects: Vec<ObjectOut> = prompts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let choice = choose(&dets, k);
            let detection = choice.best().and_then(|b| dets.iter().position(|d| std::ptr::eq(d, b)));
            ObjectOut { prompt: p.clone(), outcome: choice.label(), detection }
        })
        .collect();
    if let Some(out) = &a.output {
        l2d2_core::files::write_png_rgba(out, &overlay(&img, &dets))
            .map_err(|e| CliError::domain(format!("writing {}: {e}", out.display())))?;
    }
    if a.json {
        return print_json(&SegmentOut {
            segmenter: a.segmenter,
            image: a.image,
            width: img.width(),
            height: img.height(),
            detections: rows,
            objects,
        });
    }
    println!("{} on {} ({} x {}):", a.segmenter, a.image.display(), img.width(), img.height());
    for (k, o) in objects.iter().enumerate() {
        let choice = choose(&dets, k);
        match choice {
            Choice::NotFound => println!("  {:<24} not found", o.prompt),
            _ => {
                let d = choice.best().expect("found or ambiguous");
                let r = DetectionRow::of(d, &o.prompt);
                let note = match choice {
                    Choice::Ambiguous { second, .. } => format!(
                        "  AMBIGUOUS: another detection (score {:.2}) at ({:.0}, {:.0})",
                        second.score, second.centroid.u, second.centroid.v
                    ),
                    _ => String::new(),
                };
                println!(
                    "  {:<24} score {:.2}  centroid ({:.1}, {:.1})  box [{:.0}, {:.0}, {:.0}, {:.0}]  {} px{note}",
                    o.prompt,
                    r.score,
                    r.centroid[0],
                    r.centroid[1],
                    r.bbox[0],
                    r.bbox[1],
                    r.bbox[2],
                    r.bbox[3],
                    r.area_px
                );
            }
        }
    }
    if let Some(out) = &a.output {
        println!("overlay: {}", out.display());
    }
    Ok(())
}

/// How the evaluation's images look.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StyleArg {
    /// The renderer's flat-shaded image.
    Flat,
    /// The render turned photo-like: lighting, colour cast, blur, noise, JPEG (seeded).
    Photo,
}

impl From<StyleArg> for ImageStyle {
    fn from(s: StyleArg) -> Self {
        match s {
            StyleArg::Flat => ImageStyle::Flat,
            StyleArg::Photo => ImageStyle::Photo,
        }
    }
}

/// Arguments of `l2d2 segment-eval`.
#[derive(Debug, Args)]
#[command(after_help = "Example:\n  l2d2 segment-eval --tasks lift,push --scenes 200 --styles flat,photo --json\n\n\
Each scene seed is rendered from the drawing camera at full size; the photo style draws its\n\
lighting, blur, noise and JPEG quality from the same seed. Ground truth: the renderer's\n\
instance masks (the visible pixels of each tracked object). Objects the camera does not\n\
see are left out. Time is the segmenter call per image on this machine.")]
pub struct SegmentEvalArgs {
    /// Tasks, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "lift,push,pick-place,scoop,set-table")]
    tasks: Vec<String>,
    /// Scenes per task (seeds SEED..SEED+N).
    #[arg(long, default_value_t = 200)]
    scenes: u64,
    /// First scene seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Image styles, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "flat,photo")]
    styles: Vec<StyleArg>,
    /// Segmenter plugin.
    #[arg(long, default_value = "color")]
    segmenter: String,
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct EvalOut {
    segmenter: String,
    scenes: u64,
    width: u32,
    height: u32,
    rows: Vec<EvalRow>,
}

/// Runs `l2d2 segment-eval`.
pub fn segment_eval(a: SegmentEvalArgs, pa: &PluginArgs) -> CliResult {
    check_within("--scenes", a.scenes, 1..=100_000)?;
    check_seed_span("--seed", a.seed, "--scenes", a.scenes)?;
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    scene.check_for_tasks()?;
    let bench = pa.workbench(scene)?;
    for t in &a.tasks {
        PluginArgs::require(bench.plugins(), PluginKind::Task, t, "--tasks")?;
    }
    PluginArgs::require(bench.plugins(), PluginKind::Segmenter, &a.segmenter, "--segmenter")?;
    let (_, camera) = bench.drawing_camera()?;
    let renderer = Renderer::new(bench.scene(), camera);
    let mut seg = bench.segmenter(&a.segmenter).map_err(CliError::domain)?;
    let bar = progress(a.tasks.len() as u64 * a.styles.len() as u64 * a.scenes, "segmenting", a.json);
    let mut rows = Vec::new();
    for task in &a.tasks {
        let mut env = bench.env(task).map_err(CliError::domain)?;
        for &style in &a.styles {
            let seeds = a.seed..a.seed + a.scenes;
            let row = evaluate(&mut env, &renderer, seg.as_mut(), seeds, style.into(), &mut || bar.inc(1))
                .map_err(CliError::domain)?;
            rows.push(row);
        }
    }
    bar.finish_and_clear();
    if a.json {
        return print_json(&EvalOut {
            segmenter: a.segmenter,
            scenes: a.scenes,
            width: camera.intrinsics.width,
            height: camera.intrinsics.height,
            rows,
        });
    }
    println!(
        "{} on {} scenes per task, {} x {} (seeds {}..{}):",
        a.segmenter,
        a.scenes,
        camera.intrinsics.width,
        camera.intrinsics.height,
        a.seed,
        a.seed + a.scenes
    );
    println!(
        "  {:<11} {:<6} {:>7} {:>6} {:>8} {:>8} {:>9} {:>10} {:>9} {:>8}",
        "task", "style", "objects", "found", "missed", "ambig.", "mean IoU", "centroid", "p95", "ms/img"
    );
    for r in &rows {
        println!(
            "  {:<11} {:<6} {:>7} {:>6} {:>8} {:>8} {:>9.3} {:>7.2} px {:>6.2} px {:>8.1}",
            r.task,
            r.style.label(),
            r.objects,
            r.found,
            r.not_found,
            r.ambiguous,
            r.mean_iou,
            r.mean_centroid_error_px,
            r.p95_centroid_error_px,
            r.ms_per_image
        );
    }
    Ok(())
}

/// Arguments of `l2d2 segment-train`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
l2d2 segment-train --out my-seg                       # a folder plugin named my-seg\n  \
l2d2 --plugins . --grant my-seg segment --image photo.png --prompts \"red cube\" --segmenter my-seg\n  \
l2d2 --plugins . --grant my-seg segment-eval --segmenter my-seg --scenes 50\n  \
l2d2 segment-train --model-only --out plugins/segmenters/learned/model   # refresh the built-in model\n\n\
Each scene seed of each task is rendered from the drawing camera in each style, and its\n\
tracked objects' ground-truth masks label the pixels; crops around every visible object and\n\
anywhere in the image train a small U-Net (the engine's dense convolutional model) with\n\
per-pixel cross-entropy. The scene seeds start at 1000000 by default, apart from the seeds\n\
`segment-eval` measures on (0..).")]
pub struct SegmentTrainArgs {
    /// The folder plugin to write (plugin.toml, NAME.wasm, model/fcn.json and model/fcn.bin);
    /// with --model-only, the folder of fcn.json and fcn.bin.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The segmenter's name (what --segmenter takes).
    #[arg(long, default_value = "learned")]
    name: String,
    /// Write only the checkpoint (fcn.json, fcn.bin), not a plugin around it.
    #[arg(long)]
    model_only: bool,
    /// Tasks whose objects it learns, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "lift,push,pick-place,scoop,set-table,stack")]
    tasks: Vec<String>,
    /// Scenes per task and style.
    #[arg(long, default_value_t = 60)]
    scenes: u64,
    /// First scene seed.
    #[arg(long, default_value_t = 1_000_000)]
    scene_seed: u64,
    /// Image styles, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "flat,photo")]
    styles: Vec<StyleArg>,
    /// Shrink the images by this factor before the network (1 to 8; 2 runs 4 times faster
    /// than 1 and blurs the masks' edges by about a pixel).
    #[arg(long, default_value_t = FcnTrainConfig::default().scale)]
    scale: usize,
    /// Gradient steps.
    #[arg(long, default_value_t = FcnTrainConfig::default().steps)]
    steps: usize,
    /// Channels after each encoder layer, comma-separated (each layer halves the size).
    #[arg(long, value_delimiter = ',', default_values_t = FcnTrainConfig::default().filters)]
    filters: Vec<usize>,
    /// Side of the square training crops, pixels (a multiple of 2^layers).
    #[arg(long, default_value_t = FcnTrainConfig::default().crop)]
    crop: usize,
    /// Crops a gradient step.
    #[arg(long, default_value_t = FcnTrainConfig::default().batch_size)]
    batch_size: usize,
    /// Adam's learning rate.
    #[arg(long, default_value_t = FcnTrainConfig::default().learning_rate)]
    learning_rate: f64,
    /// Seed of the weights, crops and minibatches.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct TrainOut<'a> {
    name: &'a str,
    out: &'a std::path::Path,
    classes: &'a [String],
    images: usize,
    crops: usize,
    steps: usize,
    final_loss: f64,
    parameters: usize,
    seconds: f64,
}

/// Runs `l2d2 segment-train`.
pub fn segment_train(a: SegmentTrainArgs, pa: &PluginArgs) -> CliResult {
    check_within("--scenes", a.scenes, 1..=100_000)?;
    check_seed_span("--scene-seed", a.scene_seed, "--scenes", a.scenes)?;
    if !l2d2_plugin::folder::valid_name(&a.name) {
        return Err(CliError::usage(format!("--name \"{}\": expected 1 to 64 letters, digits, '-' or '_'", a.name)));
    }
    if !(1..=8).contains(&a.scale) {
        return Err(CliError::usage(format!("--scale {}: expected 1 to 8", a.scale)));
    }
    let cfg = FcnTrainConfig {
        scale: a.scale,
        filters: a.filters.clone(),
        crop: a.crop,
        steps: a.steps,
        batch_size: a.batch_size,
        learning_rate: a.learning_rate,
        seed: a.seed,
        ..FcnTrainConfig::default()
    };
    let scale = 1usize << cfg.filters.len().min(16);
    if scale > 512 {
        return Err(CliError::usage(format!(
            "--filters: {} layers need a crop that is a multiple of {scale}, and --crop is at most 512: use at most 9 layers",
            cfg.filters.len()
        )));
    }
    if cfg.crop == 0 || !cfg.crop.is_multiple_of(scale) || cfg.crop > 512 {
        return Err(CliError::usage(format!(
            "--crop {}: expected a multiple of {scale} (2^layers of --filters) up to 512",
            cfg.crop
        )));
    }
    // The network's shape, steps and learning rate, before minutes of rendering.
    cfg.validate(2)
        .map_err(|e| CliError::usage(format!("--filters, --steps, --batch-size or --learning-rate: {e}")))?;
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    scene.check_for_tasks()?;
    let bench = pa.workbench(scene)?;
    for t in &a.tasks {
        PluginArgs::require(bench.plugins(), PluginKind::Task, t, "--tasks")?;
    }
    // The component the folder plugin runs: the built-in `learned` plugin's.
    let component = if a.model_only {
        None
    } else {
        let entry =
            l2d2_plugin::Registry::builtin().find(PluginKind::Segmenter, "learned").map_err(CliError::domain)?.clone();
        Some(entry.wasm_bytes(usize::MAX).map_err(CliError::domain)?.into_owned())
    };
    let (_, camera) = bench.drawing_camera()?;
    let renderer = Renderer::new(bench.scene(), camera);
    let started = Instant::now();
    // The classes: the background, then every task's tracked objects' prompts in task order.
    let mut classes = vec![l2d2_workcell::segmentation::fcn::BACKGROUND.to_string()];
    let mut envs = Vec::new();
    for task in &a.tasks {
        let mut env = bench.env(task).map_err(CliError::domain)?;
        let specs = env.info().objects.clone();
        let first = env.reset(a.scene_seed).map_err(CliError::domain)?;
        for j in l2d2_workcell::perception::tracked_objects(&first.objects) {
            if !classes.iter().any(|c| c.eq_ignore_ascii_case(&specs[j].prompt)) {
                classes.push(specs[j].prompt.clone());
            }
        }
        envs.push((env, specs));
    }
    let mut set = TrainingSet::new(classes, cfg).map_err(CliError::domain)?;
    let bar = progress(a.tasks.len() as u64 * a.styles.len() as u64 * a.scenes, "rendering", a.json);
    for (env, specs) in &mut envs {
        for &style in &a.styles {
            for seed in a.scene_seed..a.scene_seed + a.scenes {
                let li = labelled_scene(env, &renderer, specs, seed, style.into()).map_err(CliError::domain)?;
                set.add(&li).map_err(CliError::domain)?;
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    let classes = set.classes().to_vec();
    let styles: Vec<&str> = a.styles.iter().map(|&s| ImageStyle::from(s).label()).collect();
    let images = a.tasks.len() * a.styles.len() * a.scenes as usize;
    let source = format!(
        "{} scenes each of {} ({} renders, seeds {}..{})",
        a.scenes,
        a.tasks.join(", "),
        styles.join(" and "),
        a.scene_seed,
        a.scene_seed + a.scenes
    );
    let spinner = progress(1, &format!("training on {} crops of {images} images", set.crops()), a.json);
    let (checkpoint, report) = set.train(&a.name, &source).map_err(CliError::domain)?;
    spinner.finish_and_clear();
    match &component {
        Some(wasm) => checkpoint.write_plugin(&a.out, wasm),
        None => checkpoint.write(&a.out),
    }
    .map_err(CliError::domain)?;
    let parameters: usize = checkpoint.weights.tensors.iter().map(|(_, _, v)| v.len()).sum();
    let out = TrainOut {
        name: &a.name,
        out: &a.out,
        classes: &classes,
        images,
        crops: checkpoint.trained.crops,
        steps: report.steps,
        final_loss: report.final_loss,
        parameters,
        seconds: started.elapsed().as_secs_f64(),
    };
    if a.json {
        return print_json(&out);
    }
    println!(
        "trained '{}' ({} parameters) on {} crops of {} images in {:.0} s: final loss {:.4}",
        out.name, out.parameters, out.crops, out.images, out.seconds, out.final_loss
    );
    println!("classes: {}", classes[1..].join(", "));
    if a.model_only {
        println!("checkpoint: {}/fcn.json, fcn.bin", a.out.display());
    } else {
        print_plugin_use(&a.out, &a.name);
    }
    Ok(())
}

/// Tells how to use a folder plugin written at `out` and named `name`.
pub(super) fn print_plugin_use(out: &std::path::Path, name: &str) {
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    println!(
        "plugin: {} (use it with --plugins {} --grant {name} --segmenter {name})",
        out.display(),
        parent.display()
    );
}
