//! The experiment's report: `report.json` (machines), `report.md` (people) and PNG bar charts
//! of success per method and task (mean and SEM) and of teaching time.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use super::experiment::{ExperimentOutcome, SeedResult};
use super::stats::{
    Anova, Pairwise, RmAnova, holm, mean, mean_ci, one_way_anova, paired_t, pairwise_holm, rm_anova, sem, welch_p,
    welch_t,
};
use crate::plot::{PlotError, render_png};
use l2d2_teach::method::{Method, ReconstructionDiagnostics};

/// One row of `report.json`'s results.
#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    /// Task.
    pub task: String,
    /// Method (paper name).
    pub method: String,
    /// Mean weighted success over all rollouts.
    pub success_mean: f64,
    /// Its standard error.
    pub success_sem: f64,
    /// Rollouts (training seeds x held-out configurations).
    pub n_rollouts: usize,
    /// Modelled teaching time, mean over training seeds, s.
    pub teaching_time_s: f64,
    /// Mean score of each success segment.
    pub segments: Vec<(String, f64)>,
    /// Welch's t-test p-value against L2D2 on the same task over rollouts (absent for L2D2).
    /// Rollouts of one policy are not independent samples: with several master seeds, judge
    /// by `p_vs_l2d2_seeds`.
    pub p_vs_l2d2: Option<f64>,
    /// Per master seed: its mean success and teaching time.
    pub seeds: Vec<SeedResult>,
    /// Success across master seeds, each seed's mean one sample.
    pub across_seeds: AcrossSeeds,
    /// Holm-adjusted p-value of the post-hoc comparison with L2D2 over master seeds (needs
    /// two or more seeds; absent for L2D2).
    pub p_vs_l2d2_seeds: Option<f64>,
    /// For the drawing methods, averaged over training seeds: how much of the drawers'
    /// intent survived reconstruction (with f_phi for L2D2-D, the grounded f_phi' for L2D2).
    pub reconstruction: Option<ReconstructionDiagnostics>,
    /// For a baseline plugin, averaged over its training seeds: its fit and how well the
    /// demonstrations recorded from the teacher's inputs did the task.
    pub baseline: Option<crate::baseline_method::BaselineReport>,
}

/// Success across master seeds.
#[derive(Debug, Clone, Serialize)]
pub struct AcrossSeeds {
    /// Master seeds.
    pub n: usize,
    /// Mean of the seeds' mean success.
    pub mean: f64,
    /// 95% confidence interval of that mean (Student's t over seeds; needs two or more).
    pub ci95: Option<(f64, f64)>,
}

/// The paper's tests on one task, over master seeds.
#[derive(Debug, Clone, Serialize)]
pub struct TaskTests {
    /// Task.
    pub task: String,
    /// One-way ANOVA of success across methods (each master seed's mean one sample).
    pub success_anova: Option<Anova>,
    /// Post-hoc pairwise Welch t-tests of success between methods, Holm-corrected.
    pub success_pairwise: Vec<Pairwise>,
    /// Repeated-measures ANOVA of teaching time across methods (a master seed's teachers
    /// teach with every method), with the Greenhouse-Geisser correction.
    pub teaching_time_rm_anova: Option<RmAnova>,
}

/// `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Experiment name.
    pub experiment: String,
    /// Per task and method.
    pub results: Vec<ResultRow>,
    /// Per task: the tests across methods over master seeds.
    pub tests: Vec<TaskTests>,
    /// The drawing camera.
    pub camera: String,
    /// f_phi per camera.
    pub mapping: Vec<super::experiment::CameraMapping>,
    /// (task, method, success with the image path, success with projected perception).
    pub perception_check: Option<(String, String, f64, f64)>,
    /// The configuration.
    pub config: super::experiment::ExperimentConfig,
    /// The user study's tests, when the run was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study: Option<StudyReport>,
    /// Per task: L2D2 taught from drawings on this run's images against the other kind
    /// (with the configuration's `image_check`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub images: Vec<ImageRow>,
}

/// L2D2 on one task taught from drawings on synthetic images against rendered ones.
#[derive(Debug, Clone, Serialize)]
pub struct ImageRow {
    /// Task.
    pub task: String,
    /// Success over rollouts (mean, SEM) with drawings on synthetic images.
    pub synthetic: (f64, f64),
    /// The same on rendered images.
    pub rendered: (f64, f64),
    /// Rollouts of each.
    pub n_rollouts: usize,
    /// Across master seeds, synthetic.
    pub synthetic_seeds: AcrossSeeds,
    /// Across master seeds, rendered.
    pub rendered_seeds: AcrossSeeds,
    /// Synthetic minus rendered, and the two-sided p-value: a paired t-test across master
    /// seeds when there are two or more, else Welch's test over rollouts.
    pub difference: f64,
    /// That p-value.
    pub p: Option<f64>,
    /// Which test gave it.
    pub test: String,
}

fn image_rows(o: &ExperimentOutcome) -> Vec<ImageRow> {
    let synthetic_first = o.config.images == super::experiment::ImageSource::Synthetic;
    let mut rows = Vec::new();
    for task in &o.config.tasks {
        let jobs: Vec<_> = o.image_check.iter().filter(|j| &j.task == task).collect();
        if jobs.is_empty() {
            continue;
        }
        let (mut syn, mut ren): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        // Per master seed, in seed order: each seed's mean over its jobs' rollouts.
        let mut masters: Vec<u64> = jobs.iter().map(|j| j.master).collect();
        masters.sort_unstable();
        masters.dedup();
        let (mut syn_seeds, mut ren_seeds) = (Vec::new(), Vec::new());
        for m in &masters {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for j in jobs.iter().filter(|j| j.master == *m) {
                let (s, r) = if synthetic_first { (&j.this, &j.other) } else { (&j.other, &j.this) };
                a.extend(s);
                b.extend(r);
            }
            syn_seeds.push(mean(&a));
            ren_seeds.push(mean(&b));
            syn.extend(a);
            ren.extend(b);
        }
        let across =
            |v: &[f64]| AcrossSeeds { n: v.len(), mean: mean(v), ci95: mean_ci(v, 0.95).map(|(_, lo, hi)| (lo, hi)) };
        let (p, test) = if masters.len() >= 2 {
            (paired_t(&syn_seeds, &ren_seeds).map(|t| t.p), "paired t-test across master seeds")
        } else {
            (welch_t(&syn, &ren).map(|t| t.p), "Welch's t-test over rollouts (one master seed: not independent)")
        };
        rows.push(ImageRow {
            task: task.clone(),
            synthetic: (mean(&syn), sem(&syn)),
            rendered: (mean(&ren), sem(&ren)),
            n_rollouts: syn.len(),
            synthetic_seeds: across(&syn_seeds),
            rendered_seeds: across(&ren_seeds),
            difference: mean(&syn) - mean(&ren),
            p,
            test: test.into(),
        });
    }
    rows
}

