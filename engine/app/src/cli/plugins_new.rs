//! `l2d2 plugins new`: a plugin crate of any kind that builds as it is, from the templates in
//! `engine/app/assets/templates/` (the task template is `examples/plugin-template/`).

use std::path::{Path, PathBuf};

use clap::Args;
use serde::Serialize;

use super::{CliError, CliResult, print_json};

#[derive(Debug, Args)]
pub struct NewArgs {
    /// What the plugin is.
    #[arg(long, value_enum)]
    kind: NewKind,
    /// The plugin's name: lowercase letters, digits and dashes (also the crate's name).
    name: String,
    /// The folder to create the crate in (it is written to DIR/NAME).
    #[arg(default_value = ".")]
    dir: PathBuf,
    /// Where the SDK comes from: a path to its folder (`sdk/` of an l2d2 checkout) or a version
    /// requirement for the registry (e.g. 0.3). Default: this build's own SDK folder when it
    /// exists on this machine, else version 0.3.
    #[arg(long, value_name = "PATH|VERSION")]
    sdk: Option<String>,
    /// Print JSON: {"name", "kind", "dir", "files", "sdk"}.
    #[arg(long)]
    json: bool,
}

/// The kinds `plugins new` can write.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum NewKind {
    /// A task: objects, scenes, the expert's plan, scoring.
    Task,
    /// An object-dynamics rule.
    Dynamics,
    /// A segmentation backend.
    Segmenter,
    /// A sketch baseline method.
    Baseline,
}

const CARGO_TOML: &str = include_str!("../../assets/templates/Cargo.toml.in");
const PLUGIN_TOML: &str = include_str!("../../assets/templates/plugin.toml.in");
const README: &str = include_str!("../../assets/templates/README.md");
const TASK: &str = include_str!("../../../../examples/plugin-template/src/lib.rs");
const DYNAMICS: &str = include_str!("../../assets/templates/dynamics.rs");
const SEGMENTER: &str = include_str!("../../assets/templates/segmenter.rs");
const BASELINE: &str = include_str!("../../assets/templates/baseline.rs");

impl NewKind {
    fn as_str(&self) -> &'static str {
        match self {
            NewKind::Task => "task",
            NewKind::Dynamics => "dynamics",
            NewKind::Segmenter => "segmenter",
            NewKind::Baseline => "baseline",
        }
    }

    /// The template's source, its plugin named `__NAME__`, and the manifest's description.
    fn template(&self) -> (String, &'static str) {
        match self {
            NewKind::Task => (
                TASK.replace("\"poke\"", "\"__NAME__\""),
                "Poke the purple ball with the closed gripper (from the task template).",
            ),
            NewKind::Dynamics => {
                (DYNAMICS.into(), "An open gripper holds objects just under it like a magnet (from the rule template).")
            }
            NewKind::Segmenter => (
                SEGMENTER.into(),
                "Finds the red pixels for prompts starting with 'red' (from the segmenter template).",
            ),
            NewKind::Baseline => (
                BASELINE.into(),
                "Maps drawn pixels to 3D with a network fitted on demonstrations (from the baseline template).",
            ),
        }
    }
}

impl NewKind {
    /// What `plugins check` does for this kind, for the generated README.
    fn check_text(&self) -> &'static str {
        match self {
            NewKind::Task => {
                "five scenes sampled, the expert plan of each run and scored. A keyframe the arm \
cannot follow (out of reach, no inverse-kinematics solution within the joint limits, not \
reached) is an error naming its number and pose; a keyframe outside W, a plan the horizon cuts \
off and an expert short of full success are warnings (`--strict` makes warnings errors)."
            }
            NewKind::Dynamics => {
                "100 steps over a scene with a cube, the gripper coming down on it, closing and \
lifting; a rule that fails, or moves an object to a pose that is not finite, is an error."
            }
            NewKind::Segmenter => {
                "a generated 320x240 image with coloured squares, asked for their prompts (or \
`--prompts` of your own); an error or a mask of the wrong size is an error."
            }
            NewKind::Baseline => {
                "fitted on 20 expert demonstrations of `--task` (default lift; fewer when its info \
asks for fewer), then 3 held-out sketches reconstructed: an error, an empty trajectory or one \
that is not finite is an error; a reconstruction far (over 100 mm on average) from the \
demonstrated path is a warning. Each check line gives the points, states and distances."
            }
        }
    }

    /// The commands that run this kind, for the generated README.
    fn run_text(&self, name: &str) -> String {
        match self {
            NewKind::Task => format!(
                "l2d2 --plugins ~/l2d2-plugins expert --task {name} --seeds 0..20 --strip episode.png\n\
l2d2 --plugins ~/l2d2-plugins reproduce --tasks {name} --quick --out out/{name}\n\
# A task runs under its own name in every command that takes --task or --tasks."
            ),
            NewKind::Dynamics => {
                "# A dynamics rule runs when a task lists it in TaskInfo::dynamics: add its name there,\n\
# then run that task, e.g.\n\
l2d2 --plugins ~/l2d2-plugins expert --task MY-TASK --seeds 0..5 --trace trace.jsonl"
                    .to_string()
            }
            NewKind::Segmenter => format!(
                "l2d2 render --task lift --seed 0 --output scene.png\n\
l2d2 --plugins ~/l2d2-plugins segment --segmenter {name} --image scene.png --prompts \"red cube\"\n\
l2d2 --plugins ~/l2d2-plugins segment-eval --segmenter {name} --tasks lift"
            ),
            NewKind::Baseline => format!(
                "# Beside the paper's methods, in the short-horizon reproduction (the report's baseline\n\
# table gives its fit loss, recorded demonstrations and failed reconstructions):\n\
l2d2 --plugins ~/l2d2-plugins reproduce --quick --tasks lift --methods {name},rt-traj,l2d2 --out out/{name}"
            ),
        }
    }
}

