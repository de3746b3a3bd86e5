//! `l2d2 segment-onnx`: wraps a user's ONNX segmentation model and its label file as a folder
//! plugin around the built-in `onnx` component, after running it once in the sandbox.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use serde::Serialize;

use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use l2d2_plugin::{LoadedPlugin, PluginKind};

/// Largest model file taken (the sandbox's memory bounds what runs anyway).
const MAX_MODEL_BYTES: u64 = 512 << 20;

/// Arguments of `l2d2 segment-onnx`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
l2d2 segment-onnx --model my-seg.onnx --labels labels.txt --out plugins/my-seg --name my-seg\n  \
l2d2 --plugins plugins --grant my-seg segment --image photo.png --prompts \"red cube\" --segmenter my-seg\n  \
l2d2 --plugins plugins --grant my-seg segment-eval --segmenter my-seg --scenes 50\n\n\
The model follows the onnx segmenter's convention:\n  \
input      float32 [1, 3, H, W]  RGB in 0..1 (H, W named: the image's size; fixed: it is resized)\n  \
masks      float32 [N, h, w]     each pixel's probability (0..1), any size (scaled to the image)\n  \
scores     float32 [N]\n  \
class_ids  int64 or int32 [N]    0-based lines of the label file\n\
The label file names one class a line; prompts are matched to it (any case). The model is run\n\
once on a grey image before anything is written, so a model that breaks the convention is\n\
refused with what it got wrong.")]
pub struct SegmentOnnxArgs {
    /// The ONNX model.
    #[arg(long, value_name = "FILE")]
    model: PathBuf,
    /// The label file: line k (0-based) names class id k.
    #[arg(long, value_name = "FILE")]
    labels: PathBuf,
    /// The folder plugin to write (plugin.toml, NAME.wasm, model/model.onnx, model/labels.txt,
    /// model/name.txt).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The segmenter's name (what --segmenter takes).
    #[arg(long, default_value = "my-onnx")]
    name: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct OnnxOut<'a> {
    name: &'a str,
    out: &'a std::path::Path,
    labels: Vec<String>,
    model_bytes: u64,
}

/// Runs `l2d2 segment-onnx`.
pub fn segment_onnx(a: SegmentOnnxArgs, pa: &PluginArgs) -> CliResult {
    if !l2d2_plugin::folder::valid_name(&a.name) {
        return Err(CliError::usage(format!("--name \"{}\": expected 1 to 64 letters, digits, '-' or '_'", a.name)));
    }
    // First, before reading the model: in a build without the `onnx` feature the registry's
    // error says how to get the component.
    let component = l2d2_plugin::Registry::builtin()
        .find(PluginKind::Segmenter, "onnx")
        .map_err(CliError::domain)?
        .wasm_bytes(usize::MAX)
        .map_err(CliError::domain)?
        .into_owned();
    let builtin = l2d2_plugin::Registry::builtin();
    if builtin.entries().iter().any(|e| e.manifest.name == a.name) && !pa.overrides.contains(&a.name) {
        return Err(CliError::usage(format!(
            "--name {0}: a built-in plugin is named '{0}'; pick another name, or pass --override {0} \
             (then every command that loads the folder needs --override {0} too)",
            a.name
        )));
    }
    let shown = a.model.display();
    let opts = pa.options()?;
    // The sandbox holds the file and the weights tract builds from it: a model over half the
    // instance's memory cannot run, so it is refused before anything is written.
    let memory = opts.sandbox.as_ref().map_or(64 << 20, |s| s.memory_bytes) as u64;
    let cap = MAX_MODEL_BYTES.min(memory / 2);
    let model = l2d2_core::files::read_bytes_capped(&a.model, cap).map_err(|e| {
        CliError::domain(format!(
            "--model {shown}: {e}{}",
            if e.kind() == std::io::ErrorKind::InvalidData && cap < MAX_MODEL_BYTES {
                format!(
                    " (a model may be half of --plugin-memory-mib, {} MiB; raise it for a larger model)",
                    memory >> 20
                )
            } else {
                String::new()
            }
        ))
    })?;
    let size = model.len() as u64;
    let labels_text = l2d2_core::files::read_input(&a.labels)
        .map_err(|e| CliError::domain(format!("--labels {}: {e}", a.labels.display())))?;
    let labels: Vec<String> = labels_text.trim_end().lines().map(|l| l.trim().to_string()).collect();
    let Some(first) = labels.first().filter(|l| !l.is_empty()) else {
        return Err(CliError::domain(format!(
            "--labels {}: no labels: expected one class name a line, line k naming class id k",
            a.labels.display()
        )));
    };
    let description = format!("an ONNX model ({}) answering: {}", shown, labels.join(", "));
    let fail = |e: std::io::Error| CliError::domain(format!("writing {}: {e}", a.out.display()));
    let out = l2d2_plugin::folder::stage_model_segmenter(&a.out, &a.name, &description, &component).map_err(fail)?;
    std::fs::write(out.path().join("model").join("model.onnx"), &model).map_err(fail)?;
    std::fs::write(out.path().join("model").join("labels.txt"), &labels_text).map_err(fail)?;
    // The component reports this name, which the engine checks against the manifest's.
    std::fs::write(out.path().join("model").join("name.txt"), format!("{}\n", a.name)).map_err(fail)?;

    // Run it once, as `segment` will, before the folder is swapped in.
    let mut opts = opts;
    opts.grants = l2d2_plugin::host::Grants::parse(std::slice::from_ref(&a.name)).map_err(CliError::usage)?;
    let plugins = l2d2_plugin::Plugins::new(&opts).map_err(CliError::domain)?;
    let entry = l2d2_plugin::registry::PluginEntry::from_file(&out.path().join(format!("{}.wasm", a.name)))
        .map_err(CliError::domain)?;
    let ctx = Arc::new(l2d2_workcell::workbench::host_context(&l2d2_core::scene::Scene::builtin_default()));
    let refused = |e: l2d2_plugin::PluginError| {
        CliError::domain(format!("--model {shown} does not run as the onnx segmenter expects: {}", e.message))
    };
    let LoadedPlugin::Segmenter(mut seg) = plugins.load_entry(&entry, ctx).map_err(refused)? else {
        return Err(CliError::domain("the built-in onnx component is not a segmenter"));
    };
    let grey = image::RgbaImage::from_pixel(96, 72, image::Rgba([128, 128, 128, 255]));
    seg.segment(&grey, std::slice::from_ref(first)).map_err(refused)?;
    drop(seg);
    out.commit().map_err(fail)?;

    let result = OnnxOut { name: &a.name, out: &a.out, labels, model_bytes: size };
    if a.json {
        return print_json(&result);
    }
    println!("wrapped {shown} as '{}' ({} labels: {})", a.name, result.labels.len(), result.labels.join(", "));
    super::segment_cmd::print_plugin_use(&a.out, &a.name);
    Ok(())
}