fn images_markdown(r: &Report, s: &mut String) {
    if r.images.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Synthetic against rendered images (Section 4.1)\n");
    let _ = writeln!(
        s,
        "L2D2 taught twice in every job: from drawings on synthetic images (one rendered scene per job, its movable \
         objects moved in the image for every drawing, as the paper does with a photo) and from drawings on a freshly \
         rendered scene each; the same physical demonstrations and held-out configurations.\n"
    );
    let _ = writeln!(
        s,
        "| task | synthetic (rollouts) | rendered (rollouts) | synthetic, across seeds | rendered, across seeds | difference | p |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for row in &r.images {
        let _ = writeln!(
            s,
            "| {} | {:.2} +- {:.2} | {:.2} +- {:.2} | {} | {} | {:+.2} | {} ({}) |",
            row.task,
            row.synthetic.0,
            row.synthetic.1,
            row.rendered.0,
            row.rendered.1,
            interval(&row.synthetic_seeds),
            interval(&row.rendered_seeds),
            row.difference,
            row.p.map_or("-".into(), p_text),
            row.test
        );
    }
    let worse: Vec<&str> = r
        .images
        .iter()
        .filter(|x| x.p.is_some_and(|p| p < 0.05) && x.difference < 0.0)
        .map(|x| x.task.as_str())
        .collect();
    let better: Vec<&str> = r
        .images
        .iter()
        .filter(|x| x.p.is_some_and(|p| p < 0.05) && x.difference > 0.0)
        .map(|x| x.task.as_str())
        .collect();
    let verdict = match (worse.is_empty(), better.is_empty()) {
        (true, true) => "Here it costs nothing measurable: no task differs significantly.".to_string(),
        (false, _) => format!("Here it costs success on {} (p < 0.05).", worse.join(", ")),
        (true, false) => format!("Here synthetic images do better on {} (p < 0.05).", better.join(", ")),
    };
    let _ = writeln!(
        s,
        "\nWhat moving pixels costs: an object moved in the image keeps the size and perspective it had where it was \
         photographed, and its drop shadow stays behind, so the drawer reads its place from pixels that are not exactly \
         how it would look there. {verdict}\n"
    );
}

/// The user study's tests (Section 5.2), as the paper ran them.
#[derive(Debug, Clone, Serialize)]
pub struct StudyReport {
    /// Participants.
    pub users: usize,
    /// Per task: success across methods over every rollout.
    pub success: Vec<StudySuccess>,
    /// Per replicate of the whole study (master seed, training seed): each participant's
    /// teaching time summed over the tasks, across methods.
    pub time: Vec<StudyTime>,
}

/// Success in the user study on one task.
#[derive(Debug, Clone, Serialize)]
pub struct StudySuccess {
    /// Task.
    pub task: String,
    /// One-way ANOVA of success across methods, each rollout one sample (the paper's F(5, 54)
    /// over 10 rollouts a method; here every training and master seed's rollouts).
    pub anova: Option<Anova>,
    /// Post-hoc Welch t-tests for every pair, Holm-corrected.
    pub pairwise: Vec<Pairwise>,
}

/// Teaching time in one replicate of the user study.
#[derive(Debug, Clone, Serialize)]
pub struct StudyTime {
    /// Master seed.
    pub master: u64,
    /// Training seed.
    pub train_seed: u64,
    /// Methods, in the configuration's order.
    pub methods: Vec<String>,
    /// Mean time per participant over the tasks, s, per method.
    pub mean_s: Vec<f64>,
    /// Its SEM over participants.
    pub sem_s: Vec<f64>,
    /// Repeated-measures ANOVA (participants the subjects) with Greenhouse-Geisser.
    pub rm_anova: Option<RmAnova>,
    /// L2D2 against each other method: (method, mean difference L2D2 - method, paired t-test
    /// p, Holm-corrected p).
    pub vs_l2d2: Vec<(String, f64, f64, f64)>,
}