#[derive(Serialize)]
struct NewOk {
    name: String,
    kind: &'static str,
    dir: String,
    files: Vec<String>,
    sdk: String,
}

/// The `l2d2-sdk = ...` dependency line for `--sdk` (a folder or a version), or this build's
/// own SDK folder when it is on this machine, else the registry's 0.3.
fn sdk_dependency(sdk: Option<&str>) -> Result<String, CliError> {
    let sdk = match sdk {
        Some(s) => s.to_string(),
        None => match Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sdk").canonicalize() {
            Ok(p) if p.join("Cargo.toml").is_file() => p.display().to_string(),
            _ => "0.3".to_string(),
        },
    };
    if sdk.starts_with(|c: char| c.is_ascii_digit()) {
        return Ok(format!("l2d2-sdk = \"{sdk}\""));
    }
    let path = Path::new(&sdk);
    if !path.join("Cargo.toml").is_file() {
        return Err(CliError::usage(format!("--sdk {sdk}: no Cargo.toml there; give the SDK's folder or a version")));
    }
    Ok(format!("l2d2-sdk = {{ path = {:?} }}", path.canonicalize().unwrap_or_else(|_| path.to_path_buf())))
}

/// Writes `files` into `out` through a temporary sibling, so a failure leaves nothing half made.
fn write_crate(out: &Path, files: &[(&str, String)]) -> std::io::Result<()> {
    let parent = out.parent().unwrap_or(Path::new("."));
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        std::fs::create_dir_all(tmp.join("src"))?;
        for (file, text) in files {
            std::fs::write(tmp.join(file), text)?;
        }
        std::fs::rename(&tmp, out)
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// Runs `l2d2 plugins new`.
pub fn run(a: NewArgs) -> CliResult {
    let name = a.name.trim();
    if !(l2d2_plugin::manifest::valid_name(name)
        && name.len() <= 64
        && name.starts_with(|c: char| c.is_ascii_lowercase()))
    {
        return Err(CliError::usage(format!(
            "plugin name \"{name}\": expected lowercase letters, digits and dashes, starting with a letter (e.g. stack-cups)"
        )));
    }
    let out = a.dir.join(name);
    if out.exists() {
        return Err(CliError {
            code: 1,
            message: format!("{} already exists: choose another name or folder (nothing was written)", out.display()),
        });
    }
    let sdk = sdk_dependency(a.sdk.as_deref())?;
    let kind = a.kind.as_str();
    let (source, description) = a.kind.template();
    let krate = name.replace('-', "_");
    let fill = |t: &str| {
        t.replace("__NAME__", name)
            .replace("__KIND__", kind)
            .replace("__CRATE__", &krate)
            .replace("__SDK__", &sdk)
            .replace("__DESCRIPTION__", description)
            .replace("__INTERFACE__", l2d2_plugin::INTERFACE_VERSION)
            .replace("__CHECK__", a.kind.check_text())
            .replace("__RUN__", &a.kind.run_text(name))
    };
    let files = [
        ("Cargo.toml", fill(CARGO_TOML)),
        ("plugin.toml", fill(PLUGIN_TOML)),
        ("src/lib.rs", fill(&source)),
        ("README.md", fill(README)),
        (".gitignore", "/target\n".to_string()),
    ];
    write_crate(&out, &files)
        .map_err(|e| CliError { code: 1, message: format!("cannot write {}: {e}", out.display()) })?;
    let ok = NewOk {
        name: name.to_string(),
        kind,
        dir: out.display().to_string(),
        files: files.iter().map(|(f, _)| f.to_string()).collect(),
        sdk,
    };
    if a.json {
        return print_json(&ok);
    }
    println!("wrote {} ({kind} plugin '{name}', {})", ok.dir, ok.sdk);
    println!("next: cd {} && cargo build --release --target wasm32-wasip2   (see its README.md)", ok.dir);
    Ok(())
}
