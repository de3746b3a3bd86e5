//! `l2d2 plugins list` and `l2d2 plugins check` (`plugins new` is in `plugins_new`).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use serde::Serialize;

use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use l2d2_core::scene::Scene;
use l2d2_plugin::{LoadedPlugin, PluginEntry, PluginError, PluginKind, PluginSource};
use l2d2_workcell::workbench::Workbench;

#[derive(Debug, Subcommand)]
pub enum PluginsCommand {
    /// List the plugins the engine can see: built-ins and those in --plugins folders.
    #[command(after_help = "Example:\n  l2d2 plugins list --plugins ./my-plugins --json")]
    List(ListArgs),
    /// Load one plugin, validate its manifest and interface, call its info export and run a
    /// short self-test for its kind (task: sample, plan and score 5 scenes, every keyframe checked for reach; dynamics rule: 100
    /// steps; segmenter: a generated image; baseline: fitted on 20 expert demonstrations of --task, then
    /// 3 held-out sketches reconstructed and compared with the demonstrated paths).
    #[command(after_help = "Example:\n  l2d2 plugins check target/wasm32-wasip2/release/my_task.wasm --json")]
    Check(CheckArgs),
    /// Write a new plugin crate that builds as it is: Cargo.toml, plugin.toml, src/lib.rs (a
    /// small working plugin of that kind to change) and a README with build, install, check,
    /// run and debug steps.
    #[command(
        after_help = "Examples:\n  l2d2 plugins new --kind task stack-cups\n  l2d2 plugins new --kind dynamics magnet ~/src --sdk ~/l2d2/sdk"
    )]
    New(super::plugins_new::NewArgs),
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
    /// For a segmenter: the prompts asked of the generated image (default: red cube, blue
    /// bowl, green bin, yellow block, the squares it shows). A model that knows other objects
    /// refuses those; ask it for its own.
    #[arg(long, value_name = "PROMPT,...", value_delimiter = ',')]
    prompts: Vec<String>,
    /// For a baseline: the task whose expert demonstrations it is fitted on (at most
    /// 20) and whose held-out sketches (3) it reconstructs.
    #[arg(long, default_value = "lift")]
    task: String,
    /// For a baseline: draw each held-out sketch's demonstrated path and its reconstruction
    /// (from above and from the side, one row a sketch) to this PNG.
    #[arg(long, value_name = "PNG")]
    picture: Option<PathBuf>,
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
        PluginsCommand::New(a) => super::plugins_new::run(a),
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
    let mut rows = rows;
    for (path, name) in plugins.native_segmenters().map_err(CliError::domain)? {
        rows.push(ListRow {
            name,
            kind: PluginKind::Segmenter.as_str().into(),
            version: "-".into(),
            interface: format!("native v{}", l2d2_plugin::native::NATIVE_ABI_VERSION),
            source: path.display().to_string(),
            description: "trusted native library (unsandboxed)".into(),
        });
    }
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
    /// A file the check was asked to write and could not (the check then exits 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    output_error: Option<String>,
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
    scene.check_for_tasks()?;
    let bench = pa.workbench(scene)?;
    let plugins = bench.plugins();
    let entry = if a.path.is_dir() {
        return Err(CliError::domain(format!(
            "{} is a folder; give the plugin's .wasm file (its NAME.toml manifest beside it) or a plugin's name",
            a.path.display()
        )));
    } else if a.path.exists() || a.path.extension().is_some() || a.path.components().count() > 1 {
        PluginEntry::from_file(&a.path)
    } else {
        let name = a.path.display().to_string();
        let found: Vec<&PluginEntry> = plugins.registry.entries().iter().filter(|e| e.manifest.name == name).collect();
        match found.as_slice() {
            [one] => Ok((*one).clone()),
            // A name on the command line that names nothing is bad usage (exit 2).
            [] => {
                let hint = match plugins.registry.file_named(&name) {
                    Some(e) => format!(": {}", l2d2_plugin::registry::manifest_hint(e, &name)),
                    None => " (see `l2d2 plugins list`)".into(),
                };
                return Err(CliError::usage(format!("no file {name} and no plugin named '{name}'{hint}")));
            }
            _ => Err(PluginError::invalid(
                &name,
                "load",
                format!("several plugins are named '{name}' (one per kind): give the .wasm file"),
            )),
        }
    };
    // A baseline is tested on --task: a typo there is bad usage, found before any work.
    if entry.as_ref().is_ok_and(|e| e.manifest.kind == PluginKind::Baseline) {
        super::plugin_args::PluginArgs::require(plugins, PluginKind::Task, &a.task, "--task")?;
    }
    let prompts: Vec<String> = a.prompts.iter().map(|p| p.trim().to_string()).filter(|p| !p.is_empty()).collect();
    match entry.and_then(|e| self_test(&bench, &e, &prompts, &a.task, a.picture.as_deref())) {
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
            if let Some(e) = &ok.output_error {
                return Err(CliError::domain(e));
            }
            if a.strict && !ok.warnings.is_empty() {
                let message = if a.json {
                    format!("{} warning(s) and --strict: {}", ok.warnings.len(), ok.warnings.join("; "))
                } else {
                    format!("{} warning(s) above and --strict", ok.warnings.len())
                };
                return Err(CliError { code: 1, message });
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

/// Loads a plugin and exercises it; the first failure is returned as it is. A segmenter is
/// asked `prompts` about the generated image (none: the prompts of its squares); a baseline is
/// fitted on and reconstructs sketches of `task` (drawn to `picture` when given).
pub fn self_test(
    bench: &Workbench,
    entry: &PluginEntry,
    prompts: &[String],
    task: &str,
    picture: Option<&std::path::Path>,
) -> Result<CheckOk, PluginError> {
    let (plugins, scene, ctx) = (bench.plugins(), bench.scene(), bench.host().clone());
    let m = entry.manifest.clone();
    let mut checks = vec![format!("manifest {} is valid; interface {} is supported", m.name, m.interface)];
    let mut warnings = Vec::new();
    let mut output_error = None;
    match plugins.load_entry(entry, ctx)? {
        LoadedPlugin::Task(t) => {
            let info = t.info().clone();
            checks.push(format!(
                "info: {} object(s), {} segment(s), horizon {} s",
                info.objects.len(),
                info.segments.len(),
                info.horizon_s
            ));
            let mut env = bench.env_with(t)?;
            // Per segment: the seeds where it fell short, and its scores there.
            let mut short: Vec<(String, Vec<u64>, f64)> = Vec::new();
            let mut successes = Vec::new();
            for seed in 0..EXPERT_SEEDS {
                let outcome = l2d2_workcell::sim::expert::run_expert_env(&mut env, seed)?;
                let (fatal, minor): (Vec<_>, Vec<_>) = outcome.problems.iter().partition(|p| p.fault.is_fatal());
                if !minor.is_empty() {
                    // Outside W (followed, but where drawings are not expected and the mapping
                    // was not trained) or cut off by the horizon.
                    let lines: Vec<String> = minor.iter().map(|p| p.to_string()).collect();
                    warnings.push(format!("seed {seed}: {}", lines.join("; ")));
                }
                if !fatal.is_empty() {
                    let lines: Vec<String> = fatal.iter().map(|p| p.to_string()).collect();
                    return Err(PluginError::invalid(
                        &m.name,
                        "expert-plan",
                        format!(
                            "seed {seed}: the arm cannot follow {} of the plan's {} keyframe(s): {}",
                            lines.len(),
                            outcome.keyframes,
                            lines.join("; ")
                        ),
                    ));
                }
                let success = l2d2_core::world::success(&outcome.scores);
                successes.push(success);
                checks.push(format!(
                    "seed {seed}: scene sampled, expert plan of {} keyframes run for {:.1} s, success {success:.2}",
                    outcome.keyframes, outcome.duration_s,
                ));
                for s in outcome.scores.iter().filter(|s| s.score < 1.0 - 1e-6) {
                    match short.iter_mut().find(|(n, _, _)| *n == s.name) {
                        Some((_, seeds, sum)) => {
                            seeds.push(seed);
                            *sum += s.score;
                        }
                        None => short.push((s.name.clone(), vec![seed], s.score)),
                    }
                }
            }
            if !short.is_empty() {
                let below = successes.iter().filter(|&&s| s < 1.0 - 1e-6).count();
                let mean = successes.iter().sum::<f64>() / successes.len() as f64;
                let segments: Vec<String> = short
                    .iter()
                    .map(|(name, seeds, sum)| {
                        let list: Vec<String> = seeds.iter().map(u64::to_string).collect();
                        format!("'{name}' scores {:.2} on seed(s) {}", sum / seeds.len() as f64, list.join(","))
                    })
                    .collect();
                warnings.push(format!(
                    "the expert falls short of success 1.00 on {below} of {EXPERT_SEEDS} seeds (mean {mean:.2}): {}. \
                     Simulated teachers follow this plan, so fix the plan or that segment's score; \
                     `l2d2 expert --task {} --seeds {} --strip episode.png` shows the episode",
                    segments.join("; "),
                    m.name,
                    short[0].1[0],
                ));
            }
        }
        LoadedPlugin::Dynamics(mut d) => {
            let steps = l2d2_workcell::sim::expert::exercise_rule(scene, d.as_mut(), 100)?;
            checks.push(format!("{steps} steps over a scene with a cube, the gripper closing on it and moving"));
        }
        LoadedPlugin::Segmenter(mut s) => {
            let (image, shown, expected) = l2d2_workcell::render::test_pattern(320, 240);
            let asked = if prompts.is_empty() { shown } else { prompts.to_vec() };
            let dets = s.segment(&image, &asked)?;
            checks.push(format!(
                "generated 320x240 image with {} coloured blobs, asked for {}: {} detection(s)",
                expected,
                asked.join(", "),
                dets.len()
            ));
        }
        LoadedPlugin::Baseline(mut b) => {
            let info = b.info().clone();
            checks.push(format!(
                "info: inputs {:?}, {} training demonstrations, rollout required: {}",
                info.inputs, info.training_demos, info.rollout_required
            ));
            let t =
                l2d2_eval::baseline_method::self_test(bench, b.as_mut(), task, BASELINE_FIT_DEMOS, BASELINE_HELD_OUT)
                    .map_err(|e| match e {
                    l2d2_teach::error::EngineError::Plugin(p) => p,
                    other => PluginError::invalid(&m.name, "self-test", other.to_string()),
                })?;
            checks.push(format!(
                "fitted on {} expert demonstration(s) of {} (hindsight sketches): fit loss {:.4} (the plugin's own measure)",
                t.fitted_on, t.task, t.fit_loss
            ));
            if let Some(path) = picture {
                // The engine's own failure, not the plugin's: reported after the checks.
                match t.chart(path) {
                    Ok(()) => checks.push(format!("the held-out paths drawn to {}", path.display())),
                    Err(e) => output_error = Some(e.to_string()),
                }
            }
            for h in &t.held_out {
                checks.push(format!(
                    "held-out scene {}: a {}-point sketch reconstructed as {} states (the demonstration has {}); {:.0} mm from the demonstrated path on average, {:.0} mm at the farthest miss",
                    h.scene_seed, h.stroke_points, h.reconstructed_states, h.demonstrated_states, h.mean_distance_mm, h.largest_miss_mm
                ));
                if h.mean_distance_mm > BASELINE_WARN_MM {
                    warnings.push(format!(
                        "the reconstruction of held-out scene {} is {:.0} mm from the demonstrated path on average ({:.0} mm at the farthest miss; a usable one stays within {BASELINE_WARN_MM:.0} mm): the policy would learn from a path the teacher did not draw",
                        h.scene_seed, h.mean_distance_mm, h.largest_miss_mm
                    ));
                }
            }
        }
    }
    Ok(CheckOk {
        plugin: m.name,
        kind: m.kind.as_str().into(),
        version: m.version,
        interface: m.interface,
        ok: output_error.is_none(),
        checks,
        warnings,
        output_error,
    })
}

/// Seeds `plugins check` runs a task's expert on.
const EXPERT_SEEDS: u64 = 5;
/// Expert demonstrations a baseline is fitted on in its self-test (fewer when it asks for fewer).
const BASELINE_FIT_DEMOS: usize = 20;
/// Held-out sketches a baseline reconstructs in its self-test.
const BASELINE_HELD_OUT: usize = 3;
/// Mean distance from the demonstrated path above which a reconstruction is a warning, mm.
const BASELINE_WARN_MM: f64 = 100.0;