/// The user-study section of the report, from each result's per-participant times.
fn study_report(o: &ExperimentOutcome) -> Option<StudyReport> {
    let study = o.config.study.as_ref()?;
    let success = o
        .config
        .tasks
        .iter()
        .map(|task| {
            let rows: Vec<(&str, Vec<f64>)> = o
                .results
                .iter()
                .filter(|m| &m.task == task)
                .map(|m| (m.method.label(), m.rollouts.iter().map(|x| x.success).collect()))
                .collect();
            let groups: Vec<&[f64]> = rows.iter().map(|(_, v)| v.as_slice()).collect();
            let named: Vec<(&str, &[f64])> = rows.iter().map(|(n, v)| (*n, v.as_slice())).collect();
            StudySuccess { task: task.clone(), anova: one_way_anova(&groups), pairwise: pairwise_holm(&named) }
        })
        .collect();
    let methods: Vec<&l2d2_teach::method::MethodId> = o.config.methods.iter().collect();
    // Replicates: every (master, training seed) the first method has times for.
    let mut replicates: Vec<(u64, u64)> =
        o.results.iter().flat_map(|m| m.user_times_s.iter().map(|(a, b, _)| (*a, *b))).collect();
    replicates.sort_unstable();
    replicates.dedup();
    let time = replicates
        .into_iter()
        .map(|(master, train_seed)| {
            // per_method[j][u]: participant u's time with method j, summed over the tasks.
            let per_method: Vec<Vec<f64>> = methods
                .iter()
                .map(|m| {
                    let mut total = vec![0.0; study.users];
                    for r in o.results.iter().filter(|r| &&r.method == m) {
                        for (_, _, t) in r.user_times_s.iter().filter(|(a, b, _)| (*a, *b) == (master, train_seed)) {
                            for (x, y) in total.iter_mut().zip(t) {
                                *x += y;
                            }
                        }
                    }
                    total
                })
                .collect();
            let data: Vec<Vec<f64>> = (0..study.users).map(|u| per_method.iter().map(|t| t[u]).collect()).collect();
            let names: Vec<String> = methods.iter().map(|m| m.label().to_string()).collect();
            let base = names.iter().position(|n| n == "L2D2");
            let mut vs: Vec<(String, f64, f64, f64)> = Vec::new();
            if let Some(b) = base {
                for (j, n) in names.iter().enumerate().filter(|(j, _)| *j != b) {
                    if let Some(t) = paired_t(&per_method[b], &per_method[j]) {
                        vs.push((n.clone(), mean(&per_method[b]) - mean(&per_method[j]), t.p, f64::NAN));
                    }
                }
                let adjusted = holm(&vs.iter().map(|v| v.2).collect::<Vec<_>>());
                for (v, p) in vs.iter_mut().zip(adjusted) {
                    v.3 = p;
                }
            }
            StudyTime {
                master,
                train_seed,
                mean_s: per_method.iter().map(|t| mean(t)).collect(),
                sem_s: per_method.iter().map(|t| sem(t)).collect(),
                methods: names,
                rm_anova: rm_anova(&data),
                vs_l2d2: vs,
            }
        })
        .collect();
    Some(StudyReport { users: study.users, success, time })
}

/// Builds the report rows.
pub fn report(o: &ExperimentOutcome) -> Report {
    let mut results = Vec::new();
    for r in &o.results {
        let s: Vec<f64> = r.rollouts.iter().map(|x| x.success).collect();
        let names: Vec<String> =
            r.rollouts.first().map(|x| x.segments.iter().map(|g| g.name.clone()).collect()).unwrap_or_default();
        let segments = names
            .iter()
            .enumerate()
            .map(|(k, n)| (n.clone(), mean(&r.rollouts.iter().map(|x| x.segments[k].score).collect::<Vec<_>>())))
            .collect();
        let base = o.results.iter().find(|b| b.task == r.task && b.method.is(Method::L2d2));
        let p = base
            .filter(|_| !r.method.is(Method::L2d2))
            .map(|b| welch_p(&b.rollouts.iter().map(|x| x.success).collect::<Vec<_>>(), &s));
        let per_seed: Vec<f64> = r.seeds.iter().map(|x| x.success_mean).collect();
        results.push(ResultRow {
            task: r.task.clone(),
            method: r.method.label().into(),
            success_mean: mean(&s),
            success_sem: sem(&s),
            n_rollouts: s.len(),
            teaching_time_s: mean(&r.teaching_time_s),
            segments,
            p_vs_l2d2: p,
            seeds: r.seeds.clone(),
            across_seeds: AcrossSeeds {
                n: per_seed.len(),
                mean: mean(&per_seed),
                ci95: mean_ci(&per_seed, 0.95).map(|(_, lo, hi)| (lo, hi)),
            },
            p_vs_l2d2_seeds: None,
            reconstruction: average(&r.diagnostics),
            baseline: average_baseline(&r.baselines),
        });
    }
    let mut tests = Vec::new();
    for task in &o.config.tasks {
        let rows: Vec<&ResultRow> = results.iter().filter(|r| &r.task == task).collect();
        let samples: Vec<(String, Vec<f64>)> =
            rows.iter().map(|r| (r.method.clone(), r.seeds.iter().map(|x| x.success_mean).collect())).collect();
        let groups: Vec<&[f64]> = samples.iter().map(|(_, v)| v.as_slice()).collect();
        let named: Vec<(&str, &[f64])> = samples.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect();
        // Subjects are master seeds, conditions the methods: only seeds every method ran.
        let seeds: Vec<u64> = rows.first().map(|r| r.seeds.iter().map(|x| x.seed).collect()).unwrap_or_default();
        let times: Vec<Vec<f64>> = seeds
            .iter()
            .filter_map(|&sd| {
                rows.iter()
                    .map(|r| r.seeds.iter().find(|x| x.seed == sd).map(|x| x.teaching_time_s))
                    .collect::<Option<Vec<f64>>>()
            })
            .collect();
        tests.push(TaskTests {
            task: task.clone(),
            success_anova: one_way_anova(&groups),
            success_pairwise: pairwise_holm(&named),
            teaching_time_rm_anova: rm_anova(&times),
        });
    }
    for r in results.iter_mut().filter(|r| r.method != Method::L2d2.label()) {
        let t = tests.iter().find(|t| t.task == r.task);
        r.p_vs_l2d2_seeds = t.and_then(|t| {
            t.success_pairwise
                .iter()
                .find(|p| (p.a == "L2D2" && p.b == r.method) || (p.b == "L2D2" && p.a == r.method))
                .map(|p| p.p_holm)
        });
    }
    Report {
        experiment: o.config.experiment.clone(),
        results,
        tests,
        camera: o.camera.clone(),
        mapping: o.mapping.clone(),
        perception_check: o.perception_check.clone(),
        config: o.config.clone(),
        study: study_report(o),
        images: image_rows(o),
    }
}

