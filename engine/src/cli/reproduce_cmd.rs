//! `l2d2 reproduce`: the paper's experiments end to end, with a report.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::plugin_args::PluginArgs;
use super::{CliError, CliResult, print_json};
use crate::eval::experiment::{ExperimentConfig, run, ticks};
use crate::method::Method;
use crate::perception::PerceptionMode;
use crate::scene::Scene;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Experiment {
    /// Section 5.1: Lift and Push; L2D2, L2D2-D, Teleop and Teleop-min.
    ShortHorizon,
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
    /// Only these tasks (comma-separated; default: the experiment's, lift and push).
    #[arg(long, value_name = "TASK,...", value_delimiter = ',')]
    tasks: Vec<String>,
    /// Only these methods, by the paper's names (comma-separated, any case; default: all four,
    /// L2D2, Teleop, L2D2-D, Teleop-min).
    #[arg(long, value_name = "METHOD,...", value_delimiter = ',')]
    methods: Vec<String>,
    /// Members of each policy's ensemble (averaged; default 5). One net steps in 4.5 µs
    /// instead of 16 µs in a rollout, at the cost of the ensemble's smoothing.
    #[arg(long, value_name = "K")]
    ensemble: Option<usize>,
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
    /// Print report.json to stdout too.
    #[arg(long)]
    json: bool,
}

pub fn reproduce(a: ReproduceArgs, pa: &PluginArgs) -> CliResult {
    let mut scene = Scene::load_or_default(a.scene.as_deref()).map_err(CliError::domain)?;
    if let Some(c) = &a.camera {
        if scene.candidate(c).is_none() {
            let names: Vec<&str> = scene.candidates.iter().map(|(n, _)| n.as_str()).collect();
            return Err(CliError::usage(format!(
                "--camera: no candidate named '{c}' (candidates: {})",
                names.join(", ")
            )));
        }
        scene.select = crate::scene::CameraSelect::Named(c.clone());
    }
    let mut cfg = match a.experiment {
        Experiment::ShortHorizon if a.quick => ExperimentConfig::quick(),
        Experiment::ShortHorizon => ExperimentConfig::short_horizon(),
    };
    if let Some(n) = a.train_seeds {
        if n == 0 || n > 100 {
            return Err(CliError::usage(format!("--train-seeds must be within 1..=100, found {n}")));
        }
        cfg.train_seeds = n;
    }
    if let Some(p) = a.perception {
        cfg.perception = match p {
            PerceptionArg::Image => PerceptionMode::Image { width: 270, every_steps: 10 },
            PerceptionArg::Projected => PerceptionMode::Projected { noise_px: 1.5 },
        };
    }
    if !a.tasks.is_empty() {
        cfg.tasks = a.tasks.clone();
    }
    if !a.methods.is_empty() {
        let mut methods = Vec::new();
        for name in &a.methods {
            let m = Method::from_name(name).ok_or_else(|| {
                let known: Vec<&str> = Method::ALL.iter().map(|m| m.label()).collect();
                CliError::usage(format!("--methods: no method named '{name}' (methods: {})", known.join(", ")))
            })?;
            if !methods.contains(&m) {
                methods.push(m);
            }
        }
        cfg.methods = methods;
    }
    if let Some(k) = a.ensemble {
        if k == 0 || k > 64 {
            return Err(CliError::usage(format!("--ensemble must be within 1..=64, found {k}")));
        }
        cfg.policy.ensemble = k;
    }
    if a.threads == 0 || a.threads > 64 {
        return Err(CliError::usage(format!("--threads must be within 1..=64, found {}", a.threads)));
    }
    cfg.threads = a.threads;
    if a.checkpoints {
        cfg.checkpoints = Some(a.out.join("checkpoints"));
    }
    cfg.seed = a.seed;
    if a.master_seeds == 0 || a.master_seeds > 100 {
        return Err(CliError::usage(format!("--master-seeds must be within 1..=100, found {}", a.master_seeds)));
    }
    cfg.master_seeds = a.master_seeds;
    let cfg = cfg.labelled();
    std::fs::create_dir_all(&a.out).map_err(|e| CliError::domain(format!("cannot create {}: {e}", a.out.display())))?;
    let opts = pa.options()?;
    let bar = super::progress(ticks(&cfg), &format!("{} ({} seeds)", cfg.experiment, cfg.train_seeds), a.json);
    let outcome = run(&scene, &opts, &cfg, &|| bar.inc(1)).map_err(CliError::domain)?;
    bar.finish_and_clear();
    let report = crate::eval::report::write(&outcome, &a.out).map_err(CliError::domain)?;
    if a.json {
        return print_json(&report);
    }
    println!(
        "{} experiment, {} master seed(s) x {} training seed(s), {:.0} s",
        report.experiment, cfg.master_seeds, cfg.train_seeds, report.wall_s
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
