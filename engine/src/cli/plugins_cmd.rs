//! `l2d2 plugins list` and `l2d2 plugins check`.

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
}

#[derive(Debug, Args)]
pub struct ListArgs {
    /// Print JSON: [{"name", "kind", "version", "interface", "source"}, ...].
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The plugin's .wasm file (its manifest NAME.toml beside it).
    path: PathBuf,
    /// Scene whose cameras and robot the plugin sees (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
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
    match self_test(&plugins, &a.path, &scene) {
        Ok(ok) => {
            if a.json {
                print_json(&ok)
            } else {
                println!("{} ({} plugin {}, interface {}): ok", ok.plugin, ok.kind, ok.version, ok.interface);
                for c in &ok.checks {
                    println!("  - {c}");
                }
                Ok(())
            }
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

/// Loads the plugin at `path` and exercises it; the first failure is returned as it is.
pub fn self_test(plugins: &Plugins, path: &std::path::Path, scene: &Scene) -> Result<CheckOk, PluginError> {
    let entry = PluginEntry::from_file(path)?;
    let ctx = Arc::new(scene.host_context());
    let m = entry.manifest.clone();
    let mut checks = vec![format!("manifest {} is valid; interface {} is compatible", m.name, m.interface)];
    match plugins.load_entry(&entry, ctx)? {
        LoadedPlugin::Task(t) => {
            let info = t.info().clone();
            checks.push(format!(
                "info: {} object(s), {} segment(s), horizon {} s",
                info.objects.len(),
                info.segments.len(),
                info.horizon_s
            ));
            let mut env = crate::sim::Env::with_task(scene, plugins, t)?;
            for seed in 0..3 {
                let outcome = crate::sim::expert::run_expert_env(&mut env, seed)?;
                checks.push(format!(
                    "seed {seed}: scene sampled, expert plan of {} keyframes run for {:.1} s, success {:.2}",
                    outcome.keyframes,
                    outcome.duration_s,
                    crate::world::success(&outcome.scores)
                ));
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
    })
}