fn average(d: &[ReconstructionDiagnostics]) -> Option<ReconstructionDiagnostics> {
    if d.is_empty() {
        return None;
    }
    let m = |f: fn(&ReconstructionDiagnostics) -> f64| mean(&d.iter().map(f).collect::<Vec<_>>());
    Some(ReconstructionDiagnostics {
        gripper_point_error_mm: m(|x| x.gripper_point_error_mm),
        gripper_point_height_error_mm: m(|x| x.gripper_point_height_error_mm),
        object_travel_reconstructed_m: m(|x| x.object_travel_reconstructed_m),
        object_travel_intended_m: m(|x| x.object_travel_intended_m),
    })
}

/// The comparison with L2D2: over master seeds (Holm-corrected) when there are two or more,
/// else over rollouts, which the report flags as not independent.
fn verdict(r: &ResultRow, base: &ResultRow) -> String {
    let (p, over) = if r.across_seeds.n >= 2 { (r.p_vs_l2d2_seeds, "seeds, Holm") } else { (r.p_vs_l2d2, "rollouts") };
    let base_mean = if r.across_seeds.n >= 2 { base.across_seeds.mean } else { base.success_mean };
    let mine = if r.across_seeds.n >= 2 { r.across_seeds.mean } else { r.success_mean };
    match p {
        Some(p) if p < 0.05 && base_mean > mine => format!("L2D2 better ({}, {over})", p_is(p)),
        Some(p) if p < 0.05 => format!("L2D2 worse ({}, {over})", p_is(p)),
        Some(p) if p.is_finite() => format!("no significant difference (p = {p:.2}, {over})"),
        _ => "-".into(),
    }
}

fn interval(a: &AcrossSeeds) -> String {
    match a.ci95 {
        Some((lo, hi)) => format!("{:.2} [{:.2}, {:.2}]", a.mean, lo, hi),
        None => format!("{:.2} (1 seed)", a.mean),
    }
}

fn p_text(p: f64) -> String {
    if p < 0.001 { "< 0.001".into() } else { format!("{p:.3}") }
}

/// "p = 0.012", or "p < 0.001" where three decimals would print 0.000.
fn p_is(p: f64) -> String {
    if p < 0.001 { "p < 0.001".into() } else { format!("p = {p:.3}") }
}

/// The across-seed tests of every task, as Markdown.
fn tests_markdown(r: &Report, s: &mut String) {
    let seeds = r.results.first().map_or(0, |x| x.across_seeds.n);
    let _ = writeln!(s, "## Tests across master seeds\n");
    if seeds < 2 {
        let _ = writeln!(
            s,
            "One master seed: the tests below need two or more (`--master-seeds N`). The rollouts of one policy \
             share its teaching data and training, so they are not independent samples and their SEM understates \
             the spread.\n"
        );
        return;
    }
    let _ = writeln!(
        s,
        "Each of the {seeds} master seeds repeats the whole experiment (new teaching data, training and held-out \
         configurations); its mean success is one sample. One-way ANOVA across methods, then Welch's t-test for each \
         pair with Holm's correction; teaching time by repeated-measures ANOVA (the seed's teachers teach with every \
         method) with the Greenhouse-Geisser correction.\n"
    );
    for t in &r.tests {
        match &t.success_anova {
            Some(a) => {
                let _ = writeln!(
                    s,
                    "- **{}**: success F({:.0}, {:.0}) = {:.2}, p {}, eta^2 = {:.2}.",
                    t.task,
                    a.df_between,
                    a.df_within,
                    a.f,
                    p_text(a.p),
                    a.eta_squared
                );
            }
            None => {
                let _ = writeln!(s, "- **{}**: success ANOVA not defined (fewer than two methods).", t.task);
            }
        }
        if let Some(a) = &t.teaching_time_rm_anova {
            let _ = writeln!(
                s,
                "  Teaching time F({:.2}, {:.2}) = {:.2}, p(GG) {} (epsilon {:.2}).",
                a.df1_gg,
                a.df2_gg,
                a.f,
                p_text(a.p_gg),
                a.epsilon_gg
            );
        }
        for p in &t.success_pairwise {
            let _ = writeln!(
                s,
                "  - {} vs {}: difference {:+.2}, t({:.1}) = {:.2}, p {} (Holm {}).",
                p.a,
                p.b,
                p.mean_diff,
                p.df,
                p.t,
                p_text(p.p),
                p_text(p.p_holm)
            );
        }
    }
    let _ = writeln!(s);
}

/// The tasks the paper's short-horizon experiment ran, with its finding for L2D2 against
/// each other method.
fn paper_finding(task: &str, method: &str) -> Option<&'static str> {
    match (task, method) {
        ("lift" | "push", "Teleop") => Some("as good"),
        ("lift" | "push", "L2D2-D") => Some("better"),
        ("lift", "Teleop-min") => Some("better"),
        ("push", "Teleop-min") => Some("as good or better"),
        ("lift", "RT-Traj") => Some("better"),
        ("push", "RT-Traj") => Some("as good"),
        ("lift" | "push", "S2S") => Some("better"),
        ("set-table", "Teleop") => Some("as good"),
        // The user study (Section 5.2), with first-time users.
        ("pick-place" | "scoop", "Teleop") => Some("as good"),
        ("pick-place" | "scoop", "RT-Traj" | "S2S") => Some("better"),
        _ => None,
    }
}

/// The mean of a baseline's per-seed reports.
fn average_baseline(v: &[crate::baseline_method::BaselineReport]) -> Option<crate::baseline_method::BaselineReport> {
    let first = v.first()?;
    let heights: Vec<f64> = v.iter().filter_map(|b| b.height_error_mm).collect();
    Some(crate::baseline_method::BaselineReport {
        training_demos: first.training_demos,
        fit_loss: mean(&v.iter().map(|b| b.fit_loss).collect::<Vec<_>>()),
        demo_success: mean(&v.iter().map(|b| b.demo_success).collect::<Vec<_>>()),
        demo_segments: first
            .demo_segments
            .iter()
            .enumerate()
            .map(|(k, (name, _))| {
                let scores: Vec<f64> = v.iter().filter_map(|b| b.demo_segments.get(k).map(|x| x.1)).collect();
                (name.clone(), mean(&scores))
            })
            .collect(),
        failed_reconstructions: v.iter().map(|b| b.failed_reconstructions).sum(),
        height_error_mm: (!heights.is_empty()).then(|| mean(&heights)),
        sketch_times_s: Vec::new(),
        traces: Vec::new(),
    })
}

