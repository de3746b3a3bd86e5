//! `l2d2 plugins list`, `l2d2 plugins check` and `l2d2 plugins new`.

use std::path::PathBuf;
use std::sync::Arc;

use clap::{Args, Subcommand};
use serde::Serialize;

use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use crate::plugin::{LoadedPlugin, PluginEntry, PluginError, PluginSource, Plugins};
use crate::scene::Scene;

#[derive(Debug, Subcommand)]
pub enum PluginsCommand {
    /// List the plugins the engine can see: built-ins and those in --plugins folders.
    #[command(after_help = "Example:\n  l2d2 plugins list --plugins ./my-plugins --json")]
    List(ListArgs),
    /// Load one plugin, validate its manifest and interface, call its info export and run a
    /// short self-test for its kind (task: sample, plan and score 3 scenes; dynamics rule: 100
    /// steps; segmenter: a generated image).
    #[command(after_help = "Example:\n  l2d2 plugins check target/wasm32-wasip2/release/my_task.wasm --json")]
    Check(CheckArgs),
    /// Write a new plugin crate that builds as it is: Cargo.toml, plugin.toml, src/lib.rs (a
    /// small working plugin of that kind to change) and a README with build, install, check,
    /// run and debug steps.
    #[command(
        after_help = "Examples:\n  l2d2 plugins new --kind task stack-cups\n  l2d2 plugins new --kind dynamics magnet ~/src --sdk ~/l2d2/sdk"
    )]
    New(NewArgs),
}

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
    /// requirement for the registry (e.g. 0.2). Default: this build's own SDK folder when it
    /// exists on this machine, else version 0.2.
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

#[derive(Debug, Args)]
pub struct ListArgs {
    /// Print JSON: [{"name", "kind", "version", "interface", "source"}, ...].
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The plugin's .wasm file (its manifest NAME.toml beside it), or the name of a plugin the
    /// engine can see (built-in or in a --plugins folder).
    path: PathBuf,
    /// Scene whose cameras and robot the plugin sees (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Exit 1 when a check only warns (e.g. a task's expert does not reach full success).
    #[arg(long)]
    strict: bool,
}

#[derive(Serialize)]
struct ListRow {
    name: String,
    kind: String,
    version: String,
    interface: String,
    source: String,
    description: String,
}

pub fn run(cmd: PluginsCommand, pa: &PluginArgs) -> CliResult {
    match cmd {
        PluginsCommand::List(a) => list(a, pa),
        PluginsCommand::Check(a) => check(a, pa),
        PluginsCommand::New(a) => new(a),
    }
}

fn list(a: ListArgs, pa: &PluginArgs) -> CliResult {
    let plugins = pa.plugins()?;
    let rows: Vec<ListRow> = plugins
        .registry
        .entries()
        .iter()
        .map(|e| ListRow {
            name: e.manifest.name.clone(),
            kind: e.manifest.kind.as_str().into(),
            version: e.manifest.version.clone(),
            interface: e.manifest.interface.clone(),
            source: match &e.source {
                PluginSource::Builtin => "builtin".into(),
                PluginSource::File(p) => p.display().to_string(),
            },
            description: e.manifest.description.clone(),
        })
        .collect();
    if a.json {
        return print_json(&rows);
    }
    println!("{:<16} {:<10} {:<8} {:<10} source", "name", "kind", "version", "interface");
    for r in &rows {
        println!("{:<16} {:<10} {:<8} {:<10} {}", r.name, r.kind, r.version, r.interface, r.source);
    }
    for p in &plugins.registry.problems {
        println!("problem: {p}");
    }
    Ok(())
}

#[derive(Serialize)]
pub struct CheckOk {
    plugin: String,
    kind: String,
    version: String,
    interface: String,
    ok: bool,
    checks: Vec<String>,
    /// Things that work but look wrong (an expert that does not reach full success).
    warnings: Vec<String>,
}

#[derive(Serialize)]
struct CheckErr<'a> {
    error: ErrorBody<'a>,
}

#[derive(Serialize)]
struct ErrorBody<'a> {
    kind: &'a str,
    plugin: &'a str,
    call: &'a str,
    message: &'a str,
}

