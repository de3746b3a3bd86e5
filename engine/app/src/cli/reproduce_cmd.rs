//! `l2d2 reproduce`: the paper's experiments end to end, with a report.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::args::{check_seed_span, check_within};
use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use l2d2_core::scene::Scene;
use l2d2_eval::data_efficiency::{DataEfficiencyConfig, run_sweep};
use l2d2_eval::experiment::{
    ExperimentConfig, PARTIAL_VERSION, PartialReport, Shard, jobs, mapping_reports, run, run_jobs, ticks,
};
use l2d2_teach::method::{Method, MethodId};
use l2d2_workcell::perception::PerceptionMode;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Experiment {
    /// Section 5.1: Lift and Push; L2D2, L2D2-D, Teleop, Teleop-min, RT-Traj and S2S.
    ShortHorizon,
    /// Section 5.2: Pick-and-Place and Scooping; 12 simulated first-time users, 5
    /// demonstrations each with L2D2, Teleop, RT-Traj and S2S, pooled.
    UserStudy,
    /// Section 5.3: Set-table; L2D2 (100 drawings + 25 physical) and Teleop (125 physical).
    LongHorizon,
    /// Beyond the paper: Lift and Pick-and-place with physical {1, 2, 5, 10} x drawings {0, 10,
    /// 25, 50}, Teleop (physical only), L2D2 and L2D2-A; a plot of success against physical
    /// demonstrations, one line per drawing count (`--quick`: Lift, {1, 5, 10} x {0, 50}).
    DataEfficiency,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ImagesArg {
    /// A freshly sampled scene rendered for every drawing.
    Rendered,
    /// One rendered scene per job; `l2d2 synth`'s moved objects for every drawing.
    Synthetic,
}

/// Who teaches: the simulated drawer, tele-operator and height typist together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TeachersArg {
    /// Experienced users of each interface (the paper's short-horizon experts).
    Expert,
    /// First-time users after five minutes of practice (the paper's user study).
    Novice,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PerceptionArg {
    /// Render the camera image and run the segmenter plugin (10 Hz).
    Image,
    /// Project the true object centres and add pixel noise (every step; for large sweeps).
    Projected,
}

/// Arguments of `l2d2 reproduce`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
l2d2 reproduce --experiment short-horizon --quick --out out/short-horizon\n  \
l2d2 reproduce --experiment short-horizon --train-seeds 5 --out out/five-seeds\n  \
l2d2 reproduce --experiment user-study --quick --out out/user-study\n  \
l2d2 reproduce --experiment data-efficiency --quick --out out/data-efficiency\n  \
l2d2 reproduce --master-seeds 5 --methods teleop --tasks lift,push,pick-place,scoop,set-table --out out/learner")]
pub struct ReproduceArgs {
    /// Which experiment.
    #[arg(long, value_enum, default_value = "short-horizon")]
    experiment: Experiment,
    /// Output folder for report.json, report.md and the PNG charts.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Training seeds (default: 3, or 2 with --quick).
    #[arg(long, value_name = "N")]
    train_seeds: Option<usize>,
    /// Fewer gradient steps, one training seed fewer and projected perception: the same
    /// protocol in a fraction of the time.
    #[arg(long)]
    quick: bool,
    /// How the policy perceives objects (default: image, or projected with --quick).
    #[arg(long, value_enum)]
    perception: Option<PerceptionArg>,
    /// The images the drawings are made on: one rendered scene per job with its objects moved
    /// in the image (Section 4.1; the default of the short- and long-horizon experiments), or
    /// a freshly rendered scene per drawing (the user study's: its participants draw the
    /// scenes they also tele-operate).
    #[arg(long, value_enum)]
    images: Option<ImagesArg>,
    /// Skip the report's comparison of synthetic and rendered images (L2D2
    /// taught a second time in every job, from drawings on the other kind).
    #[arg(long)]
    no_image_comparison: bool,
    /// Who teaches (drawer, tele-operator and height typist; their parameters are in the
    /// report's configuration). Default: the experiment's (experts; novices in the user
    /// study, where each participant is also a person of their own).
    #[arg(long, value_enum)]
    teachers: Option<TeachersArg>,
    /// Participants of the user study (default 12; with more methods or other counts, the
    /// Latin square still gives every method each position equally often when this is a
    /// multiple of the number of methods).
    #[arg(long, value_name = "N")]
    users: Option<usize>,
    /// Only these tasks (comma-separated; default: the experiment's, lift and push).
    #[arg(long, value_name = "TASK,...", value_delimiter = ',')]
    tasks: Vec<String>,
    /// Only these methods, by name (comma-separated, any case; default: the experiment's, for
    /// the short horizon L2D2, Teleop, L2D2-D, Teleop-min, RT-Traj and S2S). L2D2-S adds stage-aware grounding and L2D2-A anchored lifting (both beyond the paper). Any
    /// installed baseline plugin runs by its name (a lab's own, from `--plugins`).
    #[arg(long, value_name = "METHOD,...", value_delimiter = ',')]
    methods: Vec<String>,
    /// Members of each policy's ensemble (averaged; default 5). One net steps in 4.5 µs
    /// instead of 16 µs in a rollout, at the cost of the ensemble's smoothing.
    #[arg(long, value_name = "K")]
    ensemble: Option<usize>,
    /// Demonstration steps (60 ms each) the policy's action looks ahead (default 5; 1 is the
    /// paper's next-state difference).
    #[arg(long, value_name = "K")]
    lookahead: Option<usize>,
    /// TCP-perturbed copies of each training row that aim back at its target (default 2; 0
    /// turns them off).
    #[arg(long, value_name = "N")]
    perturbed_copies: Option<usize>,
    /// Grasp-offset copies of each training row with the gripper closed: the carry as if the
    /// object hung up to 3 cm lower under the TCP, so the release can be read from the object
    /// (default 2; 0 turns them off).
    #[arg(long, value_name = "N")]
    grasp_copies: Option<usize>,
    /// Standard deviation of those perturbations, m (default 0.008).
    #[arg(long, value_name = "M")]
    perturbation: Option<f64>,
    /// Master seed (the first, with --master-seeds).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Independent repetitions of the whole experiment (new teaching data, training and
    /// held-out configurations) with master seeds SEED, SEED+1, ...; the report judges claims
    /// on the spread across them.
    #[arg(long, value_name = "N", default_value_t = 1)]
    master_seeds: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Scene file (default: the built-in UR10 workcell).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Draw on this candidate camera instead of the one the scene selects (by information
    /// loss), e.g. front-high.
    #[arg(long, value_name = "NAME")]
    camera: Option<String>,
    /// Also save every trained policy and mapping under DIR/checkpoints.
    #[arg(long)]
    checkpoints: bool,
    /// Also draw each baseline run's first 3 sketches under DIR/baselines/
    /// (TASK-METHOD-masterM-seedS.png): the path the teacher drew from, the plugin's
    /// reconstruction and what the robot recorded playing it, from above and the side.
    #[arg(long)]
    trace_baselines: bool,
    /// Run only shard I of N of the jobs (master seed x task x training seed; 0 <= I < N) and
    /// write DIR/partial.json for `l2d2 report merge`: one array task of a Slurm, Kubernetes
    /// or Ray job each.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Print report.json to stdout too.
    #[arg(long)]
    json: bool,
}

/// Progress units of one shard: its jobs' share of [`ticks`].
fn shard_ticks(cfg: &ExperimentConfig, shard: Shard) -> u64 {
    let mine = (0..jobs(cfg).len()).filter(|k| shard.has(*k)).count();
    (mine * (1 + cfg.methods.len())) as u64
}

pub fn reproduce(a: ReproduceArgs, pa: &PluginArgs) -> CliResult {
    let mut scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    if let Some(c) = &a.camera {
        scene.select_camera(c)?;
    }
    // What the experiment needs from the scene, checked before minutes are spent on it.
    scene.check_for_tasks()?;
    let (camera_name, drawing_camera) = scene.drawing_camera()?;
    scene.check_sees_workspace(&camera_name, &drawing_camera)?;
    let sweep_defaults = if a.quick { DataEfficiencyConfig::quick() } else { DataEfficiencyConfig::full() };
    let mut cfg = match a.experiment {
        Experiment::ShortHorizon if a.quick => ExperimentConfig::quick(),
        Experiment::ShortHorizon => ExperimentConfig::short_horizon(),
        Experiment::UserStudy if a.quick => ExperimentConfig::user_study().quickened(),
        Experiment::UserStudy => ExperimentConfig::user_study(),
        Experiment::LongHorizon if a.quick => ExperimentConfig::long_horizon().quickened(),
        Experiment::LongHorizon => ExperimentConfig::long_horizon(),
        Experiment::DataEfficiency => sweep_defaults.base.clone(),
    };
    let sweep = matches!(a.experiment, Experiment::DataEfficiency);
    if sweep && a.shard.is_some() {
        return Err(CliError::usage(
            "--shard: the data-efficiency sweep runs whole (shard a short-horizon run instead)",
        ));
    }
    if let Some(n) = a.train_seeds {
        cfg.train_seeds = check_within("--train-seeds", n, 1..=100)?;
    }
    if let Some(p) = a.perception {
        cfg.perception = match p {
            PerceptionArg::Image => PerceptionMode::Image { width: 270, every_steps: 10 },
            PerceptionArg::Projected => PerceptionMode::Projected { noise_px: 1.5 },
        };
    }
    match a.images {
        Some(ImagesArg::Rendered) => cfg.images = l2d2_eval::experiment::ImageSource::Rendered,
        Some(ImagesArg::Synthetic) => cfg.images = l2d2_eval::experiment::ImageSource::Synthetic,
        None => {}
    }
    if a.no_image_comparison {
        cfg.image_check = false;
    }
    if cfg.study.is_some() && cfg.images == l2d2_eval::experiment::ImageSource::Synthetic {
        return Err(CliError::usage(
            "--images synthetic: the user study's participants draw on rendered images of their own scenes (synthetic images are not built into the study yet)",
        ));
    }
    if let Some(t) = a.teachers {
        cfg.set_teachers(t == TeachersArg::Novice);
    }
    if let Some(n) = a.users {
        cfg.set_users(n).map_err(|e| CliError::usage(format!("--users: {e}")))?;
    }
    if !a.tasks.is_empty() {
        cfg.tasks = a.tasks.clone();
    }
    // The sweep's drawing methods (Teleop runs in every sweep as the physical-only line).
    let mut sweep_methods = sweep_defaults.methods.clone();
    if sweep && !a.methods.is_empty() {
        sweep_methods.clear();
        for name in &a.methods {
            match Method::from_name(name) {
                Some(m) if m.uses_drawings() => {
                    if !sweep_methods.contains(&m) {
                        sweep_methods.push(m)
                    }
                }
                Some(Method::Teleop) => {}
                _ => {
                    return Err(CliError::usage(format!(
                        "--methods: '{name}' is not a built-in drawing method; the data-efficiency sweep runs L2D2, L2D2-D, L2D2-S or L2D2-A beside Teleop"
                    )));
                }
            }
        }
    } else if !a.methods.is_empty() {
        let mut methods = Vec::new();
        for name in &a.methods {
            let m = MethodId::parse(name);
            if !methods.contains(&m) {
                methods.push(m);
            }
        }
        cfg.methods = methods;
    }
    if let Some(k) = a.ensemble {
        cfg.policy.ensemble = check_within("--ensemble", k, 1..=64)?;
    }
    if let Some(k) = a.lookahead {
        cfg.policy.lookahead = k;
    }
    if let Some(n) = a.perturbed_copies {
        cfg.policy.perturbed_copies = n;
    }
    if let Some(n) = a.grasp_copies {
        cfg.policy.grasp_copies = n;
    }
    if let Some(m) = a.perturbation {
        cfg.policy.perturbation_m = m;
    }
    cfg.policy
        .validate()
        .map_err(|e| CliError::usage(format!("--lookahead/--perturbed-copies/--perturbation: {e}")))?;
    cfg.threads = check_within("--threads", a.threads, 1..=64)?;
    cfg.seed = a.seed;
    cfg.master_seeds = check_within("--master-seeds", a.master_seeds, 1..=100)?;
    check_seed_span("--seed", a.seed, "--master-seeds", a.master_seeds as u64)?;
    let shard = a.shard.as_deref().map(Shard::parse).transpose().map_err(CliError::usage)?;
    // One workbench for the whole run (every worker thread, every master seed).
    let bench = pa.workbench(scene)?;
    // Every task name resolves before any work: a typo must not cost a whole experiment.
    for t in &cfg.tasks {
        bench
            .plugins()
            .registry
            .find(l2d2_plugin::PluginKind::Task, t)
            .map_err(|e| CliError::usage(format!("--tasks: {e}")))?;
    }
    // So does every method: built in, or an installed baseline plugin.
    for m in &cfg.methods {
        if let MethodId::Baseline(name) = m
            && bench.plugins().registry.find(l2d2_plugin::PluginKind::Baseline, name).is_err()
        {
            let mut known: Vec<String> = Method::ALL.iter().map(|m| m.label().to_string()).collect();
            known.extend(
                bench
                    .plugins()
                    .registry
                    .entries()
                    .iter()
                    .filter(|e| e.manifest.kind == l2d2_plugin::PluginKind::Baseline)
                    .map(|e| MethodId::Baseline(e.manifest.name.clone()).label().to_string()),
            );
            return Err(CliError::usage(format!(
                "--methods: no method or baseline plugin named '{name}' (methods: {})",
                known.join(", ")
            )));
        }
    }
    // The report set is written into a staging folder and swapped in whole at the end: a
    // failed or killed run leaves the previous report as it was.
    let set = l2d2_core::files::OutputFolder::begin(&a.out).map_err(|e| CliError::domain(format!("--out: {e}")))?;
    if a.checkpoints {
        cfg.checkpoints = Some(set.path().join("checkpoints"));
    }
    if a.trace_baselines {
        cfg.trace_baselines = Some(set.path().join("baselines"));
    }
    let cfg = cfg.labelled();
    if sweep {
        let sweep = DataEfficiencyConfig { base: cfg, methods: sweep_methods, ..sweep_defaults };
        return data_efficiency(&bench, &sweep, set, &a);
    }
    let started = std::time::Instant::now();
    if let Some(shard) = shard {
        let label = format!("{} (shard {}/{})", cfg.experiment, shard.index, shard.count);
        let bar = super::progress(shard_ticks(&cfg, shard), &label, a.json);
        let (camera, done) = run_jobs(&bench, &cfg, Some(shard), &|| bar.inc(1)).map_err(CliError::domain)?;
        // The mapping reports do not depend on the jobs: shard 0 carries them.
        let mapping = if shard.index == 0 {
            let (_, cam) = bench.drawing_camera().map_err(CliError::domain)?;
            Some(mapping_reports(bench.scene(), &camera, &cam, &cfg.mapping, cfg.seed).map_err(CliError::domain)?)
        } else {
            None
        };
        bar.finish_and_clear();
        let partial = PartialReport {
            format: "l2d2-partial-report".into(),
            version: PARTIAL_VERSION,
            config: cfg.clone(),
            camera,
            shard,
            jobs: done,
            mapping,
        };
        let path = a.out.join("partial.json");
        let bytes = serde_json::to_vec(&partial).map_err(|e| CliError::domain(e.to_string()))?;
        l2d2_core::files::write_atomic(&set.path().join("partial.json"), &bytes)
            .and_then(|()| set.commit())
            .map_err(|e| CliError::domain(format!("writing {}: {e}", path.display())))?;
        if a.json {
            return print_json(&serde_json::json!({"partial": path, "shard": shard, "jobs": partial.jobs.len()}));
        }
        println!(
            "shard {}/{}: {} job(s) in {:.0} s; partial report: {}",
            shard.index,
            shard.count,
            partial.jobs.len(),
            started.elapsed().as_secs_f64(),
            path.display()
        );
        return Ok(());
    }
    let bar = super::progress(ticks(&cfg), &format!("{} ({} seeds)", cfg.experiment, cfg.train_seeds), a.json);
    let outcome = run(&bench, &cfg, &|| bar.inc(1)).map_err(CliError::domain)?;
    bar.finish_and_clear();
    let report = l2d2_eval::report::write(&outcome, set.path()).map_err(CliError::domain)?;
    set.commit().map_err(|e| CliError::domain(format!("writing {}: {e}", a.out.display())))?;
    if a.json {
        return print_json(&report);
    }
    println!(
        "{} experiment, {} master seed(s) x {} training seed(s), {:.0} s",
        report.experiment, cfg.master_seeds, cfg.train_seeds, outcome.wall_s
    );
    println!(
        "{:<10} {:<11} {:>8} {:>6} {:>5} {:>20} {:>14}",
        "task", "method", "success", "sem", "n", "across seeds (95%)", "teaching time"
    );
    for r in &report.results {
        let across = match r.across_seeds.ci95 {
            Some((lo, hi)) => format!("{:.2} [{lo:.2}, {hi:.2}]", r.across_seeds.mean),
            None => "-".into(),
        };
        println!(
            "{:<10} {:<11} {:>8.2} {:>6.2} {:>5} {:>20} {:>12.0} s",
            r.task, r.method, r.success_mean, r.success_sem, r.n_rollouts, across, r.teaching_time_s
        );
    }
    println!("report: {}", a.out.join("report.md").display());
    Ok(())
}

/// `reproduce --experiment data-efficiency`: every cell, then report.json, report.md and
/// success.png.
fn data_efficiency(
    bench: &l2d2_workcell::workbench::Workbench,
    sweep: &DataEfficiencyConfig,
    set: l2d2_core::files::OutputFolder,
    a: &ReproduceArgs,
) -> CliResult {
    let bar = super::progress(sweep.ticks(), "data-efficiency", a.json);
    let report = run_sweep(bench, sweep, &|| bar.inc(1)).map_err(CliError::domain)?;
    bar.finish_and_clear();
    let json = serde_json::to_vec_pretty(&report).map_err(|e| CliError::domain(e.to_string()))?;
    let write = |e: String| CliError::domain(format!("writing {}: {e}", a.out.display()));
    l2d2_core::files::write_atomic(&set.path().join("report.json"), &json).map_err(|e| write(e.to_string()))?;
    l2d2_core::files::write_atomic(&set.path().join("report.md"), report.markdown().as_bytes())
        .map_err(|e| write(e.to_string()))?;
    report.chart(&set.path().join("success.png")).map_err(|e| write(e.to_string()))?;
    set.commit().map_err(|e| write(e.to_string()))?;
    if a.json {
        return print_json(&report);
    }
    println!("data-efficiency sweep, {} master seed(s), {:.0} s", sweep.base.master_seeds, report.wall_s);
    println!("{:<11} {:<24} {:>9} {:>8} {:>20}", "task", "line", "physical", "success", "across seeds (95%)");
    for c in &report.cells {
        let line =
            if c.drawings == 0 { "Teleop".to_string() } else { format!("{} + {} drawings", c.method, c.drawings) };
        let across = c.ci95.map_or("-".into(), |(lo, hi)| format!("[{lo:.2}, {hi:.2}]"));
        println!("{:<11} {:<24} {:>9} {:>8.2} {:>20}", c.task, line, c.physical, c.success_mean, across);
    }
    println!("report: {}", a.out.join("report.md").display());
    Ok(())
}