/// What the sketch baselines' teachers produced: the demonstrations their reconstructions
/// recorded, and how far off the typed heights were.
fn baselines_markdown(r: &Report, s: &mut String) {
    let rows: Vec<&ResultRow> = r.results.iter().filter(|x| x.baseline.is_some()).collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Sketch baselines: what their reconstructions recorded\n");
    let _ = writeln!(
        s,
        "A sketch baseline fits its mapping on task demonstrations (hindsight sketches of expert runs), then reconstructs \
         each of the teacher's sketches; the reconstruction is rolled out on the robot and the recording is the \
         demonstration the policy learns from. A recording that fails the task still teaches the policy, as it would with \
         a person who does not redraw. Typed heights are the simulated teacher's guesses (personal bias + per-point \
         error, rounded; parameters in the configuration's `heights`). The fit loss is what the plugin's `fit` \
         returns (each method defines its own, so compare it only within a method). A reconstruction that fails \
         (an error, an empty trajectory or one that is not finite) is skipped and counted (summed over training \
         seeds).\n"
    );
    let _ = writeln!(
        s,
        "| task | method | training demos | fit loss | recorded demos that succeed | their segments | failed reconstructions | typed height error |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for row in rows {
        if let Some(b) = &row.baseline {
            let h = b.height_error_mm.map_or("-".to_string(), |h| format!("{h:.0} mm"));
            let segments: Vec<String> = b.demo_segments.iter().map(|(n, v)| format!("{n} {v:.2}")).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} | {:.2} | {} | {} | {h} |",
                row.task,
                row.method,
                b.training_demos,
                b.fit_loss,
                b.demo_success,
                if segments.is_empty() { "-".into() } else { segments.join(", ") },
                b.failed_reconstructions
            );
        }
    }
}

/// L2D2 against every other method on every task, with the paper's finding where the paper
/// ran that task; written for whatever tasks and methods the run had.
fn comparison_markdown(r: &Report, s: &mut String) {
    let c = &r.config;
    let _ = writeln!(s, "## What the paper found, and what this run shows\n");
    let with_l2d2: Vec<&String> =
        c.tasks.iter().filter(|t| r.results.iter().any(|x| &x.task == *t && x.method == "L2D2")).collect();
    if with_l2d2.is_empty() {
        let methods: Vec<&str> = c.methods.iter().map(|m| m.label()).collect();
        let _ = writeln!(
            s,
            "This run has no L2D2 rows (methods: {}), so there is no comparison with the paper's method; the table above \
             is the result.\n",
            methods.join(", ")
        );
        return;
    }
    let short = with_l2d2.iter().any(|t| *t == "lift" || *t == "push");
    let long = with_l2d2.iter().any(|t| *t == "set-table");
    let mut found = String::new();
    if short {
        found.push_str(
            "The paper ran Lift and Push (Section 5.1): it found L2D2 as good as Teleop on both, better than L2D2-D and \
             S2S on both, better than Teleop-min and RT-Traj on Lift, and as good as RT-Traj on Push. ",
        );
    }
    if long {
        found.push_str(
            "The paper ran Set-table as its long-horizon task (Section 5.3): L2D2 (100 drawings + 25 physical) as good as \
             Teleop (125 physical), independent t-test p = 0.441. ",
        );
    }
    if with_l2d2.iter().any(|t| *t == "pick-place" || *t == "scoop") {
        found.push_str(
            "The paper ran Pick-and-Place and Scooping in its user study with first-time users (Section 5.2): L2D2 as \
             good as Teleop on both (post-hoc p = 0.14 and 0.69) and better than RT-Traj and S2S on both. ",
        );
    }
    if found.is_empty() {
        found.push_str("The paper did not run these tasks, so there is no published figure to hold them against. ");
    }
    let _ = writeln!(
        s,
        "{found}Here (p < 0.05 counts as a difference; over master seeds with Holm's correction when there are two or \
         more, else Welch's t-test over rollouts):\n"
    );
    for task in with_l2d2 {
        let get = |m: &str| r.results.iter().find(|x| &x.task == task && x.method == m);
        let Some(base) = get("L2D2") else { continue };
        for row in r.results.iter().filter(|x| &x.task == task && x.method != "L2D2") {
            let paper = match paper_finding(task, &row.method) {
                Some(p) => format!(" (paper: L2D2 {p})"),
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "- {task}: L2D2 {:.2} vs {} {:.2}: {}{paper}.",
                base.success_mean,
                row.method,
                row.success_mean,
                verdict(row, base)
            );
        }
    }
}