fn check(a: CheckArgs, pa: &PluginArgs) -> CliResult {
    let scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    let plugins = pa.plugins()?;
    let entry = if a.path.is_file() || a.path.extension().is_some() || a.path.components().count() > 1 {
        PluginEntry::from_file(&a.path)
    } else {
        let name = a.path.display().to_string();
        let found: Vec<&PluginEntry> = plugins.registry.entries().iter().filter(|e| e.manifest.name == name).collect();
        match found.as_slice() {
            [one] => Ok((*one).clone()),
            [] => Err(PluginError::new(
                crate::plugin::PluginErrorKind::NotFound,
                name.as_str(),
                "load",
                format!("no file {name} and no plugin named '{name}' (see `l2d2 plugins list`)"),
            )),
            _ => Err(PluginError::invalid(
                &name,
                "load",
                format!("several plugins are named '{name}' (one per kind): give the .wasm file"),
            )),
        }
    };
    match entry.and_then(|e| self_test(&plugins, &e, &scene)) {
        Ok(ok) => {
            if !a.json {
                println!("{} ({} plugin {}, interface {}): ok", ok.plugin, ok.kind, ok.version, ok.interface);
                for c in &ok.checks {
                    println!("  - {c}");
                }
                for w in &ok.warnings {
                    println!("warning: {w}");
                }
            }
            if a.json {
                print_json(&ok)?;
            }
            if a.strict && !ok.warnings.is_empty() {
                return Err(CliError {
                    code: 1,
                    message: format!("{} warning(s) and --strict: {}", ok.warnings.len(), ok.warnings.join("; ")),
                });
            }
            Ok(())
        }
        Err(e) => {
            if a.json {
                let body = CheckErr {
                    error: ErrorBody { kind: e.kind.as_str(), plugin: &e.plugin, call: &e.call, message: &e.message },
                };
                print_json(&body)?;
                Err(CliError { code: 1, message: e.to_string() })
            } else {
                Err(CliError::domain(e))
            }
        }
    }
}

/// Loads a plugin and exercises it; the first failure is returned as it is.
pub fn self_test(plugins: &Plugins, entry: &PluginEntry, scene: &Scene) -> Result<CheckOk, PluginError> {
    let ctx = Arc::new(scene.host_context());
    let m = entry.manifest.clone();
    let mut checks = vec![format!("manifest {} is valid; interface {} is supported", m.name, m.interface)];
    let mut warnings = Vec::new();
    match plugins.load_entry(entry, ctx)? {
        LoadedPlugin::Task(t) => {
            let info = t.info().clone();
            checks.push(format!(
                "info: {} object(s), {} segment(s), horizon {} s",
                info.objects.len(),
                info.segments.len(),
                info.horizon_s
            ));
            let mut env = crate::sim::Env::with_task(scene, plugins, t)?;
            for seed in 0..EXPERT_SEEDS {
                let outcome = crate::sim::expert::run_expert_env(&mut env, seed)?;
                let success = crate::world::success(&outcome.scores);
                checks.push(format!(
                    "seed {seed}: scene sampled, expert plan of {} keyframes run for {:.1} s, success {success:.2}",
                    outcome.keyframes, outcome.duration_s,
                ));
                if success < 1.0 - 1e-6 {
                    let missed: Vec<String> = outcome
                        .scores
                        .iter()
                        .filter(|s| s.score < 1.0 - 1e-6)
                        .map(|s| format!("{} {:.2}", s.name, s.score))
                        .collect();
                    warnings.push(format!(
                        "the expert reaches success {success:.2} on seed {seed}, not 1.00 (segments short of 1: {}): simulated teachers follow this plan",
                        missed.join(", ")
                    ));
                }
            }
        }
        LoadedPlugin::Dynamics(mut d) => {
            let steps = crate::sim::expert::exercise_rule(scene, d.as_mut(), 100)?;
            checks.push(format!("{steps} steps over a scene with a cube, the gripper closing on it and moving"));
        }
        LoadedPlugin::Segmenter(mut s) => {
            let (image, prompts, expected) = crate::render::test_pattern(320, 240);
            let dets = s.segment(&image, &prompts)?;
            checks.push(format!(
                "generated 320x240 image with {} coloured blobs: {} detection(s)",
                expected,
                dets.len()
            ));
        }
        LoadedPlugin::Baseline(b) => {
            let info = b.info();
            checks.push(format!(
                "info: inputs {:?}, {} training demonstrations, rollout required: {}",
                info.inputs, info.training_demos, info.rollout_required
            ));
        }
    }
    Ok(CheckOk {
        plugin: m.name,
        kind: m.kind.as_str().into(),
        version: m.version,
        interface: m.interface,
        ok: true,
        checks,
        warnings,
    })
}

/// Seeds `plugins check` runs a task's expert on.
const EXPERT_SEEDS: u64 = 5;

const TEMPLATE_README: &str = include_str!("../../assets/templates/README.md");
const TEMPLATE_TASK: &str = include_str!("../../../examples/plugin-template/src/lib.rs");
const TEMPLATE_DYNAMICS: &str = include_str!("../../assets/templates/dynamics.rs");
const TEMPLATE_SEGMENTER: &str = include_str!("../../assets/templates/segmenter.rs");
const TEMPLATE_BASELINE: &str = include_str!("../../assets/templates/baseline.rs");