/// The user study's section: the design, the paper's tests and whether its hypotheses hold.
fn study_markdown(r: &Report, s: &mut String) {
    let (Some(st), Some(cfg)) = (&r.study, &r.config.study) else { return };
    let _ = writeln!(s, "## User study (Section 5.2)\n");
    let _ = writeln!(
        s,
        "{} simulated first-time users, each at a distance of their own from the expert profiles (log-normal around the \
         novice profile, sd {:.2}), each giving {} demonstrations per method (L2D2: {} drawings + {} physical; Teleop: \
         physical; the sketch baselines: one sketch per demonstration, S2S in two views) in the order of a row of a \
         balanced Latin square; each method already used takes {:.0}% of a participant's remaining extra error away and \
         saves {:.0}% of their time (practice). Every method learns from all participants' demonstrations, pooled. Teaching \
         time is per participant, summed over the tasks.\n",
        st.users,
        cfg.person_sd,
        cfg.demos_per_method,
        cfg.l2d2_drawings,
        cfg.demos_per_method - cfg.l2d2_drawings,
        cfg.skill_gain * 100.0,
        cfg.time_gain * 100.0,
    );
    for t in &st.success {
        match &t.anova {
            Some(a) => {
                let _ = writeln!(
                    s,
                    "- **{}** success, one-way ANOVA over rollouts: F({:.0}, {:.0}) = {:.2}, p {}.",
                    t.task,
                    a.df_between,
                    a.df_within,
                    a.f,
                    p_text(a.p)
                );
            }
            None => {
                let _ = writeln!(s, "- **{}** success: ANOVA not defined.", t.task);
            }
        }
        for p in t.pairwise.iter().filter(|p| p.a == "L2D2" || p.b == "L2D2") {
            let _ = writeln!(
                s,
                "  - {} vs {}: difference {:+.2}, p {} (Holm {}).",
                p.a,
                p.b,
                p.mean_diff,
                p_text(p.p),
                p_text(p.p_holm)
            );
        }
    }
    let _ = writeln!(
        s,
        "\n| replicate (master, training seed) | {} | RM-ANOVA (GG) |",
        st.time.first().map_or(String::new(), |t| t.methods.join(" | "))
    );
    let _ = writeln!(s, "|---|{}---|", "---|".repeat(st.time.first().map_or(0, |t| t.methods.len())));
    for t in &st.time {
        let cells: Vec<String> = t.mean_s.iter().zip(&t.sem_s).map(|(m, e)| format!("{m:.0} +- {e:.0} s")).collect();
        let anova = t.rm_anova.as_ref().map_or("-".to_string(), |a| {
            format!("F({:.2}, {:.2}) = {:.1}, p {}", a.df1_gg, a.df2_gg, a.f, p_text(a.p_gg))
        });
        let _ = writeln!(s, "| {}, {} | {} | {anova} |", t.master, t.train_seed, cells.join(" | "));
    }
    // The paper's hypotheses: over master seeds (each seed's mean one sample, Holm-corrected)
    // when the run has two or more, else over rollouts as the paper tested.
    let seeds = r.config.master_seeds.max(1);
    let mut h1 = Vec::new();
    for t in &st.success {
        let across = r.tests.iter().find(|x| x.task == t.task && seeds >= 2 && !x.success_pairwise.is_empty());
        let pairs = across.map_or(&t.pairwise, |x| &x.success_pairwise);
        for p in pairs.iter().filter(|p| p.a == "L2D2" || p.b == "L2D2") {
            let (other, diff) = if p.a == "L2D2" { (&p.b, p.mean_diff) } else { (&p.a, -p.mean_diff) };
            let holds = if other == "Teleop" { p.p_holm >= 0.05 } else { p.p_holm < 0.05 && diff > 0.0 };
            h1.push(format!(
                "{}: L2D2 vs {other} {} (Holm p {}: {})",
                t.task,
                if diff >= 0.0 { format!("+{diff:.2}") } else { format!("{diff:.2}") },
                p_text(p.p_holm),
                if holds { "holds" } else { "does not hold" }
            ));
        }
    }
    let h1_over = if seeds >= 2 {
        format!("judged across {seeds} master seeds")
    } else {
        "judged over rollouts: one master seed, use --master-seeds to judge across seeds".to_string()
    };
    let h2_all = !st.time.is_empty()
        && st
            .time
            .iter()
            .all(|t| !t.vs_l2d2.is_empty() && t.vs_l2d2.iter().all(|(_, d, _, ph)| *d < 0.0 && *ph < 0.05));
    let _ = writeln!(
        s,
        "\n- **H1** (L2D2 as good as Teleop, better than the sketch baselines; paper: holds on both tasks; {h1_over}): {}.",
        if h1.is_empty() { "no L2D2 comparison in this run".to_string() } else { h1.join("; ") }
    );
    let _ = writeln!(
        s,
        "- **H2** (less teaching time with L2D2 than with every baseline; paper: F(1.42, 15.63) = 119.99, p < 0.05, L2D2 \
         below all): {} in {} of {} replicates (paired t-tests, Holm-corrected).\n",
        if h2_all { "holds" } else { "does not hold" },
        st.time
            .iter()
            .filter(|t| !t.vs_l2d2.is_empty() && t.vs_l2d2.iter().all(|(_, d, _, ph)| *d < 0.0 && *ph < 0.05))
            .count(),
        st.time.len()
    );
}

/// `report.md`.
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let c = &r.config;
    let _ = writeln!(s, "# L2D2 reproduction: {} experiment\n", r.experiment);
    let _ = writeln!(
        s,
        "Simulated UR10 workcell; drawings by a simulated {} drawer on the `{}` camera; physical demonstrations by a \
         simulated tele-operator. {} drawings + {} physical demonstrations for L2D2, {} physical for Teleop; each policy \
         evaluated on the same {} held-out configurations per task, over {} training seeds, for each of {} master seeds \
         (from {}). Perception: {}. Drawings on {} images.\n",
        if c.study.is_some() {
            "first-time (user-study)"
        } else if c.drawer == l2d2_teach::teacher::DrawerProfile::expert() {
            "expert"
        } else if c.drawer == l2d2_teach::teacher::DrawerProfile::novice() {
            "novice"
        } else {
            "custom"
        },
        r.camera,
        c.drawings,
        c.physical_few,
        c.physical_all,
        c.eval_configs,
        c.train_seeds,
        c.master_seeds.max(1),
        c.seed,
        c.perception_label,
        c.images.label(),
    );
    let _ = writeln!(s, "## Success\n");
    let _ = writeln!(
        s,
        "Over rollouts: mean +- SEM. Across master seeds: the mean of the seeds' means and its 95% confidence interval.\n"
    );
    let _ = writeln!(
        s,
        "| task | method | success (rollouts) | n | across seeds | segments | teaching time (model) | vs L2D2 |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for row in &r.results {
        let base = r.results.iter().find(|b| b.task == row.task && b.method == "L2D2");
        let segs = row.segments.iter().map(|(n, v)| format!("{n} {v:.2}")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} +- {:.2} | {} | {} | {} | {:.0} s | {} |",
            row.task,
            row.method,
            row.success_mean,
            row.success_sem,
            row.n_rollouts,
            interval(&row.across_seeds),
            segs,
            row.teaching_time_s,
            base.map(|b| if row.method == "L2D2" { "-".to_string() } else { verdict(row, b) }).unwrap_or_default()
        );
    }
    let _ = writeln!(s, "\n![success](success.png)\n\n![teaching time](teaching_time.png)\n");
    tests_markdown(r, &mut s);
    study_markdown(r, &mut s);
    images_markdown(r, &mut s);
    comparison_markdown(r, &mut s);
    let _ = writeln!(s, "\n## Why: what survives of the drawings\n");
    let _ = writeln!(
        s,
        "Each drawing is reconstructed through f_phi (L2D2-D) or the grounded f_phi' (L2D2). Below, the reconstructed TCP \
         where the gripper buttons were pressed against where the drawer's plan opens or closes the gripper, and how far the \
         task's object travels in the reconstructed demonstrations (moved by the dynamics rules) against how far it goes when \
         the plans are carried out. The drawer's intent is kept only for this measurement; no learner sees it.\n"
    );
    let _ = writeln!(
        s,
        "| task | method | gripper point error | of which height | object travel reconstructed | intended |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for row in r.results.iter().filter(|x| x.reconstruction.is_some()) {
        let d = row.reconstruction.expect("filtered");
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} mm | {:.0} mm | {:.3} m | {:.3} m |",
            row.task,
            row.method,
            d.gripper_point_error_mm,
            d.gripper_point_height_error_mm,
            d.object_travel_reconstructed_m,
            d.object_travel_intended_m
        );
    }
    let _ = writeln!(
        s,
        "\nA single image cannot tell how far along its ray a point lies (the depth the mapping must guess), so the gripper \
         points of a drawing come back as the average position along the ray over W unless the mapping is grounded in the \
         task's states. Where a drawing's motion runs along the camera's rays (lifting, seen from a camera that looks down) \
         it barely shows in the image at all, and the reconstructed objects do not move as the plan would move them: the \
         drawings then teach the policy the reach but not the motion along the rays (a lift, a push seen end-on), and what \
         the policy needs beyond that must come from the physical demonstrations.\n"
    );
    baselines_markdown(r, &mut s);
    let _ = writeln!(s, "\n## The 2D-to-3D mapping f_phi\n");
    let _ = writeln!(
        s,
        "Held-out reconstruction of positions sampled from W, and the information loss the mapping leaves (the fraction of W's variance it does not explain) next to the linear figure I_loss(C) of the same camera (Eq. 4; lambda_3 / sum for the PCA-optimal camera). The paper's Eq. 9 claims nonlinear <= linear.\n"
    );
    let _ = writeln!(s, "| camera | mean error | 95th percentile | I_loss nonlinear | I_loss linear |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for m in &r.mapping {
        let _ = writeln!(
            s,
            "| {} | {:.1} mm | {:.1} mm | {:.4} | {:.4} |",
            m.camera, m.report.mean_error_mm, m.report.p95_error_mm, m.report.i_loss_nonlinear, m.report.i_loss_linear
        );
    }
    if let Some((task, method, img, proj)) = &r.perception_check {
        let _ = writeln!(
            s,
            "\n## Perception check\n\nThe same {method} policy on {task} (first training seed): success {img:.2} with the image path \
             (render, segmenter plugin, centroid) and {proj:.2} with projected object centres plus noise."
        );
    }
    let _ = writeln!(
        s,
        "\n## Notes\n\n- Teaching times come from a model (`TimeModel`), not from timing people.\n\
         - {}\n\
         - L2D2's physical data are tele-operated demonstrations (the paper allows these or corrections of a drawing-trained policy).\n\
         - Differences from the paper's code: no BatchNorm in the policy (inputs and outputs are standardised instead); \
         fewer gradient steps; Adam epsilon 1e-8.",
        match c.images {
            super::experiment::ImageSource::Synthetic => {
                "Drawings are made on synthetic images: one rendered scene per job, its objects moved in the image, as the paper moves segmented objects in a photo."
            }
            super::experiment::ImageSource::Rendered => {
                "Drawings are made on rendered images of freshly sampled scenes; the paper moved segmented objects in a photo (`--images synthetic`)."
            }
        }
    );
    s
}

/// Bars per task, one per method, with optional error bars.
struct Bars<'a> {
    title: String,
    y_desc: &'a str,
    y_max: f64,
    legend: SeriesLabelPosition,
    /// (method, task index, value, error).
    values: Vec<(usize, usize, f64, Option<f64>)>,
}

/// The methods that keep one colour in every chart, in palette order.
fn chart_methods() -> Vec<&'static str> {
    Method::PAPER
        .iter()
        .map(Method::label)
        .chain(l2d2_teach::method::PAPER_BASELINES.iter().map(|(_, label)| *label))
        .chain([Method::L2d2Staged.label(), Method::L2d2Anchored.label()])
        .collect()
}

/// The palette slot of method `mi` of `methods`: a known method's own (the paper's built-in
/// four, its two sketch baselines, L2D2-S, L2D2-A), so it looks the same in every report; other methods
/// (a lab's baselines) take the slots after them in turn.
fn colour_slot(methods: &[&str], mi: usize) -> usize {
    let known = chart_methods();
    match known.iter().position(|m| *m == methods[mi]) {
        Some(k) => k,
        None => known.len() + methods[..mi].iter().filter(|m| !known.contains(m)).count(),
    }
}