#[derive(Serialize)]
struct NewOk {
    name: String,
    kind: &'static str,
    dir: String,
    files: Vec<String>,
    sdk: String,
}

fn new(a: NewArgs) -> CliResult {
    let name = a.name.trim();
    let valid = !name.is_empty()
        && name.len() <= 64
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
        && name.starts_with(|c: char| c.is_ascii_lowercase());
    if !valid {
        return Err(CliError::usage(format!(
            "plugin name \"{name}\": expected lowercase letters, digits and dashes, starting with a letter (e.g. stack-cups)"
        )));
    }
    let (kind, source) = match a.kind {
        NewKind::Task => ("task", TEMPLATE_TASK.replace("\"poke\"", "\"__NAME__\"")),
        NewKind::Dynamics => ("dynamics", TEMPLATE_DYNAMICS.to_string()),
        NewKind::Segmenter => ("segmenter", TEMPLATE_SEGMENTER.to_string()),
        NewKind::Baseline => ("baseline", TEMPLATE_BASELINE.to_string()),
    };
    let out = a.dir.join(name);
    if out.exists() {
        return Err(CliError {
            code: 1,
            message: format!("{} already exists: choose another name or folder (nothing was written)", out.display()),
        });
    }
    let sdk = match a.sdk {
        Some(s) => s,
        None => {
            let own = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sdk");
            match own.canonicalize() {
                Ok(p) if p.join("Cargo.toml").is_file() => p.display().to_string(),
                _ => "0.2".to_string(),
            }
        }
    };
    let sdk_dep = if sdk.chars().next().is_some_and(|c| c.is_ascii_digit()) {
        format!("l2d2-sdk = \"{sdk}\"")
    } else {
        let path = std::path::Path::new(&sdk);
        if !path.join("Cargo.toml").is_file() {
            return Err(CliError::usage(format!(
                "--sdk {sdk}: no Cargo.toml there; give the SDK's folder or a version"
            )));
        }
        format!("l2d2-sdk = {{ path = {:?} }}", path.canonicalize().unwrap_or_else(|_| path.to_path_buf()))
    };
    let krate = name.replace('-', "_");
    let fill = |t: &str| t.replace("__NAME__", name).replace("__KIND__", kind).replace("__CRATE__", &krate);
    let description = match a.kind {
        NewKind::Task => "Poke the purple ball with the closed gripper (from the task template).",
        NewKind::Dynamics => "An open gripper holds objects just under it like a magnet (from the rule template).",
        NewKind::Segmenter => "Finds the red pixels for prompts starting with 'red' (from the segmenter template).",
        NewKind::Baseline => {
            "Maps drawn pixels to 3D with a network fitted on demonstrations (from the baseline template)."
        }
    };
    let cargo = format!(
        "[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n[lib]\ncrate-type = [\"cdylib\"]\n\n[dependencies]\n{sdk_dep}\n\n[profile.release]\nopt-level = \"s\"\nstrip = true\n\n# Its own workspace, so it builds wherever it is.\n[workspace]\n"
    );
    let manifest = format!(
        "name = \"{name}\"\nkind = \"{kind}\"\nversion = \"0.1.0\"\ninterface = \"{}\"\ndescription = \"{description}\"\ncapabilities = []\n",
        crate::plugin::INTERFACE_VERSION
    );
    let files: [(&str, String); 5] = [
        ("Cargo.toml", cargo),
        ("plugin.toml", manifest),
        ("src/lib.rs", fill(&source)),
        ("README.md", fill(TEMPLATE_README)),
        (".gitignore", "/target\n".to_string()),
    ];
    // Written into a temporary sibling and renamed, so a failure leaves nothing half made.
    let tmp = a.dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let write_all = || -> std::io::Result<()> {
        std::fs::create_dir_all(tmp.join("src"))?;
        for (file, text) in &files {
            std::fs::write(tmp.join(file), text)?;
        }
        std::fs::rename(&tmp, &out)
    };
    if let Err(e) = write_all() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(CliError { code: 1, message: format!("cannot write {}: {e}", out.display()) });
    }
    let ok = NewOk {
        name: name.to_string(),
        kind,
        dir: out.display().to_string(),
        files: files.iter().map(|(f, _)| f.to_string()).collect(),
        sdk: sdk_dep,
    };
    if a.json {
        return print_json(&ok);
    }
    println!("wrote {} ({kind} plugin '{name}', {})", ok.dir, ok.sdk);
    println!("next: cd {} && cargo build --release --target wasm32-wasip2   (see its README.md)", ok.dir);
    Ok(())
}