fn grouped_bars(path: &Path, tasks: &[String], methods: &[&str], bars: Bars<'_>) -> Result<(), PlotError> {
    // One colour a method: the paper's six, L2D2-S, L2D2-A and two for a lab's own baselines,
    // then colours repeat.
    let colours = crate::plot::PALETTE;
    render_png(path, 900, 520, |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&bars.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..(tasks.len() as f64 - 0.5), 0.0..bars.y_max)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(tasks.len())
            .x_label_formatter(&|x| {
                tasks.get(x.round() as usize).filter(|_| (x - x.round()).abs() < 0.01).cloned().unwrap_or_default()
            })
            .y_desc(bars.y_desc)
            .draw()?;
        let width = 0.8 / methods.len().max(1) as f64;
        for (mi, m) in methods.iter().enumerate() {
            let c = colours[colour_slot(methods, mi) % colours.len()];
            let at = |ti: usize| ti as f64 - 0.4 + width * (mi as f64 + 0.5);
            let mine: Vec<(f64, f64, Option<f64>)> =
                bars.values.iter().filter(|v| v.0 == mi).map(|&(_, ti, y, e)| (at(ti), y, e)).collect();
            chart
                .draw_series(
                    mine.iter()
                        .map(|(x, y, _)| Rectangle::new([(x - width * 0.45, 0.0), (x + width * 0.45, *y)], c.filled())),
                )?
                .label(*m)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
            chart.draw_series(mine.iter().filter_map(|(x, y, e)| {
                e.map(|e| {
                    ErrorBar::new_vertical(*x, (y - e).max(0.0), *y, (y + e).min(bars.y_max), BLACK.stroke_width(2), 8)
                })
            }))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .position(bars.legend)
            .draw()?;
        Ok(())
    })
}

/// Writes the charts: success per method and task (mean and SEM), and teaching time.
pub fn charts(r: &Report, dir: &Path) -> Result<(), PlotError> {
    let tasks: Vec<String> = r.config.tasks.clone();
    let methods: Vec<&str> = r.config.methods.iter().map(|m| m.label()).collect();
    let seeds = r.results.first().map_or(0, |x| x.across_seeds.n);
    let values = |f: &dyn Fn(&ResultRow) -> (f64, Option<f64>)| {
        let mut v = Vec::new();
        for (mi, m) in methods.iter().enumerate() {
            for (ti, t) in tasks.iter().enumerate() {
                if let Some(row) = r.results.iter().find(|x| &x.task == t && x.method == *m) {
                    let (y, e) = f(row);
                    v.push((mi, ti, y, e));
                }
            }
        }
        v
    };
    grouped_bars(
        &dir.join("success.png"),
        &tasks,
        &methods,
        Bars {
            title: if seeds >= 2 {
                format!("{}: success per method (mean, 95% CI over {seeds} master seeds)", r.experiment)
            } else {
                format!("{}: success per method (mean +- SEM over rollouts)", r.experiment)
            },
            y_desc: "success",
            // Room above full success for the legend.
            y_max: 1.35,
            legend: SeriesLabelPosition::UpperRight,
            // With several master seeds the spread that counts is across them.
            values: values(&|x| match x.across_seeds.ci95 {
                Some((lo, hi)) if seeds >= 2 => (x.across_seeds.mean, Some((hi - lo) / 2.0)),
                _ => (x.success_mean, Some(x.success_sem)),
            }),
        },
    )?;
    let minutes = values(&|x| (x.teaching_time_s / 60.0, None));
    let top = minutes.iter().map(|v| v.2).fold(1.0f64, f64::max) * 1.15;
    grouped_bars(
        &dir.join("teaching_time.png"),
        &tasks,
        &methods,
        Bars {
            title: if r.study.is_some() {
                "Teaching time per participant (time model, mean over participants and seeds)".into()
            } else {
                "Teaching time per method (time model, mean over training seeds)".into()
            },
            y_desc: "minutes",
            y_max: top,
            legend: SeriesLabelPosition::UpperLeft,
            values: minutes,
        },
    )
}

/// Writes `report.json`, `report.md`, `success.png` and `teaching_time.png` into `dir`.
pub fn write(o: &ExperimentOutcome, dir: &Path) -> Result<Report, String> {
    let r = report(o);
    let json = serde_json::to_vec_pretty(&r).map_err(|e| e.to_string())?;
    l2d2_core::files::write_atomic(&dir.join("report.json"), &json)
        .map_err(|e| format!("writing {}: {e}", dir.join("report.json").display()))?;
    l2d2_core::files::write_atomic(&dir.join("report.md"), markdown(&r).as_bytes())
        .map_err(|e| format!("writing {}: {e}", dir.join("report.md").display()))?;
    charts(&r, dir).map_err(|e| e.to_string())?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::{colour_slot, p_is, p_text};

    #[test]
    fn a_p_value_below_a_thousandth_prints_as_such() {
        assert_eq!(p_is(0.0004), "p < 0.001");
        assert_eq!(p_text(0.0), "< 0.001");
        assert_eq!(p_is(0.0123), "p = 0.012");
        assert_eq!(p_text(0.5), "0.500");
    }

    #[test]
    fn a_method_keeps_its_colour_whatever_else_runs() {
        let study = ["L2D2", "Teleop", "RT-Traj", "S2S"];
        let short = ["L2D2", "L2D2-D", "Teleop", "Teleop-min", "RT-Traj", "S2S"];
        let slot = |ms: &[&str], m: &str| colour_slot(ms, ms.iter().position(|x| *x == m).unwrap());
        for m in study {
            assert_eq!(slot(&study, m), slot(&short, m), "{m}");
        }
        // A lab's baselines take the slots after the known methods, in turn.
        let labs = ["my-map", "L2D2", "other"];
        assert_eq!((colour_slot(&labs, 0), colour_slot(&labs, 1), colour_slot(&labs, 2)), (8, 0, 9));
        // L2D2-A keeps its own slot, after L2D2-S.
        assert_eq!(slot(&["Teleop", "L2D2-A"], "L2D2-A"), 7);
    }
}
